"""The rigid contact's events, each on a constructed state: a posture, velocity, mode and inputs
built by hand, then the plant's event handler (or the impact / mode selection) and the physics checked."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from falldet.robots.model import Robot
from falldet.schema import ContactMode
from falldet.sim.blocks.plant import BipedPlant
from falldet.sim.contact.foot import HEEL, TOE
from falldet.sim.contact.rigid import UNLOAD, RigidContact, RigidMode
from falldet.sim.engine.simulator import MAX_HANDLER_CALLS

Q_REF = np.array([0.05, -0.10, 0.05])  # the standing posture of the default controller


def posture(robot: Robot, pivot: int | None = None, angle: float = 0.0) -> np.ndarray:
    """q standing at Q_REF with the foot pitched by ``angle`` about the heel or toe, that point on z = 0."""
    q = np.zeros(robot.model.nq)
    q[2], q[3:] = angle, Q_REF
    if pivot is not None:
        point = robot.points_xz(q, ("heel", "toe"))[pivot]
        q[:2] -= point  # the base's prismatic joints translate along world x and z
    return q


def plant_context(robot: Robot, q: np.ndarray, v: np.ndarray, mode: RigidMode, *, friction: float = 0.8,
                  f_ext: np.ndarray | None = None):
    """A plant context in ``mode`` at (q, v), the joints holding the posture against gravity."""
    plant = BipedPlant(robot, RigidContact(friction=friction), q, v)
    ctx = plant.create_context()
    ctx.discrete = mode
    ctx.fix_input("tau", pin.computeGeneralizedGravity(robot.model, robot.model.createData(), q)[3:])
    ctx.fix_input("f_ext", np.zeros(2) if f_ext is None else f_ext)
    return plant, ctx


def null_force_input(plant: BipedPlant, ctx, force_row: int, port: str, component: int) -> None:
    """Set one input component so that a ground force is zero: an unload event, exactly.

    At a fixed state and mode the forces are affine in the inputs (one linear KKT solve).
    """
    index = plant.input_port(port).index
    value = ctx.inputs[index].copy()
    samples = []
    for trial in (0.0, 100.0):
        value[component] = trial
        ctx.fix_input(port, value)
        samples.append(ctx.eval_output("contact_forces")[force_row])
    value[component] = -100.0 * samples[0] / (samples[1] - samples[0])
    ctx.fix_input(port, value)
    assert abs(ctx.eval_output("contact_forces")[force_row]) < 1e-9


def handle(plant: BipedPlant, ctx, name: str) -> int:
    """Run the plant's witness handler as the simulator does (inputs fixed here); the number of calls."""
    handler = plant.witnesses[0].handler
    for calls in range(1, MAX_HANDLER_CALLS + 1):
        if not handler(ctx, name):
            return calls
    raise AssertionError(f"the handler of {name} did not settle in {MAX_HANDLER_CALLS} calls")


def kinetic_energy(robot: Robot, ctx) -> float:
    nq = robot.model.nq
    return float(pin.computeKineticEnergy(robot.model, robot.model.createData(), ctx.x[:nq], ctx.x[nq: 2 * nq]))


def point_velocity(plant: BipedPlant, ctx, point: int) -> np.ndarray:
    """World (x, z) velocity of heel or toe."""
    dyn = plant._solve(ctx).dyn
    return dyn.vel[2 * point: 2 * point + 2].copy()


def point_acceleration(plant: BipedPlant, ctx, point: int) -> np.ndarray:
    """World (x, z) acceleration of heel or toe in the context's mode."""
    s = plant._solve(ctx)
    rows = slice(2 * point, 2 * point + 2)
    return s.dyn.Jc[rows] @ s.qdd + s.dyn.drift[rows]


# ----------------------------------------------------------------------------- unload: a release, no impact
UNLOADS = {
    # pre-event mode, slip, released point, the input that unloads it: the ankle torque moves the centre of pressure
    # to the toe or the heel, a vertical pull unloads a pivot; the pivots slide (as the 3000 N shove at toe lift-off)
    "flat, heel lifts": (ContactMode.FLAT, 0, HEEL, ("tau", 0)),
    "flat, toe lifts": (ContactMode.FLAT, 0, TOE, ("tau", 0)),
    "toe pivot sliding, toe lifts": (ContactMode.TOE, -1, TOE, ("f_ext", 1)),
    "heel pivot sliding, heel lifts": (ContactMode.HEEL, 1, HEEL, ("f_ext", 1)),
}


