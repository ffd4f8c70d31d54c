"""Dimensionless features and ``+experiment=transfer``.

The scaling against a hand computation and against mechanics (biped4 and a copy scaled by
dynamic similarity give the same dimensionless features and different raw ones); the
transfer evaluation against the in-domain one; the job end to end on two tiny data sets,
its rates recomputed from predictions.parquet, and its refusals.
"""

from __future__ import annotations

import math
import re
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pinocchio as pin
import pytest
from helpers.cli import run_app, run_main, strict_json
from helpers.learning import FEATURES, make_dataset
from helpers.scaling import LAM, MU, reference_config, scaled_config, scaled_urdf
from omegaconf import OmegaConf

import falldet.experiments.runs.transfer as transfer
from falldet import CONF_DIR
from falldet.errors import ConfigError
from falldet.experiments.app.registry import DETECTOR_CLASSES, DETECTORS, MODEL_BASED, SIGNAL_DETECTORS
from falldet.experiments.runs.transfer import SCALE_INVARIANT, compose_robot
from falldet.learn.config import EvalConfig
from falldet.learn.detectors import SVMDetector, ThresholdDetector, WardEffortDetector
from falldet.learn.evaluation import evaluate_detector, evaluate_transfer, prepare_windows
from falldet.learn.features import FEATURES_ALL, SampleFeatures, compute_features
from falldet.learn.model_selection.splits import split_folds
from falldet.learn.scaling import FEATURE_UNITS, RobotScale, dimensionless, in_units_of
from falldet.robots.model import Robot
from falldet.robots.packaged import DEFAULT_URDF
from falldet.schema import Q_NAMES, V_NAMES
from falldet.sim.scenario import simulate

# ----------------------------------------------------------------------------- the scaling


def test_every_feature_has_a_unit() -> None:
    assert set(FEATURE_UNITS) == set(FEATURES_ALL)


def test_unit_scales_by_hand() -> None:
    """l = 0.81 m, m = 50 kg, g = 9 m/s^2: sqrt(g l) = 2.7 m/s, sqrt(l / g) = 0.3 s."""
    s = RobotScale(length=0.81, mass=50.0, gravity=9.0)
    expected = {"rad": 1.0, "m": 0.81, "s": 0.3, "m/s": 2.7, "m/s^2": 9.0, "rad/s": 1 / 0.3, "kg": 50.0,
                "N": 450.0, "N m": 364.5, "J": 364.5, "W": 50 * 9 * 2.7, "kg m^2/s": 50 * 0.81 * 2.7}
    for unit, value in expected.items():
        assert s.of(unit) == pytest.approx(value, rel=1e-12), unit
    assert s.time == pytest.approx(0.3, rel=1e-12)
    with pytest.raises(ConfigError, match="no scale for unit 'furlong'"):
        s.of("furlong")
    with pytest.raises(ConfigError, match="length scale must be a finite number > 0"):
        RobotScale(length=0.0, mass=1.0, gravity=9.81)


def test_dimensionless_table_by_hand() -> None:
    table = pd.DataFrame({"trajectory_id": [3, 3], "t": [2.0, 2.03], "contact_mode": [0, 2],
                          "p_com_x": [0.405, -0.81], "v_com_x": [2.7, 0.27], "L_com": [109.35, -10.935],
                          "v_hip": [10 / 3, 0.0], "hip": [0.3, -0.2]})
    out = dimensionless(table, RobotScale(length=0.81, mass=50.0, gravity=9.0))
    assert np.allclose(out["p_com_x"], [0.5, -1.0], rtol=1e-12)
    assert np.allclose(out["v_com_x"], [1.0, 0.1], rtol=1e-12)
    assert np.allclose(out["L_com"], [1.0, -0.1], rtol=1e-12)
    assert np.allclose(out["v_hip"], [1.0, 0.0], rtol=1e-12)
    pd.testing.assert_frame_equal(out[["trajectory_id", "t", "contact_mode", "hip"]],
                                  table[["trajectory_id", "t", "contact_mode", "hip"]])


