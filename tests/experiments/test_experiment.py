"""The experiments as a user runs them: the real CLI in a fresh working directory, on real simulator data.

One small configuration (40 + 0 abrupt trajectories used of a 40 + 40 data set, 2 folds,
TLT grid step 0.3 s) runs once per session; the tests then check its files against the
definitions (recomputing every figure from predictions.parquet with code of their own),
reload the saved models, and run a two-point TLT sweep with the joblib launcher on the
cached data set.
"""

from __future__ import annotations

import json
import os
import re
import threading
import time
from pathlib import Path

import dcor
import numpy as np
import pandas as pd
import pytest
import skops.io as sio
from helpers.cli import SMALL, run_app, strict_json
from omegaconf import OmegaConf
from sklearn.preprocessing import FunctionTransformer

import falldet
from falldet.data.generate import dataset_lock
from falldet.data.store import read_dataset
from falldet.errors import ConfigError
from falldet.experiments.app.artifacts import TRUSTED_MODEL_TYPES, load_model, to_jsonable
from falldet.experiments.app.config import RunConfig
from falldet.experiments.app.jobs import job_runner
from falldet.experiments.app.registry import MODEL_BASED
from falldet.experiments.runs.pipeline import check_config, run_experiment
from falldet.learn.config import EvalConfig
from falldet.learn.evaluation import prepare_windows
from falldet.learn.features import FEATURES_ALL, FEATURES_MAIN, compute_features
from falldet.schema import PREDICTION_COLUMNS

FOLD_KEYS = {"fold", "training_lead_time", "fpr", "fnr", "early_alarm_rate", "mean_lead_time", "n_fall", "n_safe"}
SUMMARY_KEYS = {"n_folds", "training_lead_time", "fpr", "fnr", "early_alarm_rate", "mean_lead_time", "all_feasible"}


def test_small_configuration_writes_everything(small_run, workdir) -> None:
    d = small_run["dir"]
    assert d.parent == workdir / "outputs" / "abrupt"  # relative to the working directory
    for name in ("results.json", "results.md", "predictions.parquet", "decisions.parquet", "timings.json",
                 "feature_relevance.csv", "tlt_search.csv", "decisions_svm.png", "decisions_ward.png",
                 "decisions_threshold.png", "lead_time_histogram.png", ".hydra/config.yaml"):
        assert (d / name).is_file(), name
    for png in d.glob("*.png"):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    trained = ("svm", "threshold", "ward", "capture_point", "edge_time", "cop_edge")  # the default detectors
    models = [f"{name}_fold{fold}" for name in trained for fold in (1, 2)]
    assert sorted(p.name for p in (d / "models").iterdir()) == sorted(
        [f"{m}.skops" for m in models] + [f"{m}.card.json" for m in models])
    # The printed summary: a header, one line per detector, the oracle, the best rule, the run dir.
    lines = small_run["stdout"].strip().splitlines()
    assert lines[-10].split()[:3] == ["detector", "FPR", "FNR"]
    assert [line.split()[0] for line in lines[-9:-2]] == [
        "svm", "ward", "threshold", "capture_point", "edge_time", "cop_edge", "oracle"]
    assert lines[-2].startswith("best model-based rule: ")


def test_results_json_schema(small_run) -> None:
    r = small_run["results"]
    assert r["experiment"] == "abrupt" and r["fault_types"] == ["abrupt"]
    assert Path(r["dataset"]).is_dir()
    trajectories, _ = read_dataset(Path(r["dataset"]))
    assert set(trajectories["fault_type"]) == {"abrupt", "incipient"}  # one cached data set serves all experiments
    assert r["n_trajectories"] == (trajectories["fault_type"] == "abrupt").sum() == 40
    assert set(r["detectors"]) == {"svm", "ward", "threshold", "capture_point", "edge_time", "cop_edge"}
    for name, entry in r["detectors"].items():
        assert [f["fold"] for f in entry["folds"]] == [1, 2]
        for fold in entry["folds"]:
            assert FOLD_KEYS <= set(fold)
            if name in MODEL_BASED:  # a rule's number is chosen without a training lead time
                assert fold["training_lead_time"] is None
                continue
            assert 0 <= fold["training_lead_time"] <= 2.0
            assert np.isclose(fold["training_lead_time"] / 0.3, round(fold["training_lead_time"] / 0.3))  # on the grid
            for rate in ("fpr", "fnr", "early_alarm_rate"):
                assert 0 <= fold[rate] <= 1
        assert SUMMARY_KEYS <= set(entry["summary"])
        assert entry["config"]["n_folds"] == 2 and entry["config"]["tlt_step"] == 0.3


