"""``+experiment=transfer``: detectors trained on one robot's data set, tested on another's.

``transfer.train_robots=[A,...] transfer.test_robots=[B,...]`` runs every pair A -> B of distinct
robots. Each robot's run config is composed by Hydra's compose API from this run's own
command-line overrides plus ``robot=NAME``, exactly what ``python -m falldet.run <the same
overrides> robot=NAME`` would run: each robot gets its controller and its calibrated push
ranges from ``conf/robot/NAME.yaml`` and ``conf/dataset/NAME.yaml`` and shares every other
setting (data set size, sensing, ground, folds, bounds, detector settings). A robot without
ranges of its own is refused. Each data set is generated on first use, as for the other
experiments.

Each robot is evaluated in-domain once per detector, with the folds, TLT search and metrics of
the binary experiments (:mod:`falldet.learn.evaluation`). For a pair A -> B, fold k's model of
A's evaluation (fitted on A's fold-k training part, its TLT searched on A's training +
validation parts) scores B's fold-k test part, the very test sets of B's in-domain evaluation,
so its rates and lead read beside B's, against B's oracle
(:func:`~falldet.learn.evaluation.evaluate_transfer`), with each scaling of
``transfer.scalings``:

- ``raw``: B's features as they are (A's detector reads B's metres as its own);
- ``dimensionless``: every feature over its robot's scale (:mod:`falldet.learn.scaling`). Each
  detector is invariant to a positive rescaling of each feature (:data:`SCALE_INVARIANT`: the
  SVM and Ward min-max scale their inputs, the threshold baseline thresholds one feature), so a
  detector fitted on A's dimensionless features is A's raw detector composed with A's scales,
  with the same in-domain figures (``tests/experiments/test_transfer.py`` checks both). So A's detectors
  score B's features in A's units, ``x_B s_A / s_B`` (:func:`~falldet.learn.scaling.in_units_of`),
  which is the same as fitting and testing on dimensionless features, without fitting twice.

The run directory holds ``results.json`` (per robot: data, scales, oracle, onset-to-fall and its
in-domain evaluations; per pair and scaling: the transfer evaluations), ``results.md`` (the
tables), ``predictions.parquet`` (one row per evaluation, detector, fold and test trajectory:
:data:`~falldet.schema.PREDICTION_COLUMNS` plus ``scaling, trained_on, tested_on``; in-domain
rows have ``scaling`` raw), ``feature_ranges.csv`` (quantiles of each feature per robot and
scaling) and ``timings.json``.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
from omegaconf import OmegaConf, open_dict

from falldet import CONF_DIR
from falldet.errors import ConfigError
from falldet.experiments.app.artifacts import Timings, write_json
from falldet.experiments.app.config import FeatureScaling, RunConfig, TransferMode, register_configs
from falldet.experiments.app.registry import input_names, make_detector
from falldet.experiments.reports.transfer import feature_ranges, robot_summary, summary_lines, write_transfer_md
from falldet.experiments.runs.pipeline import check_config, load_dataset, robot_scale, sample_features
from falldet.experiments.runs.transfer_pool import make_pool
from falldet.learn.evaluation import Evaluation, evaluate_detector, evaluate_transfer, prepare_windows
from falldet.learn.metrics.bounds import oracle_lead_times, oracle_summary
from falldet.learn.model_selection.splits import FoldSplit, split_folds
from falldet.learn.scaling import RobotScale, dimensionless, feature_scales, in_units_of
from falldet.learn.windows import Windows

log = logging.getLogger(__name__)

#: The packaged robot whose push ranges are the default data set's (conf/dataset/calibrated.yaml).
DEFAULT_ROBOT = "biped4"
#: Command-line keys that would set one robot's values for both: a transfer run takes them from each robot's file.
ROBOT_KEYS = ("robot", "controller")
#: Detectors whose decisions do not change when each feature is multiplied by a positive constant before fitting
#: (the model-based rules read features in foot lengths, the same in every scaling).
SCALE_INVARIANT: frozenset[str] = frozenset({"svm", "ward", "threshold", "capture_point", "edge_time", "cop_edge"})


@dataclass
class RobotData:
    """One robot of a transfer run: its composed config, data set, raw features, folds, oracle, scales and its
    in-domain evaluations."""

    name: str
    cfg: RunConfig
    dataset_dir: Path
    trajectories: pd.DataFrame = field(repr=False)
    raw: pd.DataFrame = field(repr=False)
    folds: list[FoldSplit] = field(repr=False)
    oracle: dict[str, Any] = field(repr=False)
    scale: RobotScale
    in_domain: dict[str, Evaluation] = field(default_factory=dict, repr=False)
    members: tuple[str, ...] = ()  # a pool's robots (transfer_pool.py); () for one robot

    def features(self, scaling: FeatureScaling, units_of: RobotScale | None = None) -> pd.DataFrame:
        """The per-sample features: as they are, or dimensionless (in the units of ``units_of`` if given)."""
        if scaling == FeatureScaling.raw:
            return self.raw
        return dimensionless(self.raw, self.scale) if units_of is None else in_units_of(self.raw, self.scale, units_of)


def robot_names() -> list[str]:
    """The packaged robots (``conf/robot/NAME.yaml``)."""
    return sorted(p.stem for p in (CONF_DIR / "robot").glob("*.yaml"))


def robot_pairs(cfg: RunConfig) -> list[tuple[tuple[str, ...], str]]:
    """Every (train robots, test robot) of ``transfer.mode``: each distinct pair of ``transfer.train_robots`` x
    ``transfer.test_robots``, the pool of the train robots and each test robot outside it, or each test robot and
    the pool of the other train robots."""
    t = cfg.transfer
    if t.mode == TransferMode.pairs:
        return [((a,), b) for a in t.train_robots for b in t.test_robots if a != b]
    if t.mode == TransferMode.pooled:
        return [(tuple(t.train_robots), b) for b in t.test_robots if b not in t.train_robots]
    return [(others, b) for b in t.test_robots if (others := tuple(a for a in t.train_robots if a != b))]


def check_transfer(cfg: RunConfig) -> None:
    """Clear errors for a transfer config that cannot run (before any data set is loaded)."""
    t, known = cfg.transfer, robot_names()
    for key in ("train_robots", "test_robots"):
        names = list(getattr(t, key))
        unknown = [n for n in names if n not in known]
        if not names or unknown or len(set(names)) != len(names):
            raise ConfigError(f"transfer.{key} must be a non-empty list of distinct packaged robots {known}, got "
                              f"{names}")
    if not robot_pairs(cfg):
        raise ConfigError(f"transfer.train_robots {list(t.train_robots)} and transfer.test_robots "
                          f"{list(t.test_robots)} make no pair of distinct robots: nothing to transfer")
    scalings = [str(s) for s in t.scalings]
    if not scalings or len(set(scalings)) != len(scalings):
        raise ConfigError(f"transfer.scalings must be a non-empty list of distinct {[s.value for s in FeatureScaling]}"
                          f", got {scalings}")
    if t.mode != TransferMode.pairs and scalings != [FeatureScaling.dimensionless.value]:
        raise ConfigError(f"transfer.mode={t.mode.value} pools robots of other sizes: it runs with "
                          f"transfer.scalings=[dimensionless] only, got {scalings}")
    if cfg.features.dimensionless:
        raise ConfigError("features.dimensionless: a transfer run evaluates every scaling of transfer.scalings; "
                          "leave features.dimensionless false")
    variant = [d for d in cfg.detectors if d not in SCALE_INVARIANT]
    if variant:
        raise ConfigError(f"detectors {variant} are not known to be invariant to a feature's units "
                          f"(falldet.experiments.runs.transfer.SCALE_INVARIANT)")


def robot_overrides(overrides: list[str], name: str) -> list[str]:
    """The run's overrides for robot ``name``: its own, then ``robot=NAME``; a robot or controller key refused."""
    for override in overrides:
        key = override.split("=", 1)[0].lstrip("+~")
        if key.split(".", 1)[0].split("@", 1)[0] in ROBOT_KEYS:
            raise ConfigError(f"{override}: a transfer run takes each robot's robot.* and controller.* from "
                              "conf/robot/NAME.yaml (transfer.train_robots, transfer.test_robots); remove it")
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


