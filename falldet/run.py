"""Hydra entry point: ``python -m falldet.run +experiment=NAME [overrides]``."""

from __future__ import annotations

import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from falldet import CONF_DIR
from falldet.config import RunConfig, register_configs
from falldet.data.store import DatasetError
from falldet.robot import URDFError
from falldet.scenario import ConfigError

register_configs()


def run_dir() -> Path:
    """The Hydra run (or multirun job) directory."""
    return Path(HydraConfig.get().runtime.output_dir)


def job_simulate(cfg: RunConfig, config_yaml: str) -> None:
    from falldet.data.simulate_one import simulate_to_dataset

    print(simulate_to_dataset(cfg.scenario(), run_dir() / "dataset", config_yaml))


def job_dataset(cfg: RunConfig, config_yaml: str) -> None:
    from falldet.data.generate import generate_dataset

    directory = generate_dataset(cfg.scenario(), cfg.dataset, config_yaml)
    print((directory / "report.txt").read_text(), end="")
    print(f"dataset: {directory.resolve()}")


def job_calibrate(cfg: RunConfig, config_yaml: str) -> None:
    from falldet.data.calibrate import PAPER_RANGES, calibrate, calibration_yaml
    from falldet.data.store import write_text_atomic

    proposal, measured = calibrate(cfg.scenario(), cfg.dataset, n_jobs=cfg.dataset.n_jobs)
    text = calibration_yaml(proposal, measured)
    write_text_atomic(text, run_dir() / "calibrated.yaml")
    target = CONF_DIR / "dataset" / "calibrated.yaml"
    write_text_atomic(text, target)
    print(f"{'range (N)':<12} {'ours':>16} {'paper':>10}")
    for kind in ("abrupt", "incipient"):
        low, high = getattr(proposal, kind).magnitude
        print(f"{kind:<12} {f'{low:.0f}-{high:.0f}':>16} {f'0-{PAPER_RANGES[kind]:.0f}':>10}")
    prepush = f"0-{proposal.prepush_magnitude[1]:.0f}"
    print(f"{'pre-push':<12} {prepush:>16} {'0-' + str(int(PAPER_RANGES['prepush'])):>10}")
    print(f"written to {target} (data set configs use it) and {run_dir() / 'calibrated.yaml'}")


def job_experiment(cfg: RunConfig, config_yaml: str) -> None:
    from falldet.experiment import run_experiment

    run_experiment(cfg, run_dir(), config_yaml)


JOBS = {"simulate": job_simulate, "dataset": job_dataset, "calibrate": job_calibrate, "abrupt": job_experiment,
        "incipient": job_experiment, "both": job_experiment}


@hydra.main(version_base=None, config_path=str(CONF_DIR), config_name="config")
def main(cfg: DictConfig) -> None:
    if cfg.job == "none":
        sys.exit(f"error: choose an experiment: +experiment=NAME with NAME one of {sorted(JOBS)}")
    if cfg.job not in JOBS:
        sys.exit(f"error: unknown job '{cfg.job}'; known: {sorted(JOBS)}")
    try:
        JOBS[cfg.job](OmegaConf.to_object(cfg), OmegaConf.to_yaml(cfg))
    except (ConfigError, URDFError, DatasetError, ValueError) as exc:
        sys.exit(f"error: {exc}")


if __name__ == "__main__":
    main()
