"""``+experiment=detect`` on logs: the run's own test samples give its predictions, the online block gives the same
declarations, a 100 Hz re-simulation is scored as recomputed here from declarations.parquet and the outcomes, and
each bad input is one line, exit 2, nothing written; MuJoCo's logs (another simulator) are scored as recomputed
and declared the same online.

Two real training runs: a small ``+experiment=both sensors=realistic`` run made here (20 + 20
trajectories, 2 folds), and the session's ideal-sensing ``small_run`` (conftest).
"""

from __future__ import annotations

import json
import math
import re
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from helpers.blocks import feed_rows
from helpers.cli import run_app, run_main, strict_json
from omegaconf import OmegaConf

from falldet.data.generate import generate_dataset
from falldet.data.store import read_dataset
from falldet.experiments.runs.detect import run_detect
from falldet.experiments.runs.online import chain_block
from falldet.experiments.runs.saved_run import load_saved_run
from falldet.logs.resample import model_samples
from falldet.logs.tables import check_logs, outcomes_of, read_logs, samples_to_logs
from falldet.schema import (
    DECLARATION_COLUMNS,
    LOG_OPTIONAL_MEASURED_COLUMNS,
    MEASURED_COLUMNS,
)

#: The realistic training run: small, but both fault types, both outcomes and every detector.
REALISTIC = ("+experiment=both", "sensors=realistic", "dataset.n_per_fault=20", "dataset.chunk_size=20",
             "dataset.t_final=6.0", "eval.n_folds=2", "eval.tlt_step=0.3", "parallel.n_jobs=1",
             "detectors=[svm,ward,threshold,capture_point,edge_time,cop_edge]")


@pytest.fixture(scope="module")
def realistic(tmp_path_factory) -> dict:
    """The realistic run: its directory, data set tables and the overrides that made it."""
    base = tmp_path_factory.mktemp("detect")
    datasets = base / "datasets"
    result = run_app(base, *REALISTIC, f"dataset.root={datasets}", f"hydra.run.dir={base / 'run'}")
    assert result.returncode == 0, result.stderr[-3000:]
    results = strict_json(base / "run" / "results.json")
    trajectories, samples = read_dataset(Path(results["dataset"]))
    return {"dir": base / "run", "base": base, "datasets": datasets, "trajectories": trajectories,
            "samples": samples}


def write_logs(folder: Path, samples: pd.DataFrame, trajectories: pd.DataFrame, ids, *, sensing: str,
               drop=(), suffix: str = ".parquet") -> Path:
    """One log file per trajectory of ``ids`` and the outcomes table beside them, as a user would have them."""
    folder.mkdir(parents=True)
    logs = samples_to_logs(samples[samples["trajectory_id"].isin(ids)], sensing).drop(columns=list(drop))
    for tid, log in logs.groupby("trajectory_id"):
        path = folder / f"trajectory_{tid:04d}{suffix}"
        log.to_parquet(path, index=False) if suffix == ".parquet" else log.to_csv(path, index=False)
    outcomes = outcomes_of(trajectories[trajectories["trajectory_id"].isin(ids)])
    outcomes.to_parquet(folder / "outcomes.parquet", index=False) if suffix == ".parquet" else \
        outcomes.to_csv(folder / "outcomes.csv", index=False)
    return folder


def detect(compose_config, run_dir: Path, logs: Path, out: Path, *overrides: str) -> dict:
    """``+experiment=detect`` in-process (the job itself, without Hydra's run directory)."""
    cfg = OmegaConf.to_object(compose_config("+experiment=detect", f"detect.logs={logs}", f"detect.model={run_dir}",
                                             *overrides))
    return run_detect(cfg, out, "")


def test_run_directory_layout_and_loaded_model(realistic) -> None:
    saved = load_saved_run(realistic["dir"], "ward", 2)
    assert saved.sensing == "realistic" and saved.period == 0.03 and saved.n_window == 10
    assert saved.robot_names == ("biped4",) and saved.eval.t_transient == 2.0 and saved.fold_result["fold"] == 2
    assert saved.card is not None and saved.card.to_dict()["estimator"] == {"contact_on": 15.0, "contact_off": 8.0}
    assert saved.chain.inputs.estimates and saved.chain.new_estimator() is not None