def test_the_length_is_the_standing_com_height() -> None:
    """Against per-body sums of Pinocchio's link inertias at the standing posture (sole flat on z = 0)."""
    robot = Robot.from_urdf()
    q_ref = [0.05, -0.1, 0.05]  # biped4's controller.q_ref
    q = np.r_[0.0, 0.0, 0.0, q_ref]
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    masses = np.array([robot.model.inertias[j].mass for j in range(1, robot.model.njoints)])
    heights = np.array([data.oMi[j].act(robot.model.inertias[j].lever)[2] for j in range(1, robot.model.njoints)])
    scale = RobotScale.standing(robot, q_ref)
    assert scale.length == pytest.approx(masses @ heights / masses.sum(), rel=1e-12)
    assert scale.mass == pytest.approx(masses.sum(), rel=1e-12)
    assert 0.9 < scale.length < 1.1  # a 1.75 m, 75 kg body


def test_online_features_are_scaled_like_the_table(robot) -> None:
    samples = pd.DataFrame({"trajectory_id": 1, "t": [2.0], "contact_mode": [2], "f_heel_z": [0.0],
                            "f_toe_z": [700.0]} | {n: [v] for n, v in zip(Q_NAMES, [0.01, 0.0, 0.2, 0.1, -0.2, 0.3],
                                                                          strict=True)}
                           | {n: [v] for n, v in zip(V_NAMES, [0.1, 0.02, 0.5, 0.4, -0.3, 0.2], strict=True)})
    scale = RobotScale(length=0.8, mass=60.0, gravity=9.81)
    names = ("L_cop_minus_L_com", "v_com_x", "toe_minus_com_x", "v_hip", "torso_angle")
    offline = dimensionless(compute_features(samples, robot), scale)[list(names)].to_numpy()[0]
    state = samples[list(Q_NAMES + V_NAMES)].to_numpy()[0]
    online = SampleFeatures(names, robot, scale=scale)(state, 0.0, 700.0, 2)
    assert np.allclose(online, offline, rtol=1e-12, atol=0)


@pytest.fixture(scope="module")
def similar_falls(tmp_path_factory) -> dict:
    """biped4 and its copy scaled by dynamic similarity (lengths 0.5, masses 0.2), the same push on their clocks."""
    urdf = scaled_urdf(DEFAULT_URDF, tmp_path_factory.mktemp("scaled") / "biped4_small.urdf", LAM, MU)
    reference, small = Robot.from_urdf(), Robot.from_urdf(urdf)
    cfg = reference_config()
    big, little = simulate(cfg), simulate(scaled_config(cfg, urdf, small, reference))
    n = min(len(big.samples), len(little.samples))
    q_ref = cfg.controller.q_ref
    out = {}
    for name, traj, robot in (("big", big, reference), ("little", little, small)):
        raw = compute_features(traj.samples.iloc[:n].assign(trajectory_id=0), robot)
        out[name] = {"raw": raw, "dimensionless": dimensionless(raw, RobotScale.standing(robot, q_ref)),
                     "fell": traj.fell}
    return out


def relative_difference(a: pd.Series, b: pd.Series) -> float:
    """Largest difference of two feature columns over the first one's range."""
    span = float(np.ptp(a.to_numpy()))
    return float(np.max(np.abs(a.to_numpy() - b.to_numpy()))) / span if span > 0 else 0.0


def test_similar_robots_share_dimensionless_features(similar_falls) -> None:
    big, little = similar_falls["big"], similar_falls["little"]
    assert big["fell"] and little["fell"]
    assert (big["raw"]["contact_mode"].to_numpy() == little["raw"]["contact_mode"].to_numpy()).all()
    # the toe's height while it holds the ground (constraint drift, 1e-7 of l) moves too little to compare
    moving = [f for f in FEATURES_ALL if np.ptp(big["dimensionless"][f].to_numpy()) > 1e-3]
    assert len(moving) > 30
    scaled = {f: relative_difference(big["dimensionless"][f], little["dimensionless"][f]) for f in moving}
    raw = {f: relative_difference(big["raw"][f], little["raw"][f]) for f in moving}
    assert max(scaled.values()) < 1e-3, scaled  # measured 3.5e-5
    every = big["dimensionless"][list(FEATURES_ALL)].to_numpy() - little["dimensionless"][list(FEATURES_ALL)].to_numpy()
    assert np.abs(every).max() < 1e-4
    for feature in moving:
        if FEATURE_UNITS[feature] in ("rad", "1"):
            # angles and the foot-length ratios of the model-based rules are not scaled: already alike raw
            assert raw[feature] == scaled[feature] < 1e-3
        else:
            assert raw[feature] > 0.05, (feature, raw[feature])  # each raw unit differs (factor 0.07 to 1.4)


