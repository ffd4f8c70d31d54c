"""A finished experiment run as a detector to apply elsewhere (``+experiment=detect detect.model=RUN_DIR``).

:func:`load_saved_run` reads what a run of ``+experiment=abrupt|incipient|both|intermittent|all|multiclass``
leaves: ``.hydra/config.yaml`` (the robot, the sensing, the sample period, the joint-rate
filter), ``results.json`` (each detector's features, window length and evaluation settings,
its per-fold figures, the multi-class models' features) and ``models/<detector>_fold<k>.skops``
(or the three parts of a multi-class composite). Each thing that is not there is a
ConfigError naming the directory and what is missing.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

from falldet.errors import ConfigError
from falldet.experiments.app.artifacts import load_model
from falldet.learn.config import EvalConfig
from falldet.learn.detectors.multiclass import MulticlassDetector
from falldet.robots.config import RobotConfig
from falldet.robots.model import Robot

#: The jobs whose run directory holds trained detectors.
TRAINING_JOBS: tuple[str, ...] = ("abrupt", "incipient", "both", "intermittent", "all", "multiclass")
_PARTS: tuple[str, ...] = ("identifier", "abrupt", "incipient")


@dataclass(frozen=True)
class SavedRun:
    """One saved detector of a run and what it was trained with."""

    run_dir: Path
    job: str
    detector: str
    fold: int
    model: Any = field(repr=False)  # a binary detector, or a MulticlassDetector
    feature_names: tuple[str, ...]  # the windows' features (the pool of a multi-class composite)
    n_window: int
    eval: EvalConfig
    sensing: str  # sensors.kind of the run: realistic or ideal
    period: float  # sim.record_period: the features' sample period
    velocity_cutoff: float  # sensors.velocity_cutoff (Hz): the joint-rate filter
    sensor_period: float  # sensors.period: where the run's joint rates were differenced (sensors=realistic)
    robot: RobotConfig
    robot_names: tuple[str, ...]  # what logs of this robot may call it: robot.name (packaged) and the URDF's name
    fold_result: dict[str, Any] = field(repr=False)  # the fold's entry of results.json

    def load_robot(self) -> Robot:
        return self.robot.load()


def _run_files(run_dir: Path, key: str) -> tuple[Any, dict[str, Any]]:
    """``(.hydra/config.yaml, results.json)`` of a run directory."""
    if not run_dir.is_dir():
        raise ConfigError(f"{key}={run_dir}: no such directory")
    config, results = run_dir / ".hydra" / "config.yaml", run_dir / "results.json"
    if not config.is_file():
        raise ConfigError(f"{key}={run_dir}: not an experiment run directory (no .hydra/config.yaml)")
    if not results.is_file():
        raise ConfigError(f"{key}={run_dir}: no results.json (not a finished run of +experiment="
                          f"{'|'.join(TRAINING_JOBS)})")
    try:
        return OmegaConf.load(config), json.loads(results.read_text(encoding="utf-8"))
    except Exception as exc:  # a truncated or foreign file
        raise ConfigError(f"{key}={run_dir}: cannot read its config or results: {exc}") from None


def _model(run_dir: Path, detector: str, fold: int, key: str, results: dict[str, Any]) -> Any:
    """The fitted model of ``detector`` and ``fold`` (a multi-class composite from its three parts)."""
    models = run_dir / "models"
    multiclass = detector.startswith("multiclass-")
    paths = ([models / f"{detector}_fold{fold}_{part}.skops" for part in _PARTS] if multiclass
             else [models / f"{detector}_fold{fold}.skops"])
    absent = [p.name for p in paths if not p.is_file()]
    if absent:
        saved = sorted(p.stem for p in models.glob("*.skops")) if models.is_dir() else []
        raise ConfigError(f"{key}={run_dir}: no model {absent[0]} (detect.detector={detector}, detect.fold={fold}; "
                          f"a fold the run left without a model has none); saved: {saved or 'none'}")
    if not multiclass:
        return load_model(paths[0])
    features = results.get("multiclass", {}).get("features", {}).get(str(fold))
    if not features:
        raise ConfigError(f"{key}={run_dir}: results.json has no multiclass features of fold {fold}")
    parts = [load_model(p) for p in paths]
    return MulticlassDetector(*parts, *(tuple(features[part]) for part in _PARTS))


def _robot(run: Any) -> tuple[RobotConfig, tuple[str, ...]]:
    robot = RobotConfig(name=str(run.robot.name), urdf=str(run.robot.get("urdf", "") or ""))
    names = (robot.load().model.name,) if robot.urdf else (robot.name, robot.load().model.name)
    return robot, tuple(dict.fromkeys(names))


def load_saved_run(run_dir: str | Path, detector: str, fold: int, *, key: str = "detect.model") -> SavedRun:
    """The model ``detector`` of fold ``fold`` of a run directory, with its settings (ConfigError if not there)."""
    run_dir = Path(run_dir)
    run, results = _run_files(run_dir, key)
    job = str(run.get("job", ""))
    if job not in TRAINING_JOBS:
        raise ConfigError(f"{key}={run_dir} is a run of +experiment={job}, which trains no detector "
                          f"(use a run of {'|'.join(TRAINING_JOBS)})")
    detectors = results.get("detectors", {})
    if detector not in detectors:
        raise ConfigError(f"{key}={run_dir}: the run has no detector '{detector}' (detect.detector); "
                          f"it trained {sorted(detectors)}")
    entry = detectors[detector]
    folds = {int(f["fold"]): f for f in entry["folds"]}
    if fold not in folds:
        raise ConfigError(f"detect.fold={fold}: the run's folds are {sorted(folds)}")
    model = _model(run_dir, detector, fold, key, results)
    config = entry["config"]
    n_window = int(config["n_window"])
    if isinstance(model, MulticlassDetector):
        names = tuple(dict.fromkeys(model.identifier_features + model.abrupt_features + model.incipient_features))
    else:
        names = tuple(config["features"])
        width = getattr(model, "n_features_in_", None)
        if width != n_window * len(names):
            raise ConfigError(f"{key}={run_dir}: {detector}_fold{fold}.skops was fitted on {width} columns, not "
                              f"n_window * features = {n_window} * {len(names)}")
    ecfg = EvalConfig(**{k: config[k] for k in ("n_monitor", "t_transient", "incipient_from_onset", "safe_duration")})
    robot, robot_names = _robot(run)
    return SavedRun(run_dir=run_dir, job=job, detector=detector, fold=fold, model=model, feature_names=names,
                    n_window=n_window, eval=ecfg, sensing=str(run.sensors.kind), period=float(run.sim.record_period),
                    velocity_cutoff=float(run.sensors.velocity_cutoff), sensor_period=float(run.sensors.period),
                    robot=robot, robot_names=robot_names,
                    fold_result=folds[fold])


__all__ = ["TRAINING_JOBS", "SavedRun", "load_saved_run"]