@pytest.mark.parametrize("detector", ["svm", "ward", "threshold", "capture_point", "edge_time", "cop_edge"])
def test_detect_on_the_runs_own_test_samples_gives_its_predictions(realistic, compose_config, tmp_path,
                                                                   detector) -> None:
    """Logs that are a fold's test trajectories (measured columns, rates left out: computed from the encoders)
    declare exactly when the run's predictions.parquet says, trajectory by trajectory."""
    predictions = pd.read_parquet(realistic["dir"] / "predictions.parquet")
    for fold in (1, 2):
        run = predictions[(predictions["detector"] == detector) & (predictions["fold"] == fold)]
        logs = write_logs(tmp_path / f"logs{fold}", realistic["samples"], realistic["trajectories"],
                          run["trajectory_id"], sensing="realistic", drop=LOG_OPTIONAL_MEASURED_COLUMNS)
        results = detect(compose_config, realistic["dir"], logs, tmp_path / f"out{fold}", f"detect.detector={detector}",
                         f"detect.fold={fold}")
        ours = pd.read_parquet(tmp_path / f"out{fold}" / "predictions.parquet").set_index("trajectory_id")
        run = run.set_index("trajectory_id")
        assert sorted(ours.index) == sorted(run.index) and run["fault_type"].nunique() == 2
        np.testing.assert_array_equal(ours.loc[run.index, "t_declare"], run["t_declare"])
        assert (ours.loc[run.index, "outcome"] == run["outcome"]).all()
        assert run["outcome"].isin(["TP"]).any() and run["outcome"].isin(["TN", "FP"]).any()
        in_domain = strict_json(realistic["dir"] / "results.json")["detectors"][detector]["folds"][fold - 1]
        for key in ("fpr", "fnr", "early_alarm_rate", "mean_lead_time", "n_tp"):
            assert results["metrics"][key] == pytest.approx(in_domain[key], rel=1e-12, nan_ok=True)


def stream_through_block(saved, resampled: pd.DataFrame, t_start: float, robot) -> tuple[np.ndarray, float]:
    """The FallDetector block of the online path fed one trajectory's resampled rows at their instants."""
    measured = saved.sensing == "realistic"
    block = chain_block(saved.chain, t_start=t_start)  # the very chain detect ran, streamed
    assert block.measured == measured and block.period == saved.period
    record = feed_rows(block, resampled)
    return record.table()["decision"], record.t_declare


def check_online_equals_offline(saved, logs_dir: Path, declarations: pd.DataFrame) -> int:
    """Each trajectory's decisions and declaration time, block against declarations.parquet; the number declared."""
    logs = read_logs(logs_dir)
    robot = saved.load_robot()
    columns = check_logs(logs, saved.sensing, saved.period)
    resampled, _ = model_samples(logs.samples, columns, sensing=saved.sensing, period=saved.period,
                                 cutoff=saved.velocity_cutoff, robot=robot)
    outcomes = logs.outcomes.set_index("trajectory_id")
    n_declared = 0
    for tid, rows in resampled.groupby("trajectory_id"):
        t_start = saved.chain.start_time(outcomes.at[tid, "fault_type"], outcomes.at[tid, "onset"])
        decision, t_declare = stream_through_block(saved, rows, t_start, robot)
        offline = declarations[declarations["trajectory_id"] == tid]
        np.testing.assert_allclose(decision, offline["decision"], rtol=1e-9, atol=1e-9)
        assert (math.isnan(t_declare) and offline["t_declare"].isna().all()) or t_declare == offline["t_declare"].iat[0]
        n_declared += math.isfinite(t_declare)
    return n_declared