def windows_of(features_df: pd.DataFrame, robot: RobotData, cfg: RunConfig) -> dict[str, Windows]:
    """The windows of one robot's features table per detector (its inputs: ``features.names``, or a model-based
    rule's feature), with the run's window length; made once per set of inputs."""
    made: dict[tuple[str, ...], Windows] = {}
    for name in cfg.detectors:
        names = input_names(name, cfg)
        if names not in made:
            made[names] = prepare_windows(features_df, robot.trajectories, cfg.eval, feature_names=names,
                                          n_window=cfg.features.n_window)
    return {name: made[input_names(name, cfg)] for name in cfg.detectors}


def evaluate_in_domain(cfg: RunConfig, robot: RobotData, timings: Timings) -> None:
    """Each detector's evaluation on the robot's own data (raw features), into ``robot.in_domain``."""
    windows = windows_of(robot.raw, robot, cfg)
    for name in cfg.detectors:
        with timings.stage(f"in_domain_{robot.name}_{name}"):
            robot.in_domain[name] = evaluate_detector(name, make_detector(name, cfg), windows[name],
                                                      robot.trajectories, cfg.eval, folds=robot.folds)


def evaluate_pair(cfg: RunConfig, train: RobotData, test: RobotData,
                  scaling: FeatureScaling) -> dict[str, Evaluation]:
    """Per detector, ``train``'s fold models scoring ``test``'s fold test parts, its features in the scaling."""
    windows = windows_of(test.features(scaling, units_of=train.scale), test, cfg)
    out = {name: evaluate_transfer(train.in_domain[name], windows[name], test.trajectories, test.folds)
           for name in cfg.detectors}
    for name, ev in out.items():
        s = ev.summary
        log.info("%s %s %s -> %s: fpr %.3f, fnr %.3f, lead %.3f s", scaling, name, train.name, test.name, s.fpr,
                 s.fnr, s.mean_lead_time)
    return out


