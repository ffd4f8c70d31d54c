"""Per-trajectory robot variation: seeded draws, recorded values, the varied Pinocchio model, standing."""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
from omegaconf import OmegaConf

from falldet.checks import check_all
from falldet.data.faults import DatasetConfig
from falldet.data.generate import dataset_key, generate_dataset
from falldet.data.store import read_dataset
from falldet.data.variability import (
    LINK_AXES,
    VariabilityConfig,
    VariabilityKind,
    apply_variation,
    draw_variation,
    nominal_variation,
)
from falldet.errors import ConfigError, URDFError
from falldet.schema import LINK_NAMES, TRAJECTORY_COLUMNS, VARIATION_COLUMNS
from falldet.sim.config import ScenarioConfig
from falldet.sim.scenario import simulate

RANDOMIZED = VariabilityConfig(kind=VariabilityKind.randomized)


def urdf_link_masses(robot) -> dict[str, float]:
    """Link masses read from the URDF file itself (not through Pinocchio)."""
    root = ET.parse(robot.urdf_path).getroot()
    return {link.get("name"): float(link.find("inertial/mass").get("value"))
            for link in root.iter("link") if link.find("inertial/mass") is not None}


def test_draws_are_seeded_and_per_trajectory() -> None:
    scenario = ScenarioConfig()
    a = draw_variation(RANDOMIZED, scenario, 3, 17)
    assert a == draw_variation(RANDOMIZED, scenario, 3, 17)
    assert a != draw_variation(RANDOMIZED, scenario, 3, 18)
    assert a != draw_variation(RANDOMIZED, scenario, 4, 17)
    # the stream is [seed, id, 1], apart from the fault's [seed, id]
    rng = np.random.default_rng([3, 17, 1])
    np.testing.assert_allclose(a.mass_scale, rng.uniform(0.9, 1.1, size=4))
    assert a.mass_scale[0] != np.random.default_rng([3, 17]).uniform(0.9, 1.1)


def test_draws_stay_in_their_ranges() -> None:
    scenario = ScenarioConfig()
    cfg = RANDOMIZED
    rows = [draw_variation(cfg, scenario, 0, i).row() for i in range(300)]
    for name, (low, high) in {"var_friction": cfg.friction, "var_stiffness_scale": cfg.stiffness_scale,
                              "var_kp_scale": cfg.kp_scale, "var_kd_scale": cfg.kd_scale, "var_lean": cfg.lean,
                              **{f"var_mass_scale_{n}": cfg.mass_scale for n in LINK_NAMES},
                              **{f"var_com_offset_{n}": cfg.com_offset for n in LINK_NAMES}}.items():
        values = np.array([r[name] for r in rows])
        assert values.min() >= low and values.max() <= high, name
        assert values.max() - values.min() > 0.8 * (high - low), name  # the range is used, not a point
    assert set(rows[0]) == set(VARIATION_COLUMNS)


def test_none_is_the_nominal_robot(robot) -> None:
    scenario = ScenarioConfig()
    v = draw_variation(VariabilityConfig(), scenario, 0, 5)
    assert v == nominal_variation(scenario)
    assert v.row()["var_friction"] == scenario.plant.friction and v.row()["var_kp_scale"] == 1.0
    cfg, same, q0 = apply_variation(scenario, robot, v)
    assert cfg is scenario and same is robot and q0 is None


def test_bad_ranges_are_config_errors() -> None:
    with pytest.raises(ConfigError, match=r"variability.friction must be > 0"):
        check_all(dataclasses.replace(RANDOMIZED, friction=[0.0, 1.0]))
    with pytest.raises(ConfigError, match=r"variability.lean: range min 0.1 > max 0.0"):
        check_all(dataclasses.replace(RANDOMIZED, lean=[0.1, 0.0]))
    with pytest.raises(ConfigError, match=r"variability.kp_scale needs 2 values"):
        check_all(dataclasses.replace(RANDOMIZED, kp_scale=[1.0]))


def test_varied_robot_mass_and_com_follow(robot) -> None:
    scales = {"foot": 1.07, "shank": 0.93, "thigh": 1.02, "torso": 0.91}
    offsets = {"foot": 0.008, "shank": -0.01, "thigh": 0.004, "torso": 0.01}
    varied = robot.varied(scales, {k: v * np.asarray(LINK_AXES[k]) for k, v in offsets.items()})
    masses = urdf_link_masses(robot)
    expected = sum(masses[link] * scales[link] for link in LINK_NAMES)
    assert varied.mass == pytest.approx(expected, rel=1e-12)
    assert robot.mass == pytest.approx(sum(masses[link] for link in LINK_NAMES))  # the original is unchanged
    assert varied.model is not robot.model and varied.data is not robot.data
    # CoM against an independent sum over the links' world CoM positions (frame placement times the lever)
    q = np.array([0.0, 0.0, 0.01, 0.05, -0.1, 0.05])
    pin.forwardKinematics(varied.model, varied.data, q)
    pin.updateFramePlacements(varied.model, varied.data)
    total = np.zeros(3)
    for link in LINK_NAMES:
        placement = varied.data.oMf[varied.model.getFrameId(link)]
        lever = robot.model.inertias[robot.link_joint(link)].lever + offsets[link] * np.asarray(LINK_AXES[link])
        total += masses[link] * scales[link] * (placement.rotation @ lever + placement.translation)
    com, _ = varied.com(q)
    np.testing.assert_allclose(com, (total / expected)[[0, 2]], atol=1e-12)
    assert not np.allclose(com, robot.com(q)[0])
    # the dynamics follow too: gravity torque on the hip scales with the torso's mass (and its CoM lever)
    g_nom = pin.computeGeneralizedGravity(robot.model, robot.data, q)[5]
    g_var = pin.computeGeneralizedGravity(varied.model, varied.data, q)[5]
    assert g_var != pytest.approx(g_nom)