def test_offline_and_online_block_declare_the_same(realistic, small_run, compose_config, tmp_path) -> None:
    """The same resampled measurements (realistic model) and true states (ideal model) through the FallDetector
    block give declarations.parquet's decisions and declaration times."""
    ids = realistic["trajectories"]["trajectory_id"].to_numpy()[::3]
    logs = write_logs(tmp_path / "measured", realistic["samples"], realistic["trajectories"], ids,
                      sensing="realistic", drop=LOG_OPTIONAL_MEASURED_COLUMNS)
    for detector in ("svm", "capture_point"):  # a learned detector and a model-based rule, on the estimate
        detect(compose_config, realistic["dir"], logs, tmp_path / detector, f"detect.detector={detector}")
        declarations = pd.read_parquet(tmp_path / detector / "declarations.parquet")
        assert list(declarations.columns) == list(DECLARATION_COLUMNS)
        assert check_online_equals_offline(load_saved_run(realistic["dir"], detector, 1), logs, declarations) > 0

    trajectories, samples = read_dataset(Path(small_run["results"]["dataset"]))
    ids = trajectories["trajectory_id"].to_numpy()[::5]
    logs = write_logs(tmp_path / "true", samples, trajectories, ids, sensing="ideal", drop=["contact_mode"])
    detect(compose_config, small_run["dir"], logs, tmp_path / "ideal", "detect.detector=ward")
    declarations = pd.read_parquet(tmp_path / "ideal" / "declarations.parquet")
    assert check_online_equals_offline(load_saved_run(small_run["dir"], "ward", 1), logs, declarations) > 0


def test_an_ideal_model_on_true_state_logs_gives_its_predictions(small_run, compose_config, tmp_path) -> None:
    """The ideal-sensing run on logs of the true state (contact mode left out: derived from the forces)."""
    trajectories, samples = read_dataset(Path(small_run["results"]["dataset"]))
    predictions = pd.read_parquet(small_run["dir"] / "predictions.parquet")
    run = predictions[(predictions["detector"] == "svm") & (predictions["fold"] == 1)].set_index("trajectory_id")
    logs = write_logs(tmp_path / "logs", samples, trajectories, run.index, sensing="ideal", drop=["contact_mode"])
    results = detect(compose_config, small_run["dir"], logs, tmp_path / "out")
    ours = pd.read_parquet(tmp_path / "out" / "predictions.parquet").set_index("trajectory_id").loc[run.index]
    np.testing.assert_array_equal(ours["t_declare"], run["t_declare"])
    assert results["sensing"] == "ideal" and results["metrics"]["n_tp"] == (run["outcome"] == "TP").sum() > 0


def recomputed_scores(declarations: pd.DataFrame, outcomes: pd.DataFrame) -> dict:
    """FPR, FNR, early alarms and lead from the declarations and the outcomes, by the definitions of docs/logs.md."""
    first = declarations[declarations["declared"]].groupby("trajectory_id")["t"].min()
    table = outcomes.set_index("trajectory_id")
    table["t_declare"] = first.reindex(table.index)
    fell, t_dec = table["fell"].astype(bool), table["t_declare"]
    pushed = table["fault_type"] != "incipient"
    declared = t_dec.notna()
    in_time = declared & (t_dec < table["t_fall"])
    early = fell & in_time & pushed & (t_dec < table["onset"])
    tp = fell & in_time & ~early
    fed = declarations.merge(table[["onset", "t_fall"]], left_on="trajectory_id", right_index=True)
    oracle = fed[(fed["t"] >= fed["onset"]) & (fed["t"] < fed["t_fall"])].groupby("trajectory_id")["t"].min()
    falls = table[fell]
    return {"t_declare": t_dec, "fpr": (declared & ~fell).sum() / (~fell).sum(), "fnr": (fell & ~tp).sum() / fell.sum(),
            "early_alarm_rate": early.sum() / fell.sum(), "mean_lead_time": (table["t_fall"] - t_dec)[tp].mean(),
            "oracle": (falls["t_fall"] - oracle.reindex(falls.index)).mean(), "n_tp": int(tp.sum())}


