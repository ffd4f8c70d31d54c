"""The oracle bound and the one-feature baseline, on hand-made trajectories and windows."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from falldet.errors import DatasetError
from falldet.learn.detectors import OnlineDetector, ThresholdDetector
from falldet.learn.metrics.bounds import beats, oracle_lead_times, oracle_summary
from falldet.learn.model_selection.splits import FoldSplit

PERIOD = 0.03


def trajectories() -> pd.DataFrame:
    return pd.DataFrame({
        "trajectory_id": [0, 1, 2, 3],
        "fault_type": ["abrupt", "abrupt", "incipient", "abrupt"],
        "onset": [2.51, 3.0, 2.2, 2.9],
        "fell": [True, True, True, False],
        "t_fall": [4.0, 4.5, 5.05, np.nan],
    })


def samples(table: pd.DataFrame) -> pd.DataFrame:
    """Samples every 0.03 s from 0 to 8 s (to the fall for falling ones), shuffled: order must not matter."""
    rows = []
    for row in table.itertuples():
        t = np.round(np.arange(0, 8.0, PERIOD), 10)
        if row.fell:
            t = t[t < row.t_fall]
        rows.append(pd.DataFrame({"trajectory_id": row.trajectory_id, "t": t}))
    return pd.concat(rows).sample(frac=1.0, random_state=0)


def test_oracle_is_the_fall_time_minus_the_first_sample_at_or_after_the_onset() -> None:
    table = trajectories()
    oracle = oracle_lead_times(samples(table), table).set_index("trajectory_id")
    assert list(oracle.index) == [0, 1, 2]  # falling trajectories only
    # 2.51 s lies between samples 2.49 and 2.52; 3.0 s is a sample (at, not after); 2.2 s lies between 2.19 and 2.22
    np.testing.assert_allclose(oracle["t_first"], [2.52, 3.0, 2.22], atol=1e-9)
    np.testing.assert_allclose(oracle["lead_time"], [1.48, 1.5, 2.83], atol=1e-9)


def test_oracle_summary_per_fold_and_pooled() -> None:
    table = trajectories()
    oracle = oracle_lead_times(samples(table), table)
    folds = [FoldSplit(1, np.array([]), np.array([]), np.array([0, 3])),
             FoldSplit(2, np.array([]), np.array([]), np.array([1, 2]))]
    summary = oracle_summary(oracle, folds)
    assert [f["n_fall"] for f in summary["folds"]] == [1, 2]
    np.testing.assert_allclose([f["mean_lead_time"] for f in summary["folds"]], [1.48, (1.5 + 2.83) / 2])
    assert summary["mean_lead_time"] == pytest.approx((1.48 + 2.165) / 2)
    assert summary["mean_lead_time_pooled"] == pytest.approx((1.48 + 1.5 + 2.83) / 3)


def test_a_fall_without_samples_after_its_onset_is_an_error() -> None:
    table = trajectories()
    kept = samples(table)
    kept = kept[~((kept["trajectory_id"] == 1) & (kept["t"] >= 3.0))]
    with pytest.raises(DatasetError, match=r"no sample between onset and fall: \[1\]"):
        oracle_lead_times(kept, table)


def test_beats_needs_a_longer_lead_at_no_worse_rates() -> None:
    base = {"mean_lead_time": 1.0, "fpr": 0.0, "fnr": 0.0}
    assert beats({"mean_lead_time": 1.2, "fpr": 0.0, "fnr": 0.0}, base)
    assert not beats({"mean_lead_time": 0.9, "fpr": 0.0, "fnr": 0.0}, base)
    assert not beats({"mean_lead_time": 1.2, "fpr": 0.01, "fnr": 0.0}, base)  # longer, but more false alarms
    assert beats({"mean_lead_time": 0.5, "fpr": 0.0, "fnr": 0.0}, {"mean_lead_time": np.nan, "fpr": 0.0, "fnr": 1.0})


def windows(rng: np.random.Generator, n: int, jump: float, feature: int) -> np.ndarray:
    """n flattened windows of 10 samples x 3 random-walk features; ``jump`` added to one feature's last 2 samples."""
    w = np.cumsum(rng.normal(0.0, 0.01, size=(n, 10, 3)), axis=1)
    w[:, -2:, feature] += jump
    return w.reshape(n, 30)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_threshold_picks_the_feature_whose_change_separates(sign: float) -> None:
    rng = np.random.default_rng(0)
    X = np.vstack([windows(rng, 300, 0.0, 1), windows(rng, 100, sign * 0.5, 1)])
    y = np.r_[np.ones(300), -np.ones(100)]
    detector = ThresholdDetector(n_window=10, span=3).fit(X, y)
    assert (detector.feature_, detector.sign_) == (1, int(sign))
    decision = detector.decision_function(X)
    assert (decision[y == 1] > 0).all()  # no safe training window is flagged, by construction
    assert (decision[y == -1] <= 0).all()  # the jump is far beyond the safe changes
    # the streaming path gives the same values
    score = detector.online_scorer()
    np.testing.assert_allclose([score(x.reshape(10, 3)) for x in X[:50]], decision[:50], rtol=0, atol=1e-12)
    online = OnlineDetector(detector, n_window=10, n_features=3)
    assert isinstance(online.update(X[0].reshape(10, 3)[0]), bool)


def test_threshold_feature_can_be_fixed_and_is_checked() -> None:
    rng = np.random.default_rng(1)
    X = np.vstack([windows(rng, 100, 0.0, 2), windows(rng, 50, 0.5, 2)])
    y = np.r_[np.ones(100), -np.ones(50)]
    assert ThresholdDetector(n_window=10, feature=0).fit(X, y).feature_ == 0
    with pytest.raises(ValueError, match="feature=5 but a sample has 3 features"):
        ThresholdDetector(n_window=10, feature=5).fit(X, y)
