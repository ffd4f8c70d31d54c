"""The simulator's integrators on problems with known solutions, and the hot path's shortcuts against Pinocchio.

- Order of accuracy: the global error of fixed-step runs falls by 2^p when the step halves
  (p = 5 for dopri5, 3 for the Rosenbrock-W ros34pw2, whose Jacobian is lagged over steps).
- Stiffness: on a linear system with a 1e4 1/s mode, ros34pw2 takes a few dozen steps where
  an explicit pair needs thousands, at the same accuracy.
- Breakpoints: no stage of a step that ends where an input jumps sees the new input.
- The closed-form heel/toe kinematics, the Cholesky-based rigid solve and the controller's
  CoM-Jacobian gravity agree with Pinocchio's frame queries, a dense KKT solve and the RNEA.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from falldet.robots.model import LWA, standing_state
from falldet.schema import ContactMode
from falldet.sim import Context, DiagramBuilder, Simulator, System
from falldet.sim.contact.foot import FootDynamics
from falldet.sim.contact.rigid import RigidContact, RigidMode
from falldet.sim.engine.steppers import DOPRI5, ROS34PW2, TABLEAUS
from falldet.sim.scenario import build


class Linear(System):
    """x' = A x, optionally declared stiff."""

    def __init__(self, a: np.ndarray, x0: np.ndarray, stiff: bool = False, name: str = "linear") -> None:
        super().__init__(name)
        self.a, self.x0 = np.asarray(a, dtype=float), np.asarray(x0, dtype=float)
        self.declare_continuous_state(len(self.x0))
        if stiff:
            self.declare_stiff()

    def initial_continuous_state(self) -> np.ndarray:
        return self.x0.copy()

    def calc_derivatives(self, ctx: Context, out: np.ndarray) -> None:
        np.dot(self.a, ctx.x, out=out)


class Pulse(System):
    """Output 1 on [onset, end), else 0, with the edges as breakpoints (like the push disturbance)."""

    def __init__(self, onset: float, end: float, name: str = "pulse") -> None:
        super().__init__(name)
        self.onset, self.end = onset, end
        self.declare_output_port("u", 1, self._calc, feedthrough=False)
        self.declare_breakpoints([onset, end])

    def _calc(self, ctx: Context, out: np.ndarray) -> None:
        out[0] = 1.0 if self.onset <= ctx.time < self.end else 0.0


class Integrator(System):
    """x' = u: the state is the integral of the input."""

    def __init__(self, stiff: bool = False, name: str = "integrator") -> None:
        super().__init__(name)
        self.u = self.declare_input_port("u", 1)
        self.declare_continuous_state(1)
        if stiff:
            self.declare_stiff()

    def calc_derivatives(self, ctx: Context, out: np.ndarray) -> None:
        out[0] = self.u.value(ctx)[0]


def _oscillator_error(method: str, h: float, t_final: float = 2.0, w: float = 3.0) -> float:
    """Global error at t_final of x'' = -w^2 x, x(0) = 1, with every step of length h (tolerances never bind)."""
    b = DiagramBuilder()
    b.add(Linear([[0.0, 1.0], [-w * w, 0.0]], [1.0, 0.0]))
    sim = Simulator(b.build(), rtol=1e6, atol=1e6, max_step=h, method=method)
    sim._h = h
    sim.advance_to(t_final)
    assert sim.stats.rejected == 0 and sim.stats.steps == round(t_final / h)
    exact = np.array([math.cos(w * t_final), -w * math.sin(w * t_final)])
    return float(np.abs(sim.x - exact).max())


@pytest.mark.parametrize(("method", "order"), [("dopri5", 5), ("ros34pw2", 3)])
def test_order_of_accuracy(method: str, order: int) -> None:
    errors = [_oscillator_error(method, h) for h in (0.02, 0.01, 0.005)]
    ratios = [errors[i] / errors[i + 1] for i in range(2)]
    # 2^p when halving h, within what the higher-order error terms allow
    assert all(0.7 * 2**order < r < 1.4 * 2**order for r in ratios), (errors, ratios)


