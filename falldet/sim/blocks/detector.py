"""FallDetector: a trained fall detector running online in the diagram, one sample per period.

The simulator layer never imports the learning layer (docs/ARCHITECTURE.md), so the
block takes what it runs from its caller: a ``features`` function (state, heel and toe
vertical forces, contact mode -> feature vector; the experiments layer passes
:class:`falldet.learn.features.SampleFeatures`, the same code as the offline features)
and a ``make_stream`` factory of a :class:`StreamingDetector` (the experiments layer
passes those of a :class:`falldet.learn.chain.FittedChain`). The
stream is made in :meth:`FallDetector.initial_discrete_state`, so its window buffer and
latch live in the context, not on the block.

Every ``period`` s from ``t_start`` on (the offline selection's first kept sample: the
transient cut, or an incipient push's onset) it feeds one sample to the stream at the
logger's sample times, and records ``t``, the fed sample, the decision value and the
latched declaration. What is fed is :meth:`FallDetector.fed_sample`'s: the features of the
plant's (or the estimator's) state, forces and contact mode; a subclass feeding other inputs
(the raw signals of a 1D CNN, :mod:`falldet.experiments.runs.online`) overrides that one hook.

Outputs: ``decision`` (the last window's decision value, NaN before the first full window;
<= 0 means faulty), ``declared`` (1 once a fall is
declared, latched) and ``time_to_fall`` (the stream's ``last_ttf``, the predicted time to
fall in s of the last window, when the stream has a time-to-fall regressor, once the detector has declared a
fall: the regressor learnt only on falling trajectories, so it has no answer for "not falling" and its number
means something only after a declaration; NaN before, and for a stream without one).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from falldet.errors import ConfigError
from falldet.schema import CONTACT_FORCE_COLUMNS, MEASURED_COLUMNS
from falldet.sim.engine.framework import Context, System

FeatureFunction = Callable[[np.ndarray, float, float, int], np.ndarray]
_HEEL_Z = CONTACT_FORCE_COLUMNS.index("f_heel_z")
_TOE_Z = CONTACT_FORCE_COLUMNS.index("f_toe_z")


class StateEstimator(Protocol):
    """One measurement in (MEASURED_COLUMNS), the estimated sample out: ``[q, v, CONTACT_FORCE_COLUMNS, mode]``,
    or None while there is no measurement yet (what :class:`falldet.learn.estimation.StreamingEstimator` does)."""

    def update(self, measurement: np.ndarray) -> np.ndarray | None:
        """The estimated sample of one measurement, or None."""


class StreamingDetector(Protocol):
    """One feature sample in, a latched declaration out (what :class:`OnlineDetector` provides).

    A stream may also carry ``last_ttf`` (float, s): the predicted time to fall of its last full window.
    """

    last_decision: float

    def update(self, x: np.ndarray) -> bool:
        """Add one sample; True once a fall is declared (latched)."""


@dataclass
class DetectorRecord:
    """The block's discrete state: the stream and what it saw and said, one entry per fed sample."""

    stream: StreamingDetector
    estimator: StateEstimator | None = None
    t: list[float] = field(default_factory=list)
    features: list[np.ndarray] = field(default_factory=list)
    decision: list[float] = field(default_factory=list)
    declared: list[bool] = field(default_factory=list)
    ttf: list[float] = field(default_factory=list)
    t_declare: float = math.nan

    def table(self) -> dict[str, np.ndarray]:
        """``t``, ``features`` (n, n_features), ``decision``, ``declared`` and ``ttf`` as arrays."""
        n_features = self.features[0].size if self.features else 0
        return {
            "t": np.asarray(self.t, dtype=float),
            "features": np.vstack(self.features) if self.features else np.zeros((0, n_features)),
            "decision": np.asarray(self.decision, dtype=float),
            "declared": np.asarray(self.declared, dtype=bool),
            "ttf": np.asarray(self.ttf, dtype=float),
        }


