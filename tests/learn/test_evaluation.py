"""Declarations, trajectory outcomes and metrics on hand-made sequences; folds; TLT search; end to end."""

from __future__ import annotations

import itertools
import re
from collections.abc import Callable
from dataclasses import replace
from functools import partial

import numpy as np
import pandas as pd
import pytest
from helpers.learning import FEATURES, make_dataset
from hydra.errors import ConfigCompositionException
from omegaconf import OmegaConf

from falldet.errors import ConfigError
from falldet.learn.config import EvalConfig, SearchStrategy
from falldet.learn.detectors import SVMDetector, WardEffortDetector
from falldet.learn.evaluation import evaluate_detector, prepare_windows
from falldet.learn.metrics.outcomes import (
    classify_outcomes,
    declaration_index,
    faulty_run_lengths,
    outcome_metrics,
    trajectory_outcomes,
)
from falldet.learn.model_selection.splits import split_folds
from falldet.learn.model_selection.tlt_search import coarse_to_fine, grid, search_training_lead_time, tlt_grid, top_down
from falldet.learn.windows import Windows, thin_windows
from falldet.parallel import ParallelConfig, parallel_backend
from falldet.schema import PREDICTION_COLUMNS


# --------------------------------------------------------------------------- declarations
@pytest.mark.parametrize(
    "faulty,n_monitor,expected",
    [
        ([0, 0, 1, 0, 1, 1, 1], 1, 2),
        ([0, 0, 1, 0, 1, 1, 1], 2, 5),
        ([0, 0, 1, 0, 1, 1, 1], 3, 6),
        ([0, 0, 1, 0, 1, 1, 1], 4, -1),
        ([0, 0, 0], 1, -1),
        ([1], 1, 0),
    ],
)
def test_declaration_index(faulty, n_monitor, expected):
    assert declaration_index(np.array(faulty, dtype=bool), n_monitor) == expected


def test_runs_do_not_cross_trajectories():
    faulty = np.array([1, 1, 0, 1, 1, 1, 1], dtype=bool)
    tid = np.array([0, 0, 0, 0, 1, 1, 1])
    np.testing.assert_array_equal(faulty_run_lengths(faulty, tid), [1, 2, 0, 1, 1, 2, 3])


def hand_windows(spec: dict[int, list[float]]) -> Windows:
    """Windows with given end times per trajectory (X unused by the metrics)."""
    tid = np.concatenate([np.full(len(t), k) for k, t in spec.items()])
    t_end = np.concatenate([np.asarray(t, dtype=float) for t in spec.values()])
    return Windows(np.zeros((tid.size, 1)), tid, t_end - 0.27, t_end, ("a",), 1)


TRAJ = pd.DataFrame(
    {
        "trajectory_id": [1, 2, 3, 4, 5, 6, 7],
        "fault_type": ["abrupt", "abrupt", "abrupt", "incipient", "abrupt", "incipient", "abrupt"],
        "onset": [3.0, 3.0, 3.0, 2.5, 3.0, 2.5, 3.0],
        "fell": [True, True, True, True, False, False, True],
        "t_fall": [4.0, 4.0, 4.0, 3.5, np.nan, np.nan, 4.0],
    }
)