@pytest.mark.parametrize("case", list(UNLOADS))
def test_unload_applies_no_impulse_and_settles(robot, case) -> None:
    """At a heel or toe unload the released point is not a new touchdown: no impulse, at most two handler calls."""
    contact, slip, point, (port, component) = UNLOADS[case]
    pivot = {ContactMode.TOE: TOE, ContactMode.HEEL: HEEL}.get(contact)
    angle = {ContactMode.TOE: 0.1, ContactMode.HEEL: -0.1}.get(contact, 0.0)
    q = posture(robot, pivot, angle)
    # the foot slides, or rests up to the drift Baumgarte leaves on a held point (~1e-7 m/s); the joints move
    v = np.array([0.3 * slip or 1e-7, 0.0, 0.0, 0.1, -0.1, 0.2])
    mode = RigidMode(contact, slip, robot.points_xz(q, ("heel", "toe"))[:, 0])
    plant, ctx = plant_context(robot, q, v, mode)
    null_force_input(plant, ctx, 2 * point + 1, port, component)
    energy, v_before = kinetic_energy(robot, ctx), ctx.x[6:12].copy()
    calls = handle(plant, ctx, UNLOAD[point])
    assert calls <= 2
    np.testing.assert_array_equal(ctx.x[6:12], v_before)  # no impulse at all
    assert kinetic_energy(robot, ctx) == pytest.approx(energy, rel=1e-12)
    assert not ctx.discrete.active()[point]  # it let go
    assert point_acceleration(plant, ctx, point)[1] >= -1e-6  # and does not fall into the ground


# ----------------------------------------------------------------------------- touchdown: impulses push, never pull
def ground_impulse(robot: Robot, q: np.ndarray, v_before: np.ndarray, v_after: np.ndarray) -> np.ndarray:
    """The impulse (x, z) the ground gave the robot, from its change of linear momentum (N s)."""
    return robot.mass * (robot.com(q, v_after)[1] - robot.com(q, v_before)[1])


LANDINGS = {
    # a pitched foot in flight lands on one point while it moves along the ground: stopping it dead (sticking) would
    # take a normal impulse that pulls (the toe-up foot moving forward lands on its heel, the toe-down one moving
    # back on its toe)
    "heel lands sliding forward": (HEEL, -0.15, np.array([1.0, -0.05, 0.0, 0.0, 0.0, 0.0])),
    "toe lands sliding back": (TOE, 0.15, np.array([-1.0, -0.05, 0.0, 0.0, 0.0, 0.0])),
}


@pytest.mark.parametrize("case", list(LANDINGS))
def test_touchdown_impulse_never_pulls_and_stays_in_the_cone(robot, case) -> None:
    point, angle, v = LANDINGS[case]
    q = posture(robot, point, angle)
    plant, ctx = plant_context(robot, q, v, RigidMode(ContactMode.FLIGHT))
    fd = ctx.scratch.dyn
    fd.update(q, v)
    sticking = RigidMode(ContactMode.of_contacts(point == HEEL, point == TOE))
    G = fd.Jc[sticking.rows]
    assert np.linalg.solve(G @ fd.minv() @ G.T, -(G @ v))[1] < 0  # the case: sticking would pull
    energy = kinetic_energy(robot, ctx)
    assert handle(plant, ctx, ("heel_touchdown", "toe_touchdown")[point]) <= 3
    v_after = ctx.x[6:12].copy()
    px, pz = ground_impulse(robot, q, v, v_after)
    mu = plant.contact.friction
    assert pz > 0.0 and abs(px) <= mu * pz * (1 + 1e-9)  # it pushes, within the friction cone
    assert point_velocity(plant, ctx, point)[1] >= -1e-9  # the point stopped falling
    assert kinetic_energy(robot, ctx) < energy  # a plastic impact dissipates