def test_varied_rejects_unknown_links_and_bad_scales(robot) -> None:
    with pytest.raises(URDFError, match="no link named 'arm'"):
        robot.varied({"arm": 1.0}, {})
    with pytest.raises(URDFError, match="mass scale of link 'foot' must be > 0"):
        robot.varied({"foot": 0.0}, {})


@pytest.mark.parametrize("trajectory_id", [0, 1, 2])
@pytest.mark.parametrize("contact", ["rigid", "compliant"])
def test_varied_robot_still_stands_undisturbed(robot, trajectory_id, contact) -> None:
    scenario = ScenarioConfig()
    scenario.plant.contact = contact
    scenario.fault.type = "none"
    scenario.sim.t_final = 3.0  # the nominal-model controller settles a varied robot more slowly
    # the extremes of the ranges as well as random draws: heaviest-torso-forward lean is the hardest case
    draws = [draw_variation(RANDOMIZED, scenario, 0, trajectory_id)]
    extreme = dataclasses.replace(draws[0], mass_scale=(0.9, 0.9, 0.9, 1.1), com_offset=(0.01,) * 4, lean=0.02,
                                  kp_scale=0.9, kd_scale=0.9, friction=0.6, stiffness_scale=0.5)
    for variation in (*draws, extreme):
        cfg, varied, q0 = apply_variation(scenario, robot, variation)
        traj = simulate(cfg, varied, q0=q0, controller_robot=robot)  # the controller knows only the URDF
        assert not traj.fell and not traj.heel_lift and not traj.toe_lift
        last = traj.samples.iloc[-1]
        assert traj.samples["t"].iloc[-1] > 3.0 - cfg.sim.record_period - 1e-9  # ran the whole 3 s
        assert np.abs(last[[f"v_{n}" for n in ("foot_x", "foot_z", "foot_angle", "ankle", "knee", "hip")]]
                      .to_numpy(dtype=float)).max() < 1e-2  # settled
        joints = last[["ankle", "knee", "hip"]].to_numpy(dtype=float)
        # near the reference posture: the nominal-model gravity compensation leaves a steady offset of about
        # (gravity-torque error) / kp: 10 % mass and 1 cm CoM errors on a 75 kg robot make a few N m, over
        # kp = 400-800 N m/rad that is 0.01-0.02 rad
        assert np.abs(joints - np.asarray(cfg.controller.q_ref)).max() < 0.025
        if contact == "rigid":
            assert traj.samples["foot_angle"].abs().max() < 1e-9  # the sole stays flat (compliant: it sinks a bit)
        assert q0[2] == 0.0 and q0[3] == pytest.approx(cfg.controller.q_ref[0] + variation.lean)


def test_randomized_dataset_records_the_draws_and_none_keeps_the_data(tmp_path) -> None:
    dataset = DatasetConfig(n_per_fault=3, chunk_size=3, t_final=4.0, root=str(tmp_path),
                            fault_types=["abrupt", "incipient"])
    scenario = ScenarioConfig()
    assert dataset_key(scenario, dataset, RANDOMIZED) != dataset_key(scenario, dataset)
    assert dataset_key(scenario, dataset, VariabilityConfig()) == dataset_key(scenario, dataset)
    none_dir = generate_dataset(scenario, dataset, progress=False)
    rand_dir = generate_dataset(scenario, dataset, progress=False, variability=RANDOMIZED)
    t_none, s_none = read_dataset(none_dir)
    t_rand, s_rand = read_dataset(rand_dir)
    assert list(t_rand.columns) == list(TRAJECTORY_COLUMNS)
    for _, row in t_rand.iterrows():
        expected = draw_variation(RANDOMIZED, scenario, dataset.seed, int(row["trajectory_id"])).row()
        assert {k: row[k] for k in VARIATION_COLUMNS} == pytest.approx(expected)
    nominal = nominal_variation(scenario).row()
    for name in VARIATION_COLUMNS:
        assert (t_none[name] == nominal[name]).all()
    # the same pushes, a different robot: different samples
    np.testing.assert_array_equal(t_none["magnitude"], t_rand["magnitude"])
    assert not np.allclose(s_none["tau_ankle"].to_numpy()[:50], s_rand["tau_ankle"].to_numpy()[:50])
    # none = the nominal simulation, sample for sample (a trajectory simulated alone with the nominal robot)
    first = t_none.iloc[0]
    cfg = ScenarioConfig()
    cfg.fault.type, cfg.fault.magnitude, cfg.fault.onset = first["fault_type"], first["magnitude"], first["onset"]
    cfg.fault.duration = first["duration"]
    cfg.prepush.magnitude, cfg.sim.t_final = first["prepush_magnitude"], dataset.t_final
    alone = simulate(cfg).samples
    mine = s_none[s_none["trajectory_id"] == first["trajectory_id"]].drop(columns="trajectory_id")
    np.testing.assert_array_equal(mine.to_numpy(), alone.to_numpy())


def test_variability_group_composes(compose_config) -> None:
    cfg = OmegaConf.to_object(compose_config("variability=randomized"))
    assert cfg.variability.kind == VariabilityKind.randomized and cfg.variability.friction == [0.6, 1.0]
    assert OmegaConf.to_object(compose_config()).variability.kind == VariabilityKind.none
    with pytest.raises(Exception, match="variability"):
        compose_config("variability=sometimes")