def test_end_to_end_on_100_hz_logs_scores_as_recomputed(realistic, compose_config, tmp_path) -> None:
    """The run's scenarios simulated again at 100 Hz (logger and sensors), written as CSV logs without joint
    rates; the CLI's results.json equals FPR, FNR, early alarms, lead and oracle recomputed here."""
    cfg = OmegaConf.to_object(compose_config(*REALISTIC[1:], f"dataset.root={realistic['datasets']}",
                                             "sim.record_period=0.01", "sensors.period=0.01"))
    trajectories, samples = read_dataset(generate_dataset(cfg.scenario(), cfg.dataset, progress=False,
                                                          variability=cfg.variability))
    assert np.median(np.diff(samples["t"])) == pytest.approx(0.01)
    assert trajectories[["magnitude", "onset"]].equals(realistic["trajectories"][["magnitude", "onset"]])
    logs = write_logs(tmp_path / "logs", samples, trajectories, trajectories["trajectory_id"], sensing="realistic",
                      drop=LOG_OPTIONAL_MEASURED_COLUMNS, suffix=".csv")
    result = run_app(tmp_path, "+experiment=detect", f"detect.logs={logs}", f"detect.model={realistic['dir']}",
                     "detect.detector=svm", f"hydra.run.dir={tmp_path / 'out'}")
    assert result.returncode == 0, result.stderr[-3000:]
    assert re.search(r"^logs\s+[\d.]+\s+[\d.]+", result.stdout, re.MULTILINE), result.stdout
    results = strict_json(tmp_path / "out" / "results.json")
    declarations = pd.read_parquet(tmp_path / "out" / "declarations.parquet")
    assert results["n_trajectories"] == len(trajectories) == declarations["trajectory_id"].nunique()
    assert results["n_log_samples"] == pytest.approx(3 * results["n_samples"], rel=0.01)  # 100 Hz in, 33 Hz out
    expected = recomputed_scores(declarations, pd.read_csv(logs / "outcomes.csv"))
    for key in ("fpr", "fnr", "early_alarm_rate", "mean_lead_time"):
        assert results["metrics"][key] == pytest.approx(expected[key], rel=1e-12), key
    assert results["metrics"]["n_tp"] == expected["n_tp"] > 0
    assert results["oracle"]["mean_lead_time"] == pytest.approx(expected["oracle"], rel=1e-12)
    np.testing.assert_array_equal(declarations.groupby("trajectory_id")["t_declare"].first(),
                                  expected["t_declare"].sort_index())
    assert results["metrics"]["fnr"] <= 0.25 and results["metrics"]["fpr"] <= 0.25  # transfer to 100 Hz holds up


def test_end_to_end_on_mujoco_logs_scores_as_recomputed_and_online_equals_offline(realistic, compose_config,
                                                                                  tmp_path) -> None:
    """Logs from the other simulator (falldet.mujoco: MuJoCo's soft contact, its own integrator and sensor noise)
    of 2 + 2 new draws (a fall and a safe one of each type): the CLI's FPR, FNR, early alarms, lead and oracle equal
    those recomputed here from declarations.parquet and the outcomes, and the online FallDetector block declares as
    the offline job."""
    from dataclasses import replace

    from falldet.experiments.runs.mujoco_logs import generate_logs  # the mujoco extra, as in tests/mujoco/

    overrides = [o for o in REALISTIC[1:] if not o.startswith("dataset.n_per_fault")]
    cfg = OmegaConf.to_object(compose_config(*overrides, "dataset.n_per_fault=2", "dataset.chunk_size=2",
                                             "dataset.seed=66"))
    logs = generate_logs(cfg.scenario(), replace(cfg.dataset, root=str(tmp_path / "mujoco")), tmp_path / "logs",
                         settings=cfg.mujoco, variability=cfg.variability, progress=False)
    outcomes = pd.read_parquet(logs / "outcomes.parquet")
    assert outcomes.groupby("fault_type")["fell"].agg(["any", "all"]).eq([True, False]).all().all(), outcomes
    result = run_app(tmp_path, "+experiment=detect", f"detect.logs={logs}", f"detect.model={realistic['dir']}",
                     "detect.detector=svm", f"hydra.run.dir={tmp_path / 'out'}")
    assert result.returncode == 0, result.stderr[-3000:]
    results = strict_json(tmp_path / "out" / "results.json")
    declarations = pd.read_parquet(tmp_path / "out" / "declarations.parquet")
    assert results["n_trajectories"] == 4 == declarations["trajectory_id"].nunique()
    expected = recomputed_scores(declarations, outcomes)
    for key in ("fpr", "fnr", "early_alarm_rate", "mean_lead_time"):
        assert results["metrics"][key] == pytest.approx(expected[key], rel=1e-12, nan_ok=True), key
    assert results["metrics"]["n_tp"] == expected["n_tp"] > 0
    assert results["oracle"]["mean_lead_time"] == pytest.approx(expected["oracle"], rel=1e-12)
    np.testing.assert_array_equal(declarations.groupby("trajectory_id")["t_declare"].first(),
                                  expected["t_declare"].sort_index())
    assert check_online_equals_offline(load_saved_run(realistic["dir"], "svm", 1), logs, declarations) > 0


