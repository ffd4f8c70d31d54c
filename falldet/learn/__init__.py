"""The learning layer: features, sliding windows, training-lead-time labels, detectors,
metrics, splits, the training-lead-time search and the evaluation loop.

It reads tables in the data set schema (:mod:`falldet.schema`) and never imports the
simulator, so the same detectors run on logs of another simulator or a real robot
converted to that schema. Depends on :mod:`falldet.robots.model` and :mod:`falldet.schema` only.
"""
