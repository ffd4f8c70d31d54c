"""``+experiment=animate``: one push simulated with a saved detector online, shown in meshcat.

What is shown: ``animate.trajectory_id=N`` re-simulates trajectory N of the data set
(``dataset.*``, generated when missing) with its recorded fault and pre-push, or else
the push of ``fault.*``. ``animate.model=RUN_DIR`` names an experiment run
(``abrupt``, ``incipient``, ``both``); its ``models/<animate.detector>_fold<animate.fold>.skops``
runs in the loop through the :class:`~falldet.sim.blocks.detector.FallDetector` block, with the
run's own features, window and selection settings (read from ``RUN_DIR/.hydra/config.yaml``);
when the run saved a time-to-fall regressor of that fold (``eval.ttf=true``:
``models/ttf_fold<k>.skops``) the block predicts the time to fall too and the view shows it
as a countdown beside the decision bar.
Without a model only the fall is shown. Prints the declaration time, the fall time and
the lead time; writes ``animation.html`` (self-contained, plays offline) into the run
directory; ``viz.live=true`` serves the scene on 127.0.0.1, prints the URL and waits for
Enter or ``viz.hold_s`` seconds before ending the server.
"""

from __future__ import annotations

import math
import select
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import OmegaConf

from falldet.data.faults import FaultDraw
from falldet.errors import ConfigError, DatasetError
from falldet.experiments.app.config import RunConfig
from falldet.experiments.app.registry import SIGNAL_DETECTORS
from falldet.experiments.runs.online import detector_block, first_sample_time, signal_detector_block
from falldet.learn.config import EvalConfig
from falldet.learn.scaling import RobotScale
from falldet.learn.signals import signal_columns
from falldet.robots.model import Robot
from falldet.schema import Q_NAMES, FaultType
from falldet.sim.config import ScenarioConfig
from falldet.sim.scenario import simulate
from falldet.sim.trajectory import Trajectory
from falldet.viz.meshcat_view import FallAnimation, Recording
from falldet.viz.server import MeshcatServer


@dataclass(frozen=True)
class SavedDetector:
    """A fitted detector of an experiment run and the settings it was trained with."""

    model: Any
    path: Path
    feature_names: tuple[str, ...]
    n_window: int
    eval: EvalConfig
    ttf: Any = None  # the fold's time-to-fall regressor, when the run saved one
    raw: bool = False  # a raw-signal detector (the CNN): feature_names are its signals


def load_saved_detector(cfg: RunConfig) -> SavedDetector:
    """The model ``animate.model`` / ``animate.detector`` / ``animate.fold`` names, checked against the config."""
    from falldet.experiments.app.artifacts import load_model

    a = cfg.animate
    run_dir = Path(a.model)
    run_config = run_dir / ".hydra" / "config.yaml"
    if not run_dir.is_dir():
        raise ConfigError(f"animate.model={a.model}: no such directory")
    if not run_config.is_file():
        raise ConfigError(f"animate.model={a.model}: not an experiment run directory (no .hydra/config.yaml)")
    path = run_dir / "models" / f"{a.detector}_fold{a.fold}.skops"
    if not path.is_file():
        saved = sorted(p.stem for p in (run_dir / "models").glob("*.skops"))
        raise ConfigError(f"animate.model={a.model}: no model {path.name} (animate.detector={a.detector}, "
                          f"animate.fold={a.fold}); saved: {saved or 'none'}")
    run = OmegaConf.load(run_config)
    raw = str(a.detector) in SIGNAL_DETECTORS
    names, n_window = tuple(run.features.names), int(run.features.n_window)
    scaled = bool(run.features.get("dimensionless", False))
    if scaled != cfg.features.dimensionless:
        raise ConfigError(f"animate.model={a.model}: the model was trained with features.dimensionless={scaled}, "
                          f"not {cfg.features.dimensionless}; set the same features.* as that run")
    if raw:
        if run.sensors.kind != cfg.sensors.kind:
            raise ConfigError(f"animate.model={a.model}: {a.detector} was trained on sensors={run.sensors.kind} "
                              f"signals, not sensors={cfg.sensors.kind}; set sensors={run.sensors.kind}")
        names = signal_columns(run.sensors.kind)
    elif names != tuple(cfg.features.names) or n_window != cfg.features.n_window:
        raise ConfigError(
            f"animate.model={a.model}: the model was trained on features {list(names)} with n_window={n_window}, "
            f"not features.names={list(cfg.features.names)} with features.n_window={cfg.features.n_window}; "
            "set the same features.* as that run")
    ecfg = EvalConfig(**{key: run.eval[key] for key in ("n_monitor", "t_transient", "incipient_from_onset")})
    model = load_model(path)
    width = getattr(model, "n_features_in_", None)
    if width != n_window * len(names):
        raise ConfigError(f"animate.model={a.model}: {path.name} was fitted on {width} columns, not "
                          f"n_window * features = {n_window} * {len(names)}: trained on other features")
    ttf_path = run_dir / "models" / f"ttf_fold{a.fold}.skops"
    ttf = load_model(ttf_path) if ttf_path.is_file() else None
    return SavedDetector(model, path, names, n_window, ecfg, ttf, raw)


