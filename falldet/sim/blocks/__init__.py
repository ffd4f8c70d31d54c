"""The blocks of the standing scenario's diagram: plant, PD controller, disturbance, sensors, fall monitor,
logger and the online fall detector.
"""
