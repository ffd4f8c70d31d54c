"""The model card: a small JSON file beside each saved model saying what it is and how to run it.

A training run writes ``models/<detector>_fold<k>.card.json`` next to ``<detector>_fold<k>.skops``
(:func:`write_model`): the detector and fold, the job, its inputs (``features``, or ``signals``
for a raw-signal detector) and their sensing, the window, latch, sample period and selection
start, the fold's training lead time, the robot (and its scales for dimensionless features),
the state estimator's contact thresholds (features of measured signals), the sensors' joint-rate
filter (to complete logs without joint rates), the data set it was trained on (directory and
key) and the falldet version. :func:`read_card` reads it back (ConfigError naming the file and
the field for anything truncated or malformed); :meth:`ModelCard.chain` rebuilds the
:class:`~falldet.learn.chain.FittedChain` of the saved model from it.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import falldet
from falldet.errors import ConfigError
from falldet.experiments.app.artifacts import save_model, to_jsonable
from falldet.learn.chain import ChainInputs, FittedChain
from falldet.learn.estimation import CONTACT_OFF, CONTACT_ON
from falldet.learn.scaling import RobotScale
from falldet.robots.config import RobotConfig, RobotModel

#: The card's format version (``model_card`` in the file).
CARD_FORMAT = 1


def card_path(model_path: Path) -> Path:
    """Where the card of a saved model lives: ``<stem>.card.json`` beside ``<stem>.skops``."""
    return model_path.with_name(f"{model_path.stem}.card.json")


@dataclass(frozen=True)
class ModelCard:
    """What a saved model is (detector, fold, job, provenance) and every setting of its chain."""

    detector: str
    fold: int
    job: str
    inputs: tuple[str, ...]
    raw: bool  # inputs are raw signals (the JSON key is "signals"), else features
    sensing: str
    n_window: int
    n_monitor: int
    period: float
    t_transient: float
    incipient_from_onset: bool
    training_lead_time: float  # NaN (null in the JSON): a model-based rule, which has none
    robot: RobotConfig
    scale: RobotScale | None
    contact_on: float
    contact_off: float
    velocity_cutoff: float  # sensors.velocity_cutoff (Hz)
    sensor_period: float  # sensors.period (s)
    dataset: str
    dataset_key: str
    falldet_version: str

    @classmethod
    def of(cls, chain: FittedChain, *, detector: str, fold: int, job: str, training_lead_time: float,
           robot: RobotConfig, velocity_cutoff: float, sensor_period: float, dataset: Path) -> ModelCard:
        """The card of ``chain`` (its settings) with the provenance a run knows."""
        i = chain.inputs
        return cls(detector=detector, fold=int(fold), job=job, inputs=i.names, raw=i.raw, sensing=i.sensing,
                   n_window=chain.n_window, n_monitor=chain.n_monitor, period=chain.period,
                   t_transient=chain.t_transient, incipient_from_onset=chain.incipient_from_onset,
                   training_lead_time=float(training_lead_time), robot=robot, scale=i.scale,
                   contact_on=i.contact_on, contact_off=i.contact_off, velocity_cutoff=float(velocity_cutoff),
                   sensor_period=float(sensor_period), dataset=str(Path(dataset).resolve()),
                   dataset_key=Path(dataset).name, falldet_version=falldet.__version__)

    def chain(self, model: Any, ttf: Any = None) -> FittedChain:
        """The chain of the saved ``model`` (the robot loaded; widths checked)."""
        body = None
        if self.robot.whole:  # the whole robot's feet, IMU and trunk, for its state estimate
            from falldet.experiments.runs.pipeline import whole_body

            body = whole_body(self.robot.name)
        inputs = ChainInputs(self.inputs, self.robot.load(), sensing=self.sensing, raw=self.raw, scale=self.scale,
                             contact_on=self.contact_on, contact_off=self.contact_off, whole=self.robot.whole,
                             body=body)
        return FittedChain(inputs, model, n_window=self.n_window, n_monitor=self.n_monitor, period=self.period,
                           t_transient=self.t_transient, incipient_from_onset=self.incipient_from_onset, ttf=ttf)

    def to_dict(self) -> dict[str, Any]:
        """The card's JSON content."""
        scale = None if self.scale is None else {k: getattr(self.scale, k) for k in ("length", "mass", "gravity")}
        estimator = {"contact_on": self.contact_on, "contact_off": self.contact_off}
        return {
            "model_card": CARD_FORMAT, "detector": self.detector, "fold": self.fold, "job": self.job,
            "signals" if self.raw else "features": list(self.inputs), "sensing": self.sensing,
            "n_window": self.n_window, "n_monitor": self.n_monitor, "period": self.period,
            "t_transient": self.t_transient, "incipient_from_onset": self.incipient_from_onset,
            "training_lead_time": self.training_lead_time,
            "robot": {"name": self.robot.name, "urdf": self.robot.urdf, "model": str(self.robot.model)},
            "scale": scale,
            "estimator": estimator if self.sensing == "realistic" and not self.raw else None,
            "sensors": {"velocity_cutoff": self.velocity_cutoff, "period": self.sensor_period},
            "dataset": {"directory": self.dataset, "key": self.dataset_key},
            "falldet_version": self.falldet_version,
        }