def bad(monkeypatch, capsys, tmp_path: Path, name: str, *overrides: str) -> str:
    """Run detect expecting one error line and exit 2, with nothing written; the message."""
    out = tmp_path / name
    status, _, err = run_main(monkeypatch, capsys, tmp_path, "+experiment=detect", *overrides,
                              f"hydra.run.dir={out}")
    assert status == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert not any((out / f).exists() for f in ("declarations.parquet", "predictions.parquet", "results.json"))
    return lines[0]


def test_bad_inputs_are_one_line_exit_2_and_nothing_written(realistic, small_run, monkeypatch, capsys,
                                                            tmp_path) -> None:
    trajectories, samples = realistic["trajectories"], realistic["samples"]
    ids = trajectories["trajectory_id"].to_numpy()[:4]
    logs = write_logs(tmp_path / "logs", samples, trajectories, ids, sensing="realistic")
    model = f"detect.model={realistic['dir']}"
    assert "detect.logs=PATH" in bad(monkeypatch, capsys, tmp_path, "a", model)
    assert "not an experiment run directory" in bad(monkeypatch, capsys, tmp_path, "b", f"detect.logs={logs}",
                                                    f"detect.model={logs}")
    fake = tmp_path / "fake_run"
    (fake / ".hydra").mkdir(parents=True)
    (fake / ".hydra" / "config.yaml").write_text("job: dataset\n")
    (fake / "results.json").write_text(json.dumps({"detectors": {}}))
    assert "+experiment=dataset, which trains no detector" in bad(monkeypatch, capsys, tmp_path, "c",
                                                                  f"detect.logs={logs}", f"detect.model={fake}")
    trained = "it trained ['capture_point', 'cop_edge', 'edge_time', 'svm', 'threshold', 'ward']"
    assert trained in bad(monkeypatch, capsys, tmp_path, "d", f"detect.logs={logs}",
                                                           model, "detect.detector=multiclass-svm")
    assert "the run's folds are [1, 2]" in bad(monkeypatch, capsys, tmp_path, "e", f"detect.logs={logs}", model,
                                               "detect.fold=3")
    carded = tmp_path / "carded"
    shutil.copytree(realistic["dir"], carded)
    card = carded / "models" / "svm_fold1.card.json"
    card.write_text(card.read_text()[:100])
    message = bad(monkeypatch, capsys, tmp_path, "truncated_card", f"detect.logs={logs}", f"detect.model={carded}")
    assert f"the model card {card} cannot be read" in message
    message = bad(monkeypatch, capsys, tmp_path, "f", f"detect.logs={logs}", model, "detect.robot=talos")
    assert "trained a model for robot biped4, but the logs are of robot talos (detect.robot)" in message
    robot_logs = tmp_path / "talos"
    robot_logs.mkdir()
    samples_to_logs(samples[samples["trajectory_id"] == ids[0]], "realistic", robot="talos").to_parquet(
        robot_logs / "log.parquet")
    assert "the logs are of robot talos (the logs' robot column)" in bad(monkeypatch, capsys, tmp_path, "g",
                                                                        f"detect.logs={robot_logs}", model)
    true_logs = write_logs(tmp_path / "true", samples, trajectories, ids, sensing="ideal")
    message = bad(monkeypatch, capsys, tmp_path, "h", f"detect.logs={true_logs}", model)
    assert "which this model needs (trained with sensors=realistic" in message and "'meas_ankle'" in message
    assert "use a model trained with sensors=ideal" in message
    message = bad(monkeypatch, capsys, tmp_path, "i", f"detect.logs={logs}", f"detect.model={small_run['dir']}")
    assert "trained with sensors=ideal" in message and "'v_foot_x'" in message
    short = tmp_path / "short"
    short.mkdir()
    log = samples_to_logs(samples[samples["trajectory_id"] == ids[0]], "realistic")
    log[log["t"] < 2.2].to_parquet(short / "log.parquet")
    message = bad(monkeypatch, capsys, tmp_path, "j", f"detect.logs={short}", model)
    assert f"trajectory {ids[0]} has 7 samples" in message and "fewer than one window (n_window=10" in message
    broken = log.copy()
    broken.loc[broken.index[50], "meas_imu_pitch"] = np.nan
    broken.to_csv(short / "log.csv", index=False)
    (short / "log.parquet").unlink()
    message = bad(monkeypatch, capsys, tmp_path, "k", f"detect.logs={short / 'log.csv'}", model)
    assert f"log log.csv, trajectory {ids[0]}, row 50: column meas_imu_pitch is nan" in message