def test_outcomes_and_metrics_from_declaration_sequences():
    times = [2.7, 2.9, 3.1, 3.3, 3.5, 3.7, 3.9]
    spec = {k: times for k in range(1, 7)}
    spec[4] = [2.6, 2.8, 3.0, 3.2, 3.4]
    w = hand_windows(spec)
    faulty = np.zeros(len(w), dtype=bool)

    def set_faulty(tid, t):
        faulty[(w.trajectory_id == tid) & np.isclose(w.t_end, t)] = True

    set_faulty(1, 3.3)  # declared 0.7 s before the fall: TP
    set_faulty(2, 2.9)  # before the abrupt onset: early (latched, the later alarm does not rescue it)
    set_faulty(2, 3.5)
    # 3: never declared: FN
    set_faulty(4, 2.6)  # incipient, declared 0.9 s before the fall: TP
    set_faulty(5, 3.7)  # safe with an alarm: FP
    # 6: safe, quiet: TN; 7: has no windows at all (too short): FN
    out = trajectory_outcomes(w, faulty, TRAJ, [1, 2, 3, 4, 5, 6, 7])
    assert list(out["outcome"]) == ["TP", "early", "FN", "TP", "FP", "TN", "FN"]
    np.testing.assert_allclose(out["t_declare"], [3.3, 2.9, np.nan, 2.6, 3.7, np.nan, np.nan])
    m = outcome_metrics(out)
    assert (m.n_fall, m.n_safe, m.n_tp, m.n_fn, m.n_early, m.n_fp, m.n_tn) == (5, 2, 2, 2, 1, 1, 1)
    assert m.fpr == pytest.approx(1 / 2)
    assert m.fnr == pytest.approx(3 / 5)  # FN + early
    assert m.early_alarm_rate == pytest.approx(1 / 5)
    assert m.mean_lead_time == pytest.approx((0.7 + 0.9) / 2)
    assert list(m.to_dict()) == ["n_fall", "n_safe", "n_tp", "n_fn", "n_early", "n_fp", "n_tn", "fpr", "fnr",
                                 "early_alarm_rate", "mean_lead_time"]


def test_n_monitor_and_late_declarations():
    w = hand_windows({1: [3.2, 3.4, 3.6, 3.8], 5: [3.2, 3.4, 3.6, 3.8]})
    faulty = np.array([1, 0, 1, 1, 1, 0, 1, 0], dtype=bool)
    out = trajectory_outcomes(w, faulty, TRAJ, n_monitor=2)
    assert list(out["outcome"]) == ["TP", "TN"]
    assert out["t_declare"].iloc[0] == pytest.approx(3.8)  # second of two consecutive faulty windows
    # A declaration at or after the fall is a miss.
    table = TRAJ.iloc[[0, 0, 3]].assign(t_declare=[4.0, 4.2, 2.4])
    assert list(classify_outcomes(table)) == ["FN", "FN", "TP"]  # incipient before its onset: no early rule
    with pytest.raises(ValueError, match="decisions for"):
        trajectory_outcomes(w, faulty[:3], TRAJ)


# --------------------------------------------------------------------------- folds
def test_split_folds_stratified_disjoint_seeded():
    _, traj = make_dataset(25, seed=3)
    folds = split_folds(traj, 5, seed=4)
    ids = set(traj["trajectory_id"])
    key = traj.set_index("trajectory_id").apply(lambda r: f"{r.fault_type}_{r.fell}", axis=1)
    tests = [set(f.test) for f in folds]
    assert set().union(*tests) == ids and sum(len(t) for t in tests) == len(ids)
    for f in folds:
        parts = [set(f.train), set(f.val), set(f.test)]
        assert parts[0].isdisjoint(parts[1]) and parts[0].isdisjoint(parts[2]) and parts[1].isdisjoint(parts[2])
        assert set.union(*parts) == ids
        assert len(f.test) == pytest.approx(0.2 * len(ids), abs=2)
        assert len(f.val) == pytest.approx(0.2 * len(ids), abs=2)
        for group, count in key.value_counts().items():  # every stratum split 60/20/20 up to rounding
            assert (key.loc[list(f.test)] == group).sum() == pytest.approx(0.2 * count, abs=1)
            assert (key.loc[list(f.train)] == group).sum() == pytest.approx(0.6 * count, abs=1.5)
    again = split_folds(traj, 5, seed=4)
    assert all(
        np.array_equal(a.train, b.train) and np.array_equal(a.test, b.test) for a, b in zip(folds, again, strict=True)
    )
    other = split_folds(traj, 5, seed=5)
    assert any(not np.array_equal(a.test, b.test) for a, b in zip(folds, other, strict=True))


