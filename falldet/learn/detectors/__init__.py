"""Fall detectors on flattened sliding windows (scikit-learn estimators) and their streaming wrapper.

The 1D CNN (:mod:`~falldet.learn.detectors.cnn`) reads windows of raw signals rather than features; the
model-based rules (:mod:`~falldet.learn.detectors.support_edge`) windows of one support-edge feature.

Sign convention shared by all: ``decision_function > 0`` means safe (label +1,
``classes_[1]``), ``<= 0`` faulty (label -1).
"""

from falldet.learn.detectors.cnn import CNNDetector, CNNRegressor
from falldet.learn.detectors.online import OnlineDetector
from falldet.learn.detectors.support_edge import CapturePointDetector, CopEdgeDetector, EdgeTimeDetector
from falldet.learn.detectors.svm import SVMDetector
from falldet.learn.detectors.threshold import ThresholdDetector
from falldet.learn.detectors.ward import WardEffortDetector

__all__ = ["CNNDetector", "CNNRegressor", "CapturePointDetector", "CopEdgeDetector", "EdgeTimeDetector",
           "OnlineDetector", "SVMDetector", "ThresholdDetector", "WardEffortDetector"]
