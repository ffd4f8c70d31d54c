"""The notebooks run top to bottom (their code cells executed in order, headless)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import matplotlib
import pytest

NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"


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


@pytest.mark.slow
def test_detectors_notebook() -> None:
    ns = run_notebook(NOTEBOOKS / "02_dataset_and_detectors.ipynb")
    assert ns["result"].summary.n_folds == 2
