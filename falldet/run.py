"""Hydra entry point: ``python -m falldet.run +experiment=NAME [overrides]``.

A :class:`~falldet.errors.FalldetError` (bad input) becomes one line on stderr and exit
status 2; any other exception is a bug and keeps its traceback.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from falldet import CONF_DIR
from falldet.errors import FalldetError
from falldet.experiments.app.config import RunConfig, register_configs
from falldet.experiments.app.jobs import JOBS, run_job

register_configs()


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


@hydra.main(version_base=None, config_path=str(CONF_DIR), config_name="config")
def main(cfg: DictConfig) -> None:
    if cfg.job == "none":
        fail(f"choose an experiment: +experiment=NAME with NAME one of {sorted(JOBS)}")
    if cfg.job not in JOBS:
        fail(f"unknown job '{cfg.job}'; known: {sorted(JOBS)}")
    for key, value in non_finite_settings(OmegaConf.to_container(cfg, resolve=True)):
        fail(f"{key} must be a finite number, got {value}")
    try:
        run_config: RunConfig = OmegaConf.to_object(cfg)
        run_job(run_config, Path(HydraConfig.get().runtime.output_dir), OmegaConf.to_yaml(cfg))
    except FalldetError as exc:
        fail(str(exc))


if __name__ == "__main__":
    main()
