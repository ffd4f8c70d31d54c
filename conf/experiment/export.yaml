# @package _global_
# Write the data set (dataset.*, sensors=realistic, generated when missing) as ROS 2 bags in the run dir's bags/,
# one per trajectory, with the topics of the map ros=NAME (default falldet; docs/logs.md "ROS 2 bags"):
# export.storage=mcap|sqlite3, outcomes.parquet beside them. Then:
# +experiment=detect detect.logs=<run dir>/bags detect.model=RUN_DIR.
job: export
