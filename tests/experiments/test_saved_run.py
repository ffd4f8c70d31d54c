"""The one loader of a saved run (``load_saved_run``): a run with model cards and the same run without them (as
older runs are) give the same chain and the same declarations; every missing, truncated or malformed file, and a
model whose width is not its recorded inputs', is one ConfigError naming what is wrong.

On the session's ``small_run`` (conftest: ``+experiment=abrupt``, 2 folds, ideal sensing), copied before any file
is broken.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from falldet.data.store import read_dataset
from falldet.errors import ConfigError
from falldet.experiments.runs.model_card import card_path, read_card
from falldet.experiments.runs.saved_run import load_saved_run


def copy_run(small_run, target: Path, *, cards: bool = True) -> Path:
    """The small run's directory copied (without its model cards: a run from before cards)."""
    ignore = None if cards else shutil.ignore_patterns("*.card.json")
    shutil.copytree(small_run["dir"], target, ignore=ignore)
    return target


def chain_settings(saved) -> dict:
    c = saved.chain
    return {"names": c.names, "n_window": c.n_window, "n_monitor": c.n_monitor, "period": c.period,
            "t_transient": c.t_transient, "incipient_from_onset": c.incipient_from_onset, "sensing": c.inputs.sensing,
            "raw": c.inputs.raw, "scale": c.inputs.scale, "robot_names": saved.robot_names, "job": saved.job,
            "cutoff": saved.velocity_cutoff, "sensor_period": saved.sensor_period, "fold_result": saved.fold_result}


@pytest.mark.parametrize("detector", ["svm", "ward", "threshold"])
def test_a_run_with_cards_and_without_give_the_same_chain_and_declarations(small_run, tmp_path, detector) -> None:
    old = copy_run(small_run, tmp_path / "old", cards=False)
    carded, uncarded = load_saved_run(small_run["dir"], detector, 2), load_saved_run(old, detector, 2)
    assert carded.card is not None and uncarded.card is None
    assert carded.card.training_lead_time == small_run["results"]["detectors"][detector]["folds"][1][
        "training_lead_time"]
    assert chain_settings(carded) == chain_settings(uncarded)
    trajectories, samples = read_dataset(Path(small_run["results"]["dataset"]))
    samples = samples[samples["trajectory_id"].isin(trajectories["trajectory_id"].to_numpy()[::4])]
    tables = []
    for saved in (carded, uncarded):
        chain = saved.chain
        starts = pd.Series(chain.start_time(), index=samples["trajectory_id"].unique())
        tables.append(chain.declarations(chain.fed_samples(chain.inputs.table(samples), starts)))
    pd.testing.assert_frame_equal(*tables)
    assert np.isfinite(tables[0]["t_declare"]).any()


def broken(small_run, tmp_path: Path, name: str, edit) -> Path:
    """A copy of the run with one file edited by ``edit(run_dir)``."""
    run_dir = copy_run(small_run, tmp_path / name)
    edit(run_dir)
    return run_dir


def edit_json(path: Path, change) -> None:
    data = json.loads(path.read_text())
    change(data)
    path.write_text(json.dumps(data))