def scenario_to_show(cfg: RunConfig, config_yaml: str) -> tuple[ScenarioConfig, str]:
    """The scenario of ``animate.trajectory_id`` (from the data set) or of ``fault.*``, and a title for it."""
    scenario = cfg.scenario()
    if cfg.animate.trajectory_id is None:
        f = scenario.fault
        title = "no push" if f.type == FaultType.none else f"{f.type} push {f.magnitude:.0f} N at {f.onset:.2f} s"
        return scenario, title
    from falldet.data.generate import draw_scenario, generate_dataset
    from falldet.data.store import read_table

    directory = generate_dataset(scenario, cfg.dataset, config_yaml, variability=cfg.variability)
    trajectories = read_table(directory / "trajectories.parquet", ("trajectory_id", "fault_type", "magnitude",
                                                                    "onset", "duration", "prepush_magnitude",
                                                                    "first_magnitude", "first_onset"))
    tid = cfg.animate.trajectory_id
    rows = trajectories[trajectories["trajectory_id"] == tid]
    if rows.empty:
        ids = trajectories["trajectory_id"]
        raise DatasetError(f"animate.trajectory_id={tid} is not in the data set {directory} "
                           f"(ids {ids.min()} to {ids.max()}, {len(ids)} trajectories)")
    r = rows.iloc[0]
    draw = FaultDraw(int(tid), FaultType(r["fault_type"]), float(r["magnitude"]), float(r["onset"]),
                     float(r["duration"]), float(r["prepush_magnitude"]), float(r["first_magnitude"]),
                     float(r["first_onset"]))
    title = f"trajectory {tid}: {draw.fault_type} push {draw.magnitude:.0f} N at {draw.onset:.2f} s"
    return draw_scenario(scenario, cfg.dataset, draw), title


def robot_to_show(cfg: RunConfig, scenario: ScenarioConfig, robot: Robot
                  ) -> tuple[ScenarioConfig, Robot, np.ndarray | None]:
    """The simulated robot of ``animate.trajectory_id`` (its drawn variation); the nominal one for ``fault.*``."""
    from falldet.data.variability import apply_variation, draw_variation, nominal_variation

    tid = cfg.animate.trajectory_id
    variation = (nominal_variation(scenario) if tid is None
                 else draw_variation(cfg.variability, scenario, cfg.dataset.seed, int(tid)))
    return apply_variation(scenario, robot, variation)


def recording(traj: Trajectory, title: str, detector_record=None) -> Recording:
    """What the animation shows of a simulated trajectory (and the online detector's record, if any)."""
    samples = traj.samples
    t = samples["t"].to_numpy(dtype=float)
    decision = np.full(len(t), np.nan)
    ttf = np.full(len(t), np.nan)
    t_declare = math.nan
    if detector_record is not None:
        table = detector_record.table()
        index = np.searchsorted(t, table["t"])
        decision[index] = table["decision"]
        ttf[index] = table["ttf"]
        t_declare = detector_record.t_declare
    q_end = traj.simulator.contexts["plant"].eval_output("state")[: len(Q_NAMES)].copy()
    return Recording(t=t, q=samples[list(Q_NAMES)].to_numpy(dtype=float), push_x=samples["f_ext_x"].to_numpy(float),
                     decision=decision, t_declare=t_declare, t_fall=traj.t_fall if traj.fell else math.nan,
                     q_end=q_end, title=title, ttf=ttf)


