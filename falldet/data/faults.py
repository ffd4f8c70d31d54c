"""Fault sampling as Section II.C: a pre-push at t = 0, then one abrupt or incipient push, or two
(intermittent: the first within the safe range, the second the fault, as in the lab's Digit data set).

Every draw of trajectory ``i`` comes from ``numpy.random.default_rng([seed, i])``, so a
trajectory's fault depends only on the data set seed and its id, whatever the number
of workers or the order they run in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from falldet.checks import Checked
from falldet.errors import ConfigError
from falldet.schema import DATASET_FAULT_TYPES, SECTOR_AZIMUTHS, FaultType


class PushDirection(StrEnum):
    """``dataset.direction``: which way the pushes go."""

    forward = "forward"  # every push along +x (the paper)
    both = "both"  # the sign drawn per trajectory
    any = "any"  # the azimuth uniform in [0, 360) degrees (a whole 3D robot)
    list = "list"  # the azimuth drawn from dataset.azimuths (a whole 3D robot)




@dataclass
class FaultRanges:
    """Uniform ranges of one fault type (magnitudes in N, times in s)."""

    magnitude: list[float]
    onset: list[float]
    duration: float
    #: the magnitude range's factor at each of schema.SECTOR_AZIMUTHS (forward, 45, ... 315 degrees), interpolated
    #: linearly between them: a whole 3D robot falls from other forces in other directions (+experiment=calibrate3d
    #: writes them); empty: 1 in every direction
    direction_scale: list[float] = field(default_factory=list)


@dataclass
class IntermittentRanges(FaultRanges):
    """Two abrupt-type pulses of ``duration``, each at a uniform time in its own window.

    ``magnitude`` and ``onset`` are the second push (the fault, recorded as ``magnitude``,
    ``onset``); ``first_magnitude`` and ``first_onset`` the first (``first_*`` columns).
    """

    first_magnitude: list[float] = field(default_factory=lambda: [324.2, 514.2])
    first_onset: list[float] = field(default_factory=lambda: [2.0, 3.5])
    t_final: float = 9.0  # s: this fault type's horizon (its second push comes later than an abrupt one)


@dataclass
class DatasetConfig(Checked):
    """What determines a data set (besides the scenario config)."""

    n_per_fault: int = 400
    seed: int = 0
    chunk_size: int = 25
    fault_types: list[FaultType] = field(default_factory=lambda: [FaultType.abrupt, FaultType.incipient])
    direction: PushDirection = PushDirection.forward
    azimuths: list[float] = field(default_factory=list)  # degrees: direction=list draws one of them per trajectory
    t_final: float = 8.0  # s: the 2 s transient cut plus the 6 s kept of safe trajectories
    # Ranges for our robot (paper: 0-320 N abrupt, 0-46 N incipient, 0-159 N pre-push), as
    # `+experiment=calibrate` found them (conf/dataset/calibrated.yaml, which the app uses):
    # around the fall thresholds (610 N abrupt, 61 N incipient) and heel-lift thresholds
    # (467 N, 50 N) so that about half fall and half of the safe ones lift.
    abrupt: FaultRanges = field(default_factory=lambda: FaultRanges([324.2, 896.5], [2.5, 3.5], 0.075))
    incipient: FaultRanges = field(default_factory=lambda: FaultRanges([40.1, 82.0], [2.0, 3.5], 1.0))
    # Intermittent (the Digit data set: two pushes, 1.5 s windows, 2 s apart): we read "2 s apart" as start to
    # start, windows [2.0, 3.5] and [4.0, 5.5] s (a 0.5 s gap; the source we could reach does not say which), so
    # the second push comes at most 2 s later than an abrupt one and t_final 9 s leaves 3.5 s to fall after it
    # (abrupt onset-to-fall is at most 3.0 s). First push: abrupt.magnitude.min up to 0.85 x the 605 N abrupt fall
    # threshold (safe with a margin); second: the abrupt range (about half fall).
    intermittent: IntermittentRanges = field(default_factory=lambda: IntermittentRanges([324.2, 896.5], [4.0, 5.5],
                                                                                       0.075))
    prepush_magnitude: list[float] = field(default_factory=lambda: [0.0, 233.7])
    prepush_duration: float = 0.075
    root: str = "outputs/datasets"  # cache directory, relative to the working directory

    def check(self) -> None:
        """Clear errors for counts and ranges that make no sense (OmegaConf checks the enum choices)."""
        if self.n_per_fault < 1:
            raise ConfigError(f"dataset.n_per_fault must be >= 1, got {self.n_per_fault}")
        if self.chunk_size < 1:
            raise ConfigError(f"dataset.chunk_size must be >= 1, got {self.chunk_size}")
        if self.t_final <= 0:
            raise ConfigError(f"dataset.t_final must be > 0, got {self.t_final}")
        if self.seed < 0:
            raise ConfigError(f"dataset.seed must be >= 0, got {self.seed}")
        kinds = [str(kind) for kind in self.fault_types]
        if not kinds or any(kind not in DATASET_FAULT_TYPES for kind in kinds):
            raise ConfigError(f"dataset.fault_types must be a non-empty list of {list(DATASET_FAULT_TYPES)}, "
                              f"got {kinds}")
        ranges = {"dataset.prepush_magnitude": self.prepush_magnitude}
        for kind in ("abrupt", "incipient", "intermittent"):
            r: FaultRanges = getattr(self, kind)
            ranges[f"dataset.{kind}.magnitude"] = r.magnitude
            ranges[f"dataset.{kind}.onset"] = r.onset
            if r.duration <= 0:
                raise ConfigError(f"dataset.{kind}.duration must be > 0, got {r.duration}")
        i = self.intermittent
        ranges["dataset.intermittent.first_magnitude"] = i.first_magnitude
        ranges["dataset.intermittent.first_onset"] = i.first_onset
        self._check_directions()
        for key, values in ranges.items():
            if len(values) != 2:
                raise ConfigError(f"{key} needs 2 values [min, max], got {list(values)}")
            low, high = values
            if low > high:
                raise ConfigError(f"{key}: range min {low} > max {high}")
            if low < 0:
                raise ConfigError(f"{key}: range must be >= 0, got [{low}, {high}]")
        if i.first_onset[1] + i.duration > i.onset[0]:
            raise ConfigError(f"dataset.intermittent.first_onset {list(i.first_onset)} must end (plus the "
                              f"{i.duration} s push) before dataset.intermittent.onset {list(i.onset)} starts")
        if FaultType.intermittent in kinds and not i.t_final > i.onset[1] + i.duration:
            raise ConfigError(f"dataset.intermittent.t_final must be > the last second push's end "
                              f"{i.onset[1] + i.duration}, got {i.t_final}")


    def _check_directions(self) -> None:
        """``azimuths`` with ``direction=list`` only, finite; each ``direction_scale`` 8 positive factors or none."""
        if (self.direction == PushDirection.list) != bool(self.azimuths):
            raise ConfigError(f"dataset.azimuths (degrees) go with dataset.direction=list and only with it, got "
                              f"direction={self.direction} azimuths={list(self.azimuths)}")
        if not all(math.isfinite(a) for a in self.azimuths):
            raise ConfigError(f"dataset.azimuths must be finite degrees, got {list(self.azimuths)}")
        for kind in ("abrupt", "incipient", "intermittent"):
            scale = list(getattr(self, kind).direction_scale)
            if scale and (len(scale) != len(SECTOR_AZIMUTHS) or not all(math.isfinite(f) and f > 0 for f in scale)):
                raise ConfigError(f"dataset.{kind}.direction_scale needs {len(SECTOR_AZIMUTHS)} factors > 0 (at "
                                  f"{list(SECTOR_AZIMUTHS)} degrees) or none, got {scale}")

    @property
    def sideways(self) -> bool:
        """Some pushes may come from outside the sagittal plane (``any``, or a listed azimuth other than 0, 180)."""
        return self.direction == PushDirection.any or any(a % 360.0 not in (0.0, 180.0) for a in self.azimuths)


def direction_factor(scale: list[float], azimuth: float) -> float:
    """A ``direction_scale``'s factor at ``azimuth`` (degrees), linear between its eight azimuths; 1 when empty."""
    if not scale:
        return 1.0
    return float(np.interp(azimuth % 360.0, [*SECTOR_AZIMUTHS, 360.0], [*scale, scale[0]]))


