"""Intermittent faults: two pushes in their windows, the first safe, labels and metrics from the second."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pandas as pd
import pytest

from falldet.checks import check_all
from falldet.data.faults import DatasetConfig, sample_faults
from falldet.data.generate import generate_dataset
from falldet.data.store import read_dataset
from falldet.errors import ConfigError
from falldet.experiments.app.jobs import JOBS, job_runner
from falldet.learn.identifier import ABRUPT, INCIPIENT, UNLABELLED, identifier_labels
from falldet.learn.labels import FAULTY, window_labels
from falldet.learn.metrics.outcomes import trajectory_outcomes
from falldet.learn.model_selection.splits import stratification_key
from falldet.learn.windows import Windows, make_windows, select_samples
from falldet.schema import FaultType
from falldet.sim.config import ScenarioConfig
from falldet.sim.scenario import simulate

#: The abrupt push that fells the standing robot (N), as conf/dataset/calibrated.yaml's comment measured it.
ABRUPT_FALL_THRESHOLD = 605.5


def test_pushes_fall_inside_their_windows_and_the_first_is_in_the_safe_range() -> None:
    cfg = DatasetConfig(n_per_fault=2000, fault_types=["intermittent"])
    draws = sample_faults(cfg)
    first_onset = np.array([d.first_onset for d in draws])
    onset = np.array([d.onset for d in draws])
    first = np.array([d.first_magnitude for d in draws])
    second = np.array([d.magnitude for d in draws])
    # windows of 1.5 s, 2 s apart (start to start)
    assert first_onset.min() >= 2.0 and first_onset.max() <= 3.5
    assert onset.min() >= 4.0 and onset.max() <= 5.5
    assert first_onset.max() - first_onset.min() > 1.45 and onset.max() - onset.min() > 1.45
    assert np.all(onset - first_onset >= 0.5)
    # the first push: from the abrupt range's low end up to 85 % of the fall threshold; the second: the abrupt range
    assert first.min() >= cfg.abrupt.magnitude[0] and first.max() <= 0.85 * ABRUPT_FALL_THRESHOLD
    assert second.min() >= cfg.abrupt.magnitude[0] and second.max() <= cfg.abrupt.magnitude[1]
    assert all(d.duration == 0.075 and d.fault_type == FaultType.intermittent for d in draws)


def test_adding_intermittent_leaves_the_other_draws_alone() -> None:
    two = sample_faults(DatasetConfig(n_per_fault=20))
    three = sample_faults(DatasetConfig(n_per_fault=20, fault_types=["abrupt", "incipient", "intermittent"]))
    assert three[:40] == two
    assert all(np.isnan(d.first_onset) and np.isnan(d.first_magnitude) for d in two)
    assert [d.trajectory_id for d in three[40:]] == list(range(40, 60))


@pytest.mark.parametrize("first_onset", [2.0, 3.5])
def test_the_strongest_first_push_alone_does_not_fell_the_robot(first_onset) -> None:
    """The first push's largest magnitude, with the largest pre-push, stands 5 s (no second push)."""
    cfg = ScenarioConfig()
    ranges = DatasetConfig().intermittent
    cfg.fault.type, cfg.fault.magnitude, cfg.fault.onset = FaultType.intermittent, 0.0, 8.9
    cfg.fault.first_magnitude, cfg.fault.first_onset = ranges.first_magnitude[1], first_onset
    cfg.prepush.magnitude = DatasetConfig().prepush_magnitude[1]
    cfg.sim.t_final = first_onset + 5.0
    traj = simulate(cfg)
    assert not traj.fell
    assert traj.samples["f_ext_x"].max() == pytest.approx(ranges.first_magnitude[1])  # the push did happen


def test_logged_force_has_exactly_two_pulses_at_the_recorded_onsets(tmp_path) -> None:
    scenario = ScenarioConfig()
    scenario.sim.record_period = 0.005
    dataset = DatasetConfig(n_per_fault=3, chunk_size=3, fault_types=["intermittent"],
                            prepush_magnitude=[0.0, 0.0], root=str(tmp_path))
    trajectories, samples = read_dataset(generate_dataset(scenario, dataset, progress=False))
    assert trajectories["fault_type"].eq("intermittent").all()
    for _, row in trajectories.iterrows():
        s = samples[samples["trajectory_id"] == row["trajectory_id"]]
        t, f = s["t"].to_numpy(), s["f_ext_x"].to_numpy()
        on = f != 0
        starts = t[on & ~np.r_[False, on[:-1]]]
        assert len(starts) == 2
        # the first sample at or after each onset, 0.005 s grid
        for start, onset in zip(starts, (row["first_onset"], row["onset"]), strict=True):
            assert onset <= start + 1e-9 < onset + 0.005 + 1e-9
        np.testing.assert_allclose(f[on & (t < row["onset"])], row["first_magnitude"])
        np.testing.assert_allclose(f[on & (t >= row["onset"])], row["magnitude"])
        # the horizon leaves time to fall after the second push
        assert t.max() == pytest.approx(dataset.intermittent.t_final) or row["fell"]


