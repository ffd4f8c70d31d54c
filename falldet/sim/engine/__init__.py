"""The generic engine: the block-diagram framework (systems, ports, contexts, builder), the simulator and
its Runge-Kutta steppers and witness-crossing location. Knows nothing of robots.
"""