def test_a_multiclass_composite_on_its_own_test_samples_gives_its_predictions(realistic, compose_config,
                                                                              tmp_path) -> None:
    """``+experiment=multiclass`` on the realistic run's data set; detect.detector=multiclass-svm loads the three
    models and their features, and declares as the run did."""
    base = realistic["base"]
    result = run_app(base, "+experiment=multiclass", *REALISTIC[1:], "detectors=[svm]",
                     f"dataset.root={realistic['datasets']}", f"hydra.run.dir={base / 'multiclass'}")
    assert result.returncode == 0, result.stderr[-3000:]
    predictions = pd.read_parquet(base / "multiclass" / "predictions.parquet")
    run = predictions[(predictions["detector"] == "multiclass-svm") & (predictions["fold"] == 2)]
    logs = write_logs(tmp_path / "logs", realistic["samples"], realistic["trajectories"], run["trajectory_id"],
                      sensing="realistic")
    results = detect(compose_config, base / "multiclass", logs, tmp_path / "out", "detect.detector=multiclass-svm",
                     "detect.fold=2")
    ours = pd.read_parquet(tmp_path / "out" / "predictions.parquet").set_index("trajectory_id")
    run = run.set_index("trajectory_id")
    np.testing.assert_array_equal(ours.loc[run.index, "t_declare"], run["t_declare"])
    assert results["trained_by"] == "multiclass" and results["metrics"]["n_tp"] > 0
    assert set(results["features"]) >= set(strict_json(base / "multiclass" / "results.json")["multiclass"]["features"]
                                           ["2"]["identifier"])
    # online: the FallDetector block streaming the composite's chain (a MulticlassOnlineDetector) declares alike
    saved = load_saved_run(base / "multiclass", "multiclass-svm", 2)
    assert saved.card is None  # +experiment=multiclass writes no card for a composite: read from its results
    robot = saved.load_robot()
    read = read_logs(logs)
    resampled, _ = model_samples(read.samples, check_logs(read, "realistic", saved.period), sensing="realistic",
                                 period=saved.period, cutoff=saved.velocity_cutoff, robot=robot)
    declarations = pd.read_parquet(tmp_path / "out" / "declarations.parquet")
    for row in run.itertuples():
        block = chain_block(saved.chain, t_start=saved.chain.start_time(row.fault_type, row.onset))
        ctx = block.create_context()
        for sample in resampled[resampled["trajectory_id"] == row.Index].itertuples(index=False):
            ctx.time = sample.t
            ctx.fix_input("measurements", [getattr(sample, c) for c in MEASURED_COLUMNS])
            block.periodic_events[0].callback(ctx)
        offline = declarations[declarations["trajectory_id"] == row.Index]
        np.testing.assert_allclose(ctx.discrete.table()["decision"], offline["decision"], rtol=1e-9, atol=1e-9)
        assert ctx.discrete.t_declare == row.t_declare or (math.isnan(ctx.discrete.t_declare)
                                                           and math.isnan(row.t_declare))


