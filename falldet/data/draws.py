"""One data set trajectory from its draw: the scenario of the draw, its simulation with the robot's variation, and
its row of the trajectories table. These modules shape a trajectory, so they are hashed into the data set key
(:data:`falldet.data.key.TRAJECTORY_MODULES`); the chunking, caching and locking around them are not.
"""

from __future__ import annotations

import copy
import math

from falldet.data.faults import DatasetConfig, FaultDraw, horizon
from falldet.data.variability import VariabilityConfig, Variation, apply_variation, draw_variation, nominal_variation
from falldet.robots.model import Robot
from falldet.schema import FaultType
from falldet.sim.config import ScenarioConfig, fault_duration
from falldet.sim.trajectory import SimulateFn, Trajectory


def trajectory_row(cfg: ScenarioConfig, traj: Trajectory, trajectory_id: int = 0, seed: int = -1,
                   variation: Variation | None = None) -> dict:
    """The trajectories-table row of one simulated trajectory (``variation`` None: the nominal robot of ``cfg``)."""
    intermittent = cfg.fault.type == FaultType.intermittent
    variation = variation if variation is not None else nominal_variation(cfg)
    return {
        "trajectory_id": trajectory_id, "fault_type": str(cfg.fault.type), "magnitude": float(cfg.fault.magnitude),
        "onset": float(cfg.fault.onset), "duration": fault_duration(cfg.fault),
        "prepush_magnitude": float(cfg.prepush.magnitude), "fell": bool(traj.fell), "t_fall": float(traj.t_fall),
        "heel_lift": bool(traj.heel_lift), "toe_lift": bool(traj.toe_lift), "seed": int(seed),
        "first_onset": float(cfg.fault.first_onset) if intermittent else math.nan,
        "first_magnitude": float(cfg.fault.first_magnitude) if intermittent else math.nan,
        **variation.row(), **traj.extra_columns,
    }


def draw_scenario(scenario: ScenarioConfig, dataset: DatasetConfig, draw: FaultDraw) -> ScenarioConfig:
    """The scenario of one data set trajectory: its fault and pre-push on the data set's horizon."""
    cfg = copy.deepcopy(scenario)
    cfg.fault.type, cfg.fault.magnitude, cfg.fault.onset = draw.fault_type, draw.magnitude, draw.onset
    cfg.fault.duration = draw.duration
    cfg.fault.direction = float(draw.azimuth)
    if draw.fault_type == FaultType.intermittent:
        cfg.fault.first_magnitude, cfg.fault.first_onset = draw.first_magnitude, draw.first_onset
    cfg.prepush.magnitude, cfg.prepush.onset = draw.prepush_magnitude, 0.0
    cfg.prepush.duration = dataset.prepush_duration
    cfg.sim.t_final = horizon(dataset, draw.fault_type)
    cfg.sensors.seed = [int(dataset.seed), int(draw.trajectory_id), 2]  # the sensor-noise stream of this trajectory
    return cfg


def simulate_draw(scenario: ScenarioConfig, dataset: DatasetConfig, draw: FaultDraw, robot: Robot,
                  variability: VariabilityConfig | None, simulate_fn: SimulateFn) -> tuple[dict, Trajectory]:
    """Simulate one data set trajectory (its fault, pre-push and robot variation) with ``simulate_fn``: its row and
    trajectory. The controller believes the nominal ``robot`` (a real controller knows only its URDF)."""
    variation = draw_variation(variability or VariabilityConfig(), scenario, dataset.seed, draw.trajectory_id)
    cfg, varied, q0 = apply_variation(draw_scenario(scenario, dataset, draw), robot, variation)
    traj = simulate_fn(cfg, varied, q0=q0, controller_robot=robot)
    return trajectory_row(cfg, traj, draw.trajectory_id, dataset.seed, variation), traj
