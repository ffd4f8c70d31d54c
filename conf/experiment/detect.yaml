# @package _global_
# Run a saved detector on logs (docs/logs.md): detect.logs=PATH (a Parquet or CSV log, a ROS 2 bag read through the
# topic map ros=NAME, or a folder of them, with an
# optional outcomes.parquet / outcomes.csv beside them or detect.outcomes=PATH) and detect.model=RUN_DIR (a run of
# +experiment=abrupt|incipient|both|intermittent|all|multiclass); detect.detector=svm|ward|threshold|multiclass-svm|
# multiclass-ward, detect.fold=K. Writes declarations.parquet and results.json (with outcomes: rates, lead, oracle).
job: detect
