"""The model-based rules in the experiments: results.json's baselines block against predictions.parquet, the rules
in the multi-class and trade-off runs, bad settings as one line and exit 2."""

from __future__ import annotations

import pandas as pd
import pytest
from helpers.cli import SMALL, run_main, strict_json
from omegaconf import OmegaConf

from falldet.errors import ConfigError
from falldet.experiments.app.registry import MODEL_BASED
from falldet.experiments.runs.saved_run import load_saved_run
from falldet.experiments.runs.transfer import check_transfer

RULES = "detectors=[threshold,capture_point,edge_time,cop_edge]"  # the session's rules_run (tests/conftest.py)


def fold_rates(predictions: pd.DataFrame) -> pd.DataFrame:
    """Per detector and fold, FPR, FNR and the mean lead from the outcomes (the definitions of results.md)."""
    rows = []
    for (detector, fold), p in predictions.groupby(["detector", "fold"]):
        falls = p[p["fell"].astype(bool)]
        safe = p[~p["fell"].astype(bool)]
        tp = falls[falls["outcome"] == "TP"]
        rows.append({"detector": detector, "fold": fold, "fpr": (safe["outcome"] == "FP").mean(),
                     "fnr": 1 - len(tp) / len(falls), "lead": (tp["t_fall"] - tp["t_declare"]).mean()})
    return pd.DataFrame(rows)


def test_baselines_block_is_the_predictions_and_the_saved_rules(rules_run) -> None:
    results, run_dir = rules_run["results"], rules_run["dir"]
    block = results["baselines"]
    assert set(block["rules"]) == set(MODEL_BASED)
    rates = fold_rates(pd.read_parquet(run_dir / "predictions.parquet"))
    oracle = results["oracle"]["mean_lead_time"]
    for name, entry in block["rules"].items():
        mine = rates[rates["detector"] == name]
        assert entry["fpr"] == pytest.approx(mine["fpr"].mean(), abs=1e-12)
        assert entry["fnr"] == pytest.approx(mine["fnr"].mean(), abs=1e-12)
        assert entry["mean_lead_time"] == pytest.approx(mine["lead"].mean(), abs=1e-12, nan_ok=True)
        assert entry["lead_fraction"] == pytest.approx(entry["mean_lead_time"] / oracle, nan_ok=True)
        for fold, number in enumerate(entry["numbers"], start=1):
            saved = load_saved_run(run_dir, name, fold)
            assert getattr(saved.chain.model, saved.chain.model.parameter) == number >= 0
            assert saved.chain.names == (saved.chain.model.feature,)
    best = block["best"]
    errors = {n: e["fpr"] + e["fnr"] for n, e in block["rules"].items()}
    assert errors[best] == min(errors.values())
    assert f"best model-based rule: {best}" in rules_run["stdout"]
    text = (run_dir / "results.md").read_text()
    assert "## Model-based baselines" in text and all(f"| {name} |" in text for name in MODEL_BASED)
    search = pd.read_csv(run_dir / "tlt_search.csv")
    chosen = search[(search["detector"] == "capture_point") & (search["fold"] == 1)]
    assert chosen["number"].min() == 0.0  # the candidates start at the support's edge


def test_multiclass_runs_the_rules_as_binary_detectors_on_the_same_folds(rules_run, workdir, shared_datasets,
                                                                        monkeypatch, capsys, tmp_path) -> None:
    status, out, err = run_main(monkeypatch, capsys, tmp_path, "+experiment=multiclass",
                                "detectors=[threshold,capture_point]", *SMALL, f"dataset.root={shared_datasets}",
                                f"hydra.run.dir={tmp_path / 'run'}")
    assert status == 0, err
    multi = strict_json(tmp_path / "run" / "results.json")
    assert "multiclass-capture_point" not in multi["detectors"]
    for name in ("threshold", "capture_point"):
        assert multi["detectors"][name]["folds"] == rules_run["results"]["detectors"][name]["folds"]


@pytest.mark.parametrize("override,message", [
    ("capture_point.margin=-0.1", "capture_point.margin: The 'margin' parameter of CapturePointDetector must be a "
                                  "float in the range [0.0, inf) or None. Got -0.1 instead."),
    ("cop_edge.dwell=0", "cop_edge.dwell: The 'dwell' parameter of CopEdgeDetector must be an int in the range "
                         "[1, inf). Got 0 instead."),
    ("cop_edge.dwell=11", "cop_edge.dwell: 11 samples at the edge do not fit in a window of features.n_window=10"),
    ("edge_time.bound=-1", "edge_time.bound: The 'bound' parameter of EdgeTimeDetector must be a float"),
])
def test_bad_rule_settings_are_one_line_and_exit_2(override, message, monkeypatch, capsys, tmp_path) -> None:
    status, out, err = run_main(monkeypatch, capsys, tmp_path, "+experiment=both", RULES, override,
                                f"dataset.root={tmp_path / 'datasets'}")
    assert status == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0]
    assert "Traceback" not in err and not (tmp_path / "datasets").exists()


def test_a_fixed_number_is_used_as_given(rules_run, shared_datasets, monkeypatch, capsys, tmp_path) -> None:
    status, _, err = run_main(monkeypatch, capsys, tmp_path, "+experiment=both", "detectors=[capture_point]",
                              "capture_point.margin=0.25", *SMALL, f"dataset.root={shared_datasets}",
                              f"hydra.run.dir={tmp_path / 'run'}")
    assert status == 0, err
    block = strict_json(tmp_path / "run" / "results.json")["baselines"]["rules"]["capture_point"]
    assert block["numbers"] == [0.25, 0.25]
    tuned = rules_run["results"]["baselines"]["rules"]["capture_point"]
    assert block["mean_lead_time"] <= tuned["mean_lead_time"]  # a wider margin declares later


def test_a_pooled_transfer_needs_the_dimensionless_scaling(compose_config) -> None:
    cfg = OmegaConf.to_object(compose_config("+experiment=transfer", "transfer.mode=hold_out",
                                             "transfer.train_robots=[biped4,talos,g1]",
                                             "transfer.test_robots=[biped4,talos,g1]"))
    with pytest.raises(ConfigError, match=r"transfer.mode=hold_out pools robots of other sizes: it runs with "
                                          r"transfer.scalings=\[dimensionless\] only"):
        check_transfer(cfg)
