"""The notebooks run top to bottom (their code cells executed in order, headless)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import matplotlib
import pytest

NOTEBOOKS = Path(__file__).resolve().parents[2] / "notebooks"


def run_notebook(path: Path) -> dict:
    matplotlib.use("Agg")
    namespace: dict = {}
    cwd = os.getcwd()
    os.chdir(path.parent)
    try:
        for cell in json.loads(path.read_text())["cells"]:
            if cell["cell_type"] == "code":
                exec(compile("".join(cell["source"]), f"{path.name}", "exec"), namespace)  # noqa: S102
    finally:
        os.chdir(cwd)
    return namespace


def test_simulate_notebook() -> None:
    ns = run_notebook(NOTEBOOKS / "01_simulate_a_push.ipynb")
    outcomes = {m: (t.fell, t.heel_lift or t.toe_lift) for m, t in ns["results"].items()}
    assert outcomes == {300.0: (False, False), 500.0: (False, True), 650.0: (True, True)}
    assert ns["rec"].t_fall == ns["fall"].t_fall and "<iframe srcdoc=" in ns["notebook_iframe"](ns["html"])


@pytest.mark.slow
def test_dataset_and_features_notebook() -> None:
    ns = run_notebook(NOTEBOOKS / "02_dataset_and_features.ipynb")
    assert len(ns["trajectories"]) == 40 and (ns["falling"].lead_time >= 0).all()
    assert set(ns["relevance"].feature) == set(ns["FEATURES_MAIN"])


@pytest.mark.slow
def test_train_evaluate_animate_notebook() -> None:
    ns = run_notebook(NOTEBOOKS / "03_train_evaluate_animate.ipynb")
    assert {r.summary.n_folds for r in ns["results"].values()} == {2}
    rec = ns["rec"]
    assert rec.t_declare < rec.t_fall  # the animated fall was detected online before it happened


def test_notebook_outputs_are_stripped() -> None:
    for path in sorted(NOTEBOOKS.glob("*.ipynb")):
        for cell in json.loads(path.read_text())["cells"]:
            if cell["cell_type"] == "code":
                assert cell["outputs"] == [] and cell["execution_count"] is None, path.name
