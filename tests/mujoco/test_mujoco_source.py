"""The MuJoCo source (falldet.mujoco): its model is Pinocchio's, it stands and falls, its logs follow the format.

Every check runs real MuJoCo against real Pinocchio and falldet's own simulator: the expected
values come from the other engine or from physics (weight, lever rule), never from the MuJoCo code.
"""

from __future__ import annotations

import copy
import functools
from pathlib import Path

import mujoco  # in the test extra: a missing MuJoCo fails these tests rather than skipping them
import numpy as np
import pandas as pd
import pinocchio as pin
import pytest
from helpers.cli import run_main

from falldet.data.calibrate import thresholds_at
from falldet.data.faults import DatasetConfig, sample_faults
from falldet.data.generate import dataset_key, generate_dataset
from falldet.data.store import read_dataset
from falldet.data.variability import VariabilityConfig
from falldet.errors import ConfigError
from falldet.experiments.runs.mujoco_logs import OUTCOMES_COLUMNS, generate_logs
from falldet.mujoco.config import MujocoConfig
from falldet.mujoco.model import compile_model
from falldet.mujoco.simulate import FallCheck, make_controller, mujoco_simulate_fn, simulate_mujoco, step_force
from falldet.robots.model import Robot, to_foot_frame
from falldet.robots.packaged import packaged_urdf
from falldet.schema import (
    LOG_INDEX_COLUMNS,
    LOG_MEASURED_COLUMNS,
    LOG_OPTIONAL_MEASURED_COLUMNS,
    LOG_OUTCOME_COLUMNS,
    LOG_TRUE_STATE_COLUMNS,
    MIN_LOG_RATE_HZ,
)
from falldet.sim.blocks.disturbance import Pulse
from falldet.sim.blocks.monitor import FallMonitor
from falldet.sim.config import FootPitchReference, ScenarioConfig
from falldet.sim.scenario import simulate


def _dense_crba(robot: Robot, q: np.ndarray) -> np.ndarray:
    upper = np.triu(pin.crba(robot.model, robot.model.createData(), q))
    return upper + np.triu(upper, 1).T


@pytest.mark.parametrize("name", ["biped4", "talos"])
def test_mass_matrix_gravity_and_frames_equal_pinocchio(name):
    """The model transfer, checked independently: M(q), C(q, v) v + g(q) and the sites against Pinocchio."""
    robot = Robot.from_urdf(packaged_urdf(name))
    mm = compile_model(robot, 0.8, MujocoConfig())
    data = mujoco.MjData(mm.model)
    rng = np.random.default_rng(1)
    for _ in range(4):
        q, v = rng.uniform(-0.6, 0.6, 6), rng.uniform(-2.0, 2.0, 6)
        data.qpos[:], data.qvel[:] = q, v
        mujoco.mj_forward(mm.model, data)
        mass = np.zeros((6, 6))
        mujoco.mj_fullM(mm.model, data, mass)
        np.testing.assert_allclose(mass, _dense_crba(robot, q), atol=1e-10)
        pdata = robot.model.createData()
        np.testing.assert_allclose(data.qfrc_bias, pin.nonLinearEffects(robot.model, pdata, q, v), atol=1e-9)
        data.qvel[:] = 0.0
        mujoco.mj_forward(mm.model, data)
        np.testing.assert_allclose(data.qfrc_bias, pin.computeGeneralizedGravity(robot.model, pdata, q), atol=1e-9)
        pin.framesForwardKinematics(robot.model, pdata, q)
        for site, sid in mm.site_ids.items():
            np.testing.assert_allclose(data.site_xpos[sid], pdata.oMf[robot.frame_ids[site]].translation, atol=1e-12)
    limits = mm.model.jnt_range[3:]
    np.testing.assert_allclose(limits, np.c_[robot.model.lowerPositionLimit[3:], robot.model.upperPositionLimit[3:]])


def test_the_fall_check_is_falldet_s_monitor_on_mujoco_s_sites(robot):
    """The witness values read from MuJoCo's sites equal FallMonitor's own witness function, falling states included."""
    cfg = ScenarioConfig()
    cfg.fault.magnitude, cfg.fault.onset, cfg.sim.t_final = 900.0, 0.2, 3.0
    samples = simulate(cfg, robot).samples
    mm = compile_model(robot, 0.8, MujocoConfig())
    monitor = FallMonitor(robot)
    check, ctx, data = FallCheck(monitor, mm), monitor.create_context(), mujoco.MjData(mm.model)
    q_names = ["foot_x", "foot_z", "foot_angle", "ankle", "knee", "hip"]
    for _, row in samples.iloc[::5].iterrows():
        data.qpos[:] = row[q_names].to_numpy(dtype=float)
        mujoco.mj_kinematics(mm.model, data)
        ctx.fix_input("state", np.r_[data.qpos, np.zeros(6)])
        np.testing.assert_allclose(check.values(data), monitor.witnesses[0].function(ctx), atol=1e-12)
    assert samples["foot_angle"].max() > 1.0  # the states cover the fall