def summary(rec: Recording, detector: str) -> list[str]:
    """The declaration time, the fall time and the lead time, one line each (and the predicted time to fall at the
    declaration, when there is one)."""
    declared = f"{rec.t_declare:.3f} s" if math.isfinite(rec.t_declare) else "never"
    fell = f"{rec.t_fall:.3f} s" if math.isfinite(rec.t_fall) else "never (no fall)"
    if math.isfinite(rec.t_declare) and math.isfinite(rec.t_fall):
        lead = f"{rec.t_fall - rec.t_declare:.3f} s" + ("" if rec.t_declare < rec.t_fall else " (declared too late)")
    else:
        lead = "-"
    lines = [f"declared: {declared}" + (f" ({detector})" if detector else " (no model: animate.model=RUN_DIR)"),
             f"fell: {fell}", f"lead time: {lead}"]
    if math.isfinite(rec.t_declare) and rec.ttf is not None:
        k = int(np.argmin(np.abs(rec.t - rec.t_declare)))
        if math.isfinite(rec.ttf[k]):
            lines.append(f"predicted time to fall at the declaration: {rec.ttf[k]:.3f} s")
    return lines


def wait_for_enter(hold_s: float) -> None:
    """Until Enter is pressed on stdin or ``hold_s`` seconds have passed (a closed stdin just waits)."""
    deadline = time.monotonic() + hold_s
    while (left := deadline - time.monotonic()) > 0:
        try:
            ready, _, _ = select.select([sys.stdin], [], [], left)
        except (OSError, ValueError):  # no usable stdin
            time.sleep(left)
            return
        if ready:
            if sys.stdin.readline():
                return
            time.sleep(max(0.0, deadline - time.monotonic()))  # end of input: wait out the hold
            return


def run_animate(cfg: RunConfig, run_dir: Path, config_yaml: str) -> Recording:
    """The ``animate`` job; returns what it showed."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    if cfg.animate.fold < 1:
        raise ConfigError(f"animate.fold must be >= 1 (folds are numbered from 1), got {cfg.animate.fold}")
    saved = load_saved_detector(cfg) if cfg.animate.model else None
    scenario, title = scenario_to_show(cfg, config_yaml)
    robot = scenario.robot.load()
    block = None
    if saved is not None:
        scale = RobotScale.standing(robot, cfg.controller.q_ref) if cfg.features.dimensionless else None
        common = {"period": scenario.sim.record_period, "n_monitor": saved.eval.n_monitor,
                  "t_start": first_sample_time(saved.eval, scenario.fault.type, scenario.fault.onset),
                  "measured": scenario.sensors.kind == "realistic"}
        # the time-to-fall regressor reads feature windows: a raw-signal detector's block has no countdown
        block = (signal_detector_block(saved.model, saved.feature_names, saved.n_window, **common) if saved.raw
                 else detector_block(saved.model, saved.feature_names, saved.n_window, robot=robot, ttf=saved.ttf,
                                     scale=scale, **common))
    plant_scenario, plant_robot, q0 = robot_to_show(cfg, scenario, robot)  # the detector keeps the nominal robot
    traj = simulate(plant_scenario, plant_robot, detector=block, q0=q0, controller_robot=robot)
    rec = recording(traj, title, traj.simulator.contexts["detector"].discrete if block is not None else None)
    detector = f"{cfg.animate.detector} fold {cfg.animate.fold}, {saved.path}" if saved is not None else ""
    for line in summary(rec, detector):
        print(line)
    if cfg.viz.html or cfg.viz.live:
        with MeshcatServer(cfg.viz.port, cfg.viz.start_timeout_s) as server:
            FallAnimation(server.visualizer, robot).show(rec, scenario.sim.record_period)
            if cfg.viz.html:
                target = run_dir / "animation.html"
                target.write_text(server.visualizer.static_html(), encoding="utf-8")
                print(f"animation: {target.resolve()}")
            if cfg.viz.live:
                print(f"live view: {server.web_url}", flush=True)
                print(f"press Enter to close the server (it closes by itself after viz.hold_s={cfg.viz.hold_s:g} s)",
                      flush=True)
                wait_for_enter(cfg.viz.hold_s)
    return rec


__all__ = [
    "SavedDetector",
    "load_saved_detector",
    "recording",
    "robot_to_show",
    "run_animate",
    "scenario_to_show",
    "summary",
    "wait_for_enter",
]