def threshold_rules(evaluation: Evaluation, scale: RobotScale) -> list[dict[str, Any]]:
    """The threshold baseline's rule per fold: the feature, its threshold on the change (raw and dimensionless)."""
    names = evaluation.feature_names
    return [{"fold": fold, "feature": names[m.feature_], "threshold": float(m.threshold_), "sign": int(m.sign_),
             "threshold_dimensionless": float(m.threshold_) / float(feature_scales([names[m.feature_]], scale)[0])}
            for fold, m in evaluation.models.items() if hasattr(m, "threshold_") and hasattr(m, "feature_")]


def evaluation_entry(ev: Evaluation, oracle: float, scale: RobotScale | None = None) -> dict[str, Any]:
    """results.json's entry of one evaluation: folds, summary, config, the lead over the tested robot's oracle
    (and, for an in-domain threshold baseline, its rules)."""
    entry = ev.to_dict() | {"lead_fraction": ev.summary.mean_lead_time / oracle if oracle > 0 else None}
    rules = threshold_rules(ev, scale) if scale is not None else []
    return entry | ({"rules": rules} if rules else {})


def predictions_table(robots: dict[str, RobotData], transfers: dict[tuple[str, str], dict[str, dict[str, Evaluation]]]
                      ) -> pd.DataFrame:
    """Every evaluation's predictions, with ``scaling, trained_on, tested_on``."""
    tables = [ev.predictions.assign(scaling=str(FeatureScaling.raw), trained_on=name, tested_on=name)
              for name, robot in robots.items() for ev in robot.in_domain.values()]
    tables += [ev.predictions.assign(scaling=scaling, trained_on=a, tested_on=b)
               for (a, b), by_scaling in transfers.items() for scaling, detectors in by_scaling.items()
               for ev in detectors.values()]
    return pd.concat(tables, ignore_index=True)


