"""``+experiment=detect`` on a whole robot's logs (docs/logs.md, "Whole robots"): its tables or bags read through its
kinematics, for a model of the whole robot or of its planar reduction.

The logs' names are checked against the whole robot's URDF (:class:`~falldet.logs.kinematics.RobotKinematics`),
their times and values as any log's; each trajectory is held at the model's instants (the causal hold of
:mod:`falldet.logs.resample`) and the joint rates filtered from the encoders where the log has none, as the run's
sensors did. Then a whole robot's model reads the data set's measured columns (the feet in the soles' frames,
the IMU on the log's link: its state estimate runs through that link's chain), a planar model the planar signals of
:func:`~falldet.logs.whole_logs.planar_log` (the pelvis's pitch, not the IMU's).
"""

from __future__ import annotations

from dataclasses import replace

import pandas as pd

from falldet.errors import ConfigError, DatasetError
from falldet.experiments.app.artifacts import Timings
from falldet.experiments.runs.saved_run import SavedRun
from falldet.learn.chain import ChainInputs
from falldet.logs.kinematics import RobotKinematics
from falldet.logs.resample import resample, trajectory_rates
from falldet.logs.tables import LogSet
from falldet.logs.whole_logs import WholeLayout, check_whole_logs, measured_samples, planar_log, with_chain_rates
from falldet.robots.config import WHOLE_ROBOTS


def is_whole_log(logs: LogSet) -> bool:
    """The logs are a whole robot's (joint columns by URDF name)."""
    return any(c.startswith("meas_q_") for c in logs.samples.columns)


def log_kinematics(saved: SavedRun, mapped: str = "") -> RobotKinematics:
    """The kinematics of the whole robot the logs are of: the model's (a whole robot's, or the whole robot its
    planar model is a reduction of); ``mapped``, the whole robot a bag map names, must be that one."""
    name = str(saved.robot.name)
    if name not in WHOLE_ROBOTS:
        raise ConfigError(f"the logs are a whole robot's, but the model is of robot {name}, which is not a reduction "
                          f"of a whole robot falldet knows ({', '.join(WHOLE_ROBOTS)})")
    if mapped and mapped != name:
        raise ConfigError(f"the map reads the bags as the whole {mapped} (ros.whole), but the model is of {name}")
    from falldet.experiments.runs.pipeline import whole_kinematics

    return whole_kinematics(name)


def with_rates(held: pd.DataFrame, layout: WholeLayout, period: float, cutoff: float
               ) -> tuple[pd.DataFrame, WholeLayout]:
    """The held log with every joint's rate filtered from its encoder (where the log has none), as the run's
    sensors did: backward differences at the period through a first-order low-pass at ``cutoff`` Hz."""
    if layout.rates:
        return held, layout
    rates = trajectory_rates(held, [f"meas_q_{j}" for j in layout.joints], period, cutoff)
    columns = pd.DataFrame(rates, columns=[f"meas_v_{j}" for j in layout.joints], index=held.index)
    return pd.concat([held, columns], axis=1), replace(layout, rates=True)


def whole_inputs(saved: SavedRun, logs: LogSet, kin: RobotKinematics, timings: Timings
                 ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``(held log, the chain's per-sample inputs)`` of a whole robot's checked logs (module doc)."""
    if saved.sensing != "realistic":
        raise DatasetError(f"a whole robot's logs are what it measures: the model was trained with sensors="
                           f"{saved.sensing}; use a model trained with sensors=realistic")
    layout = check_whole_logs(logs, saved.period, kin)
    with timings.stage("resample"):
        samples, chain = (logs.samples, []) if saved.robot.whole else with_chain_rates(logs.samples, layout, kin)
        held = resample(samples, saved.period, [*layout.columns, *chain])
        held, layout = with_rates(held, layout, saved.period, saved.velocity_cutoff)
    with timings.stage("features"):
        if not saved.robot.whole:
            heel, toe = saved.load_robot().foot_points()
            return held, saved.chain.inputs.table(planar_log(held, layout, kin, (float(heel[0]), float(toe[0]))))
        inputs = saved.chain.inputs
        return held, _on_link(inputs, layout.imu_link).table(measured_samples(held, layout, kin))


def _on_link(inputs: ChainInputs, imu_link: str) -> ChainInputs:
    """The chain's inputs with the state estimate reading the IMU on ``imu_link``; a raw-signal model, which reads
    the IMU's channels as it was trained, only on its own link."""
    trained = inputs.body.imu_link if inputs.body is not None else imu_link
    if inputs.raw:
        if imu_link != trained:
            raise DatasetError(f"the logs' IMU is on {imu_link}; this raw-signal model learnt the IMU of {trained}")
        return inputs
    return replace(inputs, body=replace(inputs.body, imu_link=imu_link))


__all__ = ["is_whole_log", "log_kinematics", "whole_inputs", "with_rates"]
