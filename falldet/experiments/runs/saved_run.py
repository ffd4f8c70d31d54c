"""A finished training run as a fitted chain to apply elsewhere: the one loader of ``+experiment=detect`` and
``+experiment=animate``.

:func:`load_saved_run` reads what a run of ``+experiment=abrupt|incipient|both|intermittent|all|multiclass``
leaves: ``.hydra/config.yaml`` (the job), ``results.json`` (the detectors, their folds and
per-fold figures, the multi-class models' features) and ``models/<detector>_fold<k>.skops`` (or
the three parts of a multi-class composite). The chain's settings come from the model's card
(``<detector>_fold<k>.card.json``, :mod:`~falldet.experiments.runs.model_card`) when the run wrote
one, else, for older runs, from results.json (features, window, selection) and config.yaml
(robot, sensing, period, scaling, joint-rate filter) as before cards. Every file that is missing,
truncated or malformed, and a model whose width is not its recorded inputs', is one ConfigError
naming the directory and what is wrong.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from omegaconf import DictConfig, ListConfig, OmegaConf

from falldet.errors import ConfigError, FalldetError
from falldet.experiments.app.artifacts import load_model
from falldet.experiments.app.registry import SIGNAL_DETECTORS
from falldet.experiments.runs.model_card import ModelCard, card_path, read_card
from falldet.learn.chain import ChainInputs, FittedChain
from falldet.learn.config import EvalConfig
from falldet.learn.detectors.multiclass import MulticlassDetector
from falldet.learn.scaling import RobotScale
from falldet.robots.config import RobotConfig
from falldet.robots.model import Robot

#: The jobs whose run directory holds trained detectors.
TRAINING_JOBS: tuple[str, ...] = ("abrupt", "incipient", "both", "intermittent", "all", "multiclass")
_PARTS: tuple[str, ...] = ("identifier", "abrupt", "incipient")


@dataclass(frozen=True)
class SavedRun:
    """One saved detector of a run: its fitted chain and what the run says about it."""

    run_dir: Path
    job: str
    detector: str
    fold: int
    chain: FittedChain = field(repr=False)
    velocity_cutoff: float  # sensors.velocity_cutoff (Hz): the joint-rate filter
    sensor_period: float  # sensors.period: where the run's joint rates were differenced (sensors=realistic)
    robot: RobotConfig
    robot_names: tuple[str, ...]  # what logs of this robot may call it: robot.name (packaged) and the URDF's name
    fold_result: dict[str, Any] = field(repr=False)  # the fold's entry of results.json
    model_path: Path = field(repr=False)
    card: ModelCard | None = field(default=None, repr=False)  # None: an older run, read from its results
    #: sensors.delay of a sensors=realistic run (samples between a measurement and its publication, as its data
    #: set's rows hold them); 0 for an ideal-sensing run
    sensor_delay: int = 0

    @property
    def model(self) -> Any:
        """The fitted model (a binary detector, or a MulticlassDetector)."""
        return self.chain.model

    @property
    def feature_names(self) -> tuple[str, ...]:
        """The windows' inputs: features, a raw-signal detector's signals, or a composite's pool."""
        return self.chain.names

    @property
    def n_window(self) -> int:
        """Samples per window."""
        return self.chain.n_window

    @property
    def period(self) -> float:
        """sim.record_period of the run: the inputs' sample period."""
        return self.chain.period

    @property
    def sensing(self) -> str:
        """sensors.kind of the run: realistic or ideal."""
        return self.chain.inputs.sensing

    @property
    def eval(self) -> EvalConfig:
        """The selection and latch settings of the chain, as an EvalConfig."""
        c = self.chain
        return EvalConfig(n_monitor=c.n_monitor, t_transient=c.t_transient, incipient_from_onset=c.incipient_from_onset)

    def load_robot(self) -> Robot:
        """The run's robot (loaded once, with the chain)."""
        return self.chain.inputs.robot


def _one_line(exc: BaseException) -> str:
    """An exception's message on one line (YAML's and JSON's span several)."""
    return " ".join(str(exc).split())


def _kind(value: Any) -> str:
    """What a parsed YAML or JSON document is, in words."""
    names = {list: "a list", str: "a string", bool: "a boolean", int: "a number", float: "a number"}
    return "empty" if value is None else names.get(type(value), type(value).__name__)


def _read_config(config: Path, where: str) -> DictConfig:
    """``.hydra/config.yaml``: a mapping of the run's settings (ConfigError in one line for anything else)."""
    try:
        run: Any = OmegaConf.load(config)
    except Exception as exc:  # a truncated or foreign file, or a YAML scalar (OmegaConf takes a mapping or a list)
        try:
            run = yaml.safe_load(config.read_text(encoding="utf-8"))
        except Exception:
            run = None
        if run is None or isinstance(run, dict):
            raise ConfigError(f"{where}: cannot read .hydra/config.yaml: {_one_line(exc)}") from None
    if isinstance(run, ListConfig):
        run = []
    if not isinstance(run, DictConfig):
        raise ConfigError(f"{where}: .hydra/config.yaml is {_kind(run)}, not a mapping of the run's settings")
    return run


