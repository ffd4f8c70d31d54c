"""The whole robot's trajectories (``robot.model=whole``): the recorded state against Pinocchio on the same URDF,
the momentum balance of the recorded forces, the centre of pressure under the CoM at rest, the 3D data sets in the
store, and the push directions."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pinocchio as pin
import pytest

from falldet.data.faults import DatasetConfig, FaultRanges
from falldet.data.generate import generate_dataset
from falldet.data.store import read_dataset
from falldet.errors import ConfigError
from falldet.learn.features3d import center_of_pressure, compute_features_3d, state_features
from falldet.mujoco.humanoid.simulate import simulate_humanoid, standing_humanoid
from falldet.robots.config import RobotConfig, RobotModel
from falldet.robots.reduce.humanoids import humanoid_spec, robots_dir
from falldet.schema import FEET, HUMANOID_SAMPLES_COLUMNS, TRAJECTORY_3D_COLUMNS
from falldet.sim.config import ScenarioConfig

GRAVITY = 9.81


def whole_scenario(name: str = "g1", *, magnitude: float = 100.0, direction: float = 45.0, t_final: float = 2.5,
                   record_period: float = 0.03) -> ScenarioConfig:
    cfg = ScenarioConfig(robot=RobotConfig(name=name, model=RobotModel.whole))
    cfg.fault.magnitude, cfg.fault.direction, cfg.fault.onset = magnitude, direction, 1.0
    cfg.sim.t_final, cfg.sim.record_period = t_final, record_period
    return cfg


@pytest.fixture(scope="module")
def pushed() -> pd.DataFrame:
    """A G1 pushed 100 N to its left-front (45 deg) for 0.075 s, every 2 ms sample recorded."""
    samples = simulate_humanoid(whole_scenario(record_period=0.002)).samples
    return samples.assign(trajectory_id=0)


def pinocchio_state(model: pin.Model, row: pd.Series) -> tuple[np.ndarray, np.ndarray]:
    """Pinocchio's free-flyer ``q, v`` of one recorded sample: the base pose, its twist turned into the base frame,
    every joint by its URDF name."""
    q, v = pin.neutral(model), np.zeros(model.nv)
    q[:7] = [row[f"base_{a}"] for a in ("x", "y", "z", "qx", "qy", "qz", "qw")]
    rotation = pin.Quaternion(np.array(q[3:7])).toRotationMatrix()
    v[:3] = rotation.T @ np.array([row["base_vx"], row["base_vy"], row["base_vz"]])
    v[3:6] = rotation.T @ np.array([row["base_wx"], row["base_wy"], row["base_wz"]])
    for joint_id in range(2, model.njoints):
        name = model.names[joint_id]
        q[model.joints[joint_id].idx_q], v[model.joints[joint_id].idx_v] = row[f"q_{name}"], row[f"v_{name}"]
    return q, v


def test_the_recorded_state_is_pinocchios_of_the_same_urdf(pushed) -> None:
    """CoM, its velocity, the angular momentum about it and the trunk's orientation, as MuJoCo recorded them
    mid-push, against Pinocchio's of the same URDF at the recorded joints and base."""
    model = pin.buildModelFromUrdf(str(robots_dir() / humanoid_spec("g1").urdf), pin.JointModelFreeFlyer())
    data = model.createData()
    trunk = model.getFrameId("torso_link")
    moving = pushed[(pushed["t"] > 1.05) & (pushed["t"] < 1.6)].iloc[::40]
    assert np.hypot(moving["vcom_x"], moving["vcom_y"]).max() > 0.05  # not a robot at rest
    for _, row in moving.iterrows():
        q, v = pinocchio_state(model, row)
        hg = pin.computeCentroidalMomentum(model, data, q, v)
        pin.centerOfMass(model, data, q, v)
        pin.updateFramePlacements(model, data)
        np.testing.assert_allclose(data.com[0], row[["com_x", "com_y", "com_z"]].to_numpy(float), atol=1e-6)
        np.testing.assert_allclose(data.vcom[0], row[["vcom_x", "vcom_y", "vcom_z"]].to_numpy(float), atol=1e-6)
        recorded = row[["L_com_x", "L_com_y", "L_com_z"]].to_numpy(float)
        np.testing.assert_allclose(hg.angular, recorded, atol=1e-3 * max(1.0, np.abs(recorded).max()))
        quat = pin.Quaternion(data.oMf[trunk].rotation).coeffs()  # (x, y, z, w)
        recorded_quat = row[["trunk_qx", "trunk_qy", "trunk_qz", "trunk_qw"]].to_numpy(float)
        assert min(np.abs(quat - recorded_quat).max(), np.abs(quat + recorded_quat).max()) < 1e-6


def test_the_recorded_forces_balance_the_momentum(pushed) -> None:
    """m (v_com(t1) - v_com(t0)) = the sum over the 2 ms steps of (push + floor forces + m g) dt: the recorded
    forces are those that moved the robot, through the push and after it."""
    dt = 0.002
    mass = standing_humanoid("g1")[0].mass
    force = np.stack([pushed["f_ext_x"] + pushed["left_fx"] + pushed["right_fx"],
                      pushed["f_ext_y"] + pushed["left_fy"] + pushed["right_fy"],
                      pushed["left_fz"] + pushed["right_fz"] - mass * GRAVITY], axis=1)
    momentum = mass * pushed[["vcom_x", "vcom_y", "vcom_z"]].to_numpy(float)
    k0, k1 = int(np.searchsorted(pushed["t"], 0.95)), int(np.searchsorted(pushed["t"], 1.5))
    impulse = force[k0:k1].sum(axis=0) * dt
    change = momentum[k1] - momentum[k0]
    assert np.linalg.norm(change[:2]) > 1.0  # the push moved it (100 N x 0.075 s = 7.5 N s, partly held by friction)
    np.testing.assert_allclose(change, impulse, atol=0.02 * np.linalg.norm(change))
    assert pushed["f_ext_x"].max() == pytest.approx(100.0 * math.cos(math.radians(45.0)))
    assert (pushed["f_ext_x"] * dt).sum() == pytest.approx(7.5 * math.cos(math.radians(45.0)), rel=1e-9)


