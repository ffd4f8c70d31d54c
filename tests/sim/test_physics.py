"""The plant against physics: equilibrium, momentum balance, energy, falls, model agreement."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from falldet.errors import SimulationError
from falldet.robots.model import Robot, standing_state
from falldet.schema import FIRST_ACTUATED, ContactMode
from falldet.sim.blocks.logger import Logger
from falldet.sim.blocks.plant import BipedPlant, JointLimits
from falldet.sim.contact.foot import FootDynamics
from falldet.sim.engine.framework import DiagramBuilder
from falldet.sim.engine.simulator import Simulator
from falldet.sim.scenario import build, simulate

G = 9.81


def com_velocities(robot: Robot, samples) -> np.ndarray:
    q = samples[["foot_x", "foot_z", "foot_angle", "ankle", "knee", "hip"]].to_numpy()
    v = samples[[f"v_{n}" for n in ("foot_x", "foot_z", "foot_angle", "ankle", "knee", "hip")]].to_numpy()
    return np.array([robot.com(qi, vi)[1] for qi, vi in zip(q, v, strict=False)])


@pytest.mark.parametrize("contact", ["rigid", "compliant"])
def test_unpushed_standing_is_static_equilibrium(robot, make_cfg, contact) -> None:
    t_final = 10.0 if contact == "rigid" else 4.0  # the compliant model is 5x slower; 4 s shows it settled
    cfg = make_cfg(**{"fault.type": "none", "plant.contact": contact, "sim.t_final": t_final})
    traj = simulate(cfg, robot)
    s = traj.samples
    assert not traj.fell and not traj.heel_lift and not traj.toe_lift
    assert s["t"].iloc[-1] > t_final - cfg.sim.record_period  # ran to the end
    assert (s["contact_mode"] == ContactMode.FLAT).all()
    # the foot stays flat; on the compliant ground the loaded heel sinks a little deeper than the toe:
    # (f_heel - f_toe) / k over the foot length, about 0.01 rad with the default stiffness
    flat_tol = 1e-6 if contact == "rigid" else 2 * robot.mass * G / cfg.plant.stiffness / 0.266
    assert np.abs(s["foot_angle"]).max() < flat_tol
    last = s.iloc[-1]
    # joints at the reference posture; on compliant ground the foot-flat feedback (k_foot * foot_angle)
    # shifts the ankle by k_foot * angle / kp_ankle
    c = cfg.controller
    ankle_shift = abs(c.k_foot * last["foot_angle"] / c.kp[0])
    np.testing.assert_allclose(last[["ankle", "knee", "hip"]], c.q_ref, atol=2e-3 + ankle_shift)
    assert np.abs(last[["v_ankle", "v_knee", "v_hip"]].to_numpy()).max() < 1e-3  # joints settled
    vertical = last["f_heel_z"] + last["f_toe_z"]
    assert vertical == pytest.approx(robot.mass * G, rel=5e-3)  # weight within 0.5 %
    assert abs(last["f_heel_x"] + last["f_toe_x"]) < 1e-3 * robot.mass * G


def test_compliant_ground_starts_at_rest_on_its_springs(robot, make_cfg) -> None:
    """At t = 0 the springs carry the weight and its moment: with the joints given their gravity torques
    (Pinocchio's generalized gravity), nothing accelerates, and the heel and toe loads are the lever rule's
    about the centre of mass (positions from Pinocchio's frames)."""
    cfg = make_cfg(**{"plant.contact": "compliant", "fault.type": "none"})
    plant = build(cfg, robot).diagram.system("plant")
    ctx = plant.create_context()
    data = robot.model.createData()
    gravity = pin.computeGeneralizedGravity(robot.model, data, plant.q0)
    ctx.fix_input("tau", gravity[FIRST_ACTUATED:])
    ctx.fix_input("f_ext", np.zeros(2))
    assert np.abs(plant.accelerations(ctx)).max() < 1e-6  # round-off of ~600 N on a 1 kg foot; falling: 9.81
    f_heel_x, f_heel_z, f_toe_x, f_toe_z = ctx.eval_output("contact_forces")
    weight = robot.mass * G
    assert f_heel_z + f_toe_z == pytest.approx(weight, rel=1e-9)
    assert f_heel_x == f_toe_x == 0.0  # the tangential springs start unstretched
    com_x = pin.centerOfMass(robot.model, data, plant.q0)[0]
    pin.framesForwardKinematics(robot.model, data, plant.q0)
    heel, toe = (data.oMf[robot.frame_ids[name]].translation for name in ("heel", "toe"))
    assert f_toe_z * (toe[0] - heel[0]) == pytest.approx(weight * (com_x - heel[0]), rel=1e-9)
    # each point sinks by its load over the stiffness
    assert (-heel[2], -toe[2]) == pytest.approx((f_heel_z / cfg.plant.stiffness, f_toe_z / cfg.plant.stiffness),
                                                rel=1e-9)
    assert f_heel_z > f_toe_z > 0.0  # this robot stands heel-heavy


def test_no_rest_on_the_springs_with_the_com_past_the_toe(robot, make_cfg) -> None:
    cfg = make_cfg(**{"plant.contact": "compliant", "fault.type": "none"})
    q0 = standing_state(robot, np.asarray(cfg.controller.q_ref))
    q0[FIRST_ACTUATED] += 0.6  # leaning forward at the ankle by 0.6 rad: the CoM is ~0.5 m ahead
    with pytest.raises(SimulationError, match="is not over the foot"):
        build(cfg, robot, q0=q0)


@pytest.mark.parametrize("contact", ["rigid", "compliant"])
def test_momentum_balance_on_fine_log(robot, make_cfg, contact) -> None:
    """m dv_com = integral of (ground reaction + push + gravity) over each 1 ms log interval."""
    cfg = make_cfg(**{"fault.magnitude": 600.0, "fault.onset": 0.3, "sim.t_final": 2.5, "sim.record_period": 0.001,
                      "plant.contact": contact})
    traj = simulate(cfg, robot)
    assert traj.heel_lift  # the push is strong enough to rotate the foot: the hard case
    s = traj.samples
    vcom = com_velocities(robot, s)
    force = np.column_stack([s.f_heel_x + s.f_toe_x + s.f_ext_x,
                             s.f_heel_z + s.f_toe_z + s.f_ext_z - robot.mass * G])
    dt = np.diff(s["t"].to_numpy())[:, None]
    impulse = 0.5 * (force[1:] + force[:-1]) * dt
    residual = robot.mass * np.diff(vcom, axis=0) - impulse
    ground = np.column_stack([s.f_heel_x + s.f_toe_x, s.f_heel_z + s.f_toe_z])
    total_ground_impulse = np.abs(0.5 * (ground[1:] + ground[:-1]) * dt).sum()
    assert np.abs(residual).sum() < 0.01 * total_ground_impulse


def test_energy_conserved_in_flight(robot, make_cfg) -> None:
    cfg = make_cfg(**{"controller.enabled": False, "fault.type": "none", "monitor.stop_on_fall": False,
                      "sim.t_final": 1.0, "sim.rtol": 1e-9, "sim.atol": 1e-11})
    q0 = np.array([0.0, 8.0, 0.1, 0.2, -0.4, 0.3])  # high in the air: it does not land within 1 s
    v0 = np.array([0.5, 1.0, 1.5, -2.0, 1.0, 0.5])
    sim = build(cfg, robot, q0=q0, v0=v0)
    plant = sim.diagram.system("plant")
    e0 = plant.energy(sim.contexts["plant"])
    sim.initialize()
    sim.advance_to(1.0)
    assert sim.contexts["plant"].discrete.contact == ContactMode.FLIGHT
    assert plant.energy(sim.contexts["plant"]) == pytest.approx(e0, rel=1e-4)
    assert np.all(sim.x[[0, 1]] != q0[[0, 1]])  # it did move


@pytest.mark.parametrize("contact", ["rigid", "compliant"])
def test_energy_never_increases_on_ground_without_control(robot, make_cfg, contact) -> None:
    cfg = make_cfg(**{"controller.enabled": False, "fault.type": "none", "plant.contact": contact,
                      "sim.t_final": 3.0})
    sim = build(cfg, robot)
    plant, ctx = sim.diagram.system("plant"), sim.contexts["plant"]
    sim.initialize()
    energies = [plant.energy(ctx)]
    t = 0.0
    while t < 3.0 and not sim.contexts["monitor"].stop_requested:
        t = sim.advance_to(t + 0.01)
        energies.append(plant.energy(ctx))
    energies = np.array(energies)
    assert sim.contexts["monitor"].discrete.fell  # it collapsed (no joint limits, no control)
    assert np.max(np.diff(energies)) < 1e-6 * abs(energies[0])


def _falls(robot, make_cfg, magnitude: float, contact: str = "rigid", fault: str = "abrupt"):
    cfg = make_cfg(**{"fault.type": fault, "fault.magnitude": magnitude, "fault.onset": 0.3,
                      "sim.t_final": 3.5 if fault == "abrupt" else 4.5, "plant.contact": contact})
    return simulate(cfg, robot)


def test_push_threshold_and_foot_rotation_without_fall(robot, make_cfg) -> None:
    low, high = 10.0, 3000.0
    assert not _falls(robot, make_cfg, low).fell
    assert _falls(robot, make_cfg, high).fell
    for _ in range(9):  # bisection for the fall threshold
        mid = 0.5 * (low + high)
        low, high = (low, mid) if _falls(robot, make_cfg, mid).fell else (mid, high)
    threshold = high
    assert _falls(robot, make_cfg, 3.0 * threshold).fell
    lifted = [_falls(robot, make_cfg, f * threshold) for f in (0.8, 0.9, 0.97)]
    assert any((t.heel_lift or t.toe_lift) and not t.fell for t in lifted)


def test_rigid_and_compliant_agree_on_falls(robot, make_cfg) -> None:
    """20 pushes over the interesting range (around the fall threshold), both fault types."""
    magnitudes = {"abrupt": np.linspace(400.0, 1000.0, 10), "incipient": np.linspace(40.0, 100.0, 10)}
    agree, total, outcomes = 0, 0, []
    for fault, values in magnitudes.items():
        for f in values:
            rigid = _falls(robot, make_cfg, f, "rigid", fault).fell
            compliant = _falls(robot, make_cfg, f, "compliant", fault).fell
            outcomes.append((fault, f, rigid, compliant))
            agree += rigid == compliant
            total += 1
    assert agree >= 0.9 * total, outcomes
    # the range is interesting: each fault type has both outcomes
    for fault in magnitudes:
        assert {o[2] for o in outcomes if o[0] == fault} == {True, False}, outcomes


def test_coulomb_cone_holds_and_the_foot_slides_on_a_slippery_floor(robot, make_cfg) -> None:
    """mu = 0.15: the ground force stays in the friction cone; at the bound the foot slides (and balances momentum)."""
    mu = 0.15
    cfg = make_cfg(**{"plant.friction": mu, "fault.magnitude": 700.0, "fault.onset": 0.3, "sim.t_final": 3.0,
                      "sim.record_period": 0.001})
    traj = simulate(cfg, robot)
    s = traj.samples
    tangential = np.abs(s.f_heel_x + s.f_toe_x)
    normal = s.f_heel_z + s.f_toe_z
    assert np.all(tangential <= mu * normal + 1e-6 * robot.mass * G)
    at_bound = np.isclose(tangential, mu * normal, rtol=1e-9, atol=1e-9) & (normal > 1.0)
    assert at_bound.sum() > 10  # it did slide
    assert any("friction_limit" in name for _, name in traj.simulator.stats.events)
    sliding = s[at_bound & (s.contact_mode == 0)]  # flat and sliding: the whole foot moves along x
    assert len(sliding) and (np.abs(sliding["v_foot_x"]) > 1e-4).mean() > 0.9


# ----------------------------------------------------------------------------- the plant as a stateless block
def test_plant_memo_depends_on_the_inputs(robot, make_cfg) -> None:
    """A context whose torque or push changes gets the forces of the new input, not the memoised ones."""
    plant = build(make_cfg(), robot).diagram.system("plant")

    def evaluated(ctx) -> tuple[np.ndarray, np.ndarray]:
        return ctx.eval_output("contact_forces").copy(), plant.accelerations(ctx)

    ctx = plant.create_context()
    at_zero = evaluated(ctx)
    for port, value in (("tau", np.full(3, 100.0)), ("f_ext", np.array([300.0, 0.0]))):
        ctx.fix_input(port, value)
        fresh = plant.create_context()
        fresh.fix_input("tau", ctx.inputs[plant.tau_port.index])
        fresh.fix_input("f_ext", ctx.inputs[plant.f_ext_port.index])
        changed, expected = evaluated(ctx), evaluated(fresh)
        for got, want, before in zip(changed, expected, at_zero, strict=True):
            np.testing.assert_array_equal(got, want)
            assert np.abs(got - before).max() > 1.0  # N or rad/s^2: a real change, not round-off


def _array_attributes(system) -> dict[str, bytes]:
    return {key: value.tobytes() for key, value in vars(system).items() if isinstance(value, np.ndarray)}


def _rewired(sim, swap: dict):
    """A simulator of sim's diagram with some blocks swapped for others (same port names), the rest the same
    instances."""
    builder = DiagramBuilder()
    for system in sim.diagram.systems:
        builder.add(swap.get(system, system))
    for sink, source in sim.diagram.connections.items():
        sink = swap.get(sink.system, sink.system).input_port(sink.name)
        builder.connect(swap.get(source.system, source.system).output_port(source.name), sink)
    return Simulator(builder.build(), rtol=sim.rtol, atol=sim.atol, max_step=sim.max_step)


@pytest.mark.parametrize("contact", ["rigid", "compliant"])
def test_one_set_of_blocks_serves_two_simulators(robot, make_cfg, contact) -> None:
    """Two simulators sharing plant, controller, monitor and logger, advanced in turns, give the results of
    two separate diagrams: every mutable thing (memo, Pinocchio Data, mode, log) is in the contexts."""
    cfgs = [make_cfg(**{"fault.magnitude": f, "fault.onset": 0.3, "sim.t_final": 2.0, "plant.contact": contact})
            for f in (600.0, -250.0)]
    stops = np.arange(0.05, 2.0 + 1e-9, 0.05)

    def run(sims) -> None:
        for sim in sims:
            sim.initialize()
        for t in stops:
            for sim in sims:
                sim.advance_to(float(t))

    separate = [build(cfg, robot) for cfg in cfgs]
    for sim in separate:
        run([sim])
    sim_a = build(cfgs[0], robot)
    # sim_b: the disturbance of the second push, every other block the very instance sim_a uses
    disturbance = sim_a.diagram.system("disturbance")
    sim_b = _rewired(sim_a, {disturbance: build(cfgs[1], robot).diagram.system("disturbance")})
    assert sim_b.diagram.system("plant") is sim_a.diagram.system("plant")
    arrays_before = [_array_attributes(system) for system in sim_a.diagram.systems]
    run([sim_a, sim_b])  # in turns, so any state kept on a block would leak from one to the other
    # the blocks hold no work space and none of their arrays changed: all of it is in the contexts
    assert [_array_attributes(system) for system in sim_a.diagram.systems] == arrays_before
    for system in sim_a.diagram.systems:
        assert not [k for k, v in vars(system).items() if isinstance(v, pin.Data | FootDynamics)], system
    for shared, alone in zip((sim_a, sim_b), separate, strict=True):
        np.testing.assert_array_equal(Logger.table(shared.contexts["logger"]), Logger.table(alone.contexts["logger"]))
        assert shared.stats.events == alone.stats.events
    monitors = [sim.contexts["monitor"].discrete for sim in separate]
    assert monitors[0].heel_lift and monitors[1].toe_lift  # both ran through contact events


# ----------------------------------------------------------------------------- joint limits
@pytest.mark.parametrize("contact", ["rigid", "compliant"])
def test_joint_stops_hold_a_backward_push(robot, make_cfg, contact) -> None:
    """A 300 N backward abrupt push (0.075 s) drove the knee to +0.44 rad against its 0.1 rad limit; the stops keep
    every joint within 0.02 rad of the URDF's limits, all the way to the fall."""
    cfg = make_cfg(**{"fault.magnitude": -300.0, "fault.onset": 0.3, "sim.t_final": 3.0, "sim.record_period": 0.001,
                      "plant.contact": contact})
    traj = simulate(cfg, robot)
    joints = traj.samples[["ankle", "knee", "hip"]].to_numpy()
    lower, upper = robot.model.lowerPositionLimit[3:], robot.model.upperPositionLimit[3:]
    assert np.all(joints >= lower - 0.02) and np.all(joints <= upper + 0.02)
    assert joints[:, 1].max() > upper[1] - 1e-3  # the knee did reach its stop (hyperextension)
    assert traj.fell


def test_joint_stops_change_nothing_until_a_limit_is_reached(robot, make_cfg) -> None:
    """Standing and a forward push that keeps the joints inside their ranges: bitwise the same with the stops
    removed."""
    for overrides in ({"fault.type": "none", "sim.t_final": 3.0}, {"fault.magnitude": 600.0, "fault.onset": 0.3}):
        sim = build(make_cfg(**overrides), robot)
        plant = sim.diagram.system("plant")
        free = BipedPlant(robot, plant.contact, plant.q0, plant.v0, JointLimits((-np.inf,) * 3, (np.inf,) * 3))
        unlimited = _rewired(sim, {plant: free})
        for s in (sim, unlimited):
            s.initialize()
            s.advance_to(3.0)
        logged = Logger.table(sim.contexts["logger"])
        joints = logged[:, 4:7]
        assert np.all((joints > robot.model.lowerPositionLimit[3:]) & (joints < robot.model.upperPositionLimit[3:]))
        np.testing.assert_array_equal(logged, Logger.table(unlimited.contexts["logger"]))