def test_undisturbed_it_stands_still_for_10_s(robot):
    """Joints within 1e-3 rad of the reference all along, at rest, no drift; heel and toe carry the lever rule's
    shares of the weight (the rigid falldet simulator's static forces)."""
    cfg = ScenarioConfig()
    cfg.fault.type, cfg.sim.t_final = "none", 10.0
    traj = simulate_mujoco(cfg, robot)
    s = traj.samples
    assert not traj.fell and not traj.heel_lift and not traj.toe_lift
    assert s["t"].iloc[-1] == pytest.approx(9.99)
    error = (s[["ankle", "knee", "hip"]] - np.asarray(cfg.controller.q_ref)).abs().to_numpy()
    assert error.max() < 1e-3
    assert s[[f"v_{n}" for n in ("foot_x", "foot_z", "foot_angle", "ankle", "knee", "hip")]].abs().max().max() < 1e-3
    assert abs(s["foot_x"]).max() < 1e-5 and abs(s["foot_angle"]).max() < 1e-3
    rigid = simulate(cfg, robot).samples.iloc[-1]
    last = s.iloc[-1]
    weight = robot.mass * robot.gravity
    assert last["f_heel_z"] + last["f_toe_z"] == pytest.approx(weight, rel=1e-4)
    assert last["f_heel_z"] == pytest.approx(rigid["f_heel_z"], abs=2.0)
    assert last["f_toe_z"] == pytest.approx(rigid["f_toe_z"], abs=2.0)


def test_it_falls_under_a_strong_push_when_falldet_does_and_not_under_a_weak_one(robot):
    """900 N (abrupt) fells it about when falldet's rigid model falls; 300 N does not lift the heel."""
    cfg = ScenarioConfig()
    cfg.fault.magnitude, cfg.fault.onset, cfg.sim.t_final = 900.0, 0.5, 3.0
    strong, reference = simulate_mujoco(cfg, robot), simulate(cfg, robot)
    assert strong.fell and reference.fell
    assert strong.t_fall == pytest.approx(reference.t_fall, abs=0.05)
    assert strong.samples["t"].iloc[-1] < strong.t_fall
    cfg.fault.magnitude = 300.0
    weak = simulate_mujoco(cfg, robot)
    assert not weak.fell and not weak.heel_lift


def test_the_loop_feeds_falldet_s_controller_the_logged_state(robot):
    """The logged torque is falldet's PD law on the logged state (the torque held over the following step)."""
    cfg = ScenarioConfig()
    cfg.fault.magnitude, cfg.fault.onset, cfg.sim.t_final = 500.0, 0.2, 0.8
    s = simulate_mujoco(cfg, robot).samples
    controller = make_controller(cfg, robot)
    ctx = controller.create_context()
    q_v = [*(c for c in s.columns if c in ("foot_x", "foot_z", "foot_angle", "ankle", "knee", "hip")),
           *(f"v_{n}" for n in ("foot_x", "foot_z", "foot_angle", "ankle", "knee", "hip"))]
    for _, row in s.iterrows():
        ctx.fix_input("state", row[q_v].to_numpy(dtype=float))
        np.testing.assert_allclose(ctx.eval_output("tau"), row[["tau_ankle", "tau_knee", "tau_hip"]], atol=1e-9)
    assert (s["tau_ankle"].abs() > 1.0).any()


def test_a_push_keeps_its_impulse_whatever_its_onset():
    """The step-mean force integrates to the pulse's impulse on the 1 ms grid, for onsets off the grid."""
    dt = 1e-3
    for onset in (0.5, 0.50037, 2.4999):
        pulse = Pulse(600.0, onset, 0.075)
        impulse = sum(step_force([pulse], k * dt, dt) * dt for k in range(4000))
        assert impulse == pytest.approx(600.0 * 0.075, rel=1e-9)


def _tiny(root: Path, n: int = 2, t_final: float = 0.6, seed: int = 3) -> DatasetConfig:
    """A tiny data set config whose MuJoCo data sets are cached under ``root``."""
    return DatasetConfig(n_per_fault=n, seed=seed, chunk_size=2, t_final=t_final, root=str(root))


