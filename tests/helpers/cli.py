"""The CLI as a user runs it (a subprocess in a working directory) and the checks on what it writes."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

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
