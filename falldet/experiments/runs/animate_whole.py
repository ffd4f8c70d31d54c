"""``+experiment=animate robot=g1_3d|talos_3d``: one push of a whole 3D robot with a saved 3D detector, shown in
meshcat with the robot's meshes (:mod:`falldet.viz.whole_view`).

The push of ``fault.*`` (its ``fault.direction``), simulated by the whole robot's simulate function; with
``animate.model=RUN_DIR`` (a run of ``robot=g1_3d`` or ``talos_3d``) the fold's saved chain runs over the
trajectory (its features, from the state estimate with ``sensors=realistic``; the offline and online chains agree
sample for sample) and declares; at the declaring sample the fall direction is predicted as the azimuth of the CoM's
horizontal velocity (docs/robots3d.md). Prints the declaration, the fall, the lead and both fall directions;
writes ``animation.html``; ``viz.live=true`` serves it on 127.0.0.1 as the planar view does.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pinocchio as pin

from falldet.errors import ConfigError
from falldet.experiments.app.config import RunConfig
from falldet.experiments.runs.saved_run import load_saved_run
from falldet.robots.whole import WholeBody
from falldet.viz.whole_view import WholeRecording


def configurations(samples: pd.DataFrame, body: WholeBody) -> np.ndarray:
    """(n, nq): Pinocchio's free-flyer configurations of the body's URDF at each recorded sample (every joint by
    its name)."""
    model = pin.buildModelFromUrdf(str(body.urdf), pin.JointModelFreeFlyer())
    q = np.tile(np.asarray(pin.neutral(model)), (len(samples), 1))
    q[:, :7] = samples[[f"base_{a}" for a in ("x", "y", "z", "qx", "qy", "qz", "qw")]].to_numpy(dtype=float)
    for joint_id in range(2, model.njoints):
        name = model.names[joint_id]
        q[:, model.joints[joint_id].idx_q] = samples[f"q_{name}"].to_numpy(dtype=float)
    return q


def declaration(cfg: RunConfig, samples: pd.DataFrame) -> tuple[float, float, tuple[float, float], str]:
    """``(t_declare, predicted fall azimuth, the CoM's ground point there, detector)`` of the saved chain
    ``animate.*`` over the trajectory; NaN and "" without a model."""
    a = cfg.animate
    if not a.model:
        return math.nan, math.nan, (0.0, 0.0), ""
    saved = load_saved_run(a.model, str(a.detector), int(a.fold), key="animate.model")
    chain = saved.chain
    if not chain.inputs.whole:
        raise ConfigError(f"animate.model={a.model} is a planar robot's run; a whole robot's animation needs a run of "
                          "robot=g1_3d or robot=talos_3d")
    features = chain.inputs.table(samples)
    fed = chain.fed_samples(features, pd.Series([chain.start_time(cfg.fault.type, cfg.fault.onset)]))
    t_declare = float(chain.declarations(fed)["t_declare"].iloc[0])
    if not math.isfinite(t_declare):
        return math.nan, math.nan, (0.0, 0.0), f"{a.detector} fold {a.fold}"
    row = features.iloc[int(np.argmin(np.abs(features["t"].to_numpy() - t_declare)))]
    com = samples.iloc[int(np.argmin(np.abs(samples["t"].to_numpy() - t_declare)))]
    azimuth = math.degrees(math.atan2(row["vcom_y"], row["vcom_x"])) % 360.0
    return t_declare, azimuth, (float(com["com_x"]), float(com["com_y"])), f"{a.detector} fold {a.fold}"


def run_animate_whole(cfg: RunConfig, run_dir: Path, config_yaml: str) -> WholeRecording:
    """The ``animate`` job of a whole robot; returns what it showed."""
    from falldet.experiments.runs.animate import show_view
    from falldet.experiments.runs.pipeline import whole_body
    from falldet.mujoco.humanoid.simulate import simulate_humanoid
    from falldet.viz.whole_view import WholeFallAnimation

    if cfg.animate.trajectory_id is not None:
        raise ConfigError("animate.trajectory_id: a whole robot's animation shows the push of fault.* (set "
                          "fault.magnitude, fault.direction, fault.onset)")
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    scenario = cfg.scenario()
    traj = simulate_humanoid(scenario)
    samples = traj.samples.assign(trajectory_id=0)
    t_declare, predicted, point, detector = declaration(cfg, samples)
    body = whole_body(str(cfg.robot.name))
    f = scenario.fault
    rec = WholeRecording(samples["t"].to_numpy(dtype=float), configurations(samples, body),
                         samples[["f_ext_x", "f_ext_y"]].to_numpy(dtype=float), t_declare,
                         traj.t_fall if traj.fell else math.nan, predicted, point,
                         f"{f.type} push {f.magnitude:.0f} N from {f.direction:.0f} deg at {f.onset:.2f} s")
    for line in summary_lines(rec, detector, traj.extra_columns.get("fall_azimuth", math.nan)):
        print(line)
    show_view(cfg, run_dir, lambda vis: WholeFallAnimation(vis, body).show(rec, scenario.sim.record_period))
    return rec


def summary_lines(rec: WholeRecording, detector: str, fall_azimuth: float) -> list[str]:
    """The declaration, the fall, the lead and the predicted and true fall directions, one line each."""
    declared = f"{rec.t_declare:.3f} s" if math.isfinite(rec.t_declare) else "never"
    fell = f"{rec.t_fall:.3f} s" if math.isfinite(rec.t_fall) else "never (no fall)"
    lead = (f"{rec.t_fall - rec.t_declare:.3f} s" if math.isfinite(rec.t_declare) and math.isfinite(rec.t_fall)
            else "-")
    lines = [f"declared: {declared}" + (f" ({detector})" if detector else " (no model: animate.model=RUN_DIR)"),
             f"fell: {fell}", f"lead time: {lead}"]
    if math.isfinite(rec.predicted_azimuth):
        lines.append(f"predicted fall direction: {rec.predicted_azimuth:.1f} deg")
    if math.isfinite(fall_azimuth):
        lines.append(f"fall direction: {fall_azimuth:.1f} deg")
    return lines


__all__ = ["configurations", "declaration", "run_animate_whole", "summary_lines"]
