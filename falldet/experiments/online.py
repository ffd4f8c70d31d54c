"""The online detector block built from the learning layer: what :class:`falldet.sim.detector.FallDetector` runs.

The simulator layer does not import the learning layer; this module (experiments may
import both) injects a fitted detector wrapped in
:class:`~falldet.learn.detectors.OnlineDetector` and the per-sample features of
:class:`~falldet.learn.features.SampleFeatures` (the same code as the offline
:func:`~falldet.learn.features.compute_features`) into the block; a raw-signal detector (the
1D CNN) gets the raw input rows through :class:`~falldet.learn.signals.SignalSelector` instead
(:func:`signal_detector_block`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from falldet.learn.config import EvalConfig
from falldet.learn.detectors import OnlineDetector
from falldet.learn.estimation import StreamingEstimator
from falldet.learn.features import SampleFeatures
from falldet.learn.signals import SignalSelector
from falldet.model import Robot
from falldet.schema import Q_NAMES, FaultType
from falldet.sim.detector import FallDetector


def first_sample_time(ecfg: EvalConfig, fault_type: str, onset: float) -> float:
    """Where the offline selection starts a trajectory: the transient cut, or an incipient push's onset."""
    if fault_type == FaultType.incipient and ecfg.incipient_from_onset:
        return max(ecfg.t_transient, float(onset))
    return ecfg.t_transient


def detector_block(model: Any, feature_names: Sequence[str], n_window: int, *, robot: Robot, period: float,
                   t_start: float, n_monitor: int = 1, measured: bool = False) -> FallDetector:
    """A FallDetector running ``model`` (fitted on windows of ``n_window`` samples of ``feature_names``).

    ``measured`` (``sensors=realistic``): the block reads the Sensors block's measurements
    through a :class:`StreamingEstimator`, as the offline features of such a run do.
    """
    names = tuple(feature_names)
    OnlineDetector(model, n_window, len(names), n_monitor)  # checks the model's width now, not inside the simulation

    def make_stream() -> OnlineDetector:
        return OnlineDetector(model, n_window, len(names), n_monitor)

    def make_estimator() -> StreamingEstimator:
        return StreamingEstimator(robot)

    return FallDetector(SampleFeatures(names, robot), make_stream, robot.model.nq, period=period, t_start=t_start,
                        make_estimator=make_estimator if measured else None)


def signal_detector_block(model: Any, signal_names: Sequence[str], n_window: int, *, period: float, t_start: float,
                          n_monitor: int = 1, measured: bool = False) -> FallDetector:
    """A FallDetector running a raw-signal ``model`` (fitted on windows of ``n_window`` samples of ``signal_names``).

    The block reads the plant's state and contact forces, or with ``measured`` (``sensors=realistic``)
    the Sensors block's measurements, with no estimator: the columns the offline windows were made of.
    """
    names = tuple(signal_names)
    select = SignalSelector(names, "realistic" if measured else "ideal")
    OnlineDetector(model, n_window, len(names), n_monitor)  # checks the model's width now, not inside the simulation

    def make_stream() -> OnlineDetector:
        return OnlineDetector(model, n_window, len(names), n_monitor)

    return FallDetector(select, make_stream, len(Q_NAMES), period=period, t_start=t_start,
                        raw="measurements" if measured else "plant")

