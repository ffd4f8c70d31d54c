"""The jobs ``+experiment=NAME`` selects: each takes the typed run config and its YAML text."""

from __future__ import annotations

import json
import math
import shlex
from collections.abc import Callable
from pathlib import Path

from falldet import CONF_DIR
from falldet.checks import check_all
from falldet.data.faults import DatasetConfig
from falldet.errors import ConfigError
from falldet.experiments.app.config import RunConfig


def job_simulate(cfg: RunConfig, config_yaml: str, run_dir: Path) -> None:
    """One trajectory, written as a one-trajectory data set into the run directory."""
    from falldet.data.generate import simulate_to_dataset

    print(simulate_to_dataset(cfg.scenario(), run_dir / "dataset", config_yaml))


def job_dataset(cfg: RunConfig, config_yaml: str, run_dir: Path) -> None:
    """Generate (or find cached) the data set and print its report."""
    from falldet.data.generate import generate_dataset

    directory = generate_dataset(cfg.scenario(), cfg.dataset, config_yaml, variability=cfg.variability)
    print((directory / "report.txt").read_text(), end="")
    print(f"dataset: {directory.resolve()}")


def calibration_overrides(proposal: DatasetConfig) -> list[str]:
    """The command-line overrides that apply calibrated ranges to one run (shell-quoted)."""
    ranges = {"dataset.abrupt.magnitude": proposal.abrupt.magnitude,
              "dataset.incipient.magnitude": proposal.incipient.magnitude,
              "dataset.intermittent.magnitude": proposal.intermittent.magnitude,
              "dataset.intermittent.first_magnitude": proposal.intermittent.first_magnitude,
              "dataset.prepush_magnitude": proposal.prepush_magnitude}
    horizons = {"dataset.t_final": proposal.t_final, "dataset.intermittent.t_final": proposal.intermittent.t_final}
    return ([shlex.quote(f"{key}=[{','.join(str(v) for v in values)}]") for key, values in ranges.items()]
            + [f"{key}={value}" for key, value in horizons.items()])  # the horizon the outcomes were judged over


def job_calibrate(cfg: RunConfig, config_yaml: str, run_dir: Path) -> None:
    """Measure the lift and fall thresholds; write the proposed ranges into the run directory, never into conf/."""
    from falldet.data.calibrate import PAPER_RANGES, calibrate, calibration_yaml
    from falldet.data.store import write_text_atomic

    check_all(cfg.scenario(), cfg.dataset)
    proposal, measured = calibrate(cfg.scenario(), cfg.dataset)
    target = run_dir / "calibrated.yaml"
    write_text_atomic(calibration_yaml(proposal, measured), target)
    print(f"{'range (N)':<12} {'ours':>16} {'paper':>10}")
    for kind in ("abrupt", "incipient"):
        low, high = getattr(proposal, kind).magnitude
        digits = max(0, math.ceil(-math.log10(max(high - low, 1e-9) / 100)))  # a narrow range keeps its decimals
        print(f"{kind:<12} {f'{low:.{digits}f}-{high:.{digits}f}':>16} {f'0-{PAPER_RANGES[kind]:.0f}':>10}")
    first = proposal.intermittent.first_magnitude
    print(f"{'first push':<12} {f'{first[0]:g}-{first[1]:g}':>16} {'':>10}  (intermittent; its second: abrupt's)")
    prepush = f"0-{proposal.prepush_magnitude[1]:.0f}"
    print(f"{'pre-push':<12} {prepush:>16} {'0-' + str(int(PAPER_RANGES['prepush'])):>10}")
    print(f"written to {target.resolve()}")
    print("use these ranges for one run with the overrides")
    print(f"  {' '.join(calibration_overrides(proposal))}")
    if cfg.robot.urdf:  # a user's own robot: copying over a packaged robot's ranges would change that robot's
        print(f"(for robot.urdf={cfg.robot.urdf}: pass these overrides with it; the packaged ranges stay)")
        return
    print("or make them the default by copying the file over the packaged ranges:")
    # a reduced robot's ranges are conf/dataset/NAME.yaml (its conf/robot/NAME.yaml selects them); biped4's the default
    name = cfg.robot.name
    ranges_file = CONF_DIR / "dataset" / ("calibrated.yaml" if name == "biped4" else f"{name}.yaml")
    print(f"  cp {shlex.quote(str(target.resolve()))} {shlex.quote(str(ranges_file))}")