# ----------------------------------------------------------------------------- the transfer evaluation


def test_transfer_onto_its_own_data_is_the_in_domain_evaluation() -> None:
    cfg = EvalConfig(n_folds=3, tlt_step=0.15)
    features, trajectories = make_dataset(24, seed=3)
    windows = prepare_windows(features, trajectories, cfg, feature_names=FEATURES, n_window=5)
    folds = split_folds(trajectories, cfg.n_folds, val_fraction=cfg.val_fraction, seed=cfg.seed)
    trained = evaluate_detector("svm", SVMDetector(C=10.0), windows, trajectories, cfg, folds=folds)
    again = evaluate_transfer(trained, windows, trajectories, folds)
    pd.testing.assert_frame_equal(again.predictions, trained.predictions)
    assert again.summary == trained.summary

    other, other_trajectories = make_dataset(24, seed=4)
    other_windows = prepare_windows(other, other_trajectories, cfg, feature_names=FEATURES, n_window=5)
    other_folds = split_folds(other_trajectories, cfg.n_folds, val_fraction=cfg.val_fraction, seed=cfg.seed)
    moved = evaluate_transfer(trained, other_windows, other_trajectories, other_folds)
    for split, fold in zip(other_folds, moved.folds, strict=True):
        assert sorted(fold.outcomes["trajectory_id"]) == sorted(split.test)
        assert fold.training_lead_time == trained.folds[split.fold - 1].training_lead_time
    narrow = prepare_windows(other, other_trajectories, cfg, feature_names=FEATURES[:2], n_window=5)
    with pytest.raises(ConfigError, match="differ from those svm was trained on"):
        evaluate_transfer(trained, narrow, other_trajectories, other_folds)


def test_in_units_of_by_hand() -> None:
    """A 0.81 m robot's features in the units of a 0.2025 m one (a quarter the length, 1/8 the mass)."""
    table = pd.DataFrame({"trajectory_id": [1], "t": [2.0], "p_com_x": [0.405], "v_com_x": [2.7], "L_com": [109.35],
                          "v_hip": [10 / 3], "hip": [0.3]})
    big, small = RobotScale(0.81, 50.0, 9.0), RobotScale(0.2025, 6.25, 9.0)
    out = in_units_of(table, big, small)
    assert np.allclose(out[["p_com_x", "v_com_x", "L_com", "v_hip", "hip"]].to_numpy()[0],
                       [0.405 / 4, 2.7 / 2, 109.35 / 8 / 4 / 2, 20 / 3, 0.3], rtol=1e-12)


def detector_settings(name: str) -> dict:
    return {"svm": {"C": 10.0}, "ward": {"n_window": 5}, "threshold": {"n_window": 5}}[name]


@pytest.mark.parametrize("name", [d for d in DETECTORS if d not in SIGNAL_DETECTORS and d not in MODEL_BASED])
def test_detectors_do_not_depend_on_a_features_units(name) -> None:
    """Every feature detector of the registry (the CNN reads raw signals; transfer refuses it), fitted on each
    feature times a positive constant, decides as before: what
    lets a transfer run score dimensionless features with the raw-trained detectors (SCALE_INVARIANT)."""
    assert name in SCALE_INVARIANT
    cfg = EvalConfig(n_folds=2, training_lead_time=0.6)
    features, trajectories = make_dataset(16, seed=5)
    factors = np.array([0.37, 2.9, 1.0e3, 0.011])
    scaled = features.assign(**{f: features[f] * c for f, c in zip(FEATURES, factors, strict=True)})
    decisions = []
    for table in (features, scaled):
        windows = prepare_windows(table, trajectories, cfg, feature_names=FEATURES, n_window=5)
        ev = evaluate_detector(name, DETECTOR_CLASSES[name](**detector_settings(name)), windows, trajectories, cfg)
        decisions.append(ev.decisions["decision"].to_numpy())
    assert np.array_equal(decisions[0] <= 0, decisions[1] <= 0)
    assert (decisions[0] <= 0).any() and (decisions[0] > 0).any()