def test_no_detector_leads_the_oracle(small_run) -> None:
    """The oracle (declaring at the first sample at or after the onset) bounds every true positive's lead."""
    r = small_run["results"]
    trajectories, samples = read_dataset(Path(r["dataset"]))
    falls = trajectories[trajectories["fell"] & (trajectories["fault_type"] == "abrupt")].set_index("trajectory_id")
    # the oracle written out independently: t_fall minus the first logged sample at or after the onset
    first = {tid: samples.loc[(samples["trajectory_id"] == tid) & (samples["t"] >= row.onset), "t"].min()
             for tid, row in falls.iterrows()}
    bound = pd.Series({tid: falls.at[tid, "t_fall"] - t for tid, t in first.items()})
    predictions = pd.read_parquet(small_run["dir"] / "predictions.parquet")
    tp = predictions[predictions["outcome"] == "TP"]
    assert len(tp) and (tp["t_fall"] - tp["t_declare"] <= bound.reindex(tp["trajectory_id"]).to_numpy() + 1e-9).all()
    oracle = r["oracle"]
    tested = predictions[predictions["detector"] == "svm"]
    for fold in oracle["folds"]:
        ids = tested.loc[(tested["fold"] == fold["fold"]) & tested["fell"], "trajectory_id"]
        assert fold["mean_lead_time"] == pytest.approx(bound.reindex(ids).mean(), abs=1e-12)
    assert oracle["mean_lead_time"] == pytest.approx(np.mean([f["mean_lead_time"] for f in oracle["folds"]]))
    for name, entry in r["detectors"].items():
        lead = entry["summary"]["mean_lead_time"]
        if lead is None:  # a rule that declared no test fall (null: NaN)
            assert oracle["lead_fraction"][name] is None
            continue
        assert lead <= oracle["mean_lead_time"] + 1e-9
        assert oracle["lead_fraction"][name] == pytest.approx(lead / oracle["mean_lead_time"])
    others = set(r["detectors"]) - {"threshold"}
    assert r["baseline"]["detector"] == "threshold" and set(r["baseline"]["beaten_by"]) == others
    assert "## Honest bounds" in (small_run["dir"] / "results.md").read_text()


def _outcome(row: pd.Series) -> str:
    """The metric definitions (DESIGN.md section 4), written out independently of falldet.learn.evaluation."""
    declared = not np.isnan(row.t_declare)
    if row.fell:
        if not declared or row.t_declare >= row.t_fall:
            return "FN"
        if row.fault_type == "abrupt" and row.t_declare < row.onset:
            return "early"
        return "TP"
    return "FP" if declared else "TN"


def test_every_figure_recomputes_from_predictions(small_run) -> None:
    r = small_run["results"]
    pred = pd.read_parquet(small_run["dir"] / "predictions.parquet")
    assert list(pred.columns) == list(PREDICTION_COLUMNS)
    trajectories, _ = read_dataset(Path(r["dataset"]))
    abrupt_ids = set(trajectories.loc[trajectories["fault_type"] == "abrupt", "trajectory_id"])
    for detector, entry in r["detectors"].items():
        p = pred[pred["detector"] == detector]
        assert sorted(p["trajectory_id"]) == sorted(abrupt_ids)  # every trajectory tested exactly once
        assert (p.apply(_outcome, axis=1) == p["outcome"]).all()
        # The fall / onset columns are the data set's.
        merged = p.merge(trajectories, on="trajectory_id", suffixes=("", "_ds"))
        assert (merged["fell"] == merged["fell_ds"]).all()
        assert np.allclose(merged["onset"], merged["onset_ds"])
        for fold in entry["folds"]:
            f = p[p["fold"] == fold["fold"]]
            safe, fall = f[~f["fell"]], f[f["fell"]]
            tp = f[f["outcome"] == "TP"]
            assert fold["n_safe"] == len(safe) and fold["n_fall"] == len(fall)
            assert fold["fpr"] == pytest.approx(safe["t_declare"].notna().mean())
            missed = fall["outcome"].isin(["FN", "early"]).mean()
            assert fold["fnr"] == pytest.approx(missed)
            lead = (tp["t_fall"] - tp["t_declare"]).mean()
            if len(tp):
                assert fold["mean_lead_time"] == pytest.approx(lead)
                assert fold["mean_lead_time"] > 0
            else:
                assert fold["mean_lead_time"] is None  # NaN written as null
        s = entry["summary"]
        assert s["fpr"] == pytest.approx(np.mean([f["fpr"] for f in entry["folds"]]))
        assert s["fnr"] == pytest.approx(np.mean([f["fnr"] for f in entry["folds"]]))