def write_model(model: Any, path: Path, card: ModelCard) -> Path:
    """Save a fitted model with skops and its card beside it; returns the model's path."""
    save_model(model, path)
    text = json.dumps(to_jsonable(card.to_dict()), indent=2, allow_nan=False) + "\n"
    card_path(path).write_text(text, encoding="utf-8")
    return path


class _Fields:
    """Typed look-ups into a card's JSON object; a missing or mistyped field is a ConfigError naming it."""

    def __init__(self, data: Any, where: str) -> None:
        if not isinstance(data, dict):
            raise ConfigError(f"{where}: not a JSON object")
        self.data, self.where = data, where

    def get(self, key: str, kind: type | tuple[type, ...]) -> Any:
        """The field ``key``, of type ``kind`` (a float field takes an int too)."""
        value = self.data.get(key)
        numeric = kind in (float, int) and isinstance(value, bool)  # JSON true is not a number here
        if value is None or numeric or not isinstance(value, kind if kind is not float else (int, float)):
            name = kind.__name__ if isinstance(kind, type) else "/".join(k.__name__ for k in kind)
            raise ConfigError(f"{self.where}: field '{key}' is missing or not of type {name} (got {value!r})")
        return float(value) if kind is float else value

    def sub(self, key: str, optional: bool = False) -> _Fields | None:
        """The JSON object in field ``key`` (``optional``: None when it is null or absent)."""
        if optional and self.data.get(key) is None:
            return None
        return _Fields(self.get(key, dict), f"{self.where} '{key}'")


def _robot_model(robot: _Fields) -> RobotModel:
    """The card's robot model (a card without one is of a planar robot)."""
    value = robot.data.get("model", RobotModel.planar.value)
    if value not in {m.value for m in RobotModel}:
        raise ConfigError(f"{robot.where}: field 'model' must be one of {[m.value for m in RobotModel]}, got "
                          f"{value!r}")
    return RobotModel(value)


def _card_values(f: _Fields) -> dict[str, Any]:
    """The card's fields, typed, from its JSON object."""
    raw = "signals" in f.data
    inputs = f.get("signals" if raw else "features", list)
    if not inputs or not all(isinstance(n, str) for n in inputs):
        raise ConfigError(f"{f.where}: '{'signals' if raw else 'features'}' must be a non-empty list of names")
    robot, sensors, dataset = f.sub("robot"), f.sub("sensors"), f.sub("dataset")
    scale, estimator = f.sub("scale", optional=True), f.sub("estimator", optional=True)
    values = {
        "detector": f.get("detector", str), "fold": f.get("fold", int), "job": f.get("job", str),
        "inputs": tuple(inputs), "raw": raw, "sensing": f.get("sensing", str), "n_window": f.get("n_window", int),
        "n_monitor": f.get("n_monitor", int), "period": f.get("period", float),
        "t_transient": f.get("t_transient", float), "incipient_from_onset": f.get("incipient_from_onset", bool),
        "training_lead_time": (math.nan if f.data.get("training_lead_time", 0) is None
                               else f.get("training_lead_time", float)),
        "robot": RobotConfig(name=robot.get("name", str), urdf=robot.get("urdf", str),
                             model=_robot_model(robot)),
        "scale": None if scale is None else RobotScale(*(scale.get(k, float) for k in ("length", "mass", "gravity"))),
        "contact_on": estimator.get("contact_on", float) if estimator else CONTACT_ON,
        "contact_off": estimator.get("contact_off", float) if estimator else CONTACT_OFF,
        "velocity_cutoff": sensors.get("velocity_cutoff", float), "sensor_period": sensors.get("period", float),
        "dataset": dataset.get("directory", str), "dataset_key": dataset.get("key", str),
        "falldet_version": f.get("falldet_version", str),
    }
    tlt = values["training_lead_time"]
    if not all(math.isfinite(values[k]) for k in ("period", "t_transient")) or math.isinf(tlt):
        raise ConfigError(f"{f.where}: period, t_transient and training_lead_time must be finite "
                          "(training_lead_time null: a model-based rule)")
    return values


def read_card(path: Path) -> ModelCard:
    """The card at ``path`` (ConfigError naming the file for an unreadable, truncated or malformed one)."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ConfigError(f"the model card {path} cannot be read: {exc}") from None
    fields = _Fields(data, f"the model card {path}")
    version = data.get("model_card") if isinstance(data, dict) else None
    if version != CARD_FORMAT:
        raise ConfigError(f"the model card {path} is of format {version!r}, not {CARD_FORMAT}")
    return ModelCard(**_card_values(fields))


__all__ = ["CARD_FORMAT", "ModelCard", "card_path", "read_card", "write_model"]