def job_experiment(cfg: RunConfig, config_yaml: str, run_dir: Path) -> None:
    """A detection experiment (abrupt, incipient, both, intermittent, all): data set, features, detectors, reports."""
    from falldet.experiments.runs.pipeline import run_experiment

    run_experiment(cfg, run_dir, config_yaml)


def job_tradeoff(cfg: RunConfig, config_yaml: str, run_dir: Path) -> None:
    """Lead time against false alarms: the detectors at each FPR bound of ``tradeoff.max_fpr``."""
    from falldet.experiments.runs.tradeoff import run_tradeoff

    run_tradeoff(cfg, run_dir, config_yaml)


def job_animate(cfg: RunConfig, config_yaml: str, run_dir: Path) -> None:
    """One fall, detected online by a saved detector, as a meshcat animation (animation.html, or live)."""
    from falldet.experiments.runs.animate import run_animate

    run_animate(cfg, run_dir, config_yaml)


def job_multiclass(cfg: RunConfig, config_yaml: str, run_dir: Path) -> None:
    """The multi-class detectors beside the binary ones on abrupt + incipient trajectories (Section IV)."""
    from falldet.experiments.runs.multiclass import run_multiclass

    run_multiclass(cfg, run_dir, config_yaml)


def job_reduce(cfg: RunConfig, config_yaml: str, run_dir: Path) -> None:
    """Reduce a 3D humanoid of example-robot-data to the planar biped; write its URDF, print a one-line summary."""
    from falldet.robots.reduce.humanoids import HUMANOIDS, humanoid_spec
    from falldet.robots.reduce.urdf_writer import write_reduced

    if not cfg.reduce.source:
        raise ConfigError(f"choose a robot: reduce.source=NAME with NAME one of {sorted(HUMANOIDS)}")
    humanoid_spec(cfg.reduce.source)
    from falldet.robots.model import Robot
    from falldet.robots.reduce.robot_yaml import robot_config_yaml
    from falldet.sim.config import ControllerConfig, tuned_gains

    name = cfg.reduce.source
    target, reduction = write_reduced(name, Path(cfg.reduce.output) if cfg.reduce.output else None)
    # the robot group's file beside it: the checked-in conf/robot/, or reduce.output
    robot_file = (Path(cfg.reduce.output) if cfg.reduce.output else CONF_DIR / "robot") / f"{name}.yaml"
    command = f"python -m falldet.run +experiment=reduce reduce.source={name}"
    calibrated = (CONF_DIR / "dataset" / f"{name}.yaml").is_file()
    robot_file.write_text(robot_config_yaml(name, Robot.from_urdf(target), command, tuned_gains(ControllerConfig()),
                                             ControllerConfig().q_ref, calibrated=calibrated))
    print(f"{reduction.summary()}; written to {target.resolve()} and {robot_file.resolve()}")


def job_detect(cfg: RunConfig, config_yaml: str, run_dir: Path) -> None:
    """A saved detector on logs: declarations.parquet, and with outcomes the rates and lead (docs/logs.md)."""
    from falldet.experiments.runs.detect import run_detect

    run_detect(cfg, run_dir, config_yaml)


def job_logs(cfg: RunConfig, config_yaml: str, run_dir: Path) -> None:
    """The data set written as logs (docs/logs.md): what a log looks like, and input for +experiment=detect."""
    from falldet.experiments.runs.export_logs import run_export_logs

    run_export_logs(cfg, run_dir, config_yaml)