# ----------------------------------------------------------------------------- sliding is not sticking
@pytest.mark.parametrize(("speed", "event", "sticks"), [(0.01, "toe_unload", False), (1e-7, "slip_stop", True)])
def test_a_sliding_foot_is_never_taken_for_sticking(robot, speed, event, sticks) -> None:
    """A flat foot sliding forward: at an event while it slides (the toe unloads) it goes on sliding, even though the
    sticking forces would lie in the cone; once it has stopped (the slip-stop event) it sticks."""
    q = posture(robot)
    v = np.array([speed, 0.0, 0.0, 0.1, -0.1, 0.2])
    plant, ctx = plant_context(robot, q, v, RigidMode(ContactMode.FLAT, 1, robot.points_xz(q, ("heel", "toe"))[:, 0]))
    if event == "toe_unload":
        null_force_input(plant, ctx, 3, "tau", 0)
    handle(plant, ctx, event)
    mode = ctx.discrete
    assert (mode.slip == 0) == sticks
    if not sticks:
        assert (mode.contact, mode.slip) == (ContactMode.HEEL, 1)  # on the heel, still sliding forward
        sticking = RigidMode(ContactMode.HEEL, 0, mode.anchor[0::2])
        qdd, forces = np.zeros(6), np.zeros(4)
        plant.contact.solve(ctx.scratch.dyn, sticking, ctx.inputs[0], ctx.inputs[1], qdd, forces)
        assert abs(forces[0]) < plant.contact.friction * forces[1]  # the case: sticking forces in the cone


# ----------------------------------------------------------------------------- friction limit: which way it slides
def at_friction_limit(plant: BipedPlant, ctx, sign: int, port: str, component: int) -> None:
    """Set one input so that the sticking tangential force is ``sign * mu *`` the normal force: the friction limit."""
    mu, index = plant.contact.friction, plant.input_port(port).index
    value = ctx.inputs[index].copy()

    def excess(trial: float) -> float:
        value[component] = trial
        ctx.fix_input(port, value)
        f = ctx.eval_output("contact_forces")
        return (f[0] + f[2]) - sign * mu * (f[1] + f[3])

    e0, e1 = excess(0.0), excess(100.0)
    excess(-100.0 * e0 / (e1 - e0))


@pytest.mark.parametrize("sign", [1, -1])
@pytest.mark.parametrize("contact", [ContactMode.HEEL, ContactMode.FLAT])
def test_at_the_friction_limit_the_foot_slides_against_the_force_that_left_the_cone(robot, contact, sign) -> None:
    """The foot at rest, its sticking friction at the cone: it slides opposite to that force, keeps its contact,
    and no held point accelerates into the ground (after a 300 N backward push the heel pivot went to FLIGHT with
    the heel accelerating into the ground at 39 m/s^2, because round-off failed both trial directions).
    On a slippery floor (mu = 0.15) the knee torque brings the friction to the limit with the foot loaded."""
    pivot, angle = (HEEL, -0.1) if contact == ContactMode.HEEL else (None, 0.0)
    q = posture(robot, pivot, angle)
    # the foot at rest up to the drift of that event (~1e-9 m/s): Baumgarte's pull-back then opposes the sliding
    v = np.array([-sign * 1e-9, 2.5e-9, 0.0, 0.3, -0.2, 0.4])
    anchors = robot.points_xz(q, ("heel", "toe"))[:, 0]
    plant, ctx = plant_context(robot, q, v, RigidMode(contact, 0, anchors), friction=0.15)
    at_friction_limit(plant, ctx, sign, "tau", 1)
    assert ctx.eval_output("contact_forces")[1] > 100.0
    handle(plant, ctx, "friction_limit")
    mode = ctx.discrete
    assert (mode.contact, mode.slip) == (contact, -sign)
    forces = ctx.eval_output("contact_forces")
    assert forces[0] + forces[2] == pytest.approx(sign * plant.contact.friction * (forces[1] + forces[3]))
    heel = point_acceleration(plant, ctx, HEEL)
    assert abs(heel[1]) < 1e-6 and -sign * heel[0] >= -1e-6  # held on the ground, sliding the way friction opposes