class FallDetector(System):
    """Computes the features from the plant's outputs and runs a streaming detector on them.

    With ``make_estimator`` (``sensors=realistic``) the block reads the Sensors block's
    ``measurements`` instead of the plant, and the features come from the estimator's state,
    forces and contact mode; the estimator is updated at every sample from the start (its
    odometry needs the whole history), the detector from ``t_start`` on.
    """

    def __init__(self, features: FeatureFunction, make_stream: Callable[[], StreamingDetector], nq: int,
                 period: float = 0.03, t_start: float = 0.0, name: str = "detector",
                 make_estimator: Callable[[], StateEstimator] | None = None, measured: bool | None = None) -> None:
        """``measured`` (default: whether there is an estimator) declares the ``measurements`` input port instead
        of the plant's ``state``, ``contact_forces`` and ``contact_mode`` (measured without an estimator: for a
        subclass whose :meth:`fed_sample` reads the measurements itself)."""
        super().__init__(name)
        if not period > 0:
            raise ConfigError(f"sim.record_period must be > 0, got {period}")
        if t_start < 0:
            raise ConfigError(f"the detector's t_start must be >= 0, got {t_start}")
        self.measured = make_estimator is not None if measured is None else bool(measured)
        if make_estimator is not None and not self.measured:
            raise ConfigError("the detector's state estimator reads measurements: it needs measured=True")
        self.features = features
        self.make_stream = make_stream
        self.nq = int(nq)
        self.period = float(period)
        self.t_start = float(t_start)
        self.make_estimator = make_estimator
        if self.measured:
            self.measurements_port = self.declare_input_port("measurements", len(MEASURED_COLUMNS))
        else:
            self.state_port = self.declare_input_port("state", 2 * self.nq)
            self.forces_port = self.declare_input_port("contact_forces", len(CONTACT_FORCE_COLUMNS))
            self.mode_port = self.declare_input_port("contact_mode", 1)
        self.declare_output_port("decision", 1, self._calc_decision, feedthrough=False)
        self.declare_output_port("declared", 1, self._calc_declared, feedthrough=False)
        self.declare_output_port("time_to_fall", 1, self._calc_time_to_fall, feedthrough=False)
        self.declare_periodic_event(self.period, self._sample)

    def initial_discrete_state(self) -> DetectorRecord:
        """A fresh record per context: a new stream (and estimator), so their state lives in the context."""
        estimator = self.make_estimator() if self.make_estimator is not None else None
        return DetectorRecord(stream=self.make_stream(), estimator=estimator)

    def fed_sample(self, ctx: Context, record: DetectorRecord) -> np.ndarray | None:
        """The sample fed to the stream at this instant, or None (no estimate yet, or before ``t_start``): the
        features of the plant's state, heel and toe vertical forces and contact mode, or of the estimator's
        (updated at every sample from the start: its odometry needs the whole history)."""
        if record.estimator is not None:
            estimate = record.estimator.update(self.measurements_port.value(ctx))
            if estimate is None:
                return None
            n = 2 * self.nq
            state, heel_z, toe_z, mode = estimate[:n], estimate[n + _HEEL_Z], estimate[n + _TOE_Z], int(estimate[-1])
        else:
            forces = self.forces_port.value(ctx)
            state, heel_z, toe_z = self.state_port.value(ctx), forces[_HEEL_Z], forces[_TOE_Z]
            mode = int(self.mode_port.value(ctx)[0])
        if ctx.time < self.t_start:  # the offline selection's rule (t >= t_transient), on the same sample times
            return None
        return self.features(state, heel_z, toe_z, mode)

    def _sample(self, ctx: Context) -> None:
        """Feed :meth:`fed_sample` to the stream and record what it said."""
        record: DetectorRecord = ctx.discrete
        x = self.fed_sample(ctx, record)
        if x is None:
            return
        declared = record.stream.update(x)
        if declared and not math.isfinite(record.t_declare):
            record.t_declare = ctx.time
        record.t.append(ctx.time)
        record.features.append(x)
        record.decision.append(record.stream.last_decision)
        record.declared.append(declared)
        # the countdown belongs to a declaration (``declared`` is latched)
        record.ttf.append(getattr(record.stream, "last_ttf", math.nan) if declared else math.nan)

    def _calc_decision(self, ctx: Context, out: np.ndarray) -> None:
        record: DetectorRecord = ctx.discrete
        out[0] = record.decision[-1] if record.decision else math.nan

    def _calc_time_to_fall(self, ctx: Context, out: np.ndarray) -> None:
        record: DetectorRecord = ctx.discrete
        out[0] = record.ttf[-1] if record.ttf else math.nan

    def _calc_declared(self, ctx: Context, out: np.ndarray) -> None:
        out[0] = 1.0 if math.isfinite(ctx.discrete.t_declare) else 0.0