def test_intermittent_config_errors() -> None:
    cfg = DatasetConfig(fault_types=["intermittent"])
    check_all(cfg)
    with pytest.raises(ConfigError, match=r"dataset.intermittent.first_onset \[2.0, 4.5\] must end"):
        dataclasses.replace(cfg, intermittent=dataclasses.replace(cfg.intermittent, first_onset=[2.0, 4.5]))
    edited = dataclasses.replace(cfg)
    edited.intermittent.t_final = 5.0  # an edit after construction is caught by check_all at the entry points
    with pytest.raises(ConfigError, match="dataset.intermittent.t_final must be >"):
        check_all(edited)
    scenario = ScenarioConfig()
    scenario.fault.type, scenario.fault.onset, scenario.fault.first_onset = FaultType.intermittent, 3.0, 2.95
    with pytest.raises(ConfigError, match="fault.first_onset must be >= 0 and end"):
        simulate(scenario)


# ----------------------------------------------------------------------------- the learning side
PERIOD = 0.03


@pytest.fixture()
def hand_made() -> tuple[pd.DataFrame, pd.DataFrame]:
    """An intermittent fall (pushes at 2.51 and 4.51 s, fall at 5.505 s), an incipient fall, a safe intermittent."""
    trajectories = pd.DataFrame({
        "trajectory_id": [0, 1, 2],
        "fault_type": ["intermittent", "incipient", "intermittent"],
        "magnitude": [700.0, 60.0, 400.0], "onset": [4.51, 2.51, 4.51], "duration": [0.075, 1.0, 0.075],
        "prepush_magnitude": 0.0, "fell": [True, True, False], "t_fall": [5.505, 5.505, np.nan],
        "heel_lift": False, "toe_lift": False, "seed": 0,
        "first_onset": [2.51, np.nan, 2.51], "first_magnitude": [400.0, np.nan, 400.0]})
    frames = []
    for tid, t_stop in [(0, 5.505), (1, 5.505), (2, 8.0)]:
        t = np.arange(int(np.floor(t_stop / PERIOD + 1e-9)) + 1) * PERIOD
        frames.append(pd.DataFrame({"trajectory_id": tid, "t": t, "a": t}))
    return pd.concat(frames, ignore_index=True), trajectories


def test_labels_are_never_faulty_before_the_second_push(hand_made) -> None:
    samples, trajectories = hand_made
    w = make_windows(select_samples(samples, trajectories), ["a"], n_window=3)
    y = window_labels(w, trajectories, 2.5)  # t_fall - TLT = 3.005 s: between the two pushes
    mine = w.trajectory_id == 0
    assert np.all(y[mine & (w.t_end < 4.51)] == 1)  # the first push and the time after it: safe
    assert np.all(y[mine & (w.t_end >= 4.51)] == FAULTY)
    assert w.t_end[mine & (y == FAULTY)].min() == pytest.approx(4.53)
    # the incipient fall with the same t_fall is faulty from t_fall - TLT on
    inc = w.trajectory_id == 1
    assert w.t_end[inc & (y == FAULTY)].min() == pytest.approx(3.03)


def test_a_declaration_between_the_pushes_is_an_early_alarm(hand_made) -> None:
    _, trajectories = hand_made
    ends = {k: np.array([2.7, 3.3, 4.8, 5.1]) for k in (0, 1)}
    tid = np.concatenate([np.full(4, k) for k in ends])
    t_end = np.concatenate(list(ends.values()))
    w = Windows(np.zeros((8, 1)), tid, t_end - 0.06, t_end, ("a",), 1)
    between = np.isclose(t_end, 3.3)  # after the first push (2.51 s), before the second (4.51 s)
    out = trajectory_outcomes(w, between, trajectories, [0, 1]).set_index("trajectory_id")
    assert out.loc[0, "outcome"] == "early" and out.loc[1, "outcome"] == "TP"  # the incipient one has no such rule
    after = np.isclose(t_end, 4.8)
    out = trajectory_outcomes(w, after, trajectories, [0, 1]).set_index("trajectory_id")
    assert out.loc[0, "outcome"] == "TP" and out.loc[0, "t_declare"] == pytest.approx(4.8)


