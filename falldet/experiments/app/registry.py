"""The detectors an experiment can name (``detectors=[...]``), how the run config sets them, and its checks.

:data:`DETECTOR_SETTINGS` maps each detector parameter to the run-config key that sets it,
so :func:`make_detector` builds an unfitted detector from the config and
:func:`check_detector_settings` reports a bad setting by its key, before any data is loaded.
:data:`SIGNAL_DETECTORS` read windows of raw signals instead of features (:func:`input_names`).
"""

from __future__ import annotations

from typing import Any

from falldet.errors import ConfigError
from falldet.experiments.app.config import RunConfig
from falldet.learn.detectors import CNNDetector, SVMDetector, ThresholdDetector, WardEffortDetector
from falldet.learn.detectors.support_edge import SUPPORT_EDGE_DETECTORS, SupportEdgeRule
from falldet.learn.signals import signal_columns, whole_signal_columns
from falldet.learn.sklearn_compat import InvalidParameterError, validate_params

Detector = SVMDetector | WardEffortDetector | ThresholdDetector | CNNDetector | SupportEdgeRule

DETECTOR_CLASSES: dict[str, type[Detector]] = {
    "svm": SVMDetector, "ward": WardEffortDetector, "threshold": ThresholdDetector, "cnn": CNNDetector,
    **SUPPORT_EDGE_DETECTORS}
#: The detectors that read windows of raw signals (falldet.learn.signals) rather than of ``features.names``.
SIGNAL_DETECTORS: frozenset[str] = frozenset({"cnn"})
#: The model-based rules (docs/baselines.md): each reads windows of its own support-edge feature.
MODEL_BASED: tuple[str, ...] = tuple(SUPPORT_EDGE_DETECTORS)
#: The one-feature baseline the paper's detectors are compared with (``results.json["baseline"]``).
BASELINE = "threshold"
DETECTORS: tuple[str, ...] = tuple(DETECTOR_CLASSES)
#: Each detector parameter the run config sets, and its key there (the detector's group, or a shared setting).
DETECTOR_SETTINGS: dict[str, dict[str, str]] = {
    "svm": {"C": "svm.C", "gamma": "svm.gamma"},
    "ward": {"n_window": "features.n_window", "ridge": "ward.ridge", "floor": "ward.floor",
             "max_dcor_samples": "ward.max_dcor_samples",
             "random_state": "eval.seed"},
    "threshold": {"n_window": "features.n_window", "span": "threshold.span"},
    "cnn": {"n_window": "features.n_window", "n_conv": "cnn.n_conv", "n_filters": "cnn.n_filters",
            "kernel_size": "cnn.kernel_size", "hidden": "cnn.hidden", "n_epochs": "cnn.n_epochs",
            "batch_size": "cnn.batch_size", "learning_rate": "cnn.learning_rate", "alpha": "cnn.alpha",
            "class_weight": "cnn.class_weight", "backend": "cnn.backend", "random_state": "eval.seed"},
    "capture_point": {"n_window": "features.n_window", "margin": "capture_point.margin"},
    "edge_time": {"n_window": "features.n_window", "bound": "edge_time.bound", "period": "sim.record_period"},
    "cop_edge": {"n_window": "features.n_window", "distance": "cop_edge.distance", "dwell": "cop_edge.dwell"},
}


def _setting(cfg: RunConfig, key: str) -> Any:
    """The value of a dotted run-config key such as ``svm.C``."""
    group, name = key.split(".")
    return getattr(getattr(cfg, group), name)


def make_detector(name: str, cfg: RunConfig) -> Detector:
    """An unfitted detector, its parameters read from the run config as :data:`DETECTOR_SETTINGS` says."""
    if name not in DETECTOR_CLASSES:
        raise ConfigError(f"unknown detector '{name}'; known: {list(DETECTORS)}")
    return DETECTOR_CLASSES[name](**{param: _setting(cfg, key) for param, key in DETECTOR_SETTINGS[name].items()})


def input_names(name: str, cfg: RunConfig) -> tuple[str, ...]:
    """The per-sample columns a detector's windows hold: the raw signals of ``sensors.kind``, a model-based rule's
    feature, or ``features.names``."""
    if name in SIGNAL_DETECTORS:
        return whole_signals(cfg) if cfg.robot.whole else signal_columns(cfg.sensors.kind)
    if name in SUPPORT_EDGE_DETECTORS:
        return (SUPPORT_EDGE_DETECTORS[name].feature,)
    return tuple(cfg.features.names)


def whole_signals(cfg: RunConfig) -> tuple[str, ...]:
    """A whole robot's raw signals (:func:`falldet.learn.signals.whole_signal_columns`) of its samples' columns."""
    from falldet.mujoco.humanoid.sensing import measured_columns
    from falldet.mujoco.humanoid.simulate import sample_columns, standing_humanoid

    humanoid = standing_humanoid(str(cfg.robot.name))[0]
    return whole_signal_columns([*sample_columns(humanoid), *measured_columns(humanoid)], str(cfg.sensors.kind))


def check_detector_settings(name: str, cfg: RunConfig) -> None:
    """Check the detector's settings against its own constraints (``_parameter_constraints``), without fitting.

    Each setting is validated alone, on an otherwise default detector, by the validation
    ``fit`` runs, so that scikit-learn's InvalidParameterError becomes a ConfigError naming
    the config key.
    """
    cls = DETECTOR_CLASSES[name]
    for param, key in DETECTOR_SETTINGS[name].items():
        try:
            validate_params(cls(**{param: _setting(cfg, key)}))
        except InvalidParameterError as exc:
            raise ConfigError(f"{key}: {exc}") from None
    if name == "cop_edge" and cfg.cop_edge.dwell > cfg.features.n_window:
        raise ConfigError(f"cop_edge.dwell: {cfg.cop_edge.dwell} samples at the edge do not fit in a window of "
                          f"features.n_window={cfg.features.n_window}")


__all__ = [
    "BASELINE",
    "DETECTORS",
    "DETECTOR_CLASSES",
    "DETECTOR_SETTINGS",
    "Detector",
    "MODEL_BASED",
    "SIGNAL_DETECTORS",
    "input_names",
    "make_detector",
    "check_detector_settings",
]