def test_models_reload_with_skops_and_reproduce_decisions(small_run) -> None:
    d, r = small_run["dir"], small_run["results"]
    trajectories, samples = read_dataset(Path(r["dataset"]))
    trajectories = trajectories[trajectories["fault_type"] == "abrupt"]
    features = compute_features(samples)

    def windows_of(detector: str):
        settings = dict(r["detectors"][detector]["config"])
        feature_names, n_window = settings.pop("features"), settings.pop("n_window")
        cfg = EvalConfig(**settings)  # the rest of the saved config is the evaluation's own
        return prepare_windows(features, trajectories, cfg, feature_names=feature_names, n_window=n_window)

    decisions = pd.read_parquet(d / "decisions.parquet")
    pred = pd.read_parquet(d / "predictions.parquet")
    for path in sorted((d / "models").glob("*.skops")):
        assert set(sio.get_untrusted_types(file=path)) <= TRUSTED_MODEL_TYPES
        detector, fold = path.stem.split("_fold")
        model = load_model(path)
        assert type(model).__module__.startswith("falldet.learn.detectors")
        ids = pred.loc[(pred["detector"] == detector) & (pred["fold"] == int(fold)), "trajectory_id"]
        test = windows_of(detector).for_trajectories(ids.to_numpy())
        saved = decisions[(decisions["detector"] == detector) & (decisions["fold"] == int(fold))]
        assert np.array_equal(saved["trajectory_id"], test.trajectory_id)
        assert np.allclose(saved["t_end"], test.t_end)
        np.testing.assert_allclose(model.decision_function(test.X), saved["decision"], rtol=1e-9, atol=1e-9)
        # n_monitor = 1: the declaration is the first window at or below 0.
        first = saved[saved["decision"] <= 0].groupby("trajectory_id")["t_end"].min()
        p = pred[(pred["detector"] == detector) & (pred["fold"] == int(fold))].set_index("trajectory_id")
        np.testing.assert_allclose(first.reindex(p.index).to_numpy(float), p["t_declare"].to_numpy(float))


def test_each_saved_model_has_its_model_card(small_run) -> None:
    """Beside every model, its card: what results.json says of the detector and fold, the run's settings and
    robot, the data set it was trained on and the falldet version."""
    d, r = small_run["dir"], small_run["results"]
    run = OmegaConf.load(d / ".hydra" / "config.yaml")
    for path in sorted((d / "models").glob("*.skops")):
        detector, fold = path.stem.split("_fold")
        card = json.loads(path.with_name(f"{path.stem}.card.json").read_text())
        entry = r["detectors"][detector]
        (fold_entry,) = [f for f in entry["folds"] if f["fold"] == int(fold)]
        assert (card["model_card"], card["detector"], card["fold"], card["job"]) == (1, detector, int(fold), "abrupt")
        assert card["features"] == entry["config"]["features"] and "signals" not in card
        for key in ("n_window", "n_monitor", "t_transient", "incipient_from_onset"):
            assert card[key] == entry["config"][key], key
        assert card["training_lead_time"] == fold_entry["training_lead_time"]
        assert card["period"] == run.sim.record_period and card["sensing"] == "ideal" == run.sensors.kind
        assert card["robot"] == {"name": "biped4", "urdf": "", "model": "planar"}
        assert card["scale"] is None and card["estimator"] is None
        assert card["sensors"] == {"velocity_cutoff": run.sensors.velocity_cutoff, "period": run.sensors.period}
        assert card["dataset"] == {"directory": r["dataset"], "key": Path(r["dataset"]).name}
        assert card["falldet_version"] == falldet.__version__


def test_load_model_refuses_untrusted_types(tmp_path) -> None:
    path = tmp_path / "evil.skops"
    sio.dump(FunctionTransformer(func=os.system), path)
    with pytest.raises(ValueError, match="not trusted"):
        load_model(path)