def test_logs_follow_the_format_and_the_draws_are_falldet_s(tmp_path, robot):
    """The log folder's columns; each trajectory's fault, pre-push and robot are falldet's data set's."""
    scenario = ScenarioConfig()
    scenario.sensors.kind = "realistic"
    dataset, variability = _tiny(tmp_path / "mujoco"), VariabilityConfig(kind="randomized")
    folder = generate_logs(scenario, dataset, tmp_path / "logs", "seed: 3\n", variability=variability)
    logs, outcomes = pd.read_parquet(folder / "logs.parquet"), pd.read_parquet(folder / "outcomes.parquet")
    required = (*LOG_INDEX_COLUMNS, *LOG_MEASURED_COLUMNS, *LOG_OPTIONAL_MEASURED_COLUMNS, *LOG_TRUE_STATE_COLUMNS)
    assert set(required) <= set(logs.columns) and list(outcomes.columns[:5]) == list(LOG_OUTCOME_COLUMNS)
    assert list(outcomes.columns) == list(OUTCOMES_COLUMNS) and (folder / "manifest.json").is_file()
    for _, log in logs.groupby("trajectory_id"):
        dt = np.diff(log["t"].to_numpy())
        assert (dt > 0).all() and 1.0 / dt.max() >= MIN_LOG_RATE_HZ
        assert np.isfinite(log[list(required)[2:]].to_numpy()).all()
        assert log["t"].iloc[0] == pytest.approx(0.03)  # the row at t = 0 has no measurement yet: not logged
    # falldet's own data set with the same settings: the same draws, trajectory by trajectory
    dataset.root = str(tmp_path / "datasets")
    trajectories, _ = read_dataset(generate_dataset(scenario, dataset, progress=False, variability=variability))
    drawn = [c for c in OUTCOMES_COLUMNS if c not in ("fell", "t_fall", "heel_lift", "toe_lift")]
    pd.testing.assert_frame_equal(outcomes[drawn], trajectories[drawn])
    assert outcomes["magnitude"].tolist() == [d.magnitude for d in sample_faults(dataset)]


def test_the_sensors_measure_mujoco_s_state_one_sample_late(tmp_path):
    scenario = ScenarioConfig()
    scenario.sensors.kind = "realistic"
    folder = generate_logs(scenario, _tiny(tmp_path, n=1, t_final=1.0), tmp_path / "logs")
    log = pd.read_parquet(folder / "logs.parquet").query("trajectory_id == 0")
    now, before = log.iloc[1:], log.iloc[:-1]
    np.testing.assert_allclose(now["meas_knee"], before["knee"], atol=5e-4)
    pitch = before[["foot_angle", "ankle", "knee", "hip"]].sum(axis=1).to_numpy()
    np.testing.assert_allclose(now["meas_imu_pitch"], pitch, atol=2e-2)
    heel_x, heel_z = to_foot_frame(before["f_heel_x"].to_numpy(), before["f_heel_z"].to_numpy(),
                                   before["foot_angle"].to_numpy())
    np.testing.assert_allclose(now["meas_f_heel_z"], heel_z, atol=15.0)
    np.testing.assert_allclose(now["meas_f_heel_x"], heel_x, atol=15.0)


def test_same_seed_same_logs_and_another_seed_other_logs(tmp_path):
    scenario = ScenarioConfig()
    scenario.sensors.kind = "realistic"
    read = functools.partial(pd.read_parquet)
    a = read(generate_logs(scenario, _tiny(tmp_path / "ds_a", n=1), tmp_path / "a") / "logs.parquet")
    b = read(generate_logs(scenario, _tiny(tmp_path / "ds_b", n=1), tmp_path / "b") / "logs.parquet")
    c = read(generate_logs(scenario, _tiny(tmp_path / "ds_c", n=1, seed=4), tmp_path / "c") / "logs.parquet")
    pd.testing.assert_frame_equal(a, b)
    assert not np.allclose(a["meas_imu_pitch"].iloc[1:], c["meas_imu_pitch"].iloc[1:])


