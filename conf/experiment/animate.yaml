# @package _global_
# Watch one push: animation.html in the run dir (viz.live=true: a meshcat server on 127.0.0.1 too).
# animate.trajectory_id=N re-simulates trajectory N of the data set (its recorded fault and pre-push; fault.* ignored);
# animate.model=RUN_DIR runs that experiment's saved detector online (animate.detector=svm|ward, animate.fold=K).
job: animate
fault:
  type: abrupt
  magnitude: 700.0
  onset: 3.0
sim:
  t_final: 6.0
