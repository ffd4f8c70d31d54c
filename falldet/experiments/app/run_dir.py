"""A run never writes into what it reads: the run directory checked against the job's inputs (a saved run, logs,
a data set directory), from the command line before Hydra writes ``.hydra/`` and from the composed config
before the job runs. Returns the one-line reason; the CLI (:mod:`falldet.run`) prints it.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

#: Per job, the settings naming what it reads besides the data set (``dataset.root``).
RUN_INPUTS: dict[str, tuple[str, ...]] = {
    "detect": ("detect.model", "detect.logs", "detect.outcomes"),
    "animate": ("animate.model",),
}


def _within(path: Path, parent: Path) -> bool:
    """Whether ``path`` is ``parent`` or inside it."""
    return path == parent or parent in path.parents


def dataset_dirs(root: str) -> list[Path]:
    """The data set directories of the cache ``root`` (each ``root/<key>`` with chunks or a config)."""
    base = Path(root).resolve()
    if not base.is_dir():
        return []
    return [d for d in base.iterdir() if d.is_dir() and ((d / "chunks").is_dir() or (d / "config.yaml").is_file())]


def read_input(run_key: str, run_dir: str, inputs: Mapping[str, str], root: str | None,
               holds: bool = False) -> str | None:
    """The message refusing ``run_dir`` if it is, or is inside, an input (``inputs``: setting -> path; the data
    set directories of ``root``); ``holds``: also if an input is inside it (a sweep's directory). None if clear."""
    where = Path(run_dir).resolve()
    named = [(key, value, Path(value).resolve()) for key, value in inputs.items() if value]
    named += [("dataset.root", f"{root}/{d.name}", d) for d in dataset_dirs(root)] if root else []
    for key, value, path in named:
        if _within(where, path) or (holds and _within(path, where)):
            relation = "is" if where == path else ("holds" if _within(path, where) else "is inside")
            return (f"{run_key}={run_dir} {relation} {key}={value}, which the job reads: a run never writes into its "
                    f"inputs; choose another {run_key}")
    return None


def argv_settings(argv: Sequence[str]) -> dict[str, str]:
    """``key=value`` overrides of a command line (``+`` and ``++`` dropped, quotes stripped)."""
    settings = {}
    for arg in argv:
        key, sep, value = arg.lstrip("+").partition("=")
        if sep and not arg.startswith("-"):
            settings[key] = value.strip("'\"")
    return settings


def argv_run_dir_problem(argv: Sequence[str]) -> str | None:
    """Why the run directory a command line names may not be used (None if it may): checked before Hydra writes
    ``.hydra/`` into it."""
    settings = argv_settings(argv)
    job = settings.get("experiment", "")
    multirun = any(a in ("-m", "--multirun") for a in argv)
    run_key = "hydra.sweep.dir" if multirun else "hydra.run.dir"
    default = Path("outputs", *(["multirun"] if multirun else []), job, time.strftime("%Y-%m-%d_%H-%M-%S"))
    run_dir = settings.get(run_key, str(default))
    if "${" in run_dir or "," in run_dir:  # an interpolation or a sweep: checked once composed
        return None
    inputs = {key: settings.get(key, "") for key in RUN_INPUTS.get(job, ())}
    return read_input(run_key, run_dir, inputs, settings.get("dataset.root", "outputs/datasets"), holds=multirun)


def run_dir_problem(cfg: DictConfig, run_dir: Path) -> str | None:
    """Why a composed job may not write into ``run_dir``, one of its inputs or inside one (None if it may)."""
    inputs = {key: str(OmegaConf.select(cfg, key) or "") for key in RUN_INPUTS.get(str(cfg.job), ())}
    return read_input("hydra.run.dir", str(run_dir), inputs, str(OmegaConf.select(cfg, "dataset.root") or ""))