def _read_results(results: Path, where: str) -> dict[str, Any]:
    """``results.json``: a mapping with a mapping ``detectors`` (ConfigError in one line for anything else)."""
    try:
        table = json.loads(results.read_text(encoding="utf-8"))
    except Exception as exc:  # a truncated or foreign file
        raise ConfigError(f"{where}: cannot read results.json: {_one_line(exc)}") from None
    if not isinstance(table, dict):
        raise ConfigError(f"{where}: results.json is {_kind(table)}, not a mapping (not a training run's results)")
    if not isinstance(table.get("detectors"), dict):
        raise ConfigError(f"{where}: results.json has no mapping 'detectors' (not a training run's results)")
    return table


def _run_files(run_dir: Path, key: str) -> tuple[DictConfig, dict[str, Any]]:
    """``(.hydra/config.yaml, results.json)`` of a run directory."""
    if not run_dir.is_dir():
        raise ConfigError(f"{key}={run_dir}: no such directory")
    config, results = run_dir / ".hydra" / "config.yaml", run_dir / "results.json"
    if not config.is_file():
        raise ConfigError(f"{key}={run_dir}: not an experiment run directory (no .hydra/config.yaml)")
    if not results.is_file():
        raise ConfigError(f"{key}={run_dir}: no results.json (not a finished run of +experiment="
                          f"{'|'.join(TRAINING_JOBS)})")
    where = f"{key}={run_dir}"
    return _read_config(config, where), _read_results(results, where)


def _fold_entry(run_dir: Path, results: dict[str, Any], detector: str, fold: int, key: str) -> dict[str, Any]:
    """results.json's entry of ``detector`` (its ``config``) and of ``fold`` (``fold_result``)."""
    prefix = key.split(".")[0]
    detectors = results["detectors"]
    if detector not in detectors:
        raise ConfigError(f"{key}={run_dir}: the run has no detector '{detector}' ({prefix}.detector); "
                          f"it trained {sorted(detectors)}")
    try:
        entry = detectors[detector]
        folds = {int(f["fold"]): f for f in entry["folds"]}
        config = dict(entry["config"])
    except (KeyError, TypeError, ValueError) as exc:
        raise ConfigError(f"{key}={run_dir}: results.json's entry of {detector} is malformed ({exc!r})") from None
    if fold not in folds:
        raise ConfigError(f"{prefix}.fold={fold}: the run's folds are {sorted(folds)}; no model "
                          f"{detector}_fold{fold}.skops (saved: {_saved(run_dir)})")
    return {"config": config, "fold_result": folds[fold]}


def _saved(run_dir: Path) -> list[str] | str:
    models = run_dir / "models"
    return sorted(p.stem for p in models.glob("*.skops")) if models.is_dir() else "none"


def _load(path: Path, run_dir: Path, key: str) -> Any:
    """One saved model (ConfigError for a file skops cannot read)."""
    try:
        return load_model(path)
    except FalldetError:
        raise
    except Exception as exc:  # a truncated or foreign file
        raise ConfigError(f"{key}={run_dir}: cannot read the model {path.name} (truncated or not a skops file: "
                          f"{_one_line(exc)}); retrain or restore it") from None


def _model(run_dir: Path, detector: str, fold: int, key: str, results: dict[str, Any]) -> tuple[Any, Path]:
    """The fitted model of ``detector`` and ``fold`` (a multi-class composite from its three parts), and its path."""
    prefix, models = key.split(".")[0], run_dir / "models"
    multiclass = detector.startswith("multiclass-")
    paths = ([models / f"{detector}_fold{fold}_{part}.skops" for part in _PARTS] if multiclass
             else [models / f"{detector}_fold{fold}.skops"])
    absent = [p.name for p in paths if not p.is_file()]
    if absent:
        raise ConfigError(f"{key}={run_dir}: no model {absent[0]} ({prefix}.detector={detector}, {prefix}.fold={fold}; "
                          f"a fold the run left without a model has none); saved: {_saved(run_dir) or 'none'}")
    if not multiclass:
        return _load(paths[0], run_dir, key), paths[0]
    section = results.get("multiclass")
    features = section.get("features") if isinstance(section, dict) else None
    features = features.get(str(fold)) if isinstance(features, dict) else None
    if not isinstance(features, dict) or not all(isinstance(features.get(p), list) for p in _PARTS):
        raise ConfigError(f"{key}={run_dir}: results.json has no multiclass features of fold {fold}")
    parts = [_load(p, run_dir, key) for p in paths]
    return MulticlassDetector(*parts, *(tuple(features[part]) for part in _PARTS)), paths[0]


def _robot_names(robot: RobotConfig, loaded: Robot) -> tuple[str, ...]:
    """The names logs of the robot may give: the packaged name (if packaged) and the URDF's."""
    names = (loaded.model.name,) if robot.urdf else (robot.name, loaded.model.name)
    return tuple(dict.fromkeys(names))


