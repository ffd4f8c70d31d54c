"""The CLI as a user runs it (a subprocess in a working directory, or ``main`` in-process) and the checks on what
it writes."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from hydra.core.global_hydra import GlobalHydra

from falldet.run import main

#: The small experiment configuration of the session's shared run (40 + 40 trajectories, 2 folds, TLT step 0.3 s).
SMALL: tuple[str, ...] = ("dataset.n_per_fault=40", "eval.n_folds=2", "eval.tlt_step=0.3")


def run_app(cwd: Path, *args: str, timeout: float = 600) -> subprocess.CompletedProcess:
    """``python -m falldet.run ARGS`` in ``cwd``; the timeout is a hang guard, not a budget."""
    return subprocess.run([sys.executable, "-m", "falldet.run", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout)


def strict_json(path: Path) -> dict:
    """Parse JSON refusing NaN / Infinity (Python's json accepts them by default)."""
    def refuse(token: str):
        raise ValueError(f"non-standard JSON constant {token} in {path}")

    return json.loads(path.read_text(encoding="utf-8"), parse_constant=refuse)


def run_main(monkeypatch, capsys, tmp_path: Path, *overrides: str) -> tuple[int, str, str]:
    """``python -m falldet.run OVERRIDES`` in-process in ``tmp_path``: (exit status, stdout, stderr).

    ``HYDRA_FULL_ERROR=1`` lets an exception that ``main`` does not handle escape as it is
    (Hydra would otherwise print its traceback and exit 1, or re-raise it under a tracer
    such as coverage); Hydra's logging is left alone so the test session's stays intact.
    """
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("HYDRA_FULL_ERROR", "1")
    monkeypatch.setattr(sys, "argv", ["falldet.run", *overrides, "hydra/job_logging=none", "hydra/hydra_logging=none"])
    try:
        main()
        status = 0
    except SystemExit as exc:
        status = exc.code
    finally:
        GlobalHydra.instance().clear()
    out, err = capsys.readouterr()
    return status, out, err
