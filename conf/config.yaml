# falldet app config. Pick a job with +experiment=NAME (simulate, ...); every key is
# typed by the dataclasses in falldet/config.py, so a mistyped override is an error.
defaults:
  - falldet_schema
  - _self_

hydra:
  run:
    dir: outputs/${job}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: outputs/multirun/${job}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
