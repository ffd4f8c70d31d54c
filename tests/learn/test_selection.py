"""Feature selection (falldet/learn/model_selection/feature_selection.py): the lead-time scorer, the "
                      "feature-level SFS on cached windows,
grouped folds, the cache of chosen sets, and that no test trajectory reaches the selection."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from helpers.learning import FEATURES, PERIOD, make_dataset

import falldet.learn.model_selection.feature_selection as selection
from falldet.errors import ConfigError
from falldet.learn.config import EvalConfig
from falldet.learn.detectors import WardEffortDetector
from falldet.learn.detectors.multiclass import select_features as window_subset
from falldet.learn.evaluation import prepare_windows
from falldet.learn.model_selection.feature_selection import (
    SelectionConfig,
    WindowCache,
    WindowSubsetEstimator,
    lead_time_score,
    run_selection,
    select_features,
    select_for_folds,
)
from falldet.learn.model_selection.splits import split_folds
from falldet.learn.windows import make_windows

CANDIDATES = (*FEATURES, "noise")
ECFG = EvalConfig(n_folds=3)


def toy(decisions: dict[int, list[float]], fell: dict[int, bool], t_fall: float = 10.0):
    """Windows of one feature whose values are the given decisions (n_window 1), and their trajectories."""
    rows = [{"trajectory_id": i, "t": 2.0 + k * PERIOD, "d": d}
            for i, ds in decisions.items() for k, d in enumerate(ds)]
    windows = make_windows(pd.DataFrame(rows), ["d"], 1)
    traj = pd.DataFrame({"trajectory_id": list(decisions), "fault_type": "incipient", "onset": 2.0,
                         "fell": [fell[i] for i in decisions],
                         "t_fall": [t_fall if fell[i] else np.nan for i in decisions]})
    return windows, windows.X[:, 0], traj


def test_lead_time_score_takes_the_largest_threshold_meeting_the_bounds():
    # Safe trajectories dip to 0.5 and 0.3: any threshold >= 0.3 gives a false positive.
    # Falling 2 dips below 0.3 at its 2nd window (0.2), falling 3 at its 4th (0.1).
    windows, d, traj = toy({0: [1, 0.5, 1], 1: [1, 0.3, 1], 2: [1, 0.2, 0.0, -1], 3: [1, 1, 1, 0.1]},
                           {0: False, 1: False, 2: True, 3: True})
    t = 2.0 + np.arange(4) * PERIOD
    expected = np.mean([10.0 - t[1], 10.0 - t[3]])
    assert lead_time_score(windows, d, traj) == pytest.approx(expected)
    # One false positive allowed out of two safe ones: the threshold may go up to just below 0.5,
    # so trajectory 3 still declares at its 4th window, trajectory 2 at its 2nd.
    assert lead_time_score(windows, d, traj, max_fpr=0.5) == pytest.approx(expected)


def test_lead_time_score_is_negative_when_no_threshold_meets_the_bounds():
    # The falling trajectory never goes below the safe one's minimum: no threshold separates them.
    windows, d, traj = toy({0: [1, 0.1, 1], 1: [1, 0.5, 0.5]}, {0: False, 1: True})
    score = lead_time_score(windows, d, traj)
    assert -2.0 <= score < -1.0


@pytest.fixture(scope="module")
def data():
    feats, traj = make_dataset(16, fault_types=("abrupt", "incipient"), seed=3)
    feats["noise"] = np.random.default_rng(1).normal(size=len(feats))
    windows = prepare_windows(feats, traj, ECFG, feature_names=CANDIDATES, n_window=10)
    return feats, traj, windows


def test_subset_estimator_sees_the_coded_windows(data):
    _, traj, windows = data
    cache = WindowCache(windows, traj)
    codes = cache.codes()
    cols = [1, 3]
    y = np.where(np.arange(len(windows)) % 7 == 0, -1, 1)
    est = WindowSubsetEstimator(WardEffortDetector(10, random_state=0), cache).fit(codes[:, cols], y)
    direct = WardEffortDetector(10, random_state=0).fit(window_subset(windows, [CANDIDATES[c] for c in cols]).X, y)
    probe = window_subset(windows, [CANDIDATES[c] for c in cols]).X
    np.testing.assert_array_equal(est.decision_function(codes[:, cols]), direct.decision_function(probe))


def test_forward_selection_with_grouped_folds(data, monkeypatch):
    _, traj, windows = data
    seen: list[np.ndarray] = []
    score = selection.lead_time_score

    def spy(held_out, decision, trajectories, max_fpr, max_fnr):
        seen.append(np.unique(held_out.trajectory_id))
        return score(held_out, decision, trajectories, max_fpr, max_fnr)

    monkeypatch.setattr(selection, "lead_time_score", spy)
    cfg = SelectionConfig(CANDIDATES, n_select=2, training_lead_time=0.3, n_splits=3)
    chosen = run_selection(WardEffortDetector(10, random_state=0), windows, traj, cfg)
    assert len(chosen) == 2 and "noise" not in chosen
    # d + (d - 1) candidate sets, 3 grouped folds each; a held-out fold holds whole trajectories only.
    assert len(seen) == 3 * (len(CANDIDATES) + len(CANDIDATES) - 1)
    n_windows = pd.Series(windows.trajectory_id).value_counts()
    for ids in seen[:3]:
        held = windows.for_trajectories(ids)
        assert (pd.Series(held.trajectory_id).value_counts().reindex(ids) == n_windows.reindex(ids)).all()
    assert sorted(np.concatenate(seen[:3]).tolist()) == sorted(np.unique(windows.trajectory_id).tolist())
    with pytest.raises(ConfigError, match="n_select"):
        run_selection(WardEffortDetector(10), windows, traj, SelectionConfig(CANDIDATES, 5, 0.3))


def test_chosen_sets_are_saved_and_reused(data, tmp_path, monkeypatch):
    _, traj, windows = data
    cfg = SelectionConfig(CANDIDATES, n_select=1, training_lead_time=0.3)
    first, cached = select_features(WardEffortDetector(10, random_state=0), windows, traj, cfg, cache_dir=tmp_path)
    assert not cached and len(list(tmp_path.glob("*.json"))) == 1

    def refuse(*args, **kwargs):
        raise AssertionError("selection ran again")

    monkeypatch.setattr(selection, "run_selection", refuse)
    again, cached = select_features(WardEffortDetector(10, random_state=0), windows, traj, cfg, cache_dir=tmp_path)
    assert cached and again == first
    with pytest.raises(AssertionError):  # other settings: not the same key
        select_features(WardEffortDetector(10, random_state=0), windows, traj,
                        SelectionConfig(CANDIDATES, n_select=2, training_lead_time=0.3), cache_dir=tmp_path)


def test_no_test_trajectory_reaches_the_selection(data):
    feats, traj, _ = data
    folds = split_folds(traj, ECFG.n_folds, seed=ECFG.seed)[:1]
    cfg = SelectionConfig(CANDIDATES, n_select=1, training_lead_time=0.3, n_splits=2)
    args = dict(n_window=10, max_trajectories=8)
    ref = select_for_folds(WardEffortDetector(10, random_state=0), feats, traj, folds, {"abrupt": 2, "incipient": 1},
                           cfg, ECFG, **args)
    noisy = feats.copy()
    test = noisy["trajectory_id"].isin(folds[0].test).to_numpy()
    noisy.loc[test, list(CANDIDATES)] = np.random.default_rng(2).normal(size=(test.sum(), len(CANDIDATES)))
    new = select_for_folds(WardEffortDetector(10, random_state=0), noisy, traj, folds, {"abrupt": 2, "incipient": 1},
                           cfg, ECFG, **args)
    assert new == ref and set(ref[1]) == {"abrupt", "incipient"} and len(ref[1]["abrupt"]) == 2
