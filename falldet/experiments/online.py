"""The online detector block built from the learning layer: what :class:`falldet.sim.detector.FallDetector` runs.

The simulator layer does not import the learning layer; this module (experiments may
import both) injects a fitted detector wrapped in
:class:`~falldet.learn.detectors.OnlineDetector` and the per-sample features of
:class:`~falldet.learn.features.SampleFeatures` (the same code as the offline
:func:`~falldet.learn.features.compute_features`) into the block.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from falldet.learn.config import EvalConfig
from falldet.learn.detectors import OnlineDetector
from falldet.learn.estimation import StreamingEstimator
from falldet.learn.features import SampleFeatures
from falldet.learn.scaling import RobotScale
from falldet.model import Robot
from falldet.schema import FaultType
from falldet.sim.detector import FallDetector


def first_sample_time(ecfg: EvalConfig, fault_type: str, onset: float) -> float:
    """Where the offline selection starts a trajectory: the transient cut, or an incipient push's onset."""
    if fault_type == FaultType.incipient and ecfg.incipient_from_onset:
        return max(ecfg.t_transient, float(onset))
    return ecfg.t_transient


def detector_block(model: Any, feature_names: Sequence[str], n_window: int, *, robot: Robot, period: float,
                   t_start: float, n_monitor: int = 1, measured: bool = False,
                   scale: RobotScale | None = None) -> FallDetector:
    """A FallDetector running ``model`` (fitted on windows of ``n_window`` samples of ``feature_names``; with
    ``scale``, of dimensionless features).

    ``measured`` (``sensors=realistic``): the block reads the Sensors block's measurements
    through a :class:`StreamingEstimator`, as the offline features of such a run do.
    """
    names = tuple(feature_names)
    OnlineDetector(model, n_window, len(names), n_monitor)  # checks the model's width now, not inside the simulation

    def make_stream() -> OnlineDetector:
        return OnlineDetector(model, n_window, len(names), n_monitor)

    def make_estimator() -> StreamingEstimator:
        return StreamingEstimator(robot)

    return FallDetector(SampleFeatures(names, robot, scale=scale), make_stream, robot.model.nq, period=period,
                        t_start=t_start, make_estimator=make_estimator if measured else None)
