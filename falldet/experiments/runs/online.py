"""The online detector block of a fitted chain: what :class:`falldet.sim.blocks.detector.FallDetector` runs.

The simulator layer does not import the learning layer; this module (experiments may import
both) wires a :class:`~falldet.learn.chain.FittedChain` into the block: the chain's streaming
detector (made per trajectory, in the block's context), its per-sample input function (the
features of :class:`~falldet.learn.features.SampleFeatures`, the same code as the offline
features) and, for features of measured signals, its state estimator. A raw-signal chain (the
1D CNN) is fed through :class:`SignalFallDetector`, which overrides only the block's
:meth:`~falldet.sim.blocks.detector.FallDetector.fed_sample` hook.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from falldet.learn.chain import ChainInputs, FittedChain, first_sample_time
from falldet.learn.detectors import OnlineDetector
from falldet.learn.scaling import RobotScale
from falldet.learn.signals import SignalSelector
from falldet.robots.model import Robot
from falldet.schema import Q_NAMES
from falldet.sim.blocks.detector import DetectorRecord, FallDetector
from falldet.sim.engine.framework import Context


class SignalFallDetector(FallDetector):
    """The FallDetector block fed raw signals: ``select(row)`` of the plant's ``[state, contact_forces]`` (the order of
    :data:`~falldet.schema.LOG_TRUE_STATE_COLUMNS`) or, ``measured``, of the Sensors block's measurements.

    No features and no state estimator; the ports, the stream and the record are the parent's.
    """

    def __init__(self, select: SignalSelector, make_stream: Callable[[], OnlineDetector], *, period: float,
                 t_start: float, measured: bool) -> None:
        super().__init__(select, make_stream, len(Q_NAMES), period=period, t_start=t_start, measured=measured)
        self.select = select

    def fed_sample(self, ctx: Context, record: DetectorRecord) -> np.ndarray | None:
        """The chosen signals of this instant's row, from ``t_start`` on."""
        if ctx.time < self.t_start:  # the offline selection's rule, on the logger's sample times
            return None
        if self.measured:
            return self.select(self.measurements_port.value(ctx))
        return self.select(np.concatenate([self.state_port.value(ctx), self.forces_port.value(ctx)]))


def chain_block(chain: FittedChain, *, t_start: float, period: float | None = None) -> FallDetector:
    """The block running ``chain`` from ``t_start`` on, one sample every ``period`` s (default: the chain's).

    A chain of measured signals reads the Sensors block's measurements (the diagram needs
    ``sensors=realistic``), with the chain's state estimator for features; otherwise the
    plant's true state, contact forces and mode.
    """
    period = chain.period if period is None else period
    inputs = chain.inputs
    if inputs.raw:
        return SignalFallDetector(inputs.sample_function(), chain.new_stream, period=period, t_start=t_start,
                                  measured=inputs.measured)
    return FallDetector(inputs.sample_function(), chain.new_stream, inputs.robot.model.nq, period=period,
                        t_start=t_start, make_estimator=inputs.new_estimator if inputs.estimates else None)


def detector_block(model: Any, feature_names: Sequence[str], n_window: int, *, robot: Robot, period: float,
                   t_start: float, n_monitor: int = 1, measured: bool = False, ttf: Any = None,
                   scale: RobotScale | None = None) -> FallDetector:
    """:func:`chain_block` of a bare fitted feature ``model`` (windows of ``n_window`` samples of
    ``feature_names``; ``measured``: of the state estimate, ``scale``: dimensionless; ``ttf``: a time-to-fall
    regressor on the same windows), for callers that hold a model rather than a chain."""
    inputs = ChainInputs(tuple(feature_names), robot, sensing="realistic" if measured else "ideal", scale=scale)
    chain = FittedChain(inputs, model, n_window=n_window, n_monitor=n_monitor, period=period, ttf=ttf)
    return chain_block(chain, t_start=t_start)


__all__ = ["SignalFallDetector", "chain_block", "detector_block", "first_sample_time"]