def results_dict(cfg: RunConfig, robots: dict[str, RobotData],
                 transfers: dict[tuple[str, str], dict[str, dict[str, Evaluation]]]) -> dict[str, Any]:
    """results.json's content."""
    bound = {name: r.oracle["mean_lead_time"] for name, r in robots.items()}
    return {
        "experiment": cfg.job, "fault_types": list(cfg.fault_types),
        "train_robots": list(cfg.transfer.train_robots), "test_robots": list(cfg.transfer.test_robots),
        "scalings": [str(s) for s in cfg.transfer.scalings], "scale_invariant_detectors": sorted(SCALE_INVARIANT),
        "robots": {name: robot_summary(r.dataset_dir, r.trajectories, r.scale, r.oracle)
                   | {"in_domain": {d: evaluation_entry(ev, bound[name], r.scale) for d, ev in r.in_domain.items()}}
                   | ({"members": list(r.members), "dataset": [robots[m].dataset_dir.resolve().as_posix()
                                                              for m in r.members]} if r.members else {})
                   for name, r in robots.items()},
        "pairs": [{"train_robot": a, "test_robot": b, "oracle_lead_time": bound[b],
                   "scalings": {s: {d: evaluation_entry(ev, bound[b]) for d, ev in detectors.items()}
                                for s, detectors in by_scaling.items()}}
                  for (a, b), by_scaling in transfers.items()],
    }


def command_line_overrides() -> list[str]:
    """The overrides of the running Hydra app (none outside one)."""
    from hydra.core.hydra_config import HydraConfig

    return list(HydraConfig.get().overrides.task) if HydraConfig.initialized() else []


def run_transfer(cfg: RunConfig, run_dir: Path, config_yaml: str, overrides: list[str] | None = None
                 ) -> dict[str, Any]:
    """The transfer job: every robot's data and in-domain evaluation, every pair's transfer, the outputs.

    Each robot's config is composed from ``overrides`` (default: this Hydra run's command-line overrides)."""
    started = time.perf_counter()
    check_transfer(cfg)
    check_config(cfg)
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    timings = Timings()
    overrides = [o for o in (command_line_overrides() if overrides is None else overrides)
                 if not o.startswith("hydra.")]
    pairs = robot_pairs(cfg)
    names = list(dict.fromkeys([n for train, test in pairs for n in (*train, test)]))
    composed = {name: compose_robot(name, overrides) for name in names}  # every robot checked before any data
    robots = {name: load_robot(name, *composed[name], timings) for name in names}
    trained_on: dict[tuple[str, ...], str] = {}  # each pair's training robots -> the robot (or pool) trained
    for train, _ in pairs:
        if train not in trained_on:
            trained = robots[train[0]] if len(train) == 1 else make_pool([robots[n] for n in train], RobotData)
            robots[trained.name] = trained
            trained_on[train] = trained.name
    named = [(trained_on[train], test) for train, test in pairs]
    needed = {n for pair in named for n in pair}  # a pool's members need no in-domain evaluation of their own
    for name, robot in robots.items():
        if cfg.transfer.mode == TransferMode.pairs or name in needed:
            evaluate_in_domain(cfg, robot, timings)
    scalings = [FeatureScaling(s) for s in cfg.transfer.scalings]
    with timings.stage("transfer"):
        transfers = {(a, b): {str(s): evaluate_pair(cfg, robots[a], robots[b], s) for s in scalings}
                     for a, b in named}
    with timings.stage("write"):
        ranges = pd.concat([feature_ranges(r.features(s), r.trajectories, cfg, r.name, str(s))
                            for r in robots.values() for s in scalings], ignore_index=True)
        ranges.to_csv(run_dir / "feature_ranges.csv", index=False)
        predictions_table(robots, transfers).to_parquet(run_dir / "predictions.parquet", index=False)
        summary = results_dict(cfg, robots, transfers)
        write_json(summary, run_dir / "results.json")
        write_transfer_md(run_dir / "results.md", summary, cfg, ranges)
    write_json({"stages": timings.stages | {"total": time.perf_counter() - started}}, run_dir / "timings.json")
    for line in summary_lines(summary):
        print(line)
    print(f"run dir: {run_dir.resolve()}")
    return summary


__all__ = [
    "DEFAULT_ROBOT",
    "SCALE_INVARIANT",
    "RobotData",
    "check_transfer",
    "compose_robot",
    "evaluate_in_domain",
    "evaluate_pair",
    "load_robot",
    "predictions_table",
    "results_dict",
    "robot_names",
    "robot_overrides",
    "robot_pairs",
    "run_transfer",
    "threshold_rules",
]