def test_the_rules_features_are_the_same_in_every_scaling() -> None:
    """The model-based rules read features in foot lengths (unit 1): a robot's dimensionless table, and the table
    in another robot's units, hold the very same values, so the rules are in SCALE_INVARIANT without refitting."""
    features, _ = make_dataset(6, seed=3)
    features = features.assign(xcom_past_edge=features["p_com_x"] / 0.27, cop_to_edge=features["cop_x"].abs())
    a, b = RobotScale(1.0, 75.0, 9.81), RobotScale(0.6, 30.0, 9.81)
    for name in MODEL_BASED:
        column = DETECTOR_CLASSES[name].feature
        assert FEATURE_UNITS[column] == "1" and name in SCALE_INVARIANT
        for table in (dimensionless(features, a), in_units_of(features, a, b)):
            np.testing.assert_array_equal(table[column], features[column])


def test_dimensionless_transfer_without_refitting_is_the_refitted_one() -> None:
    """Fitting and testing on dimensionless features = the raw detector scoring the other robot in its units."""
    cfg = EvalConfig(n_folds=2, tlt_step=0.15)
    a_raw, a_trajectories = make_dataset(20, seed=6)
    b_raw, b_trajectories = make_dataset(20, seed=7)
    a_scale, b_scale = RobotScale(1.0, 75.0, 9.81), RobotScale(0.6, 30.0, 9.81)
    folds = {k: split_folds(t, 2, val_fraction=cfg.val_fraction, seed=0)
             for k, t in (("a", a_trajectories), ("b", b_trajectories))}

    def windows(table, trajectories):
        return prepare_windows(table, trajectories, cfg, feature_names=FEATURES, n_window=5)

    for detector in (SVMDetector(C=10.0), WardEffortDetector(n_window=5), ThresholdDetector(n_window=5)):
        refit = evaluate_detector("d", detector, windows(dimensionless(a_raw, a_scale), a_trajectories), a_trajectories,
                                  cfg, folds=folds["a"])
        moved = evaluate_transfer(refit, windows(dimensionless(b_raw, b_scale), b_trajectories), b_trajectories,
                                  folds["b"])
        raw = evaluate_detector("d", detector, windows(a_raw, a_trajectories), a_trajectories, cfg, folds=folds["a"])
        shortcut = evaluate_transfer(raw, windows(in_units_of(b_raw, b_scale, a_scale), b_trajectories),
                                     b_trajectories, folds["b"])
        assert refit.summary == raw.summary  # in-domain: the same TLTs, rates and leads
        pd.testing.assert_frame_equal(shortcut.predictions, moved.predictions)


def test_each_robot_is_composed_with_its_own_files() -> None:
    """robot=icub's controller and push ranges, from its YAML files; the run's own overrides kept."""
    cfg, config_yaml = compose_robot("icub", ["+experiment=transfer", "dataset.n_per_fault=3"])
    robot_file, dataset_file = OmegaConf.load(CONF_DIR / "robot" / "icub.yaml"), OmegaConf.load(
        CONF_DIR / "dataset" / "icub.yaml")
    assert cfg.robot.name == "icub" and cfg.job == "transfer" and cfg.dataset.n_per_fault == 3
    assert list(cfg.controller.kp) == list(robot_file.controller.kp)
    assert list(cfg.dataset.abrupt.magnitude) == list(dataset_file.abrupt.magnitude)
    assert "hydra" not in OmegaConf.create(config_yaml)
    with pytest.raises(ConfigError, match="controller.kp=.*remove it"):
        compose_robot("icub", ["controller.kp=[1,2,3]"])


# ----------------------------------------------------------------------------- the job
TINY_TRANSFER = ("+experiment=transfer", "transfer.train_robots=[biped4]", "transfer.test_robots=[icub]",
                 "dataset.n_per_fault=16", "dataset.chunk_size=16", "eval.n_folds=2", "eval.tlt_step=0.3",
                 "parallel.n_jobs=1")


