"""Witness zero crossings within a step: found at the step's ends, located on its cubic Hermite interpolant.

The simulator checks its witness functions at the end of every accepted step; a sign change in a
witness's direction is a crossing, located in time by Illinois regula falsi on the interpolant built
from the step's end states and end derivatives (no extra derivative evaluations).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

__all__ = ["Crossing", "CrossingSearch", "hermite"]

#: A located crossing: (time, scalar witness index, fraction of the step).
Crossing = tuple[float, int, float]


def hermite(x0: np.ndarray, f0: np.ndarray, x1: np.ndarray, f1: np.ndarray, h: float, s: float) -> np.ndarray:
    """The cubic Hermite interpolant of a step of length h from x0 (slope f0) to x1 (slope f1), at fraction s."""
    h00 = 2 * s**3 - 3 * s**2 + 1
    h10 = s**3 - 2 * s**2 + s
    h01 = -2 * s**3 + 3 * s**2
    h11 = s**3 - s**2
    return h00 * x0 + (h10 * h) * f0 + h01 * x1 + (h11 * h) * f1


class CrossingSearch:
    """Finds and locates the crossings of a diagram's scalar witnesses within a step.

    ``witness_values(t, x)`` evaluates all scalar witnesses at a time and state;
    ``interpolate(x0, x1, h, s)`` is the step's interpolant at fraction s; ``directions`` and
    ``publish_only`` are per scalar witness (the direction: -1 falling, +1 rising, 0 both;
    publish-only: an observer, whose crossing does not cut the step); ``time_tol`` is how
    closely a crossing is located in time (s).
    """

    def __init__(self, witness_values: Callable[[float, np.ndarray], np.ndarray],
                 interpolate: Callable[[np.ndarray, np.ndarray, float, float], np.ndarray],
                 directions: list[int], publish_only: list[bool], time_tol: float) -> None:
        self._witness_values = witness_values
        self._interpolate = interpolate
        self.directions, self.publish_only, self.time_tol = directions, publish_only, time_tol

    def find(self, w0: np.ndarray, w1: np.ndarray, t0: float, h: float, x0: np.ndarray,
             x1: np.ndarray) -> list[Crossing]:
        """The crossings of the step from (t0, x0) to (t0 + h, x1), with witness values w0 and w1 at its
        ends, earliest first."""
        if not w0.size or (w0 * w1).min() > 0.0:
            return []  # no witness changed sign: the common case, one vector operation
        ends = zip(w0.tolist(), w1.tolist(), self.directions, strict=True)
        candidates = [i for i, (a, b, direction) in enumerate(ends)
                      if (direction <= 0 and a > 0.0 and b <= 0.0) or (direction >= 0 and a < 0.0 and b >= 0.0)]
        located = []
        for i in candidates:
            s = self._locate(i, w0[i], w1[i], t0, h, x0, x1)
            located.append((t0 + s * h, i, s))
        return sorted(located)

    def first_acting(self, crossings: list[Crossing]) -> tuple[list[Crossing], Crossing | None]:
        """The observers' crossings before the first crossing that acts, and that one (None if none acts).

        The first acting crossing cuts the step; the observers' crossings before it keep it.
        """
        for i, crossing in enumerate(crossings):
            if not self.publish_only[crossing[1]]:
                return crossings[:i], crossing
        return crossings, None

    def _locate(self, i: int, f_lo: float, f_hi: float, t0: float, h: float, x0: np.ndarray,
                x1: np.ndarray) -> float:
        """Fraction of the step where witness ``i`` first crosses zero: the bracket's far end, within time_tol.

        The Illinois variant of regula falsi on the interpolant (superlinear on a smooth witness:
        a handful of evaluations instead of bisection's ~25), with a bisection step whenever an
        iteration fails to halve the bracket, so it never converges slower than bisection. The
        bracket [lo, hi] keeps lo on the witness's side before the crossing and hi at or past it.
        """
        lo, hi, f_lo, f_hi = 0.0, 1.0, float(f_lo), float(f_hi)
        sign_lo = math.copysign(1.0, f_lo)
        bisect, last = False, 0  # last: the end moved by the previous iteration (-1 lo, +1 hi)
        while (hi - lo) * h > self.time_tol:
            width = hi - lo
            if bisect or f_lo == f_hi:
                mid = 0.5 * (lo + hi)
            else:  # the secant's zero, kept off the bracket's ends
                mid = lo + width * min(max(f_lo / (f_lo - f_hi), 0.01), 0.99)
            value = float(self._witness_values(t0 + mid * h, self._interpolate(x0, x1, h, mid))[i])
            if value * sign_lo > 0.0:
                if last == -1:
                    f_hi *= 0.5  # Illinois: the same end moved twice, so weight the other end down
                lo, f_lo, last = mid, value, -1
            else:
                if last == 1:
                    f_lo *= 0.5
                hi, f_hi, last = mid, value, 1
            bisect = not bisect and (hi - lo) > 0.5 * width
        return hi