def test_at_rest_the_centre_of_pressure_is_under_the_com(pushed) -> None:
    """Static equilibrium: the floor's wrench passes through the CoM's vertical, 1 mm."""
    rest = pushed[pushed["t"] < 0.9]
    cop = center_of_pressure(rest)
    np.testing.assert_allclose(cop, rest[["com_x", "com_y"]].to_numpy(float), atol=1e-3)


@pytest.fixture(scope="module")
def lateral() -> pd.DataFrame:
    """A G1 pushed 112 N to its left (below its 117 N threshold): it rides on one foot at times and recovers."""
    samples = simulate_humanoid(whole_scenario(magnitude=112.0, direction=90.0, t_final=3.0,
                                               record_period=0.002)).samples
    return samples.assign(trajectory_id=0)


def test_the_table_features_are_pinocchios_state_features(lateral) -> None:
    """compute_features_3d on the recorded table against state_features (Pinocchio on the URDF) at the same
    states, the loaded soles' recorded corners as the contacts, both soles' for the capture point, and the table's
    centre of pressure; a push that lifts a foot, so the two polygons differ."""
    model = pin.buildModelFromUrdf(str(robots_dir() / humanoid_spec("g1").urdf), pin.JointModelFreeFlyer())
    data = model.createData()
    table = compute_features_3d(lateral)
    cops = center_of_pressure(lateral)
    one_foot = ((lateral["left_fz"] < 1.0) | (lateral["right_fz"] < 1.0)).to_numpy()
    after = (lateral["t"] > 1.0).to_numpy()
    rows = np.concatenate([np.flatnonzero(one_foot)[::8], np.flatnonzero(after & ~one_foot)[::100]])
    assert one_foot[rows].sum() >= 5 and (~one_foot[rows]).sum() >= 5  # both polygons are exercised
    for k in rows:
        row = lateral.iloc[k]
        loaded = [foot for foot in FEET if row[f"{foot}_fz"] > 1.0]
        corners = np.array([[row[f"{foot}_c{c}_x"], row[f"{foot}_c{c}_y"], 0.0] for foot in loaded
                            for c in range(4)])
        soles = np.array([[row[f"{foot}_c{c}_x"], row[f"{foot}_c{c}_y"], 0.0] for foot in FEET for c in range(4)])
        q, v = pinocchio_state(model, row)
        expected = state_features(model, data, q, v, corners, model.getFrameId("torso_link"),
                                  cop=np.append(cops[k], 0.0), soles=soles)
        for name in ("com_to_edge", "xcom_to_edge", "vcom_x", "vcom_y", "trunk_roll", "trunk_pitch", "L_cop_x",
                     "L_cop_y"):
            assert table[name].iloc[k] == pytest.approx(expected[name], abs=2e-4), name


def test_a_whole_robot_data_set_goes_through_the_store(tmp_path) -> None:
    """Drawn, chunked and cached as the planar ones: the 3D columns, the listed azimuths, the same data again."""
    dataset = DatasetConfig(n_per_fault=2, chunk_size=1, t_final=3.0, root=str(tmp_path), direction="list",
                            azimuths=[90.0, 270.0], fault_types=["abrupt"],
                            abrupt=FaultRanges([150.0, 160.0], [1.5, 1.6], 0.075, [1.0] * 8))
    scenario = whole_scenario()
    directory = generate_dataset(scenario, dataset, progress=False, simulate_fn=simulate_humanoid)
    trajectories, samples = read_dataset(directory)
    assert set(TRAJECTORY_3D_COLUMNS) <= set(trajectories.columns)
    assert list(samples.columns[: len(HUMANOID_SAMPLES_COLUMNS)]) == list(HUMANOID_SAMPLES_COLUMNS)
    assert set(trajectories["azimuth"]) <= {90.0, 270.0}
    for row in trajectories.itertuples():  # 150 N from the side fells the G1 (117-122 N) toward the push
        assert row.fell and row.fall_geom
        assert abs((row.fall_azimuth - row.azimuth + 180.0) % 360.0 - 180.0) < 60.0
        side = samples.loc[samples["trajectory_id"] == row.trajectory_id, "f_ext_y"]
        assert np.sign(side[side != 0]).unique().tolist() == [1.0 if row.azimuth == 90.0 else -1.0]
    stamp = (directory / "samples.parquet").stat().st_mtime_ns
    assert generate_dataset(scenario, dataset, progress=False, simulate_fn=simulate_humanoid) == directory
    assert (directory / "samples.parquet").stat().st_mtime_ns == stamp  # cached: nothing simulated again


def test_a_whole_robot_refuses_what_it_cannot_take() -> None:
    with pytest.raises(ConfigError, match=r"robot.model=whole simulates the whole robots \['g1', 'talos'\]"):
        ScenarioConfig(robot=RobotConfig(name="icub", model=RobotModel.whole)).check()
    with pytest.raises(ConfigError, match="robot variation"):
        simulate_humanoid(whole_scenario(), q0=np.zeros(6))
