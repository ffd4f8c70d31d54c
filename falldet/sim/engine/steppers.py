"""The integration methods: their tableaus and the stepper objects that take trial steps with them.

A stepper takes one trial step of its method from (t, x) and returns the new state and the scaled
error norm; the :class:`~falldet.sim.engine.simulator.Simulator` decides what to do with it (step-size
control, events) and tells the stepper through its hooks (:meth:`Stepper.step_accepted`,
:meth:`Stepper.step_rejected`, :meth:`Stepper.event_handled`, :meth:`Stepper.restart`). What a
method reuses from one trial to the next (the first stage, a lagged Jacobian) lives in its stepper,
so the simulator's loop is the same for every method.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack

from falldet.errors import SimulationError
from falldet.sim.engine.crossings import hermite

__all__ = [
    "BOSH3", "DOPRI5", "JACOBIAN_MAX_AGE", "ROS34PW2", "TABLEAUS", "ExplicitStepper", "RosenbrockStepper",
    "RosenbrockTableau", "Stepper", "Tableau", "make_stepper",
]

#: Rosenbrock: accepted steps a lagged Jacobian serves before it is recomputed (and after an event, one step).
#: At an event the one from before it serves that one step (it was taken off the kink), then a fresh one.
#: A Jacobian taken at a kink of the dynamics (a contact point exactly at touchdown, a friction force at its
#: cap) may miss a stiff term; with it the steps stay stable only when tiny, yet accepted, so only a refresh
#: gets rid of it. Rejected steps do not refresh it: near kinks they are about accuracy, and refreshing there
#: cost more than it saved (10 s compliant trajectory: 0.23 s with, 0.19 s without; ages 5-80 tried, 20 best).
JACOBIAN_MAX_AGE = 20

#: ``derivatives(t, x, out)``: the diagram's dx/dt at (t, x), written into ``out``.
Derivatives = Callable[[float, np.ndarray, np.ndarray], None]


# ----------------------------------------------------------------------------- tableaus
@dataclass(frozen=True)
class Tableau:
    """An explicit embedded Runge-Kutta pair whose last stage is at the new state (FSAL)."""

    name: str
    c: np.ndarray
    a: tuple[np.ndarray, ...]
    b: np.ndarray  # the propagated solution's weights
    e: np.ndarray  # b - b_embedded: the local error estimate's weights
    error_order: int  # order of the embedded solution + 1, for the step-size exponent

    def __post_init__(self) -> None:
        if not (np.array_equal(self.a[-1], self.b[:-1]) and self.b[-1] == 0.0 and self.c[-1] == 1.0):
            raise ValueError(f"tableau {self.name}: the simulator needs an FSAL pair (last stage = new state)")


# Dormand & Prince 1980, Hairer, Norsett & Wanner, Table 5.2: order 5 with an order-4 estimate.
_DP5_B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0.0])
DOPRI5 = Tableau(
    "dopri5",
    np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0]),
    (np.array([]), np.array([1 / 5]), np.array([3 / 40, 9 / 40]), np.array([44 / 45, -56 / 15, 32 / 9]),
     np.array([19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729]),
     np.array([9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656]), _DP5_B[:6]),
    _DP5_B,
    _DP5_B - np.array([5179 / 57600, 0.0, 7571 / 16695, 393 / 640, -92097 / 339200, 187 / 2100, 1 / 40]),
    5,
)
# Bogacki & Shampine 1989: order 3 with an order-2 estimate, three new stages per step.
_BS3_B = np.array([2 / 9, 1 / 3, 4 / 9, 0.0])
BOSH3 = Tableau(
    "bosh3",
    np.array([0.0, 1 / 2, 3 / 4, 1.0]),
    (np.array([]), np.array([1 / 2]), np.array([0.0, 3 / 4]), _BS3_B[:3]),
    _BS3_B,
    _BS3_B - np.array([7 / 24, 1 / 4, 1 / 3, 1 / 8]),
    3,
)


@dataclass(frozen=True)
class RosenbrockTableau:
    """A linearly implicit (Rosenbrock-W) pair with an embedded estimate, in the form without J products.

    Given as published, ``alpha`` (stage states), ``gamma`` (stage Jacobian terms, lower triangular with
    the constant diagonal ``gamma[i, i]``), ``b`` and ``b_hat``, the step is (Hairer & Wanner II, IV.7):
    with ``u = Gamma k``, (I / (h g) - J) u_i = f(t + a_i h, x + sum_j A_ij u_j) + sum_j (C_ij / h) u_j,
    x_new = x + sum_i m_i u_i, where A = alpha Gamma^-1, C = diag(1 / g) - Gamma^-1, m = b Gamma^-1.
    The derived arrays are computed here from the published ones. A W-method keeps its order for any
    matrix J, which is why :class:`RosenbrockStepper` may reuse a lagged Jacobian of the whole closed
    loop for several steps. The right-hand side must not depend on time between step boundaries
    (inputs here change only at breakpoints), so the time-derivative term is left out.
    """

    name: str
    alpha: np.ndarray
    gamma: np.ndarray
    b: np.ndarray
    b_hat: np.ndarray
    error_order: int  # order of the embedded solution + 1

    @property
    def g(self) -> float:
        return float(self.gamma[0, 0])

    @property
    def stage_a(self) -> np.ndarray:
        return np.tril(self.alpha @ np.linalg.inv(self.gamma), -1)

    @property
    def stage_c(self) -> np.ndarray:
        return np.tril(np.diag(1.0 / np.diag(self.gamma)) - np.linalg.inv(self.gamma), -1)

    @property
    def stage_times(self) -> np.ndarray:
        return self.alpha.sum(axis=1)

    @property
    def m(self) -> np.ndarray:
        return self.b @ np.linalg.inv(self.gamma)

    @property
    def e(self) -> np.ndarray:
        return (self.b - self.b_hat) @ np.linalg.inv(self.gamma)


# Rang & Angermann 2005 (BIT 45), ROS34PW2: 4 stages, order 3 as a W-method, embedded order 2, L-stable,
# stiffly accurate.
_G = 4.3586652150845900e-01
ROS34PW2 = RosenbrockTableau(
    "ros34pw2",
    np.array([[0.0, 0.0, 0.0, 0.0],
              [8.7173304301691801e-01, 0.0, 0.0, 0.0],
              [8.4457060015369423e-01, -1.1299064236484185e-01, 0.0, 0.0],
              [0.0, 0.0, 1.0, 0.0]]),
    np.array([[_G, 0.0, 0.0, 0.0],
              [-8.7173304301691801e-01, _G, 0.0, 0.0],
              [-9.0338057013044082e-01, 5.4180672388095326e-02, _G, 0.0],
              [2.4212380706095346e-01, -1.2232505839045147e+00, 5.4526025533510214e-01, _G]]),
    np.array([2.4212380706095346e-01, -1.2232505839045147e+00, 1.5452602553351020e+00, _G]),
    np.array([3.7810903145819369e-01, -9.6042292212423178e-02, 0.5, 2.1793326075422950e-01]),
    3,
)
#: The simulator's methods by ``sim.method`` name; ``auto`` (None) picks ros34pw2 for a diagram with a
#: stiff block (one that calls ``declare_stiff``: the compliant ground) and dopri5 otherwise.
TABLEAUS: dict[str, Tableau | RosenbrockTableau | None] = {t.name: t for t in (DOPRI5, BOSH3, ROS34PW2)}
TABLEAUS["auto"] = None


# ----------------------------------------------------------------------------- steppers
class Stepper:
    """Trial steps of one method, and what it reuses between them.

    ``f0`` and ``f1`` are the derivatives at the ends of the last trial step (the slopes of its
    Hermite interpolant, :meth:`interpolate`); after :meth:`step_accepted` ``f0`` is the derivative
    at the new state. The work arrays are allocated once, at construction.
    """

    #: After a rejection the next accepted step may grow h by at most this factor.
    max_growth_after_rejection = math.inf
    #: The witnesses may read the outputs an accepted trial's last evaluation left, the derivative at its end
    #: (t_hi, x_new), when the step does not end on a boundary (ros34pw2; the explicit pairs evaluate them again).
    end_outputs_current = False

    def __init__(self, tableau: Tableau | RosenbrockTableau, n: int, derivatives: Derivatives, *, rtol: float,
                 atol: float) -> None:
        self.tableau = tableau
        self.error_exponent = -1.0 / tableau.error_order  # of the step-size factor 0.9 err^exponent
        self._derivatives = derivatives
        self.rtol, self.atol = rtol, atol
        self._k = np.zeros((len(tableau.b), n))  # the stages
        self._stage, self._err, self._scale = np.zeros(n), np.zeros(n), np.zeros(n)  # work arrays of a step
        self.f0, self.f1 = self._k[0], self._k[-1]
        self._fsal_valid = False  # f0 is the derivative at the next trial's start

    def try_step(self, t: float, x: np.ndarray, h: float, t_hi: float) -> tuple[np.ndarray, float]:
        """One trial step from (t, x): the new state (a new array) and the scaled error norm.

        Stages are evaluated at times up to ``t_hi``: t + h, or just below it when the step ends
        on a breakpoint or discrete update, so that no stage sees the input of the next interval
        (a push that starts at t + h); the derivative at the end is then the interval's left limit.
        """
        raise NotImplementedError

    def retry(self, t: float, x: np.ndarray, h: float, t_hi: float) -> tuple[np.ndarray, float]:
        """A trial step from the start of the last one, (t, x), with another h: its first stage is reused."""
        self._fsal_valid = True
        return self.try_step(t, x, h, t_hi)

    def interpolate(self, x0: np.ndarray, x1: np.ndarray, h: float, s: float) -> np.ndarray:
        """The last trial step's cubic Hermite interpolant at fraction s of it (a new array)."""
        return hermite(x0, self.f0, x1, self.f1, h, s)

    # hooks: the simulator tells the stepper what became of its trial step
    def step_rejected(self) -> None:
        """The trial step was too long: the next one starts at the same state, whose derivative is in ``f0``."""
        self._fsal_valid = True

    def step_accepted(self, h: float, at_stop: bool) -> None:
        """The trial step of length h was taken; ``at_stop``: it ended on a boundary where inputs may jump."""
        self.f0[:] = self.f1
        self._fsal_valid = not at_stop  # at a boundary the last stage had the inputs before it

    def event_handled(self) -> None:
        """The step was cut at a witness crossing and its handler ran: the dynamics may have changed there."""
        self._fsal_valid = False

    def restart(self) -> None:
        """The state or the dynamics changed outside a step (a new run, a discrete update): reuse nothing."""
        self._fsal_valid = False

    def _error_norm(self, x: np.ndarray, x_new: np.ndarray, err: np.ndarray) -> float:
        """RMS of ``err`` scaled by ``atol + rtol * max(|x|, |x_new|)`` (``err`` is overwritten)."""
        scale = self._scale
        np.abs(x, out=scale)
        np.maximum(scale, np.abs(x_new), out=scale)
        scale *= self.rtol
        scale += self.atol
        err /= scale
        return math.sqrt(float(err @ err) / x.size)


