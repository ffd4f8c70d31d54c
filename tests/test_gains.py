"""The gains rule against a law of mechanics: dynamic similarity.

A copy of biped4 with every length scaled by lam and every mass by mu, given the gains of
:func:`falldet.sim.gains.similar_gains`, pushed by mu times the force for sqrt(lam) times as
long, must move as the original does on a clock slowed by sqrt(lam): the same joint angles at
the corresponding instants, the same outcome, the fall time scaled by sqrt(lam). On rigid
ground with Coulomb friction nothing else sets a scale, so any gain that broke the rule (or a
length the simulator assumed) would show.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from falldet import DEFAULT_URDF
from falldet.model import Robot
from falldet.schema import JOINT_NAMES
from falldet.sim.gains import Gains, joint_loads, similar_gains
from falldet.sim.scenario import ScenarioConfig, simulate, standing_state

LAM, MU = 0.5, 0.2  # a 0.875 m, 15 kg biped4


def scaled_urdf(source: Path, target: Path, lam: float, mu: float) -> Path:
    """biped4 with lengths times lam, masses times mu (inertias times mu lam^2); angles and limits of angles kept."""
    tree = ET.parse(source)
    for element in tree.iter():
        if element.tag == "origin" and "xyz" in element.attrib:
            element.set("xyz", " ".join(str(lam * float(v)) for v in element.get("xyz").split()))
        elif element.tag == "box":
            element.set("size", " ".join(str(lam * float(v)) for v in element.get("size").split()))
        elif element.tag in ("cylinder", "sphere"):
            for key in ("radius", "length"):
                if key in element.attrib:
                    element.set(key, str(lam * float(element.get(key))))
        elif element.tag == "mass":
            element.set("value", str(mu * float(element.get("value"))))
        elif element.tag == "inertia":
            for key in element.attrib:
                element.set(key, str(mu * lam**2 * float(element.get(key))))
    tree.write(target)
    return target


def reference_config() -> ScenarioConfig:
    cfg = ScenarioConfig()
    cfg.fault = replace(cfg.fault, magnitude=650.0, onset=2.0)  # falls (threshold about 610 N)
    cfg.sim = replace(cfg.sim, t_final=5.0, record_period=0.01)
    return cfg


def scaled_config(cfg: ScenarioConfig, urdf: Path, robot: Robot, reference: Robot) -> ScenarioConfig:
    """The same scenario for the scaled robot: forces times mu, times times sqrt(lam), gains by the rule."""
    time = math.sqrt(LAM)
    c = cfg.controller
    q_ref = standing_state(reference, np.asarray(c.q_ref))
    gains = similar_gains(robot, q_ref, reference, q_ref, Gains(tuple(c.kp), tuple(c.kd), c.d_com, c.k_foot, c.d_foot))
    controller = replace(c, kp=list(gains.kp), kd=list(gains.kd), d_com=gains.d_com, k_foot=gains.k_foot,
                         d_foot=gains.d_foot, torque_limit=[MU * LAM * t for t in c.torque_limit],
                         com_x_ref=LAM * c.com_x_ref)
    return replace(
        cfg, robot=replace(cfg.robot, urdf=str(urdf)), controller=controller,
        fault=replace(cfg.fault, magnitude=MU * cfg.fault.magnitude, onset=time * cfg.fault.onset,
                      duration=time * 0.075),
        prepush=replace(cfg.prepush, magnitude=MU * cfg.prepush.magnitude, onset=time * cfg.prepush.onset,
                        duration=time * cfg.prepush.duration),
        monitor=replace(cfg.monitor, lift_height=LAM * cfg.monitor.lift_height,
                        liftoff_height=LAM * cfg.monitor.liftoff_height),
        sim=replace(cfg.sim, t_final=time * cfg.sim.t_final, record_period=time * cfg.sim.record_period,
                    max_step=time * cfg.sim.max_step, atol=LAM * cfg.sim.atol),
        plant=replace(cfg.plant, baumgarte=cfg.plant.baumgarte / time),
    )


@pytest.fixture(scope="module")
def robots(tmp_path_factory) -> tuple[Robot, Robot, Path]:
    urdf = scaled_urdf(DEFAULT_URDF, tmp_path_factory.mktemp("scaled") / "biped4_small.urdf", LAM, MU)
    return Robot.from_urdf(), Robot.from_urdf(urdf), urdf


def test_scaled_robot_has_the_scaled_loads(robots) -> None:
    """Pinocchio on the scaled URDF: masses times mu, levers times lam, inertias about the joints times mu lam^2."""
    reference, small, _ = robots
    assert small.mass == pytest.approx(MU * reference.mass, rel=1e-12)
    q = np.zeros(6)
    for big, little in zip(joint_loads(reference, q), joint_loads(small, q), strict=True):
        assert little.mass == pytest.approx(MU * big.mass, rel=1e-12)
        assert little.lever == pytest.approx(LAM * big.lever, rel=1e-12)
        assert little.inertia == pytest.approx(MU * LAM**2 * big.inertia, rel=1e-12)


def test_the_rule_gives_the_reference_its_own_gains(robots) -> None:
    reference, _, _ = robots
    q = np.zeros(6)
    gains = Gains((800.0, 600.0, 400.0), (30.0, 20.0, 12.0), 350.0, 200.0, 20.0)
    same = similar_gains(reference, q, reference, q, gains)
    assert np.allclose(same.kp + same.kd + (same.d_com, same.k_foot, same.d_foot),
                       gains.kp + gains.kd + (gains.d_com, gains.k_foot, gains.d_foot), rtol=1e-12)


def test_a_scaled_robot_falls_like_the_original_on_a_slower_clock(robots) -> None:
    reference, small, urdf = robots
    cfg = reference_config()
    big = simulate(cfg)
    little = simulate(scaled_config(cfg, urdf, small, reference))
    assert big.fell and little.fell
    assert little.t_fall == pytest.approx(math.sqrt(LAM) * big.t_fall, rel=1e-5)  # measured 1e-8
    assert (little.heel_lift, little.toe_lift) == (big.heel_lift, big.toe_lift)
    n = min(len(big.samples), len(little.samples))
    angles = ["foot_angle", *JOINT_NAMES]
    difference = np.abs(big.samples[angles].to_numpy()[:n] - little.samples[angles].to_numpy()[:n])
    assert difference.max() < 1e-4, difference.max(axis=0)  # measured 3e-6 rad; biped4's own gains: 1.1 rad
    assert np.allclose(little.samples["t"].to_numpy()[:n], math.sqrt(LAM) * big.samples["t"].to_numpy()[:n])