def test_too_few_trajectories_for_the_folds_is_one_line_naming_the_need():
    """Strata smaller than the folds need (scikit-learn's stratification errors) are a ConfigError with the counts."""
    few = pd.DataFrame({"trajectory_id": range(6), "fell": [True] + [False] * 5, "fault_type": "abrupt"})
    with pytest.warns(UserWarning), pytest.raises(ConfigError, match=re.escape(
            "eval.n_folds=2 needs at least 5 falling and 5 safe trajectories of each fault type")) as info:
        split_folds(few, 2)
    assert "the data set has 1 falling, 5 safe: lower eval.n_folds or raise dataset.n_per_fault" in str(info.value)
    _, traj = make_dataset(10, seed=3)
    with pytest.raises(ConfigError, match="eval.n_folds=50 needs at least 50 falling and 50 safe"):
        split_folds(traj, 50)


def test_too_small_a_data_set_for_the_folds_is_one_line_from_the_cli(monkeypatch, capsys, tmp_path):
    from helpers.cli import run_main

    status, _, err = run_main(monkeypatch, capsys, tmp_path, "+experiment=abrupt", "dataset.n_per_fault=6",
                              "eval.n_folds=2", f"dataset.root={tmp_path / 'data'}")
    lines = [line for line in err.splitlines() if line.strip() and "simulating" not in line]
    assert status == 2 and len(lines) == 1  # the progress bar aside
    assert "error: eval.n_folds=2 needs at least 5 falling and 5 safe trajectories of each fault type" in err


# --------------------------------------------------------------------------- the one evaluation config
@pytest.fixture()
def compose_run_config(compose_config):
    """The app config of ``python -m falldet.run +experiment=abrupt OVERRIDES``, composed in-process."""
    return lambda *overrides: compose_config("+experiment=abrupt", *overrides)


def test_the_app_eval_node_is_the_evaluation_config(compose_run_config):
    run = OmegaConf.to_object(compose_run_config("eval.search=grid", "eval.n_folds=3"))
    assert type(run.eval) is EvalConfig
    assert run.eval == EvalConfig(search=SearchStrategy.grid, n_folds=3)
    # One set of defaults, the app's (those of docs/results.md), for Python callers too.
    defaults = OmegaConf.to_object(compose_run_config()).eval
    assert defaults == EvalConfig()
    assert (defaults.search, defaults.train_stride) == (SearchStrategy.coarse_to_fine, 2)


def test_bad_eval_settings_are_rejected_with_the_setting_named(compose_run_config):
    with pytest.raises(ConfigCompositionException) as error:
        compose_run_config("eval.search=fastest")
    assert "Invalid value 'fastest', expected one of [top_down, grid, coarse_to_fine]" in str(error.value.__cause__)
    for override, message in (
        ("eval.n_folds=1", "eval.n_folds must be >= 2, got 1"),
        ("eval.training_lead_time=2.5", "eval.training_lead_time must be in [0, eval.tlt_max=2.0], got 2.5"),
        ("eval.train_stride=0", "eval.train_stride must be >= 1, got 0"),
        ("eval.max_fpr=2", "eval.max_fpr must be a rate in [0, 1], got 2"),
        ("eval.max_fnr=-0.1", "eval.max_fnr must be a rate in [0, 1], got -0.1"),
    ):
        cfg = compose_run_config(override)
        with pytest.raises(ConfigError, match=re.escape(message)):
            OmegaConf.to_object(cfg)  # instantiates EvalConfig: __post_init__ checks the ranges
    allowed = "eval.search must be one of ['top_down', 'grid', 'coarse_to_fine'], got 'fastest'"
    with pytest.raises(ConfigError, match=re.escape(allowed)):
        EvalConfig(search="fastest")
    assert EvalConfig(search="grid").search is SearchStrategy.grid
    assert EvalConfig(search="grid").to_dict()["search"] == "grid"  # plain strings in results.json


