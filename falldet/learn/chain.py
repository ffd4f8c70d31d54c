"""The fitted chain: every step from a robot's signals to a latched fall declaration, held by one object.

The steps (Sections II.D-III): the state estimate of measured signals (``sensors=realistic``
feature detectors only), the per-sample inputs (the features, optionally dimensionless over
the robot's scales, or a raw-signal detector's signals), sliding windows of ``n_window``
samples, the model's decision value per window (<= 0 faulty) and the declaration latched after
``n_monitor`` consecutive faulty windows.

:class:`ChainInputs` is the front of the chain (what a sample is made of); it needs no model,
so the training pipeline computes its per-sample tables with it before anything is fitted.
:class:`FittedChain` adds the fitted model and its window, latch and sample period, checks
their widths once at construction, and offers the operations its users share: windows and
decisions of a table, per-sample declarations of the samples fed from each trajectory's start
(``+experiment=detect``), and a streaming detector per trajectory with the per-sample input
function and state estimator the online block (:class:`falldet.sim.blocks.detector.FallDetector`)
runs. The offline and streaming paths give the same decisions, sample for sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from falldet.errors import ConfigError, DatasetError
from falldet.learn.config import EvalConfig
from falldet.learn.detectors.multiclass import MulticlassDetector, MulticlassOnlineDetector
from falldet.learn.detectors.online import OnlineDetector
from falldet.learn.estimation import CONTACT_OFF, CONTACT_ON, StreamingEstimator, estimate_states
from falldet.learn.estimation3d import estimate_whole_states
from falldet.learn.features import FEATURES_ALL, SampleFeatures, compute_features
from falldet.learn.features3d import FEATURES_3D, compute_features_3d
from falldet.learn.metrics.outcomes import declaration_times, faulty_from_decision, faulty_run_lengths
from falldet.learn.scaling import RobotScale, dimensionless
from falldet.learn.signals import SignalSelector, raw_signals, signal_columns
from falldet.learn.windows import Windows, make_windows
from falldet.robots.model import Robot
from falldet.robots.whole import WholeBody
from falldet.schema import DECLARATION_COLUMNS, FaultType

#: The parts of a multi-class composite, each with its own features.
_PARTS: tuple[str, ...] = ("identifier", "abrupt", "incipient")


def first_sample_time(ecfg: EvalConfig, fault_type: str, onset: float) -> float:
    """Where the offline selection starts a trajectory: the transient cut, or an incipient push's onset."""
    return start_time(ecfg.t_transient, ecfg.incipient_from_onset, fault_type, onset)


def start_time(t_transient: float, incipient_from_onset: bool, fault_type: str | None, onset: float) -> float:
    """:func:`first_sample_time` from the two settings it reads (``fault_type`` None: not known, the cut)."""
    if fault_type == FaultType.incipient and incipient_from_onset:
        return max(t_transient, float(onset))
    return t_transient


