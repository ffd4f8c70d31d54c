"""Hydra entry point: ``python -m falldet.run +experiment=NAME [overrides]``.

A :class:`~falldet.errors.FalldetError` (bad input) becomes one line on stderr and exit
status 2, as does an override whose value its setting cannot take (``dataset.direction=sideways``); any other
exception is a bug and keeps its traceback. Ctrl-C is one line and exit status 130.
A run directory that is, or is inside, one of the job's inputs (a saved run, logs, a data set) is refused
before Hydra writes anything into it: from the command line's overrides before Hydra starts, and again
from the composed config before the job runs.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import hydra
import yaml
from hydra.core.hydra_config import HydraConfig
from hydra.errors import CompactHydraException
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException, ValidationError

from falldet import CONF_DIR
from falldet.errors import FalldetError
from falldet.experiments.app.config import RunConfig, register_configs
from falldet.experiments.app.jobs import JOBS, run_job
from falldet.experiments.app.run_dir import argv_run_dir_problem, run_dir_problem

register_configs()

#: What Ctrl-C prints (exit status 130).
INTERRUPTED = ("interrupted: nothing finished is lost; run the same command again to resume "
               "(a data set resumes from its finished chunks)")


def fail(message: str) -> None:
    """One line on stderr, exit status 2."""
    print(f"error: {message}", file=sys.stderr)
    sys.exit(2)


def non_finite_settings(node: Any, key: str = "") -> Iterator[tuple[str, float]]:
    """Every float setting below ``node`` (a plain container of the composed config) that is NaN or infinite.

    Range checks such as ``x >= 0`` are false for NaN but true for +inf, and a NaN magnitude or time would
    otherwise simulate silently, so no float setting may be either; ``None`` (an unset optional) is fine.
    """
    if isinstance(node, dict):
        for name, value in node.items():
            yield from non_finite_settings(value, f"{key}.{name}" if key else str(name))
    elif isinstance(node, list):
        for index, value in enumerate(node):
            yield from non_finite_settings(value, f"{key}[{index}]")
    elif isinstance(node, float) and not math.isfinite(node):
        yield key, node


def check_argv_run_dir(argv: Sequence[str]) -> None:
    """Refuse, before Hydra writes ``.hydra/`` into it, a run directory the command line puts in an input."""
    message = argv_run_dir_problem(argv)
    if message:
        fail(message)


def check_run_dir(cfg: DictConfig, run_dir: Path) -> None:
    """Refuse a composed job whose run directory is, or is inside, one of its inputs."""
    message = run_dir_problem(cfg, run_dir)
    if message:
        fail(message)


@hydra.main(version_base=None, config_path=str(CONF_DIR), config_name="config")
def hydra_main(cfg: DictConfig) -> None:
    """Compose, check and run the job (Hydra has made the run directory)."""
    if cfg.job == "none":
        fail(f"choose an experiment: +experiment=NAME with NAME one of {sorted(JOBS)}")
    if cfg.job not in JOBS:
        fail(f"unknown job '{cfg.job}'; known: {sorted(JOBS)}")
    for key, value in non_finite_settings(OmegaConf.to_container(cfg, resolve=True)):
        fail(f"{key} must be a finite number, got {value}")
    run_dir = Path(HydraConfig.get().runtime.output_dir)
    check_run_dir(cfg, run_dir)
    try:
        run_config: RunConfig = OmegaConf.to_object(cfg)
        run_job(run_config, run_dir, OmegaConf.to_yaml(cfg))
    except FalldetError as exc:
        fail(str(exc))


def yaml_error(exc: BaseException | None) -> yaml.YAMLError | None:
    """The YAML error behind ``exc`` (itself, or its cause or context), if any."""
    while exc is not None and not isinstance(exc, yaml.YAMLError):
        exc = exc.__cause__ or exc.__context__
    return exc


def override_value_error(exc: CompactHydraException) -> str | None:
    """One line for an override whose value its setting cannot take (a choice outside an enum, a word for a
    number): ``dataset.direction=sideways: Invalid value 'sideways', expected one of [...]``; None otherwise."""
    text = str(exc)
    cause = exc.__cause__
    if not text.startswith("Error merging override ") or not isinstance(cause, ValidationError):
        return None
    override = text[len("Error merging override "):].splitlines()[0]
    return f"{override}: {str(cause).splitlines()[0]}"


def report_hydra_error(exc: CompactHydraException) -> None:
    """Hydra's own compact report of a composition error (as it prints it), exit status 1."""
    print(exc, file=sys.stderr)
    if isinstance(exc.__cause__, OmegaConfBaseException):
        print(exc.__cause__, file=sys.stderr)
    print("\nSet the environment variable HYDRA_FULL_ERROR=1 for a complete stack trace.", file=sys.stderr)
    sys.exit(1)


def main() -> None:
    """The CLI: the run directory checked against the inputs, then Hydra; Ctrl-C is one line and exit 130, a config
    file that is not valid YAML one line and exit 2 (Hydra raises to here, so YAML's own lines are not printed)."""
    full_error = os.environ.get("HYDRA_FULL_ERROR")
    os.environ["HYDRA_FULL_ERROR"] = "1"
    try:
        check_argv_run_dir(sys.argv[1:])
        hydra_main()
    except KeyboardInterrupt:
        print(INTERRUPTED, file=sys.stderr)
        sys.exit(130)
    except Exception as exc:
        found = yaml_error(exc)
        if found is not None:
            fail(f"a config file is not valid YAML: {' '.join(str(found).split())}")
        if isinstance(exc, CompactHydraException):
            bad_value = override_value_error(exc)
            if bad_value:
                fail(bad_value)
            if full_error != "1":
                report_hydra_error(exc)
        raise
    finally:
        if full_error is None:
            os.environ.pop("HYDRA_FULL_ERROR", None)
        else:
            os.environ["HYDRA_FULL_ERROR"] = full_error


if __name__ == "__main__":
    main()