def test_feature_relevance_and_timings(small_run) -> None:
    d, r = small_run["dir"], small_run["results"]
    rel = pd.read_csv(d / "feature_relevance.csv")
    assert sorted(rel["feature"]) == sorted(FEATURES_ALL)
    assert rel["dcor"].between(0, 1).all() and rel["dcor"].is_monotonic_decreasing
    assert set(rel.loc[rel["in_detectors"], "feature"]) == set(FEATURES_MAIN)
    # Spot check against dcor on the falling trajectories' samples after the 2 s transient (small: no subsample).
    trajectories, samples = read_dataset(Path(r["dataset"]))
    falls = trajectories[(trajectories["fault_type"] == "abrupt") & trajectories["fell"]]
    s = samples.merge(falls[["trajectory_id", "t_fall"]], on="trajectory_id")
    s = s[(s["t"] >= 2.0) & (s["t"] <= s["t_fall"])]
    assert (rel["n_samples"] == len(s)).all()
    expected = dcor.distance_correlation(s["v_knee"].to_numpy(float), (s["t_fall"] - s["t"]).to_numpy(float))
    assert rel.set_index("feature").loc["v_knee", "dcor"] == pytest.approx(expected, rel=1e-6)

    t = strict_json(d / "timings.json")
    assert {"dataset", "features", "relevance", "windows", "evaluate_svm", "evaluate_ward", "write", "total"} <= set(
        t["stages"])
    assert all(v >= 0 for v in t["stages"].values())
    assert t["stages"]["total"] >= t["stages"]["evaluate_svm"] + t["stages"]["features"]
    for name in ("svm", "ward"):
        folds = t["detectors"][name]["folds"]
        assert [f["fold"] for f in folds] == [1, 2]
        assert all(f["n_fits"] >= 1 and f["search_s"] >= f["fit_s"] > 0 and f["test_s"] > 0 for f in folds)


def test_results_md_has_the_paper_beside_ours(small_run) -> None:
    text = (small_run["dir"] / "results.md").read_text()
    r = small_run["results"]
    assert "Table I (nearest-neighbour)" in text and "Table II (SVM)" in text
    svm_rows = text.split("## svm")[1].split("## ward")[0]
    fold1 = next(line for line in svm_rows.splitlines() if line.startswith("| 1 |"))
    lead = r["detectors"]["svm"]["folds"][0]["mean_lead_time"]
    assert fold1.split("|")[2].strip() == ("–" if lead is None else f"{lead:.2f}")
    assert fold1.split("|")[3].strip() == "0.50"  # the paper's SVM, abrupt, fold 1 (Table II)
    assert "![decisions_svm](decisions_svm.png)" in text


def test_bad_detector_name_is_a_clear_error(compose_config, tmp_path) -> None:
    cfg = compose_config("+experiment=abrupt", "detectors=[svm,knn]", f"dataset.root={tmp_path / 'datasets'}")
    message = ("detectors must be a non-empty list of ['svm', 'ward', 'threshold', 'cnn', 'capture_point', "
               "'edge_time', 'cop_edge']")
    with pytest.raises(ConfigError, match=re.escape(message)):
        job_runner(cfg.job)(OmegaConf.to_object(cfg), tmp_path / "run", OmegaConf.to_yaml(cfg))
    assert not (tmp_path / "datasets").exists()  # refused before any simulation


@pytest.mark.parametrize(
    "group,setting,value,message",
    [
        ("svm", "C", -1.0, "svm.C: The 'C' parameter of SVMDetector must be a float in the range (0.0, inf). Got -1.0"),
        ("svm", "gamma", 0, "svm.gamma: The 'gamma' parameter of SVMDetector must be a str among"),
        ("svm", "gamma", "wide", "or a float in the range (0.0, inf). Got 'wide' instead."),
        ("ward", "ridge", 0.0, "ward.ridge: The 'ridge' parameter of WardEffortDetector must be a float"),
        ("features", "n_window", 1, "features.n_window: The 'n_window' parameter of WardEffortDetector"),
    ],
)
def test_bad_detector_settings_are_config_errors_before_any_work(tmp_path, group, setting, value, message) -> None:
    """The detectors' own parameter constraints, checked up front and reported with the config key."""
    cfg = RunConfig(job="abrupt", fault_types=["abrupt"])
    cfg.dataset.root = str(tmp_path / "datasets")
    setattr(getattr(cfg, group), setting, value)
    with pytest.raises(ConfigError, match=re.escape(message)):
        run_experiment(cfg, tmp_path / "run", "")
    assert not (tmp_path / "datasets").exists()  # refused before the data set
    cfg = RunConfig(job="abrupt", fault_types=["abrupt"])
    cfg.svm.gamma = 1  # an int from the command line (svm.gamma=1) is a valid gamma
    check_config(cfg)


def test_to_jsonable_makes_strict_json() -> None:
    obj = {"a": np.float64("nan"), "b": (np.int64(3), np.inf), "c": np.array([1.5, np.nan]), "d": np.bool_(True)}
    assert json.dumps(to_jsonable(obj), allow_nan=False) == '{"a": null, "b": [3, null], "c": [1.5, null], "d": true}'