@dataclass(frozen=True)
class ChainInputs:
    """What one sample of a chain is made of, offline from a samples table and online from one sample.

    ``names``: the features (or, ``raw``, the signals of ``sensing``) the windows are made of;
    ``robot``: the nominal model the features and the estimator use; ``sensing``: ``sensors.kind``
    (``realistic``: measured signals, through the state estimator with the contact thresholds
    ``contact_on`` / ``contact_off`` N for a feature chain); ``scale``: features over the robot's
    scales (``features.dimensionless``).
    """

    names: tuple[str, ...]
    robot: Robot = field(repr=False)
    sensing: str = "ideal"
    raw: bool = False
    scale: RobotScale | None = None
    contact_on: float = CONTACT_ON
    contact_off: float = CONTACT_OFF
    #: the samples are a whole 3D robot's (``robot.model=whole``): the features of :mod:`falldet.learn.features3d`,
    #: with ``sensing=realistic`` of the state estimate on ``body``'s kinematics (:mod:`falldet.learn.estimation3d`)
    whole: bool = False
    body: WholeBody | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "names", tuple(self.names))
        signals = signal_columns(self.sensing)  # ConfigError for an unknown sensing
        if self.whole and self.scale is not None:
            raise ConfigError("a whole 3D robot's chain reads its features in SI units (features.dimensionless=false)")
        if self.whole and self.measured and not self.raw and self.body is None:
            raise ConfigError("a whole 3D robot's chain on measured signals needs its body (feet, IMU, trunk)")
        if self.whole and self.raw:  # its signals are named by its joints: checked against a table in table()
            if not self.names:
                raise ConfigError("a whole robot's raw-signal chain needs its signals' names")
            return
        source = signals if self.raw else (FEATURES_3D if self.whole else FEATURES_ALL)
        unknown = [n for n in self.names if n not in source]
        if unknown or not self.names:
            kind = f"{self.sensing} signals" if self.raw else "features"
            raise ConfigError(f"the chain's inputs {unknown or list(self.names)} are not among the {kind}")
        if self.raw and self.scale is not None:
            raise ConfigError("a raw-signal chain has no dimensionless features (scale must be None)")

    @property
    def measured(self) -> bool:
        """The chain reads measured signals (``sensors=realistic``)."""
        return self.sensing == "realistic"

    @property
    def estimates(self) -> bool:
        """The chain's features come from the state estimate of the measured signals."""
        return self.measured and not self.raw

    def table(self, samples: pd.DataFrame) -> pd.DataFrame:
        """``trajectory_id, t`` and the per-sample inputs of a samples table (data set schema): every feature
        (estimated, scaled as set) or every signal of the sensing; the windows pick ``names``."""
        if self.raw and self.whole:
            missing = [n for n in self.names if n not in samples.columns]
            if missing:
                raise DatasetError(f"a raw-signal chain of a whole robot reads {missing[:4]}, which the samples lack"
                                   + (" (a data set made with sensors=ideal)" if self.measured else ""))
            return samples[["trajectory_id", "t", *self.names]]
        if self.raw:
            return raw_signals(samples, self.sensing)
        if self.whole:
            if self.measured:
                samples = estimate_whole_states(samples, self.body, on=self.contact_on, off=self.contact_off)
            return compute_features_3d(samples, mass=self.robot.mass)
        if self.estimates:
            samples = estimate_states(samples, self.robot, on=self.contact_on, off=self.contact_off)
        features = compute_features(samples, self.robot)
        return dimensionless(features, self.scale) if self.scale is not None else features

    def sample_function(self) -> SampleFeatures | SignalSelector:
        """The online input of one sample: the features of (state, heel and toe forces, mode), or, ``raw``, the
        signals picked from the source's row (:data:`~falldet.learn.signals.SIGNAL_SOURCES`)."""
        if self.raw:
            return SignalSelector(self.names, self.sensing)
        if self.whole:
            raise ConfigError("a whole 3D robot's chain has no online input function yet (offline runs only)")
        return SampleFeatures(self.names, self.robot, scale=self.scale)

    def new_estimator(self) -> StreamingEstimator:
        """A state estimator for one trajectory (its odometry and hysteresis start afresh)."""
        return StreamingEstimator(self.robot, on=self.contact_on, off=self.contact_off)


def _check_width(model: Any, what: str, n_window: int, n_features: int) -> None:
    """A model fitted on ``n_window * n_features`` columns (one without ``n_features_in_`` passes)."""
    width = getattr(model, "n_features_in_", n_window * n_features)
    if width != n_window * n_features:
        raise ConfigError(f"{what} was fitted on {width} columns, not n_window * features = {n_window} * "
                          f"{n_features}: trained on other inputs")