def test_the_logs_are_a_cached_data_set_resumed_chunk_by_chunk_under_a_key_naming_engine_and_settings(tmp_path):
    """A second run simulates nothing; a lost chunk alone is simulated again; the key names MuJoCo and its settings
    (so falldet's data set and MuJoCo's of the same draws, or two MuJoCo settings, never share a cache entry)."""
    scenario, dataset = ScenarioConfig(), _tiny(tmp_path / "datasets")
    first = pd.read_parquet(generate_logs(scenario, dataset, tmp_path / "a", progress=False) / "logs.parquet")
    (source,) = [p for p in (tmp_path / "datasets").iterdir() if p.is_dir()]
    chunks = sorted((source / "chunks").glob("chunk_*.parquet"))
    stamps = {p.name: p.stat().st_mtime_ns for p in chunks}
    assert len(chunks) == 4  # 2 + 2 trajectories in chunks of 2
    again = pd.read_parquet(generate_logs(scenario, dataset, tmp_path / "b", progress=False) / "logs.parquet")
    assert {p.name: p.stat().st_mtime_ns for p in chunks} == stamps
    pd.testing.assert_frame_equal(again, first)
    (source / "chunks" / "chunk_00001.trajectories.parquet").unlink()
    (source / "trajectories.parquet").unlink()
    resumed = pd.read_parquet(generate_logs(scenario, dataset, tmp_path / "c", progress=False) / "logs.parquet")
    after = {p.name: p.stat().st_mtime_ns for p in chunks}
    assert {k: v for k, v in after.items() if "00000" in k} == {k: v for k, v in stamps.items() if "00000" in k}
    assert after["chunk_00001.trajectories.parquet"] != stamps["chunk_00001.trajectories.parquet"]
    pd.testing.assert_frame_equal(resumed, first)
    keys = [dataset_key(scenario, dataset, VariabilityConfig(), fn) for fn in (
        simulate, mujoco_simulate_fn(MujocoConfig()), mujoco_simulate_fn(MujocoConfig(timestep=0.0005)))]
    assert len(set(keys)) == 3 and keys[1] == source.name


def test_calibration_bisects_with_the_simulator_it_is_given():
    """The bisection runs on the simulator callable (a stub with known thresholds, then MuJoCo on a coarse grid)."""

    class Stub:
        def __init__(self, cfg: ScenarioConfig, robot: Robot) -> None:
            self.fell, self.heel_lift = cfg.fault.magnitude >= 1234.0, cfg.fault.magnitude >= 777.0
            self.toe_lift = False

    found = thresholds_at(ScenarioConfig(), "abrupt", 0.5, 0.0, 0.075, 5000.0, 1.0, simulator=Stub)
    assert found.fall == pytest.approx(1234.0, abs=1.0) and found.lift == pytest.approx(777.0, abs=1.0)


@pytest.mark.slow
def test_mujoco_thresholds_are_near_falldet_s():
    """MuJoCo's abrupt fall threshold at one onset, bisected to 10 N, within 5 % of falldet's rigid one."""
    scenario = ScenarioConfig()
    scenario.sim.t_final = 8.0
    simulator = functools.partial(simulate_mujoco, settings=MujocoConfig())
    ours = thresholds_at(copy.deepcopy(scenario), "abrupt", 3.0, 0.0, 0.075, 5000.0, 10.0, simulator=simulator)
    reference = thresholds_at(copy.deepcopy(scenario), "abrupt", 3.0, 0.0, 0.075, 5000.0, 10.0)
    assert ours.fall == pytest.approx(reference.fall, rel=0.05)


def test_a_record_period_off_the_control_grid_is_one_clear_error(robot):
    cfg = ScenarioConfig()
    cfg.sim.record_period, cfg.sim.t_final = 0.0305, 0.1
    with pytest.raises(ConfigError, match="sim.record_period = 0.0305 s must be a whole multiple of mujoco.timestep"):
        simulate_mujoco(cfg, robot)


def test_the_rest_pitch_reference_is_refused_on_mujoco(robot):
    """falldet's rest pitch is its own ground's; MuJoCo's would differ, so the option is one clear error there."""
    cfg = ScenarioConfig()
    cfg.controller.foot_pitch_reference, cfg.sim.t_final = FootPitchReference.rest, 0.1
    with pytest.raises(ConfigError, match="controller.foot_pitch_reference=rest is for falldet's own grounds"):
        simulate_mujoco(cfg, robot)


def test_cli_writes_the_log_folder(monkeypatch, capsys, tmp_path):
    status, out, err = run_main(monkeypatch, capsys, tmp_path, "+experiment=mujoco_logs", "dataset.n_per_fault=1",
                                "dataset.t_final=0.3", "parallel.n_jobs=1")
    assert status == 0, err
    folder = next(tmp_path.glob("outputs/mujoco_logs/*/logs"))
    assert {p.name for p in folder.iterdir()} == {"logs.parquet", "outcomes.parquet", "config.yaml", "manifest.json",
                                                  "report.txt"}
    assert "seed: 0" in (folder / "config.yaml").read_text() and f"logs: {folder.resolve()}" in out
    status, out, err = run_main(monkeypatch, capsys, tmp_path, "+experiment=mujoco_logs", "mujoco.timestep=0")
    assert status == 2 and err.strip() == "error: mujoco.timestep must be > 0, got 0.0"


def test_the_cli_starts_without_mujoco():
    """MuJoCo is optional: the app's config (with its ``mujoco`` group) imports no MuJoCo until a MuJoCo job runs."""
    import subprocess
    import sys

    code = "import sys, falldet.run, falldet.experiments.app.jobs; print('mujoco' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert done.stdout.strip() == "False"
