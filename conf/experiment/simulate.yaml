# @package _global_
# One trajectory: standing, the pre-push at t = 0 and one fault (fault.type=abrupt|incipient|none).
job: simulate
fault:
  type: abrupt
  magnitude: 600.0
  onset: 3.0