@pytest.fixture(scope="module")
def transfer_run(tmp_path_factory) -> dict:
    """The transfer job on two tiny data sets (16 + 16 trajectories per robot), by the CLI."""
    cwd = tmp_path_factory.mktemp("transfer")
    result = run_app(cwd, *TINY_TRANSFER, f"dataset.root={cwd / 'datasets'}")
    assert result.returncode == 0, result.stderr[-3000:]
    run_dir = Path(re.search(r"^run dir: (.+)$", result.stdout, re.MULTILINE).group(1))
    return {"dir": run_dir, "stdout": result.stdout, "results": strict_json(run_dir / "results.json"),
            "predictions": pd.read_parquet(run_dir / "predictions.parquet")}


def rates(rows: pd.DataFrame) -> tuple[float, float]:
    """FPR and FNR (early alarms count as misses) of a fold's predictions, from the outcomes."""
    counts = rows["outcome"].value_counts()
    n_safe = counts.get("FP", 0) + counts.get("TN", 0)
    n_fall = counts.get("TP", 0) + counts.get("FN", 0) + counts.get("early", 0)
    fpr = counts.get("FP", 0) / n_safe if n_safe else math.nan
    return fpr, (counts.get("FN", 0) + counts.get("early", 0)) / n_fall if n_fall else math.nan


def test_transfer_job_writes_its_outputs(transfer_run) -> None:
    run_dir, results = transfer_run["dir"], transfer_run["results"]
    for name in ("results.json", "results.md", "predictions.parquet", "feature_ranges.csv", "timings.json"):
        assert (run_dir / name).is_file(), name
    assert [(p["train_robot"], p["test_robot"]) for p in results["pairs"]] == [("biped4", "icub")]
    assert set(results["pairs"][0]["scalings"]) == {"raw", "dimensionless"}
    assert set(results["pairs"][0]["scalings"]["raw"]) == {"svm", "ward", "threshold", "capture_point", "edge_time",
                                                           "cop_edge"}
    assert set(results["robots"]) == {"biped4", "icub"}
    md = (run_dir / "results.md").read_text()
    assert "# Transfer across robots" in md and "| biped4 -> icub | svm |" in md
    assert "biped4 -> icub" in transfer_run["stdout"]


def test_each_robot_simulates_its_own_ranges(transfer_run) -> None:
    ranges = OmegaConf.load(CONF_DIR / "dataset" / "icub.yaml").abrupt.magnitude
    for name, robot in transfer_run["results"]["robots"].items():
        trajectories = pd.read_parquet(Path(robot["dataset"]) / "trajectories.parquet")
        assert len(trajectories) == 32  # dataset.n_per_fault=16 carried to both robots
        abrupt = trajectories.loc[trajectories["fault_type"] == "abrupt", "magnitude"]
        inside = abrupt.between(ranges[0], ranges[1]).all()
        assert inside == (name == "icub"), name  # biped4's abrupt range starts at 324 N, above iCub's
    icub, biped4 = (transfer_run["results"]["robots"][n]["scale"] for n in ("icub", "biped4"))
    assert icub["length"] < 0.6 < biped4["length"]


def check_rates(rows: pd.DataFrame, entry: dict) -> None:
    """Each fold's FPR and FNR of results.json recomputed from its predictions, and their fold means."""
    folds = entry["folds"]
    assert sorted(rows["fold"].unique()) == [f["fold"] for f in folds]
    for fold in folds:
        fpr, fnr = rates(rows[rows["fold"] == fold["fold"]])
        assert fpr == pytest.approx(fold["fpr"], abs=1e-12)
        assert fnr == pytest.approx(fold["fnr"], abs=1e-12)
    assert entry["summary"]["fpr"] == pytest.approx(np.mean([f["fpr"] for f in folds]), abs=1e-12)
    assert entry["summary"]["fnr"] == pytest.approx(np.mean([f["fnr"] for f in folds]), abs=1e-12)


