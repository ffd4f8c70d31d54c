"""Time to fall: the regressor, and ``eval.ttf=true`` as a user runs it, every figure recomputed from the run's tables.

The run (the session's ``ttf_run``: ``+experiment=both eval.ttf=true``, 40 + 40 trajectories,
2 folds) is checked with code of the test's own: the errors at the declarations from
predictions.parquet, the errors after them from ttf_windows.parquet, and ``ttf_at_declare``
from the saved regressors on windows rebuilt from the data set.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf

from falldet.data.store import read_dataset
from falldet.errors import ConfigError
from falldet.experiments.app.artifacts import load_model
from falldet.learn.config import EvalConfig, TTFConfig
from falldet.learn.evaluation import prepare_windows
from falldet.learn.features import compute_features
from falldet.learn.ttf import TimeToFallRegressor
from falldet.schema import PREDICTION_COLUMNS


def test_regressor_clips_at_the_horizon_and_walks_its_trees_online() -> None:
    rng = np.random.default_rng(3)
    X = rng.normal(size=(600, 12))
    y = 1.5 + X[:, 0] + 0.5 * X[:, 1] * X[:, 2]  # some above the horizon, some below 0 before the clip
    y = np.maximum(y, 0.0)
    model = TimeToFallRegressor(horizon=2.0, max_iter=60, random_state=0).fit(X, y)
    pred = model.predict(X)
    assert pred.min() >= 0.0 and pred.max() <= 2.0 and pred.max() > 1.9  # the clipped targets are learnt
    assert np.corrcoef(pred, np.minimum(y, 2.0))[0, 1] > 0.9
    online = model.online_predictor()
    Xt = rng.normal(size=(200, 12)) * 1.5
    np.testing.assert_allclose([online(x.reshape(3, 4)) for x in Xt], model.predict(Xt), rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match=">= 0"):
        TimeToFallRegressor().fit(X, y - 5.0)
    with pytest.raises(ValueError, match="features"):
        model.predict(X[:, :5])
    with pytest.raises(ValueError, match="horizon"):
        TimeToFallRegressor(horizon=0.0).fit(X, y)


def test_ttf_settings_are_checked() -> None:
    with pytest.raises(ConfigError, match="ttf.horizon"):
        TTFConfig(horizon=-1.0)
    with pytest.raises(ConfigError, match="ttf.bin_width"):
        TTFConfig(bin_width=0.0)


def _own_stats(err: np.ndarray) -> dict[str, float]:
    return {"n": len(err), "mean_error": err.mean(), "mean_abs_error": np.abs(err).mean(),
            "median_abs_error": np.median(np.abs(err)), "max_abs_error": np.abs(err).max()}


def test_declaration_errors_recomputed_from_predictions(ttf_run) -> None:
    r, d = ttf_run["results"], ttf_run["dir"]
    pred = pd.read_parquet(d / "predictions.parquet")
    assert list(pred.columns) == list(PREDICTION_COLUMNS)
    tp = pred["outcome"] == "TP"
    assert pred.loc[tp, "ttf_at_declare"].notna().all() and pred.loc[~tp, "ttf_at_declare"].isna().all()
    assert set(r["ttf"]) == set(r["detectors"]) == {"svm", "ward", "threshold", "capture_point", "edge_time",
                                                    "cop_edge"}
    for name, entry in r["ttf"].items():
        rows = pred[(pred["detector"] == name) & tp]
        assert len(rows) > 10
        fold_mae, fold_lead = [], []
        for fold_entry in entry["folds"]:
            fold = rows[rows["fold"] == fold_entry["fold"]]
            for kind in ("all", "abrupt", "incipient"):
                part = fold if kind == "all" else fold[fold["fault_type"] == kind]
                err = (part["ttf_at_declare"] - (part["t_fall"] - part["t_declare"])).to_numpy()
                for key, value in _own_stats(err).items():
                    assert fold_entry[kind][key] == pytest.approx(value, abs=1e-12), (name, kind, key)
                lead = part["ttf_at_declare"].mean() - (part["t_fall"] - part["t_declare"]).mean()
                assert fold_entry[kind]["mean_predicted"] - fold_entry[kind]["mean_actual"] == pytest.approx(lead)
            fold_mae.append(fold_entry["all"]["mean_abs_error"])
            fold_lead.append(abs(fold_entry["all"]["mean_error"]))
        assert entry["summary"]["mean_abs_error"] == pytest.approx(np.mean(fold_mae), abs=1e-12)
        assert entry["summary"]["lead_error"] == pytest.approx(np.mean(fold_lead), abs=1e-12)
        pooled = (rows["ttf_at_declare"] - (rows["t_fall"] - rows["t_declare"])).abs()
        assert entry["pooled"]["all"]["mean_abs_error"] == pytest.approx(pooled.mean(), abs=1e-12)
    assert "Time to fall" in (d / "results.md").read_text()
    for name in r["ttf"]:
        assert (d / f"ttf_{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_rest_of_the_fall_recomputed_from_the_window_table(ttf_run) -> None:
    r, d = ttf_run["results"], ttf_run["dir"]
    pred = pd.read_parquet(d / "predictions.parquet")
    windows = pd.read_parquet(d / "ttf_windows.parquet")
    for name, entry in r["ttf"].items():
        tp = pred[(pred["detector"] == name) & (pred["outcome"] == "TP")]
        rows = windows.merge(tp[["fold", "trajectory_id", "t_declare"]], on=["fold", "trajectory_id"])
        rows = rows[rows["t_end"] >= rows["t_declare"]]
        table = pd.DataFrame(entry["rest_of_fall"])
        mine = table[table["fault_type"] == "incipient"].set_index("ttf_from")
        part = rows[rows["fault_type"] == "incipient"]
        for start in (0.0, 0.5, 1.0):
            cell = part[(part["ttf_true"] >= start - 1e-9) & (part["ttf_true"] < start + 0.1 - 1e-9)]
            err = (cell["ttf_pred"] - cell["ttf_true"]).to_numpy()
            for key, value in _own_stats(err).items():
                assert mine.at[start, key] == pytest.approx(value, abs=1e-12), (name, start, key)
        assert table.loc[table["fault_type"] == "all", "n"].sum() == len(rows)


def test_ttf_at_declare_is_the_saved_regressor_on_the_declaring_window(ttf_run) -> None:
    d = ttf_run["dir"]
    run_cfg = OmegaConf.load(d / ".hydra" / "config.yaml")
    trajectories, samples = read_dataset(Path(ttf_run["results"]["dataset"]))
    trajectories = trajectories[trajectories["fault_type"].isin(["abrupt", "incipient"])]
    from falldet.robots.model import Robot

    feats = compute_features(samples, Robot.from_urdf())
    windows = prepare_windows(feats, trajectories, EvalConfig(), feature_names=list(run_cfg.features.names),
                              n_window=int(run_cfg.features.n_window))
    pred = pd.read_parquet(d / "predictions.parquet")
    tp = pred[(pred["detector"] == "svm") & (pred["outcome"] == "TP")]
    for fold, rows in tp.groupby("fold"):
        model = load_model(d / "models" / f"ttf_fold{fold}.skops")
        assert isinstance(model, TimeToFallRegressor) and model.horizon == run_cfg.ttf.horizon
        for row in rows.itertuples():
            k = np.flatnonzero((windows.trajectory_id == row.trajectory_id) & (windows.t_end == row.t_declare))
            assert k.size == 1
            assert model.predict(windows.X[k])[0] == pytest.approx(row.ttf_at_declare, abs=1e-12)


def test_without_eval_ttf_nothing_changes(small_run) -> None:
    pred = pd.read_parquet(small_run["dir"] / "predictions.parquet")
    assert pred["ttf_at_declare"].isna().all()
    assert "ttf" not in small_run["results"] and not (small_run["dir"] / "ttf_windows.parquet").exists()
    assert not list((small_run["dir"] / "models").glob("ttf_*"))


@pytest.mark.slow  # about 30 s of CPU: a data set of 24 trajectories, the CNN searched and the head fitted per fold
def test_cnn_head_beside_the_trees_recomputed_from_its_window_table(run_config, tmp_path) -> None:
    """``detectors=[threshold,cnn] eval.ttf=true``: the CNN time-to-fall head is fitted per fold on the raw-signal
    windows; its errors at each detector's declarations are recomputed from ttf_cnn_windows.parquet, its saved
    models give that table's predictions (clipped), and predictions.parquet keeps the trees' ``ttf_at_declare``."""
    from falldet.learn.detectors import CNNRegressor
    from falldet.learn.signals import raw_signals
    from falldet.schema import LOG_TRUE_STATE_COLUMNS

    cfg = run_config("+experiment=both", "dataset.n_per_fault=12", "dataset.chunk_size=12", "dataset.t_final=6.0",
                     "eval.n_folds=2", "eval.val_fraction=0.4", "eval.tlt_step=0.5", "detectors=[threshold,cnn]",
                     "cnn.n_epochs=3", "eval.ttf=true", "ttf.max_iter=20")
    from falldet.experiments.runs.pipeline import run_experiment

    d = tmp_path / "run"
    results = run_experiment(cfg, d, "")
    assert set(results["ttf_cnn_head"]) == set(results["ttf"]) == {"threshold", "cnn"}
    assert results["ttf_cnn_head_regressor"]["n_train_windows"] == results["ttf_regressor"]["n_train_windows"]
    pred = pd.read_parquet(d / "predictions.parquet")
    trees = pd.read_parquet(d / "ttf_windows.parquet").set_index(["fold", "trajectory_id", "t_end"])
    head = pd.read_parquet(d / "ttf_cnn_windows.parquet")
    assert head[["fold", "trajectory_id", "t_end", "ttf_true"]].equals(
        pd.read_parquet(d / "ttf_windows.parquet")[["fold", "trajectory_id", "t_end", "ttf_true"]])
    assert head["ttf_pred"].between(0.0, cfg.ttf.horizon).all()
    lookup = head.set_index(["fold", "trajectory_id", "t_end"])["ttf_pred"]
    for name, entry in results["ttf_cnn_head"].items():
        tp = pred[(pred["detector"] == name) & (pred["outcome"] == "TP")]
        keys = list(zip(tp["fold"], tp["trajectory_id"], tp["t_declare"], strict=True))
        np.testing.assert_array_equal(tp["ttf_at_declare"], trees.loc[keys, "ttf_pred"])  # the trees' stay
        err = lookup.loc[keys].to_numpy() - (tp["t_fall"] - tp["t_declare"]).to_numpy()
        assert entry["pooled"]["all"]["mean_abs_error"] == pytest.approx(np.abs(err).mean(), abs=1e-12)
        assert entry["pooled"]["all"]["n"] == len(tp) > 0
    trajectories, samples = read_dataset(Path(results["dataset"]))
    trajectories = trajectories[trajectories["fault_type"].isin(["abrupt", "incipient"])]
    windows = prepare_windows(raw_signals(samples, "ideal"), trajectories, cfg.eval,
                              feature_names=LOG_TRUE_STATE_COLUMNS, n_window=cfg.features.n_window)
    for fold, rows in head.groupby("fold"):
        model = load_model(d / "models" / f"ttf_cnn_fold{fold}.skops")
        assert isinstance(model, CNNRegressor)
        k = [np.flatnonzero((windows.trajectory_id == r.trajectory_id) & (windows.t_end == r.t_end))[0]
             for r in rows.itertuples()]
        np.testing.assert_allclose(np.clip(model.predict(windows.X[k]), 0.0, cfg.ttf.horizon), rows["ttf_pred"],
                                   rtol=0, atol=1e-12)
    assert "CNN time-to-fall head against the trees" in (d / "results.md").read_text()
