# falldet app config. Pick a job with +experiment=NAME (simulate, ...); every key is
# typed by the dataclasses that falldet/experiments/app/config.py assembles (choices are enums), so a mistyped override
# or an unknown choice is an error naming the allowed values.
defaults:
  - falldet_schema
  - dataset: calibrated
  - variability: none
  - features: default
  - sensors: ideal
  # the topic map of ROS 2 bags (detect.logs=BAG, +experiment=export; docs/logs.md); a whole robot's file picks its own
  - ros: falldet
  # after dataset and ros: a robot's file may set its own push ranges (dataset.*), found by +experiment=calibrate,
  # and a whole robot's its topic map
  - robot: biped4
  - _self_

hydra:
  run:
    dir: outputs/${job}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: outputs/multirun/${job}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
  # After a multirun (-m), sweep_summary.csv / .png in the sweep dir (falldet/experiments/app/sweep.py).
  callbacks:
    sweep_summary:
      _target_: falldet.experiments.app.sweep.SweepSummary
