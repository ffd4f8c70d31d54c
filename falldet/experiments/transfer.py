"""``+experiment=transfer``: detectors trained on one robot's data set, tested on another's.

``transfer.train_robot=A transfer.test_robot=B``: each robot's run config is composed by
Hydra's compose API from this run's own command-line overrides plus ``robot=NAME``, exactly
what ``python -m falldet.run <the same overrides> robot=NAME`` would run; so each robot gets
its controller and its calibrated push ranges from ``conf/robot/NAME.yaml`` and
``conf/dataset/NAME.yaml``, and shares every other setting (data set size, sensing, ground,
folds, bounds, detector settings). A robot without ranges of its own is refused. Each data
set is generated on first use, as for the other experiments.

For each scaling of ``transfer.scalings`` (the features as they are, and each over its
robot's scale, :mod:`falldet.learn.scaling`) and each detector, three evaluations with the
same folds, TLT search and metrics as the binary experiments (:mod:`falldet.learn.evaluation`):

- A in-domain and B in-domain: the 5-fold evaluation on each robot's own data;
- A -> B: fold k's model of A's evaluation (fitted on A's training part, its TLT searched on A's
  training + validation parts) scores B's fold-k test part, the very test sets of B's
  in-domain evaluation, so its rates and lead read beside B's, against B's oracle.

The run directory holds ``results.json`` (per robot its data, scale, oracle, onset-to-fall;
per scaling and detector the three evaluations), ``results.md`` (the tables),
``predictions.parquet`` (one row per scaling, evaluation, detector, fold and test trajectory:
:data:`~falldet.schema.PREDICTION_COLUMNS` plus ``scaling, trained_on, tested_on``),
``feature_ranges.csv`` (quantiles of each feature per robot and scaling) and ``timings.json``.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from omegaconf import OmegaConf, open_dict

from falldet import CONF_DIR
from falldet.errors import ConfigError
from falldet.experiments.artifacts import Timings, write_json
from falldet.experiments.config import FeatureScaling, RunConfig, register_configs
from falldet.experiments.pipeline import check_config, load_dataset, robot_scale, sample_features
from falldet.experiments.registry import make_detector
from falldet.experiments.transfer_report import feature_ranges, robot_summary, write_transfer_md
from falldet.learn.bounds import oracle_lead_times, oracle_summary
from falldet.learn.evaluation import Evaluation, evaluate_detector, evaluate_transfer, prepare_windows
from falldet.learn.scaling import RobotScale, dimensionless
from falldet.learn.splits import FoldSplit, split_folds
from falldet.learn.windows import Windows

log = logging.getLogger(__name__)

#: The packaged robot whose push ranges are the default data set's (conf/dataset/calibrated.yaml).
DEFAULT_ROBOT = "biped4"
#: Command-line keys that would set one robot's values for both: a transfer run takes them from each robot's file.
ROBOT_KEYS = ("robot", "controller")


@dataclass
class RobotData:
    """One robot of a transfer run: its composed config, data set, raw features, folds, oracle and scales."""

    name: str
    cfg: RunConfig
    dataset_dir: Path
    trajectories: pd.DataFrame = field(repr=False)
    raw: pd.DataFrame = field(repr=False)
    folds: list[FoldSplit] = field(repr=False)
    oracle: dict[str, Any] = field(repr=False)
    scale: RobotScale

    def features(self, scaling: FeatureScaling) -> pd.DataFrame:
        """The per-sample features of this robot, as they are or dimensionless."""
        return self.raw if scaling == FeatureScaling.raw else dimensionless(self.raw, self.scale)


def robot_names() -> list[str]:
    """The packaged robots (``conf/robot/NAME.yaml``)."""
    return sorted(p.stem for p in (CONF_DIR / "robot").glob("*.yaml"))


def check_transfer(cfg: RunConfig) -> None:
    """Clear errors for a transfer config that cannot run (before any data set is loaded)."""
    t, known = cfg.transfer, robot_names()
    for key in ("train_robot", "test_robot"):
        if getattr(t, key) not in known:
            raise ConfigError(f"transfer.{key} must be one of the packaged robots {known}, got {getattr(t, key)!r}")
    if t.train_robot == t.test_robot:
        raise ConfigError(f"transfer.train_robot and transfer.test_robot are both {t.train_robot!r}: nothing to "
                          "transfer (+experiment=both evaluates one robot)")
    scalings = [str(s) for s in t.scalings]
    if not scalings or len(set(scalings)) != len(scalings):
        raise ConfigError(f"transfer.scalings must be a non-empty list of distinct {[s.value for s in FeatureScaling]}"
                          f", got {scalings}")
    if cfg.features.dimensionless:
        raise ConfigError("features.dimensionless: a transfer run evaluates every scaling of transfer.scalings; "
                          "leave features.dimensionless false")


def robot_overrides(overrides: list[str], name: str) -> list[str]:
    """The run's overrides for robot ``name``: its own, then ``robot=NAME``; a robot or controller key refused."""
    for override in overrides:
        key = override.split("=", 1)[0].lstrip("+~")
        if key.split(".", 1)[0].split("@", 1)[0] in ROBOT_KEYS:
            raise ConfigError(f"{override}: a transfer run takes each robot's robot.* and controller.* from "
                              "conf/robot/NAME.yaml (transfer.train_robot, transfer.test_robot); remove it")
    return [*overrides, f"robot={name}"]


