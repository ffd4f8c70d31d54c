# @package _global_
# Write the data set (dataset.*, sensors=..., generated when missing) as logs in the run dir's logs/ (docs/logs.md):
# logs.format=parquet|csv, logs.per_trajectory=true|false, logs.drop_rates=true (rates computed by detect), with
# outcomes.<format> beside them. Then: +experiment=detect detect.logs=<run dir>/logs detect.model=RUN_DIR.
job: logs