def test_dataset_lock_is_exclusive(tmp_path) -> None:
    events: list[str] = []
    inside = threading.Event()

    def other() -> None:
        inside.wait(5)
        with dataset_lock(tmp_path, "k"):
            events.append("other")

    thread = threading.Thread(target=other)
    thread.start()
    with dataset_lock(tmp_path, "k"):
        inside.set()
        time.sleep(0.3)
        events.append("first")
    thread.join(60)  # a hang guard: the order below is the check
    assert events == ["first", "other"]


@pytest.mark.slow  # minutes: a whole experiment per back end / launcher
def test_tlt_sweep_with_joblib_writes_the_summary(small_run, workdir, shared_datasets) -> None:
    """Two fixed training lead times in parallel; the callback's CSV holds what each job's results.json says."""
    result = run_app(workdir, "-m", "+experiment=abrupt", *SMALL, f"dataset.root={shared_datasets}",
                     "eval.training_lead_time=0.0,0.6", "hydra/launcher=joblib")
    assert result.returncode == 0, result.stderr[-3000:]
    [sweep] = list((workdir / "outputs" / "multirun" / "abrupt").iterdir())
    table = pd.read_csv(sweep / "sweep_summary.csv")
    assert (sweep / "sweep_summary.png").read_bytes()[:4] == b"\x89PNG"
    default = {"svm", "ward", "threshold", "capture_point", "edge_time", "cop_edge"}  # the rules ignore the TLT
    assert len(table) == 2 * len(default) and set(table["detector"]) == default
    assert sorted(table["training_lead_time"].unique()) == [0.0, 0.6]
    for job in ("0", "1"):
        hydra_cfg = (sweep / job / ".hydra" / "hydra.yaml").read_text()
        assert "JoblibLauncher" in hydra_cfg
        r = strict_json(sweep / job / "results.json")
        assert r["dataset"] == small_run["results"]["dataset"]  # the cached data set, not a new one
        for name, entry in r["detectors"].items():
            tlt = entry["config"]["training_lead_time"]
            folds_tlt = {f["training_lead_time"] for f in entry["folds"]}
            assert folds_tlt == ({None} if name in MODEL_BASED else {tlt})  # a rule's number, no TLT
            row = table[(table["job"] == int(job)) & (table["detector"] == name)].iloc[0]
            assert row["training_lead_time"] == tlt
            assert row["fpr"] == pytest.approx(np.mean([f["fpr"] for f in entry["folds"]]))
            assert row["fnr"] == pytest.approx(np.mean([f["fnr"] for f in entry["folds"]]))
            assert f"eval.training_lead_time={tlt}" in row["overrides"]


def test_tradeoff_evaluates_each_fpr_bound_on_the_same_folds(small_run, shared_datasets, compose_config,
                                                             tmp_path) -> None:
    """+experiment=tradeoff: a looser FPR bound never picks a smaller training lead time (same data and folds)."""
    cfg = compose_config("+experiment=tradeoff", *SMALL, "eval.search=grid", f"dataset.root={shared_datasets}",
                         "detectors=[threshold,ward]", "tradeoff.max_fpr=[0.0,0.5]")
    run_dir = tmp_path / "tradeoff"
    job_runner(cfg.job)(OmegaConf.to_object(cfg), run_dir, OmegaConf.to_yaml(cfg))
    table = pd.read_csv(run_dir / "tradeoff.csv")
    assert sorted(zip(table["detector"], table["max_fpr"], strict=True)) == [
        ("threshold", 0.0), ("threshold", 0.5), ("ward", 0.0), ("ward", 0.5)]
    for _, group in table.groupby("detector"):
        tlt = group.sort_values("max_fpr")["training_lead_time"].to_numpy()
        assert tlt[1] >= tlt[0]
    r = strict_json(run_dir / "results.json")
    assert r["dataset"] == small_run["results"]["dataset"]  # the cached data set
    assert r["oracle"]["mean_lead_time"] == pytest.approx(small_run["results"]["oracle"]["mean_lead_time"])
    assert (run_dir / "tradeoff.png").read_bytes()[:4] == b"\x89PNG"
    bad = compose_config("+experiment=tradeoff", *SMALL, f"dataset.root={shared_datasets}",
                         "tradeoff.max_fpr=[1.5]")
    with pytest.raises(ConfigError, match=re.escape("tradeoff.max_fpr must be a non-empty list of rates in [0, 1]")):
        job_runner(bad.job)(OmegaConf.to_object(bad), tmp_path / "bad", OmegaConf.to_yaml(bad))