@dataclass(frozen=True)
class FaultDraw:
    trajectory_id: int
    fault_type: FaultType
    magnitude: float
    onset: float
    duration: float
    prepush_magnitude: float
    first_magnitude: float = math.nan  # intermittent only: the first push
    first_onset: float = math.nan
    azimuth: float = 0.0  # degrees: 0 forward (dataset.direction=forward|both: the sign is the magnitude's)


def horizon(cfg: DatasetConfig, fault_type: FaultType | str) -> float:
    """The simulated horizon (s) of a trajectory of this fault type: ``t_final``, or intermittent's own."""
    return float(cfg.intermittent.t_final) if fault_type == FaultType.intermittent else float(cfg.t_final)


def sample_faults(cfg: DatasetConfig) -> list[FaultDraw]:
    """All trajectories' faults: ids 0.. grouped by fault type in ``cfg.fault_types`` order.

    The azimuth (``direction=any|list``) is drawn after everything else, so the other draws are those of
    ``forward``; its ``direction_scale`` factor scales the fault's magnitude and the pre-push (by the abrupt
    push's factor) and the intermittent first push (by the intermittent one's).
    """
    draws = []
    for k, kind in enumerate(cfg.fault_types):
        r: FaultRanges = getattr(cfg, kind)
        for j in range(cfg.n_per_fault):
            tid = k * cfg.n_per_fault + j
            rng = np.random.default_rng([cfg.seed, tid])
            magnitude = rng.uniform(*r.magnitude)
            onset = rng.uniform(*r.onset)
            prepush = rng.uniform(*cfg.prepush_magnitude)
            sign = 1.0 if cfg.direction != PushDirection.both else float(rng.choice([-1.0, 1.0]))
            first_magnitude = first_onset = math.nan
            if kind == FaultType.intermittent:  # drawn after the others: abrupt and incipient draws are unchanged
                first_magnitude = sign * rng.uniform(*cfg.intermittent.first_magnitude)  # scaled below
                first_onset = rng.uniform(*cfg.intermittent.first_onset)
            azimuth = 0.0
            if cfg.direction == PushDirection.any:
                azimuth = float(rng.uniform(0.0, 360.0))
            elif cfg.direction == PushDirection.list:
                azimuth = float(cfg.azimuths[int(rng.integers(len(cfg.azimuths)))]) % 360.0
            factor, prepush_factor = direction_factor(r.direction_scale, azimuth), direction_factor(
                cfg.abrupt.direction_scale, azimuth)
            if kind == FaultType.intermittent:
                first_magnitude *= factor
            draws.append(FaultDraw(tid, FaultType(kind), sign * magnitude * factor, onset, float(r.duration),
                                   sign * prepush * prepush_factor, float(first_magnitude), float(first_onset),
                                   azimuth))
    return draws
