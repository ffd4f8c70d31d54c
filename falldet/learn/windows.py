"""Which samples the detectors see, and sliding windows over them (Section II.D).

Selection rules (all parameters, defaults from the paper):

- the first ``t_transient`` = 2 s of every trajectory are a start-up transient and dropped;
- safe trajectories keep only ``safe_duration`` = 6 s after that cut (t < 8 s);
- incipient trajectories keep only the data from the force onset on ("only the data
  collected after the force is applied is kept", Section II.C), ``incipient_from_onset``;
- falling trajectories keep only samples strictly before ``t_fall`` (a declaration at or
  after the fall is worthless, and the logs stop there anyway).

A window is ``n_window`` consecutive kept samples; one window ends at each sample from
the ``n_window``-th on. Rows of X are the flattened windows, oldest sample first:
``[x_1 (all features), x_2, ..., x_n_window]`` as X_i of Section III.A.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import pandas as pd
from numpy.lib.stride_tricks import sliding_window_view

from falldet.errors import ConfigError, DatasetError
from falldet.schema import OUTCOME_COLUMNS


def check_trajectories(trajectories: pd.DataFrame) -> None:
    missing = [c for c in OUTCOME_COLUMNS if c not in trajectories.columns]
    if missing:
        raise DatasetError(f"trajectories table lacks columns {missing}")
    if trajectories["trajectory_id"].duplicated().any():
        raise DatasetError("trajectories table has duplicate trajectory_id values")
    bad = trajectories["fell"].astype(bool) & ~np.isfinite(trajectories["t_fall"].to_numpy(float))
    if bad.any():
        ids = trajectories.loc[bad, "trajectory_id"].tolist()[:5]
        raise DatasetError(f"falling trajectories without a finite t_fall: {ids}")


def select_samples(
    features_df: pd.DataFrame,
    trajectories: pd.DataFrame,
    *,
    t_transient: float = 2.0,
    safe_duration: float | None = 6.0,
    incipient_from_onset: bool = True,
) -> pd.DataFrame:
    """The rows of ``features_df`` (any per-sample table with ``trajectory_id, t``) the detectors use.

    Returns a copy sorted by ``trajectory_id, t``. ``safe_duration=None`` keeps all of a
    safe trajectory. Samples of trajectories missing from ``trajectories`` are dropped.
    """
    check_trajectories(trajectories)
    if t_transient < 0 or (safe_duration is not None and safe_duration <= 0):
        raise ConfigError(f"need t_transient >= 0 and safe_duration > 0, got {t_transient}, {safe_duration}")
    info = trajectories.set_index("trajectory_id")
    tid = features_df["trajectory_id"].to_numpy()
    known = np.isin(tid, info.index.to_numpy())
    t = features_df["t"].to_numpy(dtype=float)
    fell = info["fell"].astype(bool).reindex(tid).to_numpy(dtype=bool, na_value=False)
    t_fall = info["t_fall"].astype(float).reindex(tid).to_numpy(dtype=float)
    onset = info["onset"].astype(float).reindex(tid).to_numpy(dtype=float)
    incipient = (info["fault_type"].reindex(tid) == "incipient").to_numpy(dtype=bool, na_value=False)

    keep = known & (t >= t_transient)
    if safe_duration is not None:
        keep &= fell | (t < t_transient + safe_duration)
    keep &= ~fell | (t < t_fall)
    if incipient_from_onset:
        keep &= ~incipient | (t >= onset)
    out = features_df.loc[keep]
    return out.sort_values(["trajectory_id", "t"], kind="stable")


@dataclass(frozen=True)
class Windows:
    """Flattened sliding windows and their metadata.

    ``X`` (n_windows, n_window * n_features), oldest sample first; ``trajectory_id``,
    ``t_start`` and ``t_end`` (time of the window's first and last sample) per row.
    Rows of one trajectory are contiguous and in time order.
    """

    X: np.ndarray
    trajectory_id: np.ndarray
    t_start: np.ndarray
    t_end: np.ndarray
    feature_names: tuple[str, ...]
    n_window: int

    def __len__(self) -> int:
        return self.X.shape[0]

    @property
    def n_features(self) -> int:
        """Features per sample."""
        return len(self.feature_names)

    @property
    def meta(self) -> pd.DataFrame:
        """Per-window metadata as a DataFrame (``trajectory_id, t_start, t_end``)."""
        return pd.DataFrame({"trajectory_id": self.trajectory_id, "t_start": self.t_start, "t_end": self.t_end})

    def mask(self, trajectory_ids: Sequence[int] | np.ndarray) -> np.ndarray:
        """Boolean row mask of the windows of the given trajectories."""
        return np.isin(self.trajectory_id, np.asarray(trajectory_ids))

    def subset(self, rows: np.ndarray) -> Windows:
        """The windows selected by a boolean mask or index array (order kept)."""
        return Windows(
            X=self.X[rows],
            trajectory_id=self.trajectory_id[rows],
            t_start=self.t_start[rows],
            t_end=self.t_end[rows],
            feature_names=self.feature_names,
            n_window=self.n_window,
        )

    def for_trajectories(self, trajectory_ids: Sequence[int] | np.ndarray) -> Windows:
        """The windows of the given trajectories."""
        return self.subset(self.mask(trajectory_ids))


def _check_window_arguments(samples: pd.DataFrame, feature_names: tuple[str, ...], n_window: int,
                            on_short: str) -> None:
    """Clear errors for a bad window length, feature list or ``on_short``, and for missing columns."""
    if not isinstance(n_window, int | np.integer) or n_window < 1:
        raise ConfigError(f"n_window must be a positive integer, got {n_window!r}")
    if not feature_names:
        raise ConfigError("need at least one feature")
    if on_short not in ("raise", "drop"):
        raise ConfigError(f"on_short must be 'raise' or 'drop', got {on_short!r}")
    missing = [c for c in ("trajectory_id", "t", *feature_names) if c not in samples.columns]
    if missing:
        raise DatasetError(f"samples lack columns {missing}")


def _check_times(trajectory_id: int, t: np.ndarray, max_gap: float | None) -> None:
    """A trajectory's sample times strictly increase, with no step longer than ``max_gap`` (if given)."""
    if np.any(np.diff(t) <= 0):
        raise DatasetError(f"trajectory {trajectory_id} has repeated or unsorted sample times")
    if max_gap is not None and np.any(np.diff(t) > max_gap):
        raise DatasetError(f"trajectory {trajectory_id} has a gap longer than max_gap={max_gap} s between samples")


def make_windows(
    samples: pd.DataFrame,
    feature_names: Sequence[str],
    n_window: int = 10,
    *,
    on_short: Literal["raise", "drop"] = "raise",
    max_gap: float | None = None,
) -> Windows:
    """Sliding windows of ``n_window`` consecutive samples, one ending at each sample.

    ``samples`` holds ``trajectory_id, t`` and the feature columns (already selected,
    e.g. by :func:`select_samples`). A trajectory with fewer than ``n_window`` samples
    raises DatasetError (``on_short="raise"``) or yields no window (``"drop"``; the
    evaluation then counts it as never declared). ``max_gap`` (s), if given, rejects
    trajectories whose consecutive samples are further apart, i.e. windows that would
    silently span a hole in the log.
    """
    feature_names = tuple(feature_names)
    _check_window_arguments(samples, feature_names, n_window, on_short)
    ordered = samples.sort_values(["trajectory_id", "t"], kind="stable")
    values = ordered[list(feature_names)].to_numpy(dtype=float)
    if not np.isfinite(values).all():
        bad = [name for j, name in enumerate(feature_names) if not np.isfinite(values[:, j]).all()]
        raise DatasetError(f"non-finite values in features {bad}")
    tid = ordered["trajectory_id"].to_numpy()
    t = ordered["t"].to_numpy(dtype=float)
    # Boundaries of each trajectory's block of rows.
    starts = np.flatnonzero(np.r_[True, tid[1:] != tid[:-1]])
    ends = np.r_[starts[1:], len(tid)]
    d = len(feature_names)
    blocks_x, blocks_id, blocks_t0, blocks_t1, short = [], [], [], [], []
    for a, b in zip(starts, ends, strict=True):
        if b - a < n_window:
            short.append((tid[a], b - a))
            continue
        tb = t[a:b]
        _check_times(tid[a], tb, max_gap)
        view = sliding_window_view(values[a:b], (n_window, d))[:, 0]  # (n - m + 1, m, d)
        blocks_x.append(view.reshape(view.shape[0], n_window * d))
        blocks_id.append(np.full(view.shape[0], tid[a]))
        blocks_t0.append(tb[: b - a - n_window + 1])
        blocks_t1.append(tb[n_window - 1 :])
    if short and on_short == "raise":
        listed = ", ".join(f"{i} ({n} samples)" for i, n in short[:5])
        raise DatasetError(
            f"n_window={n_window} is longer than the data of {len(short)} trajectories: {listed}"
            f"{' ...' if len(short) > 5 else ''}; use on_short='drop' or a shorter window"
        )
    if not blocks_x:
        raise DatasetError(f"no trajectory has n_window={n_window} samples; no windows")
    return Windows(X=np.concatenate(blocks_x), trajectory_id=np.concatenate(blocks_id),
                   t_start=np.concatenate(blocks_t0), t_end=np.concatenate(blocks_t1),
                   feature_names=feature_names, n_window=n_window)


def thin_windows(windows: Windows, stride: int) -> Windows:
    """Every ``stride``-th window of each trajectory, counted back from its last (the one nearest the fall).

    Consecutive windows share ``n_window - 1`` samples, so a detector fitted on the
    thinned set sees nearly the same data at a fraction of the cost (SVC fits grow
    faster than linearly with the number of windows).
    """
    if stride < 1:
        raise ConfigError(f"stride must be >= 1, got {stride}")
    if stride == 1 or len(windows) == 0:
        return windows
    tid = windows.trajectory_id
    last = np.r_[tid[1:] != tid[:-1], True]
    # Position counted from the trajectory's last window: reverse cumulative count within each trajectory.
    end_index = np.flatnonzero(last)
    owner_end = end_index[np.searchsorted(end_index, np.arange(len(tid)))]
    return windows.subset((owner_end - np.arange(len(tid))) % stride == 0)


def unflatten(X: np.ndarray, n_window: int) -> np.ndarray:
    """(n, n_window * d) flattened windows -> (n, n_window, d), oldest sample first."""
    X = np.asarray(X)
    if X.ndim != 2 or X.shape[1] % n_window:
        raise DatasetError(f"a flattened window of {X.shape[-1]} values is not {n_window} samples")
    return X.reshape(X.shape[0], n_window, X.shape[1] // n_window)


__all__ = ["Windows", "check_trajectories", "make_windows", "select_samples", "thin_windows", "unflatten"]