def job_export(cfg: RunConfig, config_yaml: str, run_dir: Path) -> None:
    """The data set written as ROS 2 bags with the topics of ``ros=NAME`` (docs/logs.md, "ROS 2 bags")."""
    from falldet.experiments.runs.export_bags import run_export_bags

    run_export_bags(cfg, run_dir, config_yaml)


def job_mujoco_logs(cfg: RunConfig, config_yaml: str, run_dir: Path) -> None:
    """The data set's draws simulated in MuJoCo (a data set cached under ``dataset.root``, generated when missing),
    written as a log folder ``logs/`` in the run directory."""
    from falldet.experiments.runs.mujoco_logs import generate_logs

    directory = generate_logs(cfg.scenario(), cfg.dataset, run_dir / "logs", config_yaml, cfg.mujoco, cfg.variability)
    print((directory / "report.txt").read_text(), end="")
    wall = json.loads((directory / "manifest.json").read_text())["wall_time_s"]
    print(f"logs: {directory.resolve()} ({wall:.1f} s)")


def job_mujoco_calibrate(cfg: RunConfig, config_yaml: str, run_dir: Path) -> None:
    """The lift and fall thresholds in MuJoCo, bisected as ``+experiment=calibrate`` does in falldet."""
    import time

    from falldet.data.calibrate import calibrate, calibration_yaml
    from falldet.data.store import write_text_atomic
    from falldet.mujoco.simulate import mujoco_simulate_fn

    check_all(cfg.scenario(), cfg.dataset, cfg.mujoco)
    simulator = mujoco_simulate_fn(cfg.mujoco)
    start = time.perf_counter()
    proposal, measured = calibrate(cfg.scenario(), cfg.dataset, simulator=simulator)
    wall = time.perf_counter() - start
    target = run_dir / "calibrated.yaml"
    write_text_atomic(calibration_yaml(proposal, measured).replace("+experiment=calibrate",
                                                                   "+experiment=mujoco_calibrate"), target)
    print(f"{'MuJoCo (N)':<12} {'lift':>8} {'fall':>8}   median over onsets and pre-pushes")
    for kind in ("abrupt", "incipient"):
        rows = [m for m in measured if m.fault_type == kind]
        lift, fall = (sorted(getattr(m, key) for m in rows)[len(rows) // 2] for key in ("lift", "fall"))
        print(f"{kind:<12} {lift:8.1f} {fall:8.1f}")
    print(f"written to {target.resolve()} ({wall:.0f} s)")


def job_transfer(cfg: RunConfig, config_yaml: str, run_dir: Path) -> None:
    """Detectors trained on ``transfer.train_robot``'s data set, tested on ``transfer.test_robot``'s, beside the
    test robot's in-domain figures; each robot's config composed from this run's command-line overrides."""
    from hydra.core.hydra_config import HydraConfig

    from falldet.experiments.runs.transfer import run_transfer

    overrides = list(HydraConfig.get().overrides.task) if HydraConfig.initialized() else []
    run_transfer(cfg, run_dir, config_yaml, overrides)


def run_job(cfg: RunConfig, config_yaml: str, run_dir: Path) -> None:
    """Run ``cfg.job`` inside the ``parallel.*`` back end, entered once for every fan-out of the job."""
    from falldet.parallel import parallel_backend

    with parallel_backend(cfg.parallel):
        JOBS[cfg.job](cfg, config_yaml, run_dir)


JOBS: dict[str, Callable[[RunConfig, str, Path], None]] = {
    "simulate": job_simulate,
    "dataset": job_dataset,
    "calibrate": job_calibrate,
    "abrupt": job_experiment,
    "incipient": job_experiment,
    "both": job_experiment,
    "intermittent": job_experiment,
    "all": job_experiment,
    "tradeoff": job_tradeoff,
    "animate": job_animate,
    "multiclass": job_multiclass,
    "reduce": job_reduce,
    "detect": job_detect,
    "logs": job_logs,
    "export": job_export,
    "mujoco_logs": job_mujoco_logs,
    "mujoco_calibrate": job_mujoco_calibrate,
    "transfer": job_transfer,
}
