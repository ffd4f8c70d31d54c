"""The gains rule against a law of mechanics: dynamic similarity.

A copy of biped4 with every length scaled by lam and every mass by mu, given the gains of
:func:`falldet.robots.gains.similar_gains`, pushed by mu times the force for sqrt(lam) times as
long, must move as the original does on a clock slowed by sqrt(lam): the same joint angles at
the corresponding instants, the same outcome, the fall time scaled by sqrt(lam). On rigid
ground with Coulomb friction nothing else sets a scale, so any gain that broke the rule (or a
length the simulator assumed) would show.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from helpers.scaling import LAM, MU, reference_config, scaled_config, scaled_urdf

from falldet.robots.gains import Gains, joint_loads, similar_gains
from falldet.robots.model import Robot
from falldet.robots.packaged import DEFAULT_URDF
from falldet.schema import JOINT_NAMES
from falldet.sim.scenario import simulate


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