# --------------------------------------------------------------------------- TLT search and end to end
def config(**settings) -> EvalConfig:
    """The settings these tests were written with (top-down search, all windows, one process), with ``settings``."""
    return EvalConfig(**({"search": "top_down", "train_stride": 1} | settings))


@pytest.fixture(scope="module")
def pendulum():
    feats, traj = make_dataset(30, fault_types=("abrupt",), seed=1)
    return feats, traj, prepare_windows(feats, traj, config(), feature_names=FEATURES, n_window=10)


@pytest.mark.parametrize("detector", [SVMDetector(C=10.0), WardEffortDetector(n_window=10)], ids=["svm", "ward"])
def test_tlt_search_strategies_agree_with_the_grid(pendulum, detector):
    feats, traj, windows = pendulum
    split = split_folds(traj, 5, seed=0)[0]
    eval_ids = np.concatenate([split.train, split.val])
    results = {}
    for search in ("grid", "top_down", "coarse_to_fine"):
        cfg = config(search=search, max_fpr=0.0, max_fnr=0.2)
        results[search] = search_training_lead_time(
            detector, windows.for_trajectories(split.train), windows.for_trajectories(eval_ids), traj, eval_ids, cfg
        )
    table = results["grid"].table
    assert len(table) == len(tlt_grid(cfg))
    feasible = table[(table.fpr <= 0.0) & (table.fnr <= 0.2)]
    assert results["grid"].feasible == (len(feasible) > 0)
    if len(feasible):
        assert results["grid"].tlt == pytest.approx(feasible.tlt.max())
        assert 0 < results["grid"].tlt < 2.0  # the bounds really bind: neither end of the grid
    for search in ("top_down", "coarse_to_fine"):
        assert results[search].tlt == pytest.approx(results["grid"].tlt)
    assert len(results["coarse_to_fine"].table) < len(table)


def exhaustive(feasible: set[int], n: int) -> int | None:
    """The largest feasible index, by definition."""
    return max((i for i in range(n) if i in feasible), default=None)


def counted(feasible: set[int]) -> tuple[Callable[[int], bool], list[int]]:
    """A feasibility check over a fixed set, recording the indices asked (memoised, as the search's)."""
    asked: list[int] = []

    def check(i: int) -> bool:
        if i not in asked:
            asked.append(i)
        return i in feasible

    return check, asked


@pytest.mark.parametrize("n", [1, 2, 5, 6, 11, 12, 67])
@pytest.mark.parametrize("factor", [1, 2, 5])
def test_strategies_equal_an_exhaustive_scan_when_feasibility_is_an_interval(n, factor):
    """Monotone (feasible up to some TLT) and interval patterns, including empty ones: every strategy is exact."""
    patterns = [set(range(a, b)) for a in range(n + 1) for b in range(a, n + 1)]  # every interval [a, b)
    for feasible in patterns:
        expected = exhaustive(feasible, n)
        for name, search in (("top_down", top_down), ("grid", grid),
                             ("coarse_to_fine", partial(coarse_to_fine, factor=factor))):
            check, asked = counted(feasible)
            assert search(check, n) == expected, (name, sorted(feasible))
            assert all(0 <= i < n for i in asked)
    # The point of coarse_to_fine: few checks on a wide interval of the paper's 67-point grid.
    check, asked = counted(set(range(10, 50)))
    assert coarse_to_fine(check, 67, 5) == 49 and len(asked) < 67 / 3