def truncate(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


CARD = Path("models") / "svm_fold1.card.json"
BROKEN = {
    "truncated card": (lambda d: truncate(d / CARD), r"the model card .*svm_fold1.card.json cannot be read"),
    "mistyped card": (lambda d: edit_json(d / CARD, lambda c: c.update(n_window="ten")),
                      r"svm_fold1.card.json: field 'n_window' is missing or not of type int \(got 'ten'\)"),
    "card without robot": (lambda d: edit_json(d / CARD, lambda c: c.pop("robot")),
                           r"field 'robot' is missing or not of type dict"),
    "card of another format": (lambda d: edit_json(d / CARD, lambda c: c.update(model_card=7)),
                               r"is of format 7, not 1"),
    "card of another fold": (lambda d: edit_json(d / CARD, lambda c: c.update(fold=2)),
                             r"the model card svm_fold1.card.json is of svm fold 2"),
    "card of another width": (lambda d: edit_json(d / CARD, lambda c: c.update(n_window=5)),
                              r"svm_fold1.skops: the model was fitted on 70 columns, not n_window \* features = "
                              r"5 \* 7"),
    "truncated model": (lambda d: truncate(d / "models" / "svm_fold1.skops"), r"cannot read the model svm_fold1.skops"),
    "random-bytes model": (lambda d: (d / "models" / "svm_fold1.skops").write_bytes(np.random.default_rng(0).bytes(
        4000)), r"cannot read the model svm_fold1.skops \(truncated or not a skops file: .*\); retrain or restore it$"),
    "truncated results": (lambda d: truncate(d / "results.json"), r"cannot read results.json: "),
    "foreign results": (lambda d: (d / "results.json").write_text("[1, 2]"),
                        r"results.json is a list, not a mapping \(not a training run's results\)$"),
    "scalar results": (lambda d: (d / "results.json").write_text("3"), r"results.json is a number, not a mapping"),
    "results without detectors": (lambda d: (d / "results.json").write_text('{"detectors": [1]}'),
                                  r"results.json has no mapping 'detectors'"),
    "scalar config": (lambda d: (d / ".hydra" / "config.yaml").write_text("3\n"),
                      r"\.hydra/config.yaml is a number, not a mapping of the run's settings$"),
    "list config": (lambda d: (d / ".hydra" / "config.yaml").write_text("- a\n- b\n"),
                    r"\.hydra/config.yaml is a list, not a mapping of the run's settings$"),
    "truncated config": (lambda d: (d / ".hydra" / "config.yaml").write_text("job: [abrupt\n"),
                         r"cannot read \.hydra/config.yaml: [^\n]*$"),
    "malformed entry": (lambda d: edit_json(d / "results.json", lambda r: r["detectors"]["svm"].pop("folds")),
                        r"results.json's entry of svm is malformed"),
    "no config": (lambda d: (d / ".hydra" / "config.yaml").unlink(), r"not an experiment run directory"),
    "old run lacking a setting": (
        lambda d: (card_path(d / "models" / "svm_fold1.skops").unlink(),
                   edit_json(d / "results.json", lambda r: r["detectors"]["svm"]["config"].pop("n_window"))),
        r"results.json or .hydra/config.yaml lacks a setting of the model \(KeyError\('n_window'\)\)"),
    "old run of another width": (
        lambda d: (card_path(d / "models" / "svm_fold1.skops").unlink(),
                   edit_json(d / "results.json", lambda r: r["detectors"]["svm"]["config"].update(
                       features=["p_com_x", "v_com_x"]))),
        r"svm_fold1.skops: the model was fitted on 70 columns, not n_window \* features = 10 \* 2"),
}

#: The cases that break the whole run, not one model.
RUN_WIDE = {"truncated results", "foreign results", "no config", "scalar results", "results without detectors",
            "scalar config", "list config", "truncated config"}


@pytest.mark.parametrize("case", list(BROKEN))
def test_a_broken_run_directory_is_one_clear_error(small_run, tmp_path, case) -> None:
    edit, message = BROKEN[case]
    run_dir = broken(small_run, tmp_path, case.replace(" ", "_"), edit)
    with pytest.raises(ConfigError, match=message) as raised:
        load_saved_run(run_dir, "svm", 1)
    assert raised.value.__cause__ is None or isinstance(raised.value.__cause__, ConfigError)
    assert "\n" not in str(raised.value)  # one line (YAML's and JSON's messages span several)
    if case not in RUN_WIDE:
        assert load_saved_run(run_dir, "ward", 1).card is not None  # the run's other models still load


def test_the_card_reads_back_what_was_written(small_run) -> None:
    card = read_card(small_run["dir"] / CARD)
    saved = load_saved_run(small_run["dir"], "svm", 1)
    assert card.chain(saved.model).names == saved.feature_names and card.to_dict() == json.loads(
        (small_run["dir"] / CARD).read_text())
