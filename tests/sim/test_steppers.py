"""The stepper objects alone, on linear ODEs whose exact solutions are known: each method's order of
convergence, FSAL reuse through the hooks, the Rosenbrock method's stiff stability and its Jacobian reuse.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from falldet.sim.engine.steppers import BOSH3, DOPRI5, JACOBIAN_MAX_AGE, ROS34PW2, make_stepper

#: A damped oscillator, x' = A x: exact solution expm(A t) x0.
A = np.array([[0.0, 1.0], [-4.0, -0.3]])
X0 = np.array([1.0, 0.0])
LOOSE = 1e3


class Linear:
    """dx/dt = matrix @ x, counting its evaluations."""

    def __init__(self, matrix: np.ndarray) -> None:
        self.matrix, self.calls = matrix, 0

    def __call__(self, t: float, x: np.ndarray, out: np.ndarray) -> None:
        self.calls += 1
        np.dot(self.matrix, x, out=out)


def integrate(tableau, rhs: Linear, h: float, n_steps: int, jacobians: list | None = None) -> np.ndarray:
    """n_steps accepted steps of length h from X0, telling the stepper each one was accepted.

    The tolerances are loose, so that every step's scaled error is below 1: the simulator accepts only
    those (a Rosenbrock step evaluates the derivative at its end only when it passes).
    """
    jacobians = [] if jacobians is None else jacobians
    stepper = make_stepper(tableau, 2, rhs, rtol=LOOSE, atol=LOOSE, max_step=10.0,
                           count_jacobian=lambda: jacobians.append(1))
    x, t = X0.copy(), 0.0
    for _ in range(n_steps):
        x, error = stepper.try_step(t, x, h, t + h)
        assert error <= 1.0
        stepper.step_accepted(h, at_stop=False)
        t += h
    return x


@pytest.mark.parametrize(("tableau", "order"), [(DOPRI5, 5), (BOSH3, 3), (ROS34PW2, 3)])
def test_global_error_falls_with_the_methods_order(tableau, order: int) -> None:
    """Halving h divides the error at t = 2 s by about 2^order (fixed steps, FSAL reused between them)."""
    exact = expm(A * 2.0) @ X0
    errors = [np.linalg.norm(integrate(tableau, Linear(A), 2.0 / n, n) - exact) for n in (40, 80, 160)]
    observed = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(observed - order) < 0.4), observed


def test_explicit_pair_reuses_its_last_stage() -> None:
    """FSAL: after the first step, dopri5 evaluates 6 new stages per accepted step, not 7."""
    rhs = Linear(A)
    integrate(DOPRI5, rhs, 0.01, 10)
    assert rhs.calls == 7 + 9 * 6


def test_a_rejected_step_reuses_the_first_stage_and_an_event_does_not() -> None:
    rhs = Linear(A)
    stepper = make_stepper(DOPRI5, 2, rhs, rtol=LOOSE, atol=LOOSE, max_step=1.0, count_jacobian=lambda: None)
    stepper.try_step(0.0, X0, 0.1, 0.1)
    stepper.step_rejected()
    calls = rhs.calls
    stepper.try_step(0.0, X0, 0.05, 0.05)
    assert rhs.calls - calls == 6
    stepper.event_handled()
    calls = rhs.calls
    stepper.try_step(0.0, X0, 0.05, 0.05)
    assert rhs.calls - calls == 7


def test_rosenbrock_is_stable_on_a_stiff_mode_where_the_explicit_pair_is_not() -> None:
    """x' = -1e6 x with h = 0.01: exact decay e^-1e4 ~ 0; ROS34PW2 (L-stable) damps it, dopri5 explodes."""
    stiff = np.diag([-1e6, -1e6])
    implicit = integrate(ROS34PW2, Linear(stiff), 0.01, 5)
    explicit = integrate(DOPRI5, Linear(stiff), 0.01, 5)
    assert np.linalg.norm(implicit) < 1e-3 * np.linalg.norm(X0)
    assert np.linalg.norm(explicit) > 1e6


def test_rosenbrock_jacobian_is_lagged_then_refreshed() -> None:
    """One finite-difference Jacobian serves JACOBIAN_MAX_AGE accepted steps; it matches A."""
    jacobians: list = []
    n_steps = 2 * JACOBIAN_MAX_AGE + 5
    integrate(ROS34PW2, Linear(A), 0.01, n_steps, jacobians)
    assert len(jacobians) == 3  # at the first step and after each JACOBIAN_MAX_AGE accepted steps
    stepper = make_stepper(ROS34PW2, 2, Linear(A), rtol=LOOSE, atol=LOOSE, max_step=10.0, count_jacobian=lambda: None)
    stepper.try_step(0.0, X0, 0.01, 0.01)
    assert np.allclose(stepper.jacobian(0.0, X0), A, atol=1e-6)


def test_rosenbrock_event_keeps_the_old_jacobian_for_one_step_only() -> None:
    jacobians: list = []
    stepper = make_stepper(ROS34PW2, 2, Linear(A), rtol=LOOSE, atol=LOOSE, max_step=10.0,
                           count_jacobian=lambda: jacobians.append(1))
    x = X0.copy()
    x, _ = stepper.try_step(0.0, x, 0.01, 0.01)
    stepper.step_accepted(0.01, at_stop=False)
    stepper.event_handled()
    x, _ = stepper.try_step(0.01, x, 0.01, 0.02)  # the Jacobian from before the event
    assert len(jacobians) == 1
    stepper.step_accepted(0.01, at_stop=False)
    stepper.try_step(0.02, x, 0.01, 0.03)  # a fresh one after it
    assert len(jacobians) == 2
