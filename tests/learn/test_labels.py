"""Sample selection, sliding windows and training-lead-time labels on hand-made trajectories."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from falldet.learn.labels import window_labels
from falldet.learn.windows import make_windows, select_samples, unflatten

PERIOD = 0.03


def grid(t_stop: float) -> np.ndarray:
    """Sample times k * 0.03 s up to t_stop (inclusive), as a logger records them."""
    return np.arange(int(np.floor(t_stop / PERIOD + 1e-9)) + 1) * PERIOD


@pytest.fixture()
def hand_made():
    """Safe abrupt (0), abrupt fall (onset 3.01, fall 3.505), incipient fall (2.51, 3.805), safe incipient."""
    trajectories = pd.DataFrame(
        {
            "trajectory_id": [0, 1, 2, 3],
            "fault_type": ["abrupt", "abrupt", "incipient", "incipient"],
            "magnitude": [50.0, 300.0, 40.0, 10.0],
            "onset": [3.01, 3.01, 2.51, 2.51],
            "duration": [0.075, 0.075, 1.0, 1.0],
            "prepush_magnitude": 0.0,
            "fell": [False, True, True, False],
            "t_fall": [np.nan, 3.505, 3.805, np.nan],
            "heel_lift": False,
            "toe_lift": False,
            "seed": 0,
        }
    )
    frames = []
    for tid, t_stop in [(0, 10.0), (1, 3.505), (2, 3.805), (3, 10.0)]:
        t = grid(t_stop)
        frames.append(pd.DataFrame({"trajectory_id": tid, "t": t, "a": 10 * tid + t, "b": -t}))
    return pd.concat(frames, ignore_index=True), trajectories


def test_select_samples_rules(hand_made):
    feats, traj = hand_made
    kept = select_samples(feats, traj)
    by = {tid: g["t"].to_numpy() for tid, g in kept.groupby("trajectory_id")}
    t0 = grid(10.0)
    np.testing.assert_array_equal(by[0], t0[(t0 >= 2.0) & (t0 < 8.0)])  # transient cut, first 6 s kept
    np.testing.assert_array_equal(by[3], t0[(t0 >= 2.51) & (t0 < 8.0)])  # incipient: from the force onset
    t1 = grid(3.505)
    np.testing.assert_array_equal(by[1], t1[t1 >= 2.0])  # abrupt keeps the pre-push part
    t2 = grid(3.805)
    np.testing.assert_array_equal(by[2], t2[t2 >= 2.51])
    assert by[0][0] == pytest.approx(2.01) and by[0][-1] == pytest.approx(7.98)
    assert by[3][0] == pytest.approx(2.52)


def test_select_samples_parameters(hand_made):
    feats, traj = hand_made
    kept = select_samples(feats, traj, t_transient=1.0, safe_duration=None, incipient_from_onset=False)
    by = {tid: g["t"].to_numpy() for tid, g in kept.groupby("trajectory_id")}
    assert by[0][0] == pytest.approx(1.02) and by[0][-1] == pytest.approx(9.99)
    assert by[2][0] == pytest.approx(1.02)
    kept = select_samples(feats, traj, safe_duration=3.0)
    assert kept.loc[kept.trajectory_id == 0, "t"].max() == pytest.approx(4.98)
    # A sample exactly at the fall instant is dropped with everything after it.
    extra = pd.DataFrame({"trajectory_id": [1, 1], "t": [3.505, 3.6], "a": 0.0, "b": 0.0})
    kept = select_samples(pd.concat([feats, extra]), traj)
    assert kept.loc[kept.trajectory_id == 1, "t"].max() == pytest.approx(3.48)


def test_windows_are_consecutive_samples_oldest_first(hand_made):
    feats, traj = hand_made
    kept = select_samples(feats, traj)
    w = make_windows(kept, ["a", "b"], n_window=3)
    n_kept = kept.groupby("trajectory_id").size()
    assert len(w) == int((n_kept - 2).sum())
    first = w.for_trajectories([2])
    t = grid(3.805)
    t = t[t >= 2.51]
    np.testing.assert_allclose(first.X[0], [20 + t[0], -t[0], 20 + t[1], -t[1], 20 + t[2], -t[2]])
    np.testing.assert_allclose(first.t_start, t[:-2])
    np.testing.assert_allclose(first.t_end, t[2:])
    assert unflatten(first.X, 3).shape == (len(t) - 2, 3, 2)
    assert np.all(np.diff(w.t_end[w.trajectory_id == 0]) > 0)


def test_windows_errors(hand_made):
    feats, traj = hand_made
    kept = select_samples(feats, traj)
    with pytest.raises(ValueError, match="longer than the data of 1 trajectories: 2"):
        make_windows(kept, ["a"], n_window=44)  # trajectory 2 keeps 43 samples
    dropped = make_windows(kept, ["a"], n_window=44, on_short="drop")
    assert 2 not in set(dropped.trajectory_id) and 1 in set(dropped.trajectory_id)
    with pytest.raises(ValueError, match="no trajectory"):
        make_windows(kept, ["a"], n_window=1000, on_short="drop")
    with pytest.raises(ValueError, match="lack columns"):
        make_windows(kept, ["missing"])
    with pytest.raises(ValueError, match="positive integer"):
        make_windows(kept, ["a"], n_window=0)
    holey = kept.drop(index=kept.index[kept.trajectory_id == 0][5])
    with pytest.raises(ValueError, match="gap"):
        make_windows(holey, ["a"], n_window=3, max_gap=1.5 * PERIOD)
    bad = kept.copy()
    bad.loc[bad.index[0], "a"] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        make_windows(bad, ["a"])


def labels_of(feats, traj, tlt, n_window=3):
    w = make_windows(select_samples(feats, traj), ["a", "b"], n_window=n_window)
    return w, window_labels(w, traj, tlt)


def test_tlt_zero_labels_nothing_faulty(hand_made):
    _, y = labels_of(*hand_made, 0.0)
    assert np.all(y == 1)


def test_tlt_in_between(hand_made):
    w, y = labels_of(*hand_made, 0.2)
    faulty_ends = {tid: w.t_end[(w.trajectory_id == tid) & (y == -1)] for tid in range(4)}
    # Abrupt fall at 3.505: windows ending after 3.305 (samples 3.33 ... 3.48).
    np.testing.assert_allclose(faulty_ends[1], [3.33, 3.36, 3.39, 3.42, 3.45, 3.48])
    # Incipient fall at 3.805: after 3.605 (3.63 ... 3.78).
    np.testing.assert_allclose(faulty_ends[2], [3.63, 3.66, 3.69, 3.72, 3.75, 3.78])
    assert faulty_ends[0].size == 0 and faulty_ends[3].size == 0


def test_tlt_two_seconds_and_the_abrupt_before_push_rule(hand_made):
    w, y = labels_of(*hand_made, 2.0)
    # Incipient fall: the kept data (from 2.51 s) is shorter than 2 s, so every window is faulty.
    assert np.all(y[w.trajectory_id == 2] == -1)
    # Abrupt fall: t_fall - 2 = 1.505 s precedes all data, but windows before the push stay safe.
    ab = w.trajectory_id == 1
    np.testing.assert_array_equal(y[ab] == -1, w.t_end[ab] >= 3.01)
    assert w.t_end[ab & (y == 1)].max() == pytest.approx(3.0)
    assert w.t_end[ab & (y == -1)].min() == pytest.approx(3.03)
    # A window whose last sample is after the onset is faulty although its first samples are before it.
    assert np.any(ab & (y == -1) & (w.t_start < 3.01))
    assert np.all(y[np.isin(w.trajectory_id, [0, 3])] == 1)


def test_labels_errors(hand_made):
    feats, traj = hand_made
    w = make_windows(feats, ["a"], n_window=3)
    with pytest.raises(ValueError, match="negative|>= 0"):
        window_labels(w, traj, -0.1)
    late = pd.concat([feats, pd.DataFrame({"trajectory_id": [1], "t": [3.6], "a": 0.0, "b": 0.0})])
    with pytest.raises(ValueError, match="past t_fall"):
        window_labels(make_windows(late, ["a"], n_window=3), traj, 0.5)
    with pytest.raises(ValueError, match="not in the trajectories"):
        window_labels(w, traj[traj.trajectory_id != 2], 0.5)
