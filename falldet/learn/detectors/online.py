"""Streaming wrapper: one feature sample in, a latched fall declaration out.

The window is a preallocated ring buffer written twice (at ``i`` and ``i + n_window``)
so the last ``n_window`` samples are always one contiguous slice, oldest first: no
copy, no allocation per sample beyond the detector's own arithmetic. A window is faulty
when its decision value is <= 0 (the sign convention of both detectors); the
declaration latches after ``n_monitor`` consecutive faulty windows, until :meth:`reset`.
This reproduces the offline path (:func:`falldet.learn.metrics.outcomes.declaration_index`) exactly.
With a time-to-fall regressor (``ttf``, e.g. :class:`falldet.learn.ttf.TimeToFallRegressor`)
each full window's prediction is ``last_ttf`` (s; NaN before the first full window), the
value the regressor's ``predict`` gives offline.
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


def make_ttf_predictor(regressor, n_window: int, n_features: int) -> Callable[[np.ndarray], float]:
    """``window (n_window, n_features) -> predicted time to fall``: the regressor's fast path if it has one."""
    expected = getattr(regressor, "n_features_in_", n_window * n_features)
    if expected != n_window * n_features:
        raise ConfigError(f"the time-to-fall regressor was fitted on {expected} columns, not n_window * n_features "
                          f"= {n_window * n_features}")
    if hasattr(regressor, "online_predictor"):
        return regressor.online_predictor()

    def predict(window: np.ndarray) -> float:
        return float(regressor.predict(window.reshape(1, n_window * n_features))[0])

    return predict


class SlidingWindow:
    """The last ``n_window`` samples, oldest first, as one contiguous view (a ring buffer written twice)."""

    def __init__(self, n_window: int, n_features: int) -> None:
        self.n_window = n_window
        self._buffer = np.zeros((2 * n_window, n_features))
        self.reset()

    def reset(self) -> None:
        """Empty the window."""
        self._buffer[:] = 0.0
        self._pos = 0
        self.n_seen = 0

    def push(self, x: np.ndarray) -> np.ndarray | None:
        """Add one sample; the full window (a view, valid until the next push), or None while filling."""
        n, i = self.n_window, self._pos
        self._buffer[i] = x
        self._buffer[i + n] = x
        i += 1
        self._pos = 0 if i == n else i
        self.n_seen += 1
        return self._buffer[i : i + n] if self.n_seen >= n else None


class DeclarationLatch:
    """Declares after ``n_monitor`` consecutive faulty decisions (value <= 0) and stays declared until reset."""

    def __init__(self, n_monitor: int) -> None:
        self.n_monitor = n_monitor
        self.reset()

    def reset(self) -> None:
        """Forget the run of faulty decisions and the declaration."""
        self.n_faulty_run = 0
        self.declared = False
        self.declared_at: int | None = None  # index of the sample at which the declaration latched

    def observe(self, value: float, index: int) -> bool:
        """One window's decision value at sample ``index``; True if a fall is (or was) declared."""
        if value <= 0.0:
            self.n_faulty_run += 1
            if not self.declared and self.n_faulty_run >= self.n_monitor:
                self.declared, self.declared_at = True, index
        else:
            self.n_faulty_run = 0
        return self.declared


class StreamingDeclarations:
    """The part every streaming detector shares: the sliding window, the latch and their state.

    A subclass sets ``self._window`` / ``self._latch`` through :meth:`_init_stream` and
    implements :meth:`_decision` (one full window -> decision value); :meth:`update`,
    :meth:`reset` and the read-outs are the same for all.
    """

    def _init_stream(self, n_window: int, n_features: int, n_monitor: int, ttf=None) -> None:
        self._window = SlidingWindow(n_window, n_features)
        self._latch = DeclarationLatch(n_monitor)
        self._ttf = make_ttf_predictor(ttf, n_window, n_features) if ttf is not None else None
        self.reset()

    def _decision(self, window: np.ndarray, index: int) -> float:
        raise NotImplementedError

    def reset(self) -> None:
        """Forget the buffer and the declaration (start of a new trajectory)."""
        self._window.reset()
        self._latch.reset()
        self.last_decision = float("nan")
        self.last_ttf = float("nan")

    @property
    def n_seen(self) -> int:
        """Samples fed since the last reset."""
        return self._window.n_seen

    @property
    def declared(self) -> bool:
        return self._latch.declared

    @property
    def declared_at(self) -> int | None:
        """Index of the sample at which the declaration latched (None before)."""
        return self._latch.declared_at

    def update(self, x: np.ndarray) -> bool:
        """Add one feature sample; True if a fall is (or was) declared."""
        window = self._window.push(x)
        if window is None:
            return self._latch.declared
        index = self._window.n_seen - 1
        if self._ttf is not None:
            self.last_ttf = self._ttf(window)
        self.last_decision = value = self._decision(window, index)
        return self._latch.observe(value, index)


class OnlineDetector(StreamingDeclarations):
    """Feed samples with :meth:`update`; it returns True once a fall is declared (latched).

    ``ttf``: an optional fitted time-to-fall regressor on the same windows (``last_ttf``).
    """

    def __init__(self, detector, n_window: int, n_features: int, n_monitor: int = 1, ttf=None) -> None:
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
        self._init_stream(n_window, n_features, n_monitor, ttf)

    def _decision(self, window: np.ndarray, index: int) -> float:
        return self._score(window)
