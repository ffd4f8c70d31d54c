"""The recordings layer: a robot's logs (tables in the log format, read, checked and resampled) and
``ros/`` (ROS 2 bags through a topic map). May import :mod:`falldet.learn` (its state estimator); the learning
layer never imports this one.
"""
