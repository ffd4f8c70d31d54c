"""The app: the typed config schema, the job table, the detector registry, the sweep callback and the run
directory's artifacts."""
