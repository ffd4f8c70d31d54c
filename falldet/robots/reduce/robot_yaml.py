"""A reduced robot's config file, ``conf/robot/<name>.yaml``: its own controller settings, by stated rules.

- ``q_ref`` = [0, 0, 0]: a reduced URDF's q = 0 is its standing posture (falldet/robots/reduce/reduction.py);
- ``kp``, ``kd``, ``d_com``, ``k_foot``, ``d_foot``: dynamic similarity with the tuned biped4
  (:func:`falldet.robots.gains.similar_gains`: the dimensionless gains are kept, the numbers are the
  robot's own, from its masses, lengths and inertias at the standing posture);
- ``torque_limit``: the URDF's effort limits of ankle, knee and hip (the reduction sums the two legs');
- ``com_x_ref``: the standing CoM's x ahead of the ankle, so the standing posture is the CoM target;
- the push ranges: ``conf/dataset/<name>.yaml`` when the robot has been calibrated, else biped4's.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from falldet.robots.gains import Gains, similar_gains
from falldet.robots.model import Robot, standing_state
from falldet.robots.packaged import DEFAULT_URDF
from falldet.schema import FIRST_ACTUATED

__all__ = ["controller_settings", "robot_config_yaml"]


def _round(value: float) -> float:
    """Six significant digits: the file stays readable and its text reproducible."""
    return float(f"{value:.6g}")


def controller_settings(robot: Robot, tuned: Gains, tuned_q_ref: Sequence[float]) -> dict[str, list[float] | float]:
    """The ``controller.*`` values of a reduced robot (rules in the module docstring), from biped4's ``tuned``
    gains at its posture ``tuned_q_ref``."""
    reference = Robot.from_urdf(DEFAULT_URDF)
    q_stand = standing_state(robot, np.zeros(3))
    gains = similar_gains(robot, q_stand, reference, standing_state(reference, np.asarray(tuned_q_ref)), tuned)
    effort = robot.model.effortLimit[FIRST_ACTUATED:].tolist()
    com_x = robot.com(q_stand)[0][0] - robot.frame_xz(q_stand, "ankle")[0]
    return {
        "q_ref": [0.0, 0.0, 0.0], "kp": [_round(k) for k in gains.kp], "kd": [_round(k) for k in gains.kd],
        "torque_limit": [_round(t) for t in effort], "com_x_ref": _round(com_x), "d_com": _round(gains.d_com),
        "k_foot": _round(gains.k_foot), "d_foot": _round(gains.d_foot),
    }


def _yaml_value(value: list[float] | float) -> str:
    return f"[{', '.join(repr(v) for v in value)}]" if isinstance(value, list) else repr(value)


def robot_config_yaml(name: str, robot: Robot, command: str, tuned: Gains, tuned_q_ref: Sequence[float], *,
                      calibrated: bool = False) -> str:
    """The text of ``conf/robot/<name>.yaml`` for the reduced robot ``robot`` (``command``: what wrote it).

    ``calibrated``: ``conf/dataset/<name>.yaml`` holds the robot's push ranges (from ``+experiment=calibrate
    robot=<name>``), which the file then selects in place of biped4's.
    """
    settings = controller_settings(robot, tuned, tuned_q_ref)
    ranges = ["defaults:", f"  - override /dataset: {name}  # its push ranges, conf/dataset/{name}.yaml"]
    lines = [
        "# @package _global_",
        *(ranges if calibrated else []),
        f"# robot={name}: urdf/reduced/{name}.urdf ({robot.mass:.2f} kg). Written by `{command}`",
        "# (falldet/robots/reduce/robot_yaml.py); do not edit by hand: rerun it.",
        "# q_ref 0: the URDF's q = 0 is its standing posture. kp, kd, d_com, k_foot, d_foot: biped4's tuned",
        "# gains carried over by dynamic similarity (falldet/robots/gains.py: stiffness over m g l of what each",
        "# joint carries, the damping ratio kept, the CoM and foot gains over M sqrt(g h) and M g L).",
        "# torque_limit: the URDF's effort limits (both legs' pitch joints summed). com_x_ref: the standing CoM",
        "# ahead of the ankle.",
        "robot:",
        f"  name: {name}",
        "controller:",
        *(f"  {key}: {_yaml_value(value)}" for key, value in settings.items()),
    ]
    return "\n".join(lines) + "\n"