@dataclass(frozen=True)
class FittedChain:
    """A fitted detector with everything that turns its inputs into declarations (widths checked here).

    ``model``: a binary detector (``decision_function`` of flattened windows) or a
    :class:`~falldet.learn.detectors.multiclass.MulticlassDetector` (of windows of the pool
    ``inputs.names``); ``period``: the sample period (s) the inputs are at; ``t_transient``
    and ``incipient_from_onset``: where the selection starts a trajectory; ``ttf``: a fitted
    time-to-fall regressor on the same windows (feature chains only), or None.
    """

    inputs: ChainInputs
    model: Any = field(repr=False)
    n_window: int
    n_monitor: int = 1
    period: float = 0.03
    t_transient: float = 2.0
    incipient_from_onset: bool = True
    ttf: Any = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if self.n_window < 1 or self.n_monitor < 1 or not (math.isfinite(self.period) and self.period > 0):
            raise ConfigError(f"a chain needs n_window >= 1, n_monitor >= 1 and period > 0, got {self.n_window}, "
                              f"{self.n_monitor}, {self.period}")
        names = self.inputs.names
        if self.multiclass:
            if self.n_window < 2:
                raise ConfigError(f"a multi-class chain needs n_window >= 2, got {self.n_window}")
            for part in _PARTS:
                part_names = tuple(getattr(self.model, f"{part}_features"))
                missing = [n for n in part_names if n not in names]
                if missing or not part_names:
                    raise ConfigError(f"the {part} model's features {missing or []} are not in the pool {list(names)}")
                _check_width(getattr(self.model, part), f"the {part} model", self.n_window, len(part_names))
        else:
            _check_width(self.model, "the model", self.n_window, len(names))
        if self.ttf is not None:
            if self.inputs.raw or self.multiclass:
                raise ConfigError("a time-to-fall regressor reads the windows of a binary feature chain only")
            width = getattr(self.ttf, "n_features_in_", self.n_window * len(names))
            if width != self.n_window * len(names):
                raise ConfigError(f"the time-to-fall regressor was fitted on {width} columns, not n_window * "
                                  f"n_features = {self.n_window * len(names)}")

    @property
    def names(self) -> tuple[str, ...]:
        """The inputs each window is made of (features, signals, or a composite's pool)."""
        return self.inputs.names

    @property
    def multiclass(self) -> bool:
        """The model is a multi-class composite."""
        return isinstance(self.model, MulticlassDetector)

    def start_time(self, fault_type: str | None = None, onset: float = math.nan) -> float:
        """The first sample fed for a trajectory of this fault type and onset (unknown: the transient cut)."""
        return start_time(self.t_transient, self.incipient_from_onset, fault_type, onset)

    # ------------------------------------------------------------------------- offline: a table at once
    def windows(self, fed: pd.DataFrame) -> Windows:
        """Sliding windows of ``names`` over fed samples (``trajectory_id, t`` and the inputs)."""
        return make_windows(fed, self.names, self.n_window)

    def decisions(self, windows: Windows) -> np.ndarray:
        """The model's decision value of each window (> 0 safe)."""
        if self.multiclass:
            return self.model.decision_function(windows)
        return self.model.decision_function(windows.X)

    def fed_samples(self, table: pd.DataFrame, t_start: pd.Series) -> pd.DataFrame:
        """The rows of a per-sample table fed to the chain (each trajectory from ``t_start[trajectory_id]``),
        sorted; DatasetError for a trajectory shorter than a window."""
        kept = table[table["t"].to_numpy() >= t_start.reindex(table["trajectory_id"]).to_numpy()]
        kept = kept.sort_values(["trajectory_id", "t"], kind="stable")
        counts = kept.groupby("trajectory_id").size().reindex(t_start.index, fill_value=0)
        short = counts[counts < self.n_window]
        if not short.empty:
            tid, n = short.index[0], self.n_window
            more = f"; {len(short)} such trajectories" if len(short) > 1 else ""
            raise DatasetError(f"trajectory {tid} has {short.iloc[0]} samples at the model's period {self.period:g} s "
                               f"from t = {t_start[tid]:g} s, fewer than one window (n_window={n}, "
                               f"{n * self.period:.3g} s){more}")
        return kept

    def declarations(self, fed: pd.DataFrame) -> pd.DataFrame:
        """Per fed sample (sorted, as :meth:`fed_samples` gives): ``trajectory_id, t``, the decision of the window
        ending there (NaN before the first full window), the latched declaration and the trajectory's
        ``t_declare`` (NaN: never) -- what the streaming detector says at each of these samples."""
        windows = self.windows(fed)
        decision = self.decisions(windows)
        tid = fed["trajectory_id"].to_numpy()
        starts = np.flatnonzero(np.r_[True, tid[1:] != tid[:-1]])
        ends = np.r_[starts[1:], len(tid)]
        window_ends = np.concatenate([np.arange(a + self.n_window - 1, b) for a, b in zip(starts, ends, strict=True)])
        value = np.full(len(fed), np.nan)
        value[window_ends] = decision
        faulty = faulty_from_decision(decision)
        hit = pd.Series(faulty_run_lengths(faulty, windows.trajectory_id) >= self.n_monitor)
        declared = np.zeros(len(fed), dtype=bool)
        declared[window_ends] = hit.groupby(windows.trajectory_id).cummax().to_numpy(dtype=bool)
        table = pd.DataFrame({"trajectory_id": tid, "t": fed["t"].to_numpy(dtype=float), "decision": value,
                              "declared": declared})
        t_declare = declaration_times(windows, faulty, self.n_monitor)
        table["t_declare"] = t_declare.reindex(tid).to_numpy(dtype=float)
        return table[list(DECLARATION_COLUMNS)]

    # ------------------------------------------------------------------------- online: a sample at a time
    def new_stream(self) -> OnlineDetector | MulticlassOnlineDetector:
        """A streaming detector for one trajectory: one input sample in, the latched declaration out."""
        if self.multiclass:
            return MulticlassOnlineDetector(self.model, self.names, self.n_window, self.n_monitor)
        return OnlineDetector(self.model, self.n_window, len(self.names), self.n_monitor, self.ttf)

    def sample_function(self) -> SampleFeatures | SignalSelector:
        """The online input of one sample (:meth:`ChainInputs.sample_function`)."""
        return self.inputs.sample_function()

    def new_estimator(self) -> StreamingEstimator | None:
        """A state estimator for one trajectory when the features come from measured signals, else None."""
        return self.inputs.new_estimator() if self.inputs.estimates else None


__all__ = ["ChainInputs", "FittedChain", "first_sample_time", "start_time"]
