"""The data layer: fault sampling, parallel cached generation of simulated data sets,
the Parquet store and the calibration of the push ranges. Depends on :mod:`falldet.sim`.
"""