def compose_robot(name: str, overrides: list[str]) -> tuple[RunConfig, str]:
    """The run config (and its YAML) of ``python -m falldet.run OVERRIDES robot=NAME``, by Hydra's compose API
    (inside the running app, or from the packaged conf/ outside one)."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    register_configs()
    args = {"config_name": "config", "overrides": robot_overrides(overrides, name), "return_hydra_config": True}
    if GlobalHydra.instance().is_initialized():
        composed = compose(**args)
    else:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base=None):
            composed = compose(**args)
    chosen = composed.hydra.runtime.choices.get("dataset")
    if name != DEFAULT_ROBOT and chosen != name:
        raise ConfigError(f"robot {name!r} has no calibrated push ranges (conf/dataset/{name}.yaml; its data set would "
                          f"use {chosen!r}): run +experiment=calibrate robot={name} first (docs/robots.md)")
    with open_dict(composed):
        del composed["hydra"]
    cfg: RunConfig = OmegaConf.to_object(composed)
    return cfg, OmegaConf.to_yaml(composed)


def load_robot(name: str, cfg: RunConfig, config_yaml: str, timings: Timings) -> RobotData:
    """The robot's data set (loaded or generated), its raw features, folds, oracle and scales."""
    with timings.stage(f"dataset_{name}"):
        directory, trajectories, samples = load_dataset(cfg, config_yaml)
    with timings.stage(f"features_{name}"):
        raw = sample_features(cfg, samples, directory)
    e = cfg.eval
    folds = split_folds(trajectories, e.n_folds, val_fraction=e.val_fraction, seed=e.seed)
    oracle = oracle_summary(oracle_lead_times(raw, trajectories), folds)
    log.info("%s: data set %s, %d trajectories (%d fell)", name, directory, len(trajectories),
             int(trajectories["fell"].sum()))
    return RobotData(name, cfg, directory, trajectories, raw, folds, oracle, robot_scale(cfg))


def windows_of(robot: RobotData, scaling: FeatureScaling, cfg: RunConfig) -> Windows:
    """The robot's windows of the run's features, in the scaling."""
    return prepare_windows(robot.features(scaling), robot.trajectories, cfg.eval,
                           feature_names=tuple(cfg.features.names), n_window=cfg.features.n_window)


def evaluate_pair(cfg: RunConfig, train: RobotData, test: RobotData, scaling: FeatureScaling,
                  timings: Timings) -> dict[str, dict[str, Evaluation]]:
    """Per detector: ``train`` (A in-domain), ``test`` (B in-domain) and ``transfer`` (A's fold models on B)."""
    windows = {r.name: windows_of(r, scaling, cfg) for r in (train, test)}
    out: dict[str, dict[str, Evaluation]] = {}
    for name in cfg.detectors:
        with timings.stage(f"{scaling}_{name}"):
            evaluations = {
                role: evaluate_detector(name, make_detector(name, cfg), windows[robot.name], robot.trajectories,
                                        cfg.eval, folds=robot.folds)
                for role, robot in (("train", train), ("test", test))
            }
            evaluations["transfer"] = evaluate_transfer(evaluations["train"], windows[test.name],
                                                        test.trajectories, test.folds)
        s = evaluations["transfer"].summary
        log.info("%s %s %s -> %s: fpr %.3f, fnr %.3f, lead %.3f s", scaling, name, train.name, test.name, s.fpr,
                 s.fnr, s.mean_lead_time)
        out[name] = evaluations
    return out


def predictions_table(results: dict[str, dict[str, dict[str, Evaluation]]], train: str, test: str) -> pd.DataFrame:
    """Every evaluation's predictions, with ``scaling, trained_on, tested_on``."""
    robots = {"train": (train, train), "test": (test, test), "transfer": (train, test)}
    tables = [ev.predictions.assign(scaling=scaling, trained_on=robots[role][0], tested_on=robots[role][1])
              for scaling, detectors in results.items() for evaluations in detectors.values()
              for role, ev in evaluations.items()]
    return pd.concat(tables, ignore_index=True)