def test_coarse_to_fine_when_feasibility_is_not_an_interval():
    """Documented behaviour: a feasible index, the exact answer only if no feasible index hides above a gap."""
    n, factor = 11, 5  # coarse points 10, 5, 0
    for feasible in map(set, itertools.chain.from_iterable(
            itertools.combinations(range(n), k) for k in range(n + 1))):
        found = coarse_to_fine(counted(feasible)[0], n, factor)
        expected = exhaustive(feasible, n)
        assert (found is None) == (expected is None)
        if found is not None:
            assert found in feasible and found <= expected
    # Feasible {0, 1, 8}: only 0 is feasible on the coarse grid, the bisection towards 5 stops at 1, 8 is missed.
    assert coarse_to_fine(counted({0, 1, 8})[0], n, factor) == 1
    # Feasible {5, 6, 8}: coarse 5, the bisection towards 10 tries 7 (infeasible) then 6: 8 is missed.
    assert coarse_to_fine(counted({5, 6, 8})[0], n, factor) == 6
    # Feasible {8} only: nothing on the coarse grid, so the full scan finds it.
    assert coarse_to_fine(counted({8})[0], n, factor) == 8


def test_evaluate_detector_end_to_end(pendulum):
    feats, traj, windows = pendulum
    cfg = config(n_folds=3, max_fnr=0.2, search="coarse_to_fine", seed=2)
    ev = evaluate_detector("svm", SVMDetector(C=10.0), windows, traj, cfg)
    folds, predictions = ev.folds, ev.predictions
    assert [f.fold for f in folds] == [1, 2, 3] and set(ev.models) == {1, 2, 3}
    assert list(predictions.columns) == list(PREDICTION_COLUMNS)
    assert sorted(predictions["trajectory_id"]) == sorted(traj["trajectory_id"])  # every trajectory tested once
    for f in folds:
        p = predictions[predictions.fold == f.fold]
        assert f.metrics.n_fall == p.fell.sum() and f.metrics.n_safe == (~p.fell).sum()
        assert f.metrics.fpr == pytest.approx((p.outcome == "FP").sum() / (~p.fell).sum())
        tp = p[p.outcome == "TP"]
        assert f.metrics.mean_lead_time == pytest.approx((tp.t_fall - tp.t_declare).mean())
        row = ev.tlt_search[(ev.tlt_search.fold == f.fold) & np.isclose(ev.tlt_search.tlt, f.training_lead_time)]
        assert len(row) == 1 and bool(row.feasible.iloc[0]) == f.tlt_feasible
    assert np.all(
        predictions.loc[predictions.outcome == "TP", "t_declare"]
        < predictions.loc[predictions.outcome == "TP", "t_fall"]
    )
    assert ev.summary.mean_lead_time == pytest.approx(np.mean([f.metrics.mean_lead_time for f in folds]))
    assert ev.summary.mean_lead_time > 0.1  # it does predict falls ahead of time on this data
    assert set(ev.decisions.columns) >= {"detector", "fold", "trajectory_id", "t_end", "decision"}
    # Same seed, same answer.
    again = evaluate_detector("svm", SVMDetector(C=10.0), windows, traj, cfg)
    pd.testing.assert_frame_equal(again.predictions, predictions)


def test_fixed_training_lead_time(pendulum):
    feats, traj, windows = pendulum
    cfg = config(n_folds=2, training_lead_time=0.3)
    ev = evaluate_detector("nn", WardEffortDetector(n_window=10), windows, traj, cfg)
    assert [f.training_lead_time for f in ev.folds] == [0.3, 0.3]
    assert ev.tlt_search.empty
    with pytest.raises(ValueError, match="detector's n_window=5 differs from the windows' n_window=10"):
        evaluate_detector("nn", WardEffortDetector(n_window=5), windows, traj, cfg)