def test_identifier_labels_the_second_push_abrupt_and_leaves_the_first_out(hand_made) -> None:
    samples, trajectories = hand_made
    w = make_windows(select_samples(samples, trajectories), ["a"], n_window=3)
    labels = identifier_labels(w, trajectories)
    mine = w.trajectory_id == 0
    spans = lambda start: (w.t_end > start) & (w.t_start < start + 0.075)  # noqa: E731
    assert np.all(labels[mine & spans(4.51)] == ABRUPT) and (mine & spans(4.51)).any()
    assert np.all(labels[mine & spans(2.51)] == UNLABELLED) and (mine & spans(2.51)).any()
    assert np.all(labels[mine & ~spans(2.51) & (w.t_end <= 4.51)] == INCIPIENT)
    assert np.all(labels[mine & (w.t_start >= 4.585)] == UNLABELLED)
    assert np.all(labels[w.trajectory_id == 1] == INCIPIENT)


def test_folds_stratify_intermittent_separately(hand_made) -> None:
    _, trajectories = hand_made
    mixed = pd.concat([trajectories, trajectories.assign(trajectory_id=[3, 4, 5], fault_type="abrupt")])
    assert set(stratification_key(mixed)) == {"intermittent_fall", "intermittent_safe", "incipient_fall",
                                              "abrupt_fall", "abrupt_safe"}


# ----------------------------------------------------------------------------- end to end
def test_intermittent_experiment_runs_end_to_end(run_config, tmp_path) -> None:
    cfg = run_config("+experiment=intermittent", "dataset.n_per_fault=20", "dataset.chunk_size=10",
                     "eval.n_folds=2", "eval.tlt_step=0.3", "detectors=[svm,threshold]")
    assert cfg.job == "intermittent" and list(cfg.dataset.fault_types) == ["intermittent"]
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    job_runner(cfg.job)(cfg, run_dir, "")
    results = json.loads((run_dir / "results.json").read_text())
    assert results["fault_types"] == ["intermittent"] and results["n_trajectories"] == 20
    predictions = pd.read_parquet(run_dir / "predictions.parquet")
    assert set(predictions["fault_type"]) == {"intermittent"}
    (directory,) = [d for d in (tmp_path / "datasets").iterdir() if d.is_dir()]
    trajectories, _ = read_dataset(directory)
    assert 0 < trajectories["fell"].sum() < 20  # both outcomes occur
    assert trajectories["first_onset"].notna().all()
    # the recorded onset is the second push: every fall comes after it, and every TP is declared after it
    fell = trajectories[trajectories["fell"]]
    assert (fell["t_fall"] > fell["onset"]).all()
    tp = predictions[predictions["outcome"] == "TP"]
    assert (tp["t_declare"] >= tp["onset"]).all()
    assert results["oracle"]["mean_lead_time"] > 0


def test_all_experiment_composes_the_three_fault_types(run_config) -> None:
    cfg = run_config("+experiment=all")
    assert cfg.job == "all" and "all" in JOBS
    assert list(cfg.fault_types) == ["abrupt", "incipient", "intermittent"]
    assert [str(k) for k in cfg.dataset.fault_types] == ["abrupt", "incipient", "intermittent"]


def test_the_multiclass_routes_intermittent_to_the_abrupt_detector(hand_made) -> None:
    from falldet.learn.multiclass import fault_type_ids, routed

    samples, trajectories = hand_made
    assert fault_type_ids(trajectories, np.array([0, 1, 2]), "abrupt").tolist() == [0, 2]
    assert fault_type_ids(trajectories, np.array([0, 1, 2]), "incipient").tolist() == [1]
    w = make_windows(select_samples(samples, trajectories), ["a"], n_window=3)
    parts = routed(w, np.zeros(len(w), dtype=bool), trajectories)  # never switched
    assert set(parts["abrupt"].trajectory_id) == {0, 2}
    assert set(parts["incipient"].trajectory_id) == {0, 1, 2}  # before a switch everything is incipient's