def test_the_logs_job_writes_a_data_set_as_logs_detect_reads(realistic, monkeypatch, capsys, tmp_path) -> None:
    """``+experiment=logs``: one CSV table without rates and its outcomes, which detect reads and scores as the
    per-trajectory Parquet logs of the same data."""
    status, out, err = run_main(monkeypatch, capsys, tmp_path, "+experiment=logs", *REALISTIC[1:],
                                f"dataset.root={realistic['datasets']}", "logs.format=csv",
                                "logs.per_trajectory=false", "logs.drop_rates=true", f"hydra.run.dir={tmp_path / 'x'}")
    assert status == 0, err
    folder = tmp_path / "x" / "logs"
    assert sorted(p.name for p in folder.iterdir()) == ["logs.csv", "outcomes.csv"]
    logs = read_logs(folder)
    assert logs.robot == "biped4" and len(logs.trajectory_ids) == len(realistic["trajectories"])
    assert not set(LOG_OPTIONAL_MEASURED_COLUMNS) & set(logs.samples.columns)
    assert f"logs: {folder.resolve()}" in out
    status, out, err = run_main(monkeypatch, capsys, tmp_path, "+experiment=detect", f"detect.logs={folder}",
                                f"detect.model={realistic['dir']}", f"hydra.run.dir={tmp_path / 'y'}")
    assert status == 0, err
    predictions = pd.read_parquet(tmp_path / "y" / "predictions.parquet")
    run = pd.read_parquet(realistic["dir"] / "predictions.parquet")
    run = run[(run["detector"] == "svm") & (run["fold"] == 1)].set_index("trajectory_id")
    np.testing.assert_array_equal(predictions.set_index("trajectory_id").loc[run.index, "t_declare"], run["t_declare"])


def test_without_outcomes_only_declarations(realistic, compose_config, tmp_path) -> None:
    """A single log table and no outcomes: declarations for every trajectory from the transient cut, no scores."""
    ids = realistic["trajectories"]["trajectory_id"].to_numpy()[:6]
    log = samples_to_logs(realistic["samples"][realistic["samples"]["trajectory_id"].isin(ids)], "realistic")
    log.to_parquet(tmp_path / "log.parquet", index=False)
    results = detect(compose_config, realistic["dir"], tmp_path / "log.parquet", tmp_path / "out", "detect.fold=2")
    declarations = pd.read_parquet(tmp_path / "out" / "declarations.parquet")
    assert sorted(declarations["trajectory_id"].unique()) == sorted(ids)
    assert declarations.groupby("trajectory_id")["t"].min().eq(2.01).all()  # the first instant k T >= 2 s
    assert "metrics" not in results and not results["from_onset"] and results["n_declared"] >= 1
    assert not (tmp_path / "out" / "predictions.parquet").exists()
    saved = strict_json(tmp_path / "out" / "results.json")
    assert saved["n_trajectories"] == 6 and saved["fold"] == 2 and set(saved["timings"]) >= {"read", "total"}


@pytest.mark.parametrize("damage", ["truncated", "random bytes"])
@pytest.mark.parametrize("job", ["detect", "animate"])
def test_a_damaged_model_file_is_one_line_naming_it(small_run, monkeypatch, capsys, tmp_path, damage, job) -> None:
    """A truncated or random-bytes ``.skops`` file: one line naming the file, exit 2, in detect and in animate."""
    run = tmp_path / "run"
    shutil.copytree(small_run["dir"], run)
    model = run / "models" / "svm_fold1.skops"
    data = model.read_bytes()
    model.write_bytes(data[: len(data) // 2] if damage == "truncated" else np.random.default_rng(1).bytes(len(data)))
    inputs = ("detect.logs=anything", f"detect.model={run}") if job == "detect" else (f"animate.model={run}",)
    status, _, err = run_main(monkeypatch, capsys, tmp_path, f"+experiment={job}", *inputs,
                              f"hydra.run.dir={tmp_path / 'out'}")
    assert status == 2
    [line] = err.strip().splitlines()
    assert line.startswith(f"error: {job}.model={run}: cannot read the model svm_fold1.skops (truncated or not a "
                           "skops file: ") and line.endswith("); retrain or restore it"), line