# --------------------------------------------------------------------------- report
def test_report_tables_and_figures(pendulum, tmp_path):
    from falldet.experiments.reports.results import plot_decisions, plot_lead_time_histogram, write_results_md

    feats, traj, windows = pendulum
    cfg = config(n_folds=2, training_lead_time=0.6)
    ev = evaluate_detector("svm", SVMDetector(C=10.0), windows, traj, cfg)
    results = {"abrupt": {"svm": ev.to_dict()["folds"]}}
    md = write_results_md(tmp_path / "results.md", results, title="t", figures=["a.png"]).read_text()
    lines = md.splitlines()
    header = next(line for line in lines if line.startswith("| Fold"))
    for scenario in ("abrupt", "incipient", "both"):
        assert f"{scenario}: lead (s)" in header  # the paper's three column groups, even when not run
    fold1 = next(line for line in lines if line.startswith("| 1 |")).split(" | ")
    assert fold1[1] == f"{ev.folds[0].metrics.mean_lead_time:.2f}" and fold1[2] == "0.50"  # ours, then the paper's
    assert fold1[6] == "–" and fold1[7] == "1.00"  # incipient: not run here; paper 1.0
    average = next(line for line in lines if line.startswith("| **Average**")).split(" | ")
    assert average[1] == f"{np.mean([f.metrics.mean_lead_time for f in ev.folds]):.2f}" and average[2] == "0.48"
    assert sum(line.startswith("| 5 |") for line in lines) == 1  # five paper folds listed
    fig = plot_decisions(ev.decisions, ev.predictions, tmp_path / "fig2.png", n=4)
    hist = plot_lead_time_histogram(ev.predictions, tmp_path / "lead.png")
    for path in (fig, hist):
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 5000


def test_fixed_tlt_zero_trains_nothing_and_never_declares(pendulum):
    """TLT = 0 labels no window faulty: no detector, NaN decisions, every fall missed, no false alarm."""
    feats, traj, windows = pendulum
    cfg = config(n_folds=2, training_lead_time=0.0)
    ev = evaluate_detector("svm", SVMDetector(C=10.0), windows, traj, cfg)
    assert ev.models == {}
    assert ev.decisions["decision"].isna().all()
    assert set(ev.predictions["outcome"]) <= {"FN", "TN"} and ev.predictions["t_declare"].isna().all()
    for fold in ev.folds:
        assert fold.metrics.fnr == 1.0 and fold.metrics.fpr == 0.0 and not fold.tlt_feasible and fold.model is None


def test_thin_windows_keeps_every_kth_counted_from_the_last():
    tid = np.array([7, 7, 7, 7, 7, 9, 9, 9])
    t_end = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 1.0, 2.0, 3.0])
    w = Windows(X=t_end[:, None], trajectory_id=tid, t_start=t_end, t_end=t_end, feature_names=("a",), n_window=1)
    thin = thin_windows(w, 2)
    assert list(zip(thin.trajectory_id, thin.t_end, strict=True)) == [(7, 1.0), (7, 3.0), (7, 5.0), (9, 1.0), (9, 3.0)]
    assert thin_windows(w, 1) is w
    assert list(thin_windows(w, 10).t_end) == [5.0, 3.0]  # the last window of each trajectory always stays


def test_parallel_folds_and_thinning(pendulum):
    """Folds in 2 joblib workers give the sequential answer; a training stride fits on fewer windows."""
    feats, traj, windows = pendulum
    cfg = config(n_folds=3, max_fnr=0.2, search="coarse_to_fine", seed=2)
    seq = evaluate_detector("svm", SVMDetector(C=10.0), windows, traj, cfg)
    with parallel_backend(ParallelConfig(n_jobs=2)):
        par = evaluate_detector("svm", SVMDetector(C=10.0), windows, traj, cfg)
    pd.testing.assert_frame_equal(par.predictions, seq.predictions)
    assert [f.training_lead_time for f in par.folds] == [f.training_lead_time for f in seq.folds]
    thin = evaluate_detector("svm", SVMDetector(C=10.0), windows, traj, replace(cfg, train_stride=3))
    for a, b in zip(thin.timings, seq.timings, strict=True):
        assert a.n_train_windows < 0.4 * b.n_train_windows
    assert len(thin.decisions) == len(seq.decisions)  # every test window is still scored
    assert thin.summary.mean_lead_time > 0.1  # still predicts falls ahead of time
