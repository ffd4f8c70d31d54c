"""The online detector block built from the learning layer: what :class:`falldet.sim.blocks.detector.FallDetector` runs.

The simulator layer does not import the learning layer; this module (experiments may
import both) injects a fitted detector wrapped in
:class:`~falldet.learn.detectors.OnlineDetector` and the per-sample features of
:class:`~falldet.learn.features.SampleFeatures` (the same code as the offline
:func:`~falldet.learn.features.compute_features`) into the block; a raw-signal detector (the
1D CNN) gets the raw input rows through :class:`~falldet.learn.signals.SignalSelector` instead
(:func:`signal_detector_block`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from falldet.learn.config import EvalConfig
from falldet.learn.detectors import OnlineDetector
from falldet.learn.estimation import StreamingEstimator
from falldet.learn.features import SampleFeatures
from falldet.learn.scaling import RobotScale
from falldet.learn.signals import SignalSelector
from falldet.robots.model import Robot
from falldet.schema import Q_NAMES, FaultType
from falldet.sim.blocks.detector import DetectorRecord, FallDetector
from falldet.sim.engine.framework import Context


def first_sample_time(ecfg: EvalConfig, fault_type: str, onset: float) -> float:
    """Where the offline selection starts a trajectory: the transient cut, or an incipient push's onset."""
    if fault_type == FaultType.incipient and ecfg.incipient_from_onset:
        return max(ecfg.t_transient, float(onset))
    return ecfg.t_transient


def detector_block(model: Any, feature_names: Sequence[str], n_window: int, *, robot: Robot, period: float,
                   t_start: float, n_monitor: int = 1, measured: bool = False, ttf: Any = None,
                   scale: RobotScale | None = None) -> FallDetector:
    """A FallDetector running ``model`` (fitted on windows of ``n_window`` samples of ``feature_names``; with
    ``scale``, of dimensionless features).

    ``measured`` (``sensors=realistic``): the block reads the Sensors block's measurements
    through a :class:`StreamingEstimator`, as the offline features of such a run do.
    ``ttf``: a fitted time-to-fall regressor on the same windows, for the block's ``time_to_fall`` output.
    """
    names = tuple(feature_names)
    OnlineDetector(model, n_window, len(names), n_monitor, ttf)  # checks the widths now, not inside the simulation

    def make_stream() -> OnlineDetector:
        return OnlineDetector(model, n_window, len(names), n_monitor, ttf)

    def make_estimator() -> StreamingEstimator:
        return StreamingEstimator(robot)

    return FallDetector(SampleFeatures(names, robot, scale=scale), make_stream, robot.model.nq, period=period,
                        t_start=t_start, make_estimator=make_estimator if measured else None)


class SignalFallDetector(FallDetector):
    """The FallDetector block fed raw signals: ``select(row)`` of the plant's ``[state, contact_forces]`` (the order of
    :data:`~falldet.schema.LOG_TRUE_STATE_COLUMNS`) or, ``measured``, of the Sensors block's measurements.

    No features and no state estimator. It is a subclass here rather than a mode of
    :class:`~falldet.sim.blocks.detector.FallDetector` because every file under ``falldet/sim`` is hashed
    into the data set key (``data/generate.py`` ``SIMULATOR_SOURCES``): editing the block there
    would orphan every cached data set. The ports are the parent's; only what is fed differs.
    """

    def __init__(self, select: SignalSelector, make_stream: Callable[[], OnlineDetector], *, period: float,
                 t_start: float, measured: bool) -> None:
        # The parent declares the measurements port when given an estimator factory; this one makes none.
        super().__init__(select, make_stream, len(Q_NAMES), period=period, t_start=t_start,
                         make_estimator=_no_estimator if measured else None)
        self.select = select

    def _sample(self, ctx: Context) -> None:
        if ctx.time < self.t_start:  # the offline selection's rule, on the logger's sample times
            return
        if self.measured:
            row = self.measurements_port.value(ctx)
        else:
            row = np.concatenate([self.state_port.value(ctx), self.forces_port.value(ctx)])
        record: DetectorRecord = ctx.discrete
        x = self.select(row)
        declared = record.stream.update(x)
        if declared and not math.isfinite(record.t_declare):
            record.t_declare = ctx.time
        record.t.append(ctx.time)
        record.features.append(x)
        record.decision.append(record.stream.last_decision)
        record.declared.append(declared)
        record.ttf.append(math.nan)  # no time-to-fall head on raw signals online


def _no_estimator() -> None:
    """The raw-signal block's 'estimator': none (the record's estimator stays None)."""
    return None


def signal_detector_block(model: Any, signal_names: Sequence[str], n_window: int, *, period: float, t_start: float,
                          n_monitor: int = 1, measured: bool = False) -> SignalFallDetector:
    """A block running a raw-signal ``model`` (fitted on windows of ``n_window`` samples of ``signal_names``).

    The block reads the plant's state and contact forces, or with ``measured`` (``sensors=realistic``)
    the Sensors block's measurements, with no estimator: the columns the offline windows were made of.
    """
    names = tuple(signal_names)
    select = SignalSelector(names, "realistic" if measured else "ideal")
    OnlineDetector(model, n_window, len(names), n_monitor)  # checks the model's width now, not inside the simulation

    def make_stream() -> OnlineDetector:
        return OnlineDetector(model, n_window, len(names), n_monitor)

    return SignalFallDetector(select, make_stream, period=period, t_start=t_start, measured=measured)