def test_rates_recomputed_from_predictions(transfer_run) -> None:
    predictions, results = transfer_run["predictions"], transfer_run["results"]

    def rows(scaling: str, detector: str, trained: str, tested: str) -> pd.DataFrame:
        p = predictions
        return p[(p["scaling"] == scaling) & (p["detector"] == detector) & (p["trained_on"] == trained)
                 & (p["tested_on"] == tested)]

    for name, robot in results["robots"].items():
        for detector, entry in robot["in_domain"].items():
            check_rates(rows("raw", detector, name, name), entry)
    pair = results["pairs"][0]
    for scaling, detectors in pair["scalings"].items():
        for detector, entry in detectors.items():
            moved = rows(scaling, detector, "biped4", "icub")
            check_rates(moved, entry)
            # the transfer is tested on the very trajectories of the test robot's in-domain folds
            own = rows("raw", detector, "icub", "icub")
            assert np.array_equal(moved.sort_values("trajectory_id")[["fold", "trajectory_id"]].to_numpy(),
                                  own.sort_values("trajectory_id")[["fold", "trajectory_id"]].to_numpy())


@pytest.mark.parametrize(("overrides", "message"), [
    (("transfer.test_robots=[biped4]",), "make no pair of distinct robots: nothing to transfer"),
    (("transfer.test_robots=[hrp2]",), "transfer.test_robots must be a non-empty list of distinct packaged robots"),
    (("features.dimensionless=true",), "leave features.dimensionless false"),
    (("controller.kp=[1,2,3]",), "controller.kp=[1,2,3]: a transfer run takes each robot's"),
])
def test_bad_transfer_settings_are_one_line(monkeypatch, capsys, tmp_path, overrides, message) -> None:
    status, _, err = run_main(monkeypatch, capsys, tmp_path, "+experiment=transfer", "transfer.train_robots=[biped4]",
                              *overrides)
    assert status == 2
    assert err.count("\n") == 1 and message in err, err


def test_a_robot_without_ranges_is_refused(monkeypatch, tmp_path) -> None:
    """A robot freshly reduced (its conf/robot file, no conf/dataset file yet) cannot be a transfer's robot."""
    conf = tmp_path / "conf"
    shutil.copytree(CONF_DIR, conf)
    (conf / "dataset" / "g1.yaml").unlink()
    robot_file = conf / "robot" / "g1.yaml"
    robot_file.write_text(robot_file.read_text().replace("  - override /dataset: g1", "  - _self_"))
    monkeypatch.setattr(transfer, "CONF_DIR", conf)
    with pytest.raises(ConfigError, match="robot 'g1' has no calibrated push ranges"):
        compose_robot("g1", [])
    assert compose_robot("talos", [])[0].robot.name == "talos"


def test_a_pool_is_its_members_dimensionless_with_each_fold_the_union_of_theirs() -> None:
    """Two robots of other sizes pooled: ids offset apart, features each over its own scale, fold k's parts the
    members' fold-k parts, so no member's test trajectory is in its fold's training part."""
    from falldet.experiments.runs.transfer_pool import ID_STRIDE, make_pool

    members = []
    for name, seed, scale in [("a", 0, RobotScale(1.0, 75.0, 9.81)), ("b", 1, RobotScale(0.6, 30.0, 9.81))]:
        features, trajectories = make_dataset(20, seed=seed)
        folds = split_folds(trajectories, 2, val_fraction=0.2, seed=0)
        members.append(transfer.RobotData(name, None, Path(name), trajectories, features, folds, {}, scale))
    pool = make_pool(members, transfer.RobotData)
    assert pool.name == "pool(a+b)" and pool.members == ("a", "b") and pool.scale.length == 1.0
    assert pool.trajectories["trajectory_id"].is_unique
    assert len(pool.trajectories) == sum(len(m.trajectories) for m in members)
    for i, member in enumerate(members):
        offset = (i + 1) * ID_STRIDE
        mine = pool.raw[pool.raw["trajectory_id"] // ID_STRIDE == i + 1]
        expected = dimensionless(member.raw, member.scale)
        np.testing.assert_allclose(mine["p_com_x"].to_numpy(), expected["p_com_x"].to_numpy(), rtol=0, atol=0)
        assert mine["p_com_x"].abs().max() == pytest.approx(member.raw["p_com_x"].abs().max() / member.scale.length)
        for fold, split in zip(pool.folds, member.folds, strict=True):
            for part in ("train", "val", "test"):
                assert set(split.__dict__[part] + offset) <= set(getattr(fold, part))
    for fold in pool.folds:
        assert not set(fold.test) & set(fold.train) and not set(fold.test) & set(fold.val)