class ExplicitStepper(Stepper):
    """An explicit embedded Runge-Kutta pair (dopri5, bosh3), first same as last.

    The pairs are FSAL: the last stage is at the new state (its row of ``a`` is ``b``), so the
    new state is that stage's, bit for bit, and the witness check and the next step's first
    stage that follow see exactly the state the last stage evaluated (their memos hit). The
    first and last stages are ``f0`` and ``f1``; accepting a step copies the last into the first.
    """

    tableau: Tableau

    def try_step(self, t: float, x: np.ndarray, h: float, t_hi: float) -> tuple[np.ndarray, float]:
        k = self._k
        if not self._fsal_valid:
            self._derivatives(t, x, k[0])
        tab = self.tableau
        stage = self._stage
        for i in range(1, len(tab.c)):
            np.dot(tab.a[i], k[:i], out=stage)
            stage *= h
            stage += x
            self._derivatives(min(t + tab.c[i] * h, t_hi), stage, k[i])
        x_new = stage.copy()
        if not x.size:
            return x_new, 0.0
        err = self._err
        np.dot(tab.e, k, out=err)
        return x_new, h * self._error_norm(x, x_new, err)


class RosenbrockStepper(Stepper):
    """A linearly implicit Rosenbrock-W pair (ros34pw2) with a lagged finite-difference Jacobian.

    The Jacobian is reused while it serves: it is recomputed after :data:`JACOBIAN_MAX_AGE`
    accepted steps shorter than ``max_step``, after a :meth:`restart`, and around events (the one
    from before an event serves the first step after it, then a fresh one is taken there).
    """

    tableau: RosenbrockTableau
    max_growth_after_rejection = 1.0  # no growth right after a rejection (Hairer & Wanner II, IV.8)
    end_outputs_current = True

    def __init__(self, tableau: RosenbrockTableau, n: int, derivatives: Derivatives, *, rtol: float, atol: float,
                 max_step: float, count_jacobian: Callable[[], None]) -> None:
        super().__init__(tableau, n, derivatives, rtol=rtol, atol=atol)
        self.max_step = max_step
        self._count_jacobian = count_jacobian
        a, c = tableau.stage_a, tableau.stage_c
        self._coefficients = (tableau.g, [a[i, :i] for i in range(len(a))], [c[i, :i] for i in range(len(c))],
                              tableau.stage_times, tableau.m, tableau.e)
        self.f0, self.f1 = np.zeros(n), np.zeros(n)
        self._jac, self._w = np.zeros((n, n)), np.zeros((n, n))  # the Jacobian, the step matrix (LU in place)
        self._identity = np.eye(n)
        self._jac_valid = False  # the Jacobian may be reused (lagged: computed at an earlier state)
        self._jac_age = 0  # accepted steps since it was computed
        self._jac_at_event = False  # the next one is computed at an event's state

    def try_step(self, t: float, x: np.ndarray, h: float, t_hi: float) -> tuple[np.ndarray, float]:
        """One trial Rosenbrock-W step (see :class:`RosenbrockTableau`): one LU of I / (h g) - J, one
        derivative per stage; on success also the derivative at the new state (the next step's first
        stage and the interpolant's end slope)."""
        g, a_rows, c_rows, times, m, e = self._coefficients
        k, f0 = self._k, self.f0
        if not self._fsal_valid:
            self._derivatives(t, x, f0)
        w = np.multiply(self._identity, 1.0 / (h * g), out=self._w)
        w -= self.jacobian(t, x)  # I / (h g) - J
        lu, piv, info = lapack.dgetrf(w, overwrite_a=1)
        if info:
            raise SimulationError(f"the Rosenbrock step matrix is singular at t = {t:.9g} s (h = {h:.3g} s)")
        stage, rhs = self._stage, self._err
        k[0] = lapack.dgetrs(lu, piv, f0)[0]
        for i in range(1, len(m)):
            np.dot(a_rows[i], k[:i], out=stage)
            stage += x
            self._derivatives(min(t + times[i] * h, t_hi), stage, rhs)
            rhs += np.dot(c_rows[i] * (1.0 / h), k[:i])
            k[i] = lapack.dgetrs(lu, piv, rhs)[0]
        x_new = x + m @ k
        if not x.size:
            return x_new, 0.0
        err = np.dot(e, k, out=self._err)
        # Shampine's filtered estimate, (I - h g J)^-1 err (Hairer & Wanner II, IV.8 (8.20)): unchanged where h J
        # is small, damped on the stiff ground-spring modes that the L-stable step damps anyway (fewer rejections)
        err = lapack.dgetrs(lu, piv, err, overwrite_b=1)[0]
        err *= 1.0 / (h * g)
        norm = self._error_norm(x, x_new, err)
        if norm <= 1.0:
            self._derivatives(t_hi, x_new, self.f1)
        return x_new, norm

    def jacobian(self, t: float, x: np.ndarray) -> np.ndarray:
        """d(dx/dt)/dx of the whole diagram (feedback through feedthrough blocks included), by forward
        differences from the derivative at (t, x) (``f0``); reused until it is too old or an event changes
        the dynamics (a W-method keeps its order with any matrix, so a lagged one is fine).

        Why not the plant's analytic contact Jacobian alone: the stiffest closed-loop mode standing on the
        compliant ground (about -1200 1/s) comes from the controller's damping on the light foot, through
        the torque input, not from the plant's own state.
        """
        if not self._jac_valid:
            jac, column = self._jac, self._err
            for j in range(x.size):
                delta = 1.5e-8 * max(abs(x[j]), 1.0)
                self._stage[:] = x
                self._stage[j] += delta
                self._derivatives(t, self._stage, column)
                column -= self.f0
                jac[:, j] = column / delta
            self._count_jacobian()
            self._jac_valid = True
            self._jac_age = JACOBIAN_MAX_AGE - 1 if self._jac_at_event else 0  # at an event: one step only
            self._jac_at_event = False
        return self._jac

    def step_accepted(self, h: float, at_stop: bool) -> None:
        super().step_accepted(h, at_stop)
        if h < self.max_step:  # a step at max_step with an accepted error: the Jacobian serves well
            self._jac_age += 1
        if self._jac_age >= JACOBIAN_MAX_AGE:
            self._jac_valid = False

    def event_handled(self) -> None:
        # the Jacobian from before the event serves the first step after it, then a fresh one is taken there,
        # off the event's kink (one per event, not one at the kink and one a step later)
        super().event_handled()
        self._jac_age = JACOBIAN_MAX_AGE - 1
        self._jac_at_event = not self._jac_valid  # none to keep: the one taken at the kink serves one step

    def restart(self) -> None:
        super().restart()
        self._jac_valid = False


def make_stepper(tableau: Tableau | RosenbrockTableau, n: int, derivatives: Derivatives, *, rtol: float,
                 atol: float, max_step: float, count_jacobian: Callable[[], None]) -> Stepper:
    """The stepper of ``tableau`` for n states, evaluating ``derivatives`` (``count_jacobian``: called per
    finite-difference Jacobian, for the statistics)."""
    if isinstance(tableau, RosenbrockTableau):
        return RosenbrockStepper(tableau, n, derivatives, rtol=rtol, atol=atol, max_step=max_step,
                                 count_jacobian=count_jacobian)
    return ExplicitStepper(tableau, n, derivatives, rtol=rtol, atol=atol)
