"""The multi-class detector of Section IV: a fault-type identifier switching between two fall detectors.

Switching rule: the incipient-fault detector's output is used by default; from the first
window the identifier calls abrupt on, the abrupt-fault detector's output is used, latched
until :meth:`MulticlassOnlineDetector.reset`. The declaration itself is the usual one on
the resulting sequence of faulty windows (``n_monitor`` consecutive ones, latched): a run
of faulty windows may straddle the switch.

Each of the three models reads its own features (a subset of a common pool): the window
of the pool is sliced per model, so per-detector feature selection needs no other change.
:class:`MulticlassDetector` runs offline on :class:`~falldet.learn.windows.Windows`;
:class:`MulticlassOnlineDetector` streams one pool sample at a time with the interface of
:class:`~falldet.learn.detectors.OnlineDetector` and declares at the same sample.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from falldet.errors import ConfigError
from falldet.learn.detectors.online import StreamingDeclarations, make_scorer
from falldet.learn.identifier import identification_times, switched
from falldet.learn.windows import Windows, unflatten


def feature_columns(pool: Sequence[str], names: Sequence[str]) -> np.ndarray:
    """Positions of ``names`` in the feature pool (ConfigError naming the missing ones)."""
    pool = list(pool)
    missing = [n for n in names if n not in pool]
    if missing or not names:
        raise ConfigError(f"features {missing or list(names)} are not in the feature pool {pool}")
    return np.array([pool.index(n) for n in names])


def select_features(windows: Windows, names: Sequence[str]) -> Windows:
    """The same windows restricted to some of their features (in the order given)."""
    cols = feature_columns(windows.feature_names, names)
    X = unflatten(windows.X, windows.n_window)[:, :, cols].reshape(len(windows), -1)
    return Windows(X=X, trajectory_id=windows.trajectory_id, t_start=windows.t_start, t_end=windows.t_end,
                   feature_names=tuple(names), n_window=windows.n_window)


def combine(is_switched: np.ndarray, abrupt_value: np.ndarray, incipient_value: np.ndarray) -> np.ndarray:
    """The switching rule on per-window values: the abrupt detector's where switched, else the incipient's."""
    return np.where(is_switched, abrupt_value, incipient_value)


@dataclass
class MulticlassDetector:
    """Three fitted models and the features each reads (names from the pool of the windows they score)."""

    identifier: Any
    abrupt: Any
    incipient: Any
    identifier_features: tuple[str, ...]
    abrupt_features: tuple[str, ...]
    incipient_features: tuple[str, ...]

    def switched(self, windows: Windows) -> np.ndarray:
        """Per window: has the identifier called abrupt at this window or before in its trajectory (latched)?"""
        decision = self.identifier.decision_function(select_features(windows, self.identifier_features).X)
        return switched(windows, identification_times(windows, decision))

    def decision_function(self, windows: Windows) -> np.ndarray:
        """The composite decision value of each window (> 0 safe), by the switching rule."""
        a = self.abrupt.decision_function(select_features(windows, self.abrupt_features).X)
        i = self.incipient.decision_function(select_features(windows, self.incipient_features).X)
        return combine(self.switched(windows), a, i)


class MulticlassOnlineDetector(StreamingDeclarations):
    """Streaming :class:`MulticlassDetector`: :meth:`update` one pool sample, True once a fall is declared.

    ``pool`` names the features of each sample fed to :meth:`update`. Only the models the
    rule needs are evaluated: the identifier and the incipient detector until the switch,
    the abrupt detector after it.
    """

    def __init__(self, model: MulticlassDetector, pool: Sequence[str], n_window: int, n_monitor: int = 1) -> None:
        if n_window < 2 or n_monitor < 1:
            raise ConfigError(f"need n_window >= 2 and n_monitor >= 1, got {n_window}, {n_monitor}")
        self.model = model
        self.n_window, self.n_monitor = n_window, n_monitor
        self.n_features = len(pool)
        self._cols = {k: feature_columns(pool, getattr(model, f"{k}_features"))
                      for k in ("identifier", "abrupt", "incipient")}
        self._score = {k: make_scorer(getattr(model, k), n_window, len(c)) for k, c in self._cols.items()}
        self._init_stream(n_window, self.n_features, n_monitor)

    def reset(self) -> None:
        """Forget the buffer, the switch and the declaration (start of a new trajectory)."""
        super().reset()
        self.switched = False
        self.switched_at: int | None = None  # index of the sample at which the identifier said abrupt

    def _decision(self, window: np.ndarray, index: int) -> float:
        """The identifier may switch (latched); then the incipient or the abrupt detector decides."""
        if not self.switched and self._score["identifier"](window[:, self._cols["identifier"]]) > 0.0:
            self.switched, self.switched_at = True, index
        which = "abrupt" if self.switched else "incipient"
        return self._score[which](window[:, self._cols[which]])


__all__ = ["MulticlassDetector", "MulticlassOnlineDetector", "combine", "feature_columns", "select_features"]
