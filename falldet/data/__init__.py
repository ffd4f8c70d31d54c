"""Data sets: the Parquet store (and, later, fault sampling, generation and calibration)."""
