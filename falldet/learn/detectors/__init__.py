"""Fall detectors on flattened sliding windows (scikit-learn estimators) and their streaming wrapper.

The 1D CNN (:mod:`~falldet.learn.detectors.cnn`) reads windows of raw signals rather than features.

Sign convention shared by all: ``decision_function > 0`` means safe (label +1,
``classes_[1]``), ``<= 0`` faulty (label -1).
"""

from falldet.learn.detectors.cnn import CNNDetector, CNNRegressor
from falldet.learn.detectors.online import OnlineDetector
from falldet.learn.detectors.svm import SVMDetector
from falldet.learn.detectors.threshold import ThresholdDetector
from falldet.learn.detectors.ward import WardEffortDetector

__all__ = ["CNNDetector", "CNNRegressor", "OnlineDetector", "SVMDetector", "ThresholdDetector", "WardEffortDetector"]
