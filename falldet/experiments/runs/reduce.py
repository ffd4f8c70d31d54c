"""``+experiment=reduce``: a 3D humanoid of example-robot-data reduced to the planar biped, its URDF and its robot
config file written (the checked-in ones, or into ``reduce.output``)."""

from __future__ import annotations

from pathlib import Path

from falldet import CONF_DIR
from falldet.errors import ConfigError
from falldet.experiments.app.config import RunConfig
from falldet.robots.model import Robot
from falldet.robots.reduce.humanoids import HUMANOIDS, humanoid_spec
from falldet.robots.reduce.robot_yaml import robot_config_yaml
from falldet.robots.reduce.urdf_writer import write_reduced
from falldet.sim.config import ControllerConfig, tuned_gains


def run_reduce(cfg: RunConfig, run_dir: Path, config_yaml: str) -> None:
    """Reduce ``reduce.source``; write its URDF and ``conf/robot/<name>.yaml``; print a one-line summary."""
    if not cfg.reduce.source:
        raise ConfigError(f"choose a robot: reduce.source=NAME with NAME one of {sorted(HUMANOIDS)}")
    humanoid_spec(cfg.reduce.source)
    name = cfg.reduce.source
    target, reduction = write_reduced(name, Path(cfg.reduce.output) if cfg.reduce.output else None)
    # the robot group's file beside it: the checked-in conf/robot/, or reduce.output
    robot_file = (Path(cfg.reduce.output) if cfg.reduce.output else CONF_DIR / "robot") / f"{name}.yaml"
    command = f"python -m falldet.run +experiment=reduce reduce.source={name}"
    calibrated = (CONF_DIR / "dataset" / f"{name}.yaml").is_file()
    tuned = ControllerConfig()  # biped4's tuned controller, carried over by dynamic similarity
    robot_file.write_text(robot_config_yaml(name, Robot.from_urdf(target), command, tuned_gains(tuned), tuned.q_ref,
                                            calibrated=calibrated))
    print(f"{reduction.summary()}; written to {target.resolve()} and {robot_file.resolve()}")