def test_rosenbrock_on_a_stiff_linear_system() -> None:
    """x1' = -x1, x2' = lam (x1 - x2): x2 = lam/(lam-1) e^-t + (1 - lam/(lam-1)) e^(-lam t)."""
    lam, t_final = 1.0e4, 3.0
    exact = np.array([math.exp(-t_final), lam / (lam - 1) * math.exp(-t_final)])
    runs = {}
    for method in ("ros34pw2", "dopri5"):
        b = DiagramBuilder()
        b.add(Linear([[-1.0, 0.0], [lam, -lam]], [1.0, 1.0], stiff=True))
        sim = Simulator(b.build(), rtol=1e-6, atol=1e-9, max_step=1.0, method=method)
        sim.advance_to(t_final)
        assert np.abs(sim.x - exact).max() < 1e-5
        runs[method] = sim.stats
    assert runs["ros34pw2"].steps < 200 < 20 * 200 < runs["dopri5"].steps, runs  # dopri5: h ~ 3.3 / lam at most
    assert runs["ros34pw2"].jacobians >= 1


def test_auto_method_follows_stiffness(make_cfg) -> None:
    for stiff, expected in ((True, ROS34PW2), (False, DOPRI5)):
        b = DiagramBuilder()
        b.add(Linear([[-1.0]], [1.0], stiff=stiff))
        assert Simulator(b.build()).stepper.tableau is expected
    assert build(make_cfg(**{"plant.contact": "compliant"})).stepper.tableau is ROS34PW2
    assert build(make_cfg()).stepper.tableau is DOPRI5
    assert TABLEAUS["auto"] is None


def test_finite_difference_jacobian_is_the_systems_matrix() -> None:
    a = np.array([[-2.0, 1.0, 0.0], [0.5, -30.0, 4.0], [0.0, 7.0, -1.0e3]])
    b = DiagramBuilder()
    b.add(Linear(a, [1.0, -2.0, 0.5], stiff=True))
    sim = Simulator(b.build(), method="ros34pw2")
    sim._derivatives(0.0, sim.x.copy(), sim.stepper.f0)
    np.testing.assert_allclose(sim.stepper.jacobian(0.0, sim.x.copy()), a, rtol=1e-6, atol=1e-5)


def test_energy_of_an_undamped_oscillator_is_kept() -> None:
    """100 periods of x'' = -x at a tight tolerance: the L-stable Rosenbrock method does not bleed energy."""
    b = DiagramBuilder()
    b.add(Linear([[0.0, 1.0], [-1.0, 0.0]], [1.0, 0.0], stiff=True))
    sim = Simulator(b.build(), rtol=1e-9, atol=1e-12, max_step=0.5, method="ros34pw2")
    energies = []
    for k in range(1, 101):
        sim.advance_to(2 * math.pi * k)
        energies.append(0.5 * float(sim.x @ sim.x))
    assert max(abs(e - 0.5) for e in energies) < 1e-6


@pytest.mark.parametrize("method", ["dopri5", "bosh3", "ros34pw2"])
def test_no_stage_sees_the_input_after_a_breakpoint(method: str) -> None:
    """x' = u with u a unit pulse on [1, 1.5): x is exactly 0 up to t = 1, then grows with slope 1."""
    b = DiagramBuilder()
    pulse, integrator = b.add(Pulse(1.0, 1.5)), b.add(Integrator(stiff=True))
    b.connect(pulse.output_port("u"), integrator.input_port("u"))
    sim = Simulator(b.build(), rtol=1e-6, atol=1e-9, max_step=0.3, method=method)
    sim.advance_to(1.0)
    assert sim.x[0] == 0.0  # a stage at t = 1 with u = 1 would have leaked a fraction of a step's length
    sim.advance_to(2.0)
    assert sim.x[0] == pytest.approx(0.5, abs=1e-9)


# ----------------------------------------------------------------------------- hot-path shortcuts
def _random_states(n: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)  # the draws are the test's inputs, listed in the assertion messages
    return [(rng.uniform(-0.6, 0.6, 6), rng.uniform(-2.0, 2.0, 6)) for _ in range(n)]


