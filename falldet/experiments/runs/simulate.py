"""``+experiment=simulate`` (one trajectory as a one-trajectory data set) and ``+experiment=dataset`` (the data set,
generated when missing or found in the cache)."""

from __future__ import annotations

from pathlib import Path

from falldet.data.generate import generate_dataset, simulate_to_dataset
from falldet.experiments.app.config import RunConfig


def run_simulate(cfg: RunConfig, run_dir: Path, config_yaml: str) -> None:
    """One trajectory, written as a one-trajectory data set into the run directory; prints its summary line."""
    print(simulate_to_dataset(cfg.scenario(), run_dir / "dataset", config_yaml))


def run_dataset(cfg: RunConfig, run_dir: Path, config_yaml: str) -> None:
    """Generate (or find cached) the data set and print its report."""
    directory = generate_dataset(cfg.scenario(), cfg.dataset, config_yaml, variability=cfg.variability)
    print((directory / "report.txt").read_text(), end="")
    print(f"dataset: {directory.resolve()}")
