"""Painlevé's paradox in the rigid contact (falldet/sim/contact/painleve.py), on G1 pitched onto its toe.

The state of G1 at the friction limit that stopped its calibration (an incipient 125 N push from 2.5 s):
its toe sticks at 63 degrees of foot pitch and its force reaches the cone, where sliding forward has a
negative normal response. Every expected value here is computed from Pinocchio's own terms (crba, the
toe frame's Jacobian), not from the rigid contact's solve.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from falldet.robots.model import LWA, Robot
from falldet.robots.packaged import packaged_urdf
from falldet.schema import ContactMode
from falldet.sim.blocks.plant import BipedPlant
from falldet.sim.contact.foot import TOE, FootDynamics
from falldet.sim.contact.painleve import PAINLEVE
from falldet.sim.contact.rigid import FRICTION_LIMIT, RigidContact, RigidMode
from falldet.sim.engine.simulator import MAX_HANDLER_CALLS
from falldet.sim.scenario import simulate

MU = 0.8
#: G1 at t = 2.8967265 s of `+experiment=simulate robot=g1 fault.type=incipient fault.magnitude=125 fault.onset=2.5`
Q_JAM = np.array([0.05913286700174942, 0.10623810030299413, 1.0158038615310345, -0.5763212146680575,
                  -0.1283580251727762, -0.08842289194528534])
V_JAM = np.array([0.5774620983417702, 0.35802318654923876, 5.435556257577122, -1.9097206272223375,
                  -1.8685869352801543, -2.372126297847998])
TAU_JAM = np.array([0.49793570708956736, 0.6821375898432933, 2.865805391622443])
F_JAM = np.array([125.0, 0.0])


@pytest.fixture(scope="module")
def g1() -> Robot:
    return Robot.from_urdf(packaged_urdf("g1"))


def handle(plant: BipedPlant, ctx, name: str) -> None:
    """Run the plant's rigid-contact witness handler as the simulator does, until it settles."""
    for _ in range(MAX_HANDLER_CALLS):
        if not plant.witnesses[0].handler(ctx, name):
            return
    raise AssertionError(f"the handler of {name} did not settle in {MAX_HANDLER_CALLS} calls")


def toe_rows(robot: Robot, q: np.ndarray) -> np.ndarray:
    """The toe's world (x, z) Jacobian rows, from Pinocchio's frame Jacobian."""
    model, data = robot.model, robot.model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    return pin.getFrameJacobian(model, data, robot.frame_ids["toe"], LWA)[0:3:2]