def test_contact_kinematics_match_pinocchio_frames(robot) -> None:
    fd = FootDynamics(robot)
    model, data = robot.model, robot.model.createData()
    for q, v in _random_states(20, seed=11):
        fd.update(q, v)
        pin.forwardKinematics(model, data, q, v, np.zeros(6))
        pin.computeJointJacobians(model, data, q)
        for point, name in enumerate(("heel", "toe")):
            fid, rows = robot.frame_ids[name], slice(2 * point, 2 * point + 2)
            np.testing.assert_allclose(fd.pos[rows], pin.updateFramePlacement(model, data, fid).translation[0:3:2],
                                       atol=1e-12, err_msg=f"q={q}")
            np.testing.assert_allclose(fd.Jc[rows], pin.getFrameJacobian(model, data, fid, LWA)[0:3:2], atol=1e-12)
            np.testing.assert_allclose(fd.vel[rows], pin.getFrameVelocity(model, data, fid, LWA).linear[0:3:2],
                                       atol=1e-12)
            np.testing.assert_allclose(
                fd.drift[rows], pin.getFrameClassicalAcceleration(model, data, fid, LWA).linear[0:3:2], atol=1e-12)
        np.testing.assert_allclose(fd.M, pin.crba(model, data, q), atol=1e-12)
        np.testing.assert_allclose(fd.nle, pin.nonLinearEffects(model, data, q, v), atol=1e-12)


@pytest.mark.parametrize("contact", [ContactMode.FLAT, ContactMode.HEEL, ContactMode.TOE])
@pytest.mark.parametrize("slip", [0, 1])
def test_rigid_solve_matches_a_dense_kkt_solve(robot, contact: ContactMode, slip: int) -> None:
    """The mode's accelerations and forces against numpy on [[M, -W^T], [G, 0]], pushed and not."""
    rigid, fd = RigidContact(), FootDynamics(robot)
    model, data = robot.model, robot.model.createData()
    for (q, v), f_ext in zip(_random_states(6, seed=12), ([0.0, 0.0], [250.0, 0.0]) * 3, strict=True):
        fd.update(q, v)
        mode = RigidMode(contact, slip, fd.pos[0::2] + 0.01)
        tau, f_ext = np.array([30.0, -20.0, 10.0]), np.array(f_ext)
        qdd, forces = np.zeros(6), np.zeros(4)
        rigid.solve(fd, mode, tau, f_ext, qdd, forces)
        pin.computeJointJacobians(model, data, q)
        b = -pin.nonLinearEffects(model, data, q, v)
        b[3:] += tau
        b += f_ext @ pin.getFrameJacobian(model, data, robot.frame_ids["push"], LWA)[0:3:2]
        G = fd.Jc[mode.rows]
        W = G - rigid.friction * slip * fd.Jc[mode.tangent_rows] if slip else G
        kp, kd = rigid.baumgarte**2, 2 * rigid.baumgarte
        rhs = (kp * (mode.anchor - fd.pos) - kd * fd.vel - fd.drift)[mode.rows]
        k = len(mode.rows)
        kkt = np.block([[pin.crba(model, data, q), -W.T], [G, np.zeros((k, k))]])
        solution = np.linalg.solve(kkt, np.concatenate([b, rhs]))
        np.testing.assert_allclose(qdd, solution[:6], rtol=1e-9, atol=1e-8, err_msg=f"q={q}, v={v}")
        np.testing.assert_allclose(forces[mode.normal_rows], solution[6:][np.isin(mode.rows, mode.normal_rows)],
                                   rtol=1e-9, atol=1e-8)


def test_controller_gravity_from_the_com_jacobian_is_the_rnea_gravity(robot, make_cfg) -> None:
    """PD torque with gravity compensation from one CoM-Jacobian pass against the RNEA's G(q) and centerOfMass."""
    cfg = make_cfg()
    sim = build(cfg, robot)
    ctx = sim.contexts["controller"]
    c = cfg.controller
    model, data = robot.model, robot.model.createData()
    q_ref = np.asarray(c.q_ref)
    for q, v in _random_states(10, seed=13):
        q = standing_state(robot, q_ref) + 0.2 * q
        ctx.fix_input("state", np.concatenate([q, v]))
        tau = ctx.eval_output("tau").copy()
        expected = np.asarray(c.kp) * (q_ref - q[3:]) - np.asarray(c.kd) * v[3:]
        expected += pin.computeGeneralizedGravity(model, data, q)[3:]
        com = pin.centerOfMass(model, data, q, v)
        expected[0] += (c.k_foot * q[2] + c.d_foot * v[2] - c.k_com * (com[0] - q[0] - c.com_x_ref)
                        - c.d_com * (data.vcom[0][0] - v[0]))
        np.testing.assert_allclose(tau, np.clip(expected, -np.asarray(c.torque_limit), c.torque_limit),
                                   rtol=1e-10, atol=1e-9, err_msg=f"q={q}, v={v}")