def _settings_of_run(run: DictConfig, config: dict[str, Any], detector: str, model: Any) -> dict[str, Any]:
    """An older run's chain settings (no model card): results.json's detector ``config`` and config.yaml."""
    if isinstance(model, MulticlassDetector):
        names = tuple(dict.fromkeys(model.identifier_features + model.abrupt_features + model.incipient_features))
    else:
        names = tuple(str(n) for n in config["features"])
    raw = detector in SIGNAL_DETECTORS
    return {"robot": RobotConfig(name=str(run.robot.name), urdf=str(run.robot.get("urdf", "") or "")),
            "names": names, "raw": raw, "sensing": str(run.sensors.kind),
            "dimensionless": bool(run.features.get("dimensionless", False)) and not raw,
            "q_ref": [float(q) for q in run.controller.q_ref], "n_window": int(config["n_window"]),
            "n_monitor": int(config["n_monitor"]), "period": float(run.sim.record_period),
            "t_transient": float(config["t_transient"]), "incipient_from_onset": bool(config["incipient_from_onset"]),
            "velocity_cutoff": float(run.sensors.velocity_cutoff), "sensor_period": float(run.sensors.period)}


def _chain_of_run(run: DictConfig, config: dict[str, Any], detector: str, model: Any, ttf: Any, where: str
                  ) -> tuple[FittedChain, RobotConfig, float, float]:
    """``(chain, robot, velocity cutoff, sensor period)`` of an older run (no model card)."""
    try:
        s = _settings_of_run(run, config, detector, model)
    except Exception as exc:  # a key or a value missing from a foreign or truncated file
        raise ConfigError(f"{where}: results.json or .hydra/config.yaml lacks a setting of the model ({exc!r})") \
            from None
    robot = s["robot"].load()
    scale = RobotScale.standing(robot, s["q_ref"]) if s["dimensionless"] else None
    inputs = ChainInputs(s["names"], robot, sensing=s["sensing"], raw=s["raw"], scale=scale)
    chain = FittedChain(inputs, model, n_window=s["n_window"], n_monitor=s["n_monitor"], period=s["period"],
                        t_transient=s["t_transient"], incipient_from_onset=s["incipient_from_onset"], ttf=ttf)
    return chain, s["robot"], s["velocity_cutoff"], s["sensor_period"]


def _chain(run: DictConfig, config: dict[str, Any], detector: str, fold: int, model: tuple[Any, Path], ttf: Any,
           where: str) -> tuple[FittedChain, RobotConfig, float, float, ModelCard | None]:
    """The saved model's chain from its card when there is one (checked against the file's name), else from the
    run's files; ConfigError naming the model file for a width that is not its inputs'."""
    fitted, path = model
    card = read_card(card_path(path)) if card_path(path).is_file() else None
    if card is not None and (card.detector, card.fold) != (detector, fold):
        raise ConfigError(f"{where}: the model card {card_path(path).name} is of {card.detector} fold {card.fold}")
    try:
        if card is not None:
            return card.chain(fitted, ttf), card.robot, card.velocity_cutoff, card.sensor_period, card
        return (*_chain_of_run(run, config, detector, fitted, ttf, where), None)
    except ConfigError as exc:
        message = str(exc)
        raise ConfigError(message if message.startswith(where) else f"{where}: {path.name}: {message}") from None


def load_saved_run(run_dir: str | Path, detector: str, fold: int, *, key: str = "detect.model",
                   ttf: bool = False) -> SavedRun:
    """The model ``detector`` of fold ``fold`` of a run directory as a :class:`SavedRun` (ConfigError if not there).

    ``key`` names the setting in messages (its prefix the ``.detector`` and ``.fold`` settings); ``ttf``: attach
    the fold's time-to-fall regressor (``models/ttf_fold<k>.skops``) when the run saved one.
    """
    run_dir = Path(run_dir)
    run, results = _run_files(run_dir, key)
    job = str(run.get("job", ""))
    if job not in TRAINING_JOBS:
        raise ConfigError(f"{key}={run_dir} is a run of +experiment={job}, which trains no detector "
                          f"(use a run of {'|'.join(TRAINING_JOBS)})")
    entry = _fold_entry(run_dir, results, detector, fold, key)
    model = _model(run_dir, detector, fold, key, results)
    ttf_path = run_dir / "models" / f"ttf_fold{fold}.skops"
    regressor = (_load(ttf_path, run_dir, key) if ttf and ttf_path.is_file() and detector not in SIGNAL_DETECTORS
                 and not detector.startswith("multiclass-") else None)
    chain, robot, cutoff, sensor_period, card = _chain(run, entry["config"], detector, fold, model, regressor,
                                                       f"{key}={run_dir}")
    robot_names = _robot_names(robot, chain.inputs.robot)
    return SavedRun(run_dir=run_dir, job=job, detector=detector, fold=fold, chain=chain, velocity_cutoff=cutoff,
                    sensor_period=sensor_period, robot=robot, robot_names=robot_names,
                    fold_result=entry["fold_result"], model_path=model[1], card=card,
                    sensor_delay=int(run.sensors.get("delay", 0)) if chain.inputs.sensing == "realistic" else 0)


__all__ = ["TRAINING_JOBS", "SavedRun", "load_saved_run"]