def threshold_rules(evaluation: Evaluation) -> list[dict[str, Any]]:
    """The threshold baseline's fitted rule per fold: which feature, its threshold on the change, the direction."""
    names = evaluation.feature_names
    return [{"fold": fold, "feature": names[m.feature_], "threshold": float(m.threshold_), "sign": int(m.sign_)}
            for fold, m in evaluation.models.items() if hasattr(m, "threshold_") and hasattr(m, "feature_")]


def evaluation_entry(evaluations: dict[str, Evaluation], oracles: dict[str, float]) -> dict[str, Any]:
    """results.json's entry of one detector and scaling: the three evaluations, each lead over its robot's oracle."""
    entry: dict[str, Any] = {}
    for role, ev in evaluations.items():
        bound = oracles[role]
        entry[role] = ev.to_dict() | {"lead_fraction": ev.summary.mean_lead_time / bound if bound > 0 else None}
        rules = threshold_rules(ev) if role != "transfer" else []
        if rules:
            entry[role]["rules"] = rules
    return entry


def run_transfer(cfg: RunConfig, run_dir: Path, config_yaml: str, overrides: list[str]) -> dict[str, Any]:
    """The transfer job: both robots' data, every scaling's evaluations, the outputs in ``run_dir``."""
    started = time.perf_counter()
    check_transfer(cfg)
    check_config(cfg)
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    timings = Timings()
    t = cfg.transfer
    overrides = [o for o in overrides if not o.startswith("hydra.")]
    composed = {name: compose_robot(name, overrides) for name in (t.train_robot, t.test_robot)}  # both checked first
    train, test = (load_robot(name, *composed[name], timings) for name in (t.train_robot, t.test_robot))
    scalings = [FeatureScaling(s) for s in t.scalings]
    results = {str(s): evaluate_pair(cfg, train, test, s, timings) for s in scalings}
    with timings.stage("write"):
        oracles = {"train": train.oracle["mean_lead_time"], "test": test.oracle["mean_lead_time"],
                   "transfer": test.oracle["mean_lead_time"]}
        ranges = pd.concat([feature_ranges(r.features(s), r.trajectories, cfg, r.name, str(s))
                            for r in (train, test) for s in scalings], ignore_index=True)
        ranges.to_csv(run_dir / "feature_ranges.csv", index=False)
        predictions_table(results, train.name, test.name).to_parquet(run_dir / "predictions.parquet", index=False)
        summary = {
            "experiment": cfg.job, "train_robot": train.name, "test_robot": test.name,
            "fault_types": list(cfg.fault_types), "oracle": test.oracle,
            "robots": {r.name: robot_summary(r.dataset_dir, r.trajectories, r.scale, r.oracle) for r in (train, test)},
            "scalings": {s: {name: evaluation_entry(evs, oracles) for name, evs in detectors.items()}
                         for s, detectors in results.items()},
        }
        write_json(summary, run_dir / "results.json")
        write_transfer_md(run_dir / "results.md", summary, cfg, ranges)
    stages = timings.stages | {"total": time.perf_counter() - started}
    write_json({"stages": stages}, run_dir / "timings.json")
    for line in summary_lines(summary):
        print(line)
    print(f"run dir: {run_dir.resolve()}")
    return summary


def summary_lines(summary: dict[str, Any]) -> list[str]:
    """One line per scaling and detector: B in-domain and A -> B FPR, FNR, lead; then B's oracle."""
    a, b = summary["train_robot"], summary["test_robot"]
    lines = [f"{'features':<14}{'detector':<10}{'tested':<22}{'FPR':>7}{'FNR':>7}{'lead (s)':>10}{'/oracle':>9}"]
    for scaling, detectors in summary["scalings"].items():
        for name, entry in detectors.items():
            for role, label in (("test", f"{b} (in-domain)"), ("transfer", f"{a} -> {b}")):
                s = entry[role]["summary"]
                fraction = entry[role]["lead_fraction"]
                lines.append(f"{scaling:<14}{name:<10}{label:<22}{s['fpr']:>7.3f}{s['fnr']:>7.3f}"
                             f"{_number(s['mean_lead_time']):>10}{_number(fraction, 2):>9}")
    lines.append(f"oracle on {b}: {summary['oracle']['mean_lead_time']:.3f} s")
    return lines


def _number(value: float | None, digits: int = 3) -> str:
    return "-" if value is None or not np.isfinite(value) else f"{value:.{digits}f}"


__all__ = [
    "DEFAULT_ROBOT",
    "RobotData",
    "check_transfer",
    "compose_robot",
    "evaluate_pair",
    "load_robot",
    "predictions_table",
    "robot_names",
    "robot_overrides",
    "run_transfer",
    "summary_lines",
    "threshold_rules",
]
