"""``+experiment=animate``: one push simulated with a saved detector online, shown in meshcat.

What is shown: ``animate.trajectory_id=N`` re-simulates trajectory N of the data set
(``dataset.*``, generated when missing) with its recorded fault and pre-push, or else
the push of ``fault.*``. ``animate.model=RUN_DIR`` names an experiment run
(``abrupt``, ``incipient``, ``both``); its ``models/<animate.detector>_fold<animate.fold>.skops``,
loaded as a fitted chain by :func:`~falldet.experiments.runs.saved_run.load_saved_run` (its model
card, or the run's results.json and config.yaml), runs in the loop through the
:class:`~falldet.sim.blocks.detector.FallDetector` block with the run's own features, window and
selection settings;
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
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from falldet.data.faults import FaultDraw
from falldet.errors import ConfigError, DatasetError
from falldet.experiments.app.config import RunConfig
from falldet.experiments.app.registry import MODEL_BASED, input_names
from falldet.experiments.runs.online import chain_block
from falldet.experiments.runs.saved_run import SavedRun, load_saved_run
from falldet.learn.chain import FittedChain
from falldet.learn.scaling import RobotScale
from falldet.robots.model import Robot
from falldet.schema import Q_NAMES, FaultType
from falldet.sim.blocks.detector import DetectorRecord
from falldet.sim.config import ScenarioConfig
from falldet.sim.scenario import simulate
from falldet.sim.trajectory import Trajectory
from falldet.viz.meshcat_view import FallAnimation, Recording
from falldet.viz.server import MeshcatServer


def load_animated_run(cfg: RunConfig) -> SavedRun:
    """The saved run ``animate.model`` / ``animate.detector`` / ``animate.fold`` names (with its time-to-fall
    regressor, if any), checked against the config's features and, for a raw-signal detector, sensing."""
    a = cfg.animate
    saved = load_saved_run(a.model, str(a.detector), int(a.fold), key="animate.model", ttf=True)
    inputs = saved.chain.inputs
    scaled = inputs.scale is not None
    if not inputs.raw and scaled != cfg.features.dimensionless:
        raise ConfigError(f"animate.model={a.model}: the model was trained with features.dimensionless={scaled}, "
                          f"not {cfg.features.dimensionless}; set the same features.* as that run")
    if inputs.raw:
        if inputs.sensing != cfg.sensors.kind:
            raise ConfigError(f"animate.model={a.model}: {a.detector} was trained on sensors={inputs.sensing} "
                              f"signals, not sensors={cfg.sensors.kind}; set sensors={inputs.sensing}")
    elif inputs.names != input_names(str(a.detector), cfg) or saved.n_window != cfg.features.n_window:
        expected = "features.names" if str(a.detector) not in MODEL_BASED else f"{a.detector}'s feature"
        raise ConfigError(
            f"animate.model={a.model}: the model was trained on features {list(inputs.names)} with "
            f"n_window={saved.n_window}, not {expected}={list(input_names(str(a.detector), cfg))} with "
            f"features.n_window={cfg.features.n_window}; set the same features.* as that run")
    return saved


def animated_chain(cfg: RunConfig, saved: SavedRun, robot: Robot) -> FittedChain:
    """The saved chain as the animation runs it: on the scenario's nominal ``robot`` and sensing (a feature chain
    of measured signals runs on the true state under ``sensors=ideal``), scaled by that robot if dimensionless."""
    inputs = saved.chain.inputs
    if inputs.raw:
        return saved.chain
    scale = RobotScale.standing(robot, cfg.controller.q_ref) if inputs.scale is not None else None
    return replace(saved.chain, inputs=replace(inputs, robot=robot, sensing=cfg.sensors.kind, scale=scale))


def scenario_to_show(cfg: RunConfig, config_yaml: str) -> tuple[ScenarioConfig, str]:
    """The scenario of ``animate.trajectory_id`` (from the data set) or of ``fault.*``, and a title for it."""
    scenario = cfg.scenario()
    if cfg.animate.trajectory_id is None:
        f = scenario.fault
        title = "no push" if f.type == FaultType.none else f"{f.type} push {f.magnitude:.0f} N at {f.onset:.2f} s"
        return scenario, title
    from falldet.data.draws import draw_scenario
    from falldet.data.generate import generate_dataset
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


def recording(traj: Trajectory, title: str, detector_record: DetectorRecord | None = None) -> Recording:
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
    """The ``animate`` job; returns what it showed (a whole robot's: :mod:`falldet.experiments.runs.animate_whole`)."""
    if cfg.robot.whole:
        from falldet.experiments.runs.animate_whole import run_animate_whole

        return run_animate_whole(cfg, run_dir, config_yaml)
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    if cfg.animate.fold < 1:
        raise ConfigError(f"animate.fold must be >= 1 (folds are numbered from 1), got {cfg.animate.fold}")
    saved = load_animated_run(cfg) if cfg.animate.model else None
    scenario, title = scenario_to_show(cfg, config_yaml)
    robot = scenario.robot.load()
    block = None
    if saved is not None:
        # the time-to-fall regressor reads feature windows: a raw-signal chain has none, so no countdown
        block = chain_block(animated_chain(cfg, saved, robot), period=scenario.sim.record_period,
                            t_start=saved.chain.start_time(scenario.fault.type, scenario.fault.onset))
    plant_scenario, plant_robot, q0 = robot_to_show(cfg, scenario, robot)  # the detector keeps the nominal robot
    traj = simulate(plant_scenario, plant_robot, detector=block, q0=q0, controller_robot=robot)
    rec = recording(traj, title, traj.simulator.contexts["detector"].discrete if block is not None else None)
    detector = f"{cfg.animate.detector} fold {cfg.animate.fold}, {saved.model_path}" if saved is not None else ""
    for line in summary(rec, detector):
        print(line)
    show_view(cfg, run_dir, lambda vis: FallAnimation(vis, robot).show(rec, scenario.sim.record_period))
    return rec


def show_view(cfg: RunConfig, run_dir: Path, draw: Callable[[Any], None]) -> None:
    """As ``viz.*`` asks: a meshcat server on 127.0.0.1 where ``draw(visualizer)`` builds the scene, saved as
    ``animation.html`` (``viz.html``) and served until Enter or ``viz.hold_s`` (``viz.live``)."""
    if not (cfg.viz.html or cfg.viz.live):
        return
    with MeshcatServer(cfg.viz.port, cfg.viz.start_timeout_s) as server:
        draw(server.visualizer)
        if cfg.viz.html:
            target = run_dir / "animation.html"
            target.write_text(server.visualizer.static_html(), encoding="utf-8")
            print(f"animation: {target.resolve()}")
        if cfg.viz.live:
            print(f"live view: {server.web_url}", flush=True)
            print(f"press Enter to close the server (it closes by itself after viz.hold_s={cfg.viz.hold_s:g} s)",
                  flush=True)
            wait_for_enter(cfg.viz.hold_s)


__all__ = [
    "animated_chain",
    "load_animated_run",
    "recording",
    "robot_to_show",
    "run_animate",
    "scenario_to_show",
    "show_view",
    "summary",
    "wait_for_enter",
]
