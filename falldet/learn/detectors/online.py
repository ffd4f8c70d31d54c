"""Streaming wrapper: one feature sample in, a latched fall declaration out.

The window is a preallocated ring buffer written twice (at ``i`` and ``i + n_window``)
so the last ``n_window`` samples are always one contiguous slice, oldest first: no
copy, no allocation per sample beyond the detector's own arithmetic. A window is faulty
when its decision value is <= 0 (the sign convention of both detectors); the
declaration latches after ``n_monitor`` consecutive faulty windows, until :meth:`reset`.
This reproduces the offline path (:func:`falldet.learn.metrics.declaration_index`) exactly.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from falldet.errors import ConfigError


def make_scorer(detector, n_window: int, n_features: int) -> Callable[[np.ndarray], float]:
    """``window (n_window, n_features) -> decision value``: the detector's fast path if it has one."""
    if hasattr(detector, "online_scorer"):
        return detector.online_scorer()

    def score(window: np.ndarray) -> float:
        return float(detector.decision_function(window.reshape(1, n_window * n_features))[0])

    return score


class OnlineDetector:
    """Feed samples with :meth:`update`; it returns True once a fall is declared (latched)."""

    def __init__(self, detector, n_window: int, n_features: int, n_monitor: int = 1) -> None:
        if n_window < 1 or n_features < 1 or n_monitor < 1:
            raise ConfigError(f"need n_window, n_features, n_monitor >= 1, got {n_window}, {n_features}, {n_monitor}")
        expected = getattr(detector, "n_features_in_", n_window * n_features)
        if expected != n_window * n_features:
            raise ConfigError(
                f"detector was fitted on {expected} columns, not n_window * n_features = {n_window * n_features}"
            )
        self.detector = detector
        self.n_window = n_window
        self.n_features = n_features
        self.n_monitor = n_monitor
        self._score = make_scorer(detector, n_window, n_features)
        self._buffer = np.zeros((2 * n_window, n_features))
        self.reset()

    def reset(self) -> None:
        """Forget the buffer and the declaration (start of a new trajectory)."""
        self._buffer[:] = 0.0
        self._pos = 0
        self.n_seen = 0
        self.n_faulty_run = 0
        self.declared = False
        self.declared_at: int | None = None  # index of the sample at which the declaration latched
        self.last_decision = float("nan")

    def update(self, x: np.ndarray) -> bool:
        """Add one feature sample (length n_features); True if a fall is (or was) declared."""
        n, i = self.n_window, self._pos
        self._buffer[i] = x
        self._buffer[i + n] = x
        i += 1
        self._pos = 0 if i == n else i
        self.n_seen += 1
        if self.n_seen < n:
            return self.declared
        value = self._score(self._buffer[i : i + n])
        self.last_decision = value
        if value <= 0.0:
            self.n_faulty_run += 1
            if not self.declared and self.n_faulty_run >= self.n_monitor:
                self.declared = True
                self.declared_at = self.n_seen - 1
        else:
            self.n_faulty_run = 0
        return self.declared
