"""The evaluation settings (everything the evaluation needs besides the data and the detector)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from falldet.errors import ConfigError
from falldet.learn.features import FEATURES_MAIN


@dataclass(frozen=True)
class EvalConfig:
    """Everything the evaluation needs besides the data and the detector (defaults: the paper's)."""

    features: tuple[str, ...] = FEATURES_MAIN
    n_window: int = 10
    n_monitor: int = 1
    n_folds: int = 5
    #: Fraction of the non-test trajectories used for validation (0.25 of 80 % = 20 %: a 60/20/20 split).
    val_fraction: float = 0.25
    seed: int = 0
    max_fpr: float = 0.0
    max_fnr: float = 0.0
    #: Fixed training lead time (s); None searches [0, tlt_max] on a grid of tlt_step.
    tlt: float | None = None
    tlt_max: float = 2.0
    tlt_step: float = 0.03
    #: "top_down": scan the grid from tlt_max down, stop at the first feasible value (exact grid answer);
    #: "grid": evaluate every grid value (exact, and gives the whole FPR/FNR curve);
    #: "coarse_to_fine": every coarse_factor-th value from the top, then bisect above the best feasible one
    #: (exact when the feasible TLTs form an interval at least one coarse step wide).
    search: Literal["top_down", "grid", "coarse_to_fine"] = "top_down"
    coarse_factor: int = 5
    t_transient: float = 2.0
    safe_duration: float | None = 6.0
    incipient_from_onset: bool = True
    on_short: Literal["raise", "drop"] = "drop"
    #: Fit on every train_stride-th window of each training trajectory (1: all, as the paper); scoring
    #: (validation, test) always uses every window.
    train_stride: int = 1
    #: Folds evaluated in parallel (joblib processes; -1: all cores).
    n_jobs: int = 1

    def __post_init__(self) -> None:
        if self.n_monitor < 1 or self.n_window < 1 or self.n_folds < 2:
            raise ConfigError("need n_monitor >= 1, n_window >= 1, n_folds >= 2")
        if self.train_stride < 1 or self.n_jobs == 0:
            raise ConfigError(f"need train_stride >= 1 and n_jobs != 0, got {self.train_stride}, {self.n_jobs}")
        if not 0 < self.val_fraction < 1:
            raise ConfigError(f"val_fraction must be in (0, 1), got {self.val_fraction}")
        if self.tlt_step <= 0 or self.tlt_max < 0:
            raise ConfigError("need tlt_step > 0 and tlt_max >= 0")
        if self.search not in ("top_down", "grid", "coarse_to_fine"):
            raise ConfigError(f"unknown search {self.search!r}")
        object.__setattr__(self, "features", tuple(self.features))

    def tlt_grid(self) -> np.ndarray:
        """The candidate training lead times, ascending, 0 .. tlt_max."""
        n = int(np.floor(self.tlt_max / self.tlt_step + 1e-9))
        return np.round(np.arange(n + 1) * self.tlt_step, 10)