def delassus(robot: Robot, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """M, the toe's rows J and its Delassus matrix J M^-1 J^T, by Pinocchio."""
    M = pin.crba(robot.model, robot.model.createData(), q)
    M = np.triu(M) + np.triu(M, 1).T
    J = toe_rows(robot, q)
    return M, J, J @ np.linalg.solve(M, J.T)


def on_toe(robot: Robot, q: np.ndarray) -> np.ndarray:
    """q moved so that the toe is on z = 0."""
    q = q.copy()
    q[1] -= robot.points_xz(q, ("heel", "toe"))[TOE][1]
    return q


def toe_sliding(robot: Robot, q: np.ndarray, v: np.ndarray, speed: float) -> np.ndarray:
    """v changed (base x and z only) so that the toe has no normal velocity and slides at ``speed``."""
    J = toe_rows(robot, q)
    v = v.copy()
    v[1] -= (J[1] @ v) / J[1, 1]  # the base's z moves the toe only along z
    v[0] += speed - J[0] @ v
    return v


def test_g1_state_is_painleve(g1: Robot) -> None:
    """At the friction limit, sliding forward has a negative normal response (sticking's is positive)."""
    _, _, D = delassus(g1, Q_JAM)
    assert D[1, 1] > 0.4 and D[1, 1] - MU * D[1, 0] < -0.05  # -0.074 (sticking 0.48), as docs/robots.md found
    fd = FootDynamics(g1)
    fd.update(Q_JAM, V_JAM)
    mode = RigidMode(ContactMode.TOE, 1, fd.pos[0::2])
    assert RigidContact(friction=MU).normal_margin(fd, mode) == pytest.approx(D[1, 1] - MU * D[1, 0], rel=1e-9)


def test_stick_to_slip_into_the_paradox_lifts_off(g1: Robot) -> None:
    """From rest, sliding would accelerate against its own friction: the toe lifts off, accelerating upward."""
    contact = RigidContact(friction=MU)
    fd = FootDynamics(g1)
    q, v = Q_JAM.copy(), V_JAM.copy()
    fd.update(q, v)
    before = RigidMode(ContactMode.TOE, 0, fd.pos[0::2])
    chosen = contact.select_mode(fd, before, q, v, TAU_JAM, F_JAM, FRICTION_LIMIT)
    assert chosen.contact == ContactMode.FLIGHT
    M = pin.crba(g1.model, g1.model.createData(), q)
    free = fd.applied_force(TAU_JAM, F_JAM) - pin.nonLinearEffects(g1.model, g1.model.createData(), q, v)
    toe_accel_z = toe_rows(g1, q)[1] @ np.linalg.solve(np.triu(M) + np.triu(M, 1).T, free) + fd.drift[3]
    assert toe_accel_z > 0.1  # b_n = -A lambda > 0


@pytest.mark.parametrize("speed", [0.05, 0.5])
def test_tangential_impact_stops_the_sliding_toe(g1: Robot, speed: float) -> None:
    """The painleve event while the toe slides: an impulse in the cone stops it; energy drops, momentum balances."""
    q = on_toe(g1, Q_JAM)
    v = toe_sliding(g1, q, V_JAM, speed)
    plant = BipedPlant(g1, RigidContact(friction=MU), q, v)
    ctx = plant.create_context()
    ctx.discrete = RigidMode(ContactMode.TOE, 1, plant._initial_dynamics().pos[0::2])
    ctx.fix_input("tau", TAU_JAM)
    ctx.fix_input("f_ext", F_JAM)
    M, J, D = delassus(g1, q)
    v_before = v.copy()
    handle(plant, ctx, PAINLEVE)
    v_after = ctx.x[g1.model.nq: 2 * g1.model.nq]
    np.testing.assert_allclose(J @ v_after, 0.0, atol=1e-12)  # the toe stopped
    # momentum balance: M dv = J^T P for the toe's impulse P (no residual outside the toe's rows)
    P, residual, *_ = np.linalg.lstsq(J.T, M @ (v_after - v_before), rcond=None)
    np.testing.assert_allclose(J.T @ P, M @ (v_after - v_before), atol=1e-10 * speed)
    assert P[1] > 0 and abs(P[0]) <= MU * P[1]  # compressive, inside the cone
    A = D[1, 1] - MU * D[1, 0]
    assert MU * P[1] - abs(P[0]) == pytest.approx(-A * speed / np.linalg.det(D), rel=1e-6)
    energy = [0.5 * w @ M @ w for w in (v_before, v_after)]
    assert energy[1] < energy[0]
    assert energy[0] - energy[1] == pytest.approx(0.5 * speed**2 * np.linalg.inv(D)[0, 0], rel=1e-6)
    assert ctx.discrete.slip == 0  # the toe sticks or lifts, it does not slide on


def test_sticking_impulse_in_the_cone_exactly_when_the_normal_response_is_not_positive(g1: Robot) -> None:
    """Over random postures on the toe: the impact stops a sliding toe in the cone iff its normal response <= 0."""
    rng = np.random.default_rng(7)  # test states only
    contact, fd = RigidContact(friction=MU), FootDynamics(g1)
    seen = set()
    for _ in range(200):
        q = np.concatenate([[0.0, 0.0, rng.uniform(0.1, 1.4)], rng.uniform(-0.6, 0.6, 3)])
        q = on_toe(g1, q)
        speed = rng.choice([-1.0, 1.0]) * rng.uniform(0.01, 1.0)
        v = toe_sliding(g1, q, rng.uniform(-1.0, 1.0, 6), speed)
        _, _, D = delassus(g1, q)
        A = D[1, 1] - MU * np.sign(speed) * D[1, 0]
        if abs(A) < 1e-3:
            continue
        fd.update(q, v)
        mode = contact.impact(fd, (False, True), v.copy())
        sticks = mode.contact == ContactMode.TOE and mode.slip == 0
        assert sticks == (A < 0), (q, v, A)
        seen.add(sticks)
    assert seen == {True, False}  # both cases were drawn


def test_g1_push_that_stopped_its_calibration_now_falls(g1: Robot, compose_config) -> None:
    """The push that raised a SimulationError at 2.898 s runs to the fall, the toe hopping once it reaches the cone."""
    from omegaconf import OmegaConf

    cfg = OmegaConf.to_object(compose_config("robot=g1", "fault.type=incipient", "fault.magnitude=125",
                                             "fault.onset=2.5", "sim.t_final=8"))
    trajectory = simulate(cfg.scenario())
    assert trajectory.fell and 2.9 < trajectory.t_fall < 3.5
