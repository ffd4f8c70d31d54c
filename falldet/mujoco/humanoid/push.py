"""Pushing a standing humanoid from any direction, and where its falls begin.

A push is a horizontal force at the torso's CoM (the heaviest body named ``torso``, else the root), of a
magnitude (N), an azimuth (degrees: 0 forward, 90 to the robot's left, the robot facing +x at the start),
an onset and a duration (abrupt 0.075 s, incipient 1 s, as the planar pushes). The robot starts at rest on
the floor (:func:`~falldet.mujoco.humanoid.support.settled_state`) under the standing controller. A fall is
the first floor contact of any geom other than the two sole plates; its direction is the azimuth of the
CoM's horizontal displacement from the start at that instant.

:func:`fall_threshold` bisects the smallest magnitude that falls in one direction (the outcome is monotone
in the magnitude there, as for the planar robots); :func:`direction_thresholds` does it at every 45 degrees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from falldet.errors import ConfigError
from falldet.mujoco.humanoid.config import AZIMUTHS
from falldet.mujoco.humanoid.model import HumanoidModel
from falldet.mujoco.humanoid.support import settled_state, step_controlled
from falldet.mujoco.model import require_mujoco
from falldet.schema import FaultType
from falldet.sim.config import DEFAULT_DURATION

#: The push kinds a 3D humanoid takes, each with the planar faults' default duration (sim.config.DEFAULT_DURATION).
KINDS: tuple[str, ...] = (FaultType.abrupt.value, FaultType.incipient.value)


@dataclass(frozen=True)
class Push:
    """One push: ``magnitude`` (N, >= 0), ``azimuth`` (degrees, 0 forward, 90 left), ``onset`` (s), ``kind``."""

    magnitude: float
    azimuth: float = 0.0
    onset: float = 1.0
    kind: str = "abrupt"

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ConfigError(f"push kind must be one of {list(KINDS)}, got {self.kind!r}")
        if not (math.isfinite(self.magnitude) and self.magnitude >= 0):
            raise ConfigError(f"push magnitude must be a finite number >= 0 N, got {self.magnitude}")
        if not math.isfinite(self.azimuth):
            raise ConfigError(f"push azimuth must be a finite number of degrees, got {self.azimuth}")

    @property
    def duration(self) -> float:
        """Seconds the force acts."""
        return DEFAULT_DURATION[FaultType(self.kind)]


@dataclass(frozen=True)
class PushOutcome:
    """Whether it fell, when (s, NaN: not), the first non-sole geom on the floor and the fall's azimuth (deg)."""

    fell: bool
    t_fall: float
    geom: str
    fall_azimuth: float


def torso_body(model) -> int:
    """The heaviest body whose name holds ``torso`` (the push point), else the root body."""
    named = [b for b in range(1, model.nbody) if "torso" in model.body(b).name]
    return max(named, key=lambda b: model.body_mass[b]) if named else 1


def apply_push(data, body: int, force: np.ndarray) -> None:
    """``force`` (3,) at the body's CoM, not its frame origin: the force and its moment about the origin in
    ``xfrc_applied`` (the cross product written out: this runs every step of a push)."""
    arm = data.xipos[body] - data.xpos[body]
    data.xfrc_applied[body, :3] = force
    data.xfrc_applied[body, 3:] = (arm[1] * force[2] - arm[2] * force[1], arm[2] * force[0] - arm[0] * force[2],
                                   arm[0] * force[1] - arm[1] * force[0])


def fall_of(model, data, geom: int, com0: np.ndarray) -> tuple[str, float]:
    """``(name of the geom on the floor, azimuth of the CoM's horizontal shift from com0 in degrees)`` at a fall."""
    shift = data.subtree_com[0] - com0
    name = model.geom(geom).name or model.body(model.geom_bodyid[geom]).name
    return name, math.degrees(math.atan2(shift[1], shift[0])) % 360.0


def floor_contact(humanoid: HumanoidModel, data, floor: int) -> int | None:
    """A geom other than the soles touching the floor, or None (the contacts' geom pairs read as one array: this
    runs every step)."""
    if data.ncon == 0:
        return None
    soles = humanoid.soles
    for first, second in data.contact.geom[: data.ncon].tolist():
        other = second if first == floor else first if second == floor else None
        if other is not None and other not in soles:
            return int(other)
    return None


def simulate_push(humanoid: HumanoidModel, push: Push, t_final: float = 6.0, *, support_period: float = 0.02,
                  start: np.ndarray | None = None) -> PushOutcome:
    """Push the humanoid standing at rest and run to ``t_final`` or the fall (module doc)."""
    mujoco = require_mujoco()
    model = humanoid.model
    data = mujoco.MjData(model)
    data.qpos[:] = settled_state(humanoid) if start is None else start
    mujoco.mj_forward(model, data)
    com0 = data.subtree_com[0].copy()
    body, floor = torso_body(model), model.geom("floor").id
    angle = math.radians(push.azimuth)
    force = push.magnitude * np.array([math.cos(angle), math.sin(angle), 0.0])
    touched: list[int] = []

    def pushing(d) -> None:
        apply_push(d, body, force if push.onset <= d.time < push.onset + push.duration else np.zeros(3))

    def fallen(d) -> bool:
        geom = floor_contact(humanoid, d, floor)
        if geom is not None:
            touched.append(geom)
        return geom is not None

    if not step_controlled(humanoid, data, t_final, support_period, before_step=pushing, after_step=fallen):
        return PushOutcome(False, math.nan, "", math.nan)
    return PushOutcome(True, float(data.time), *fall_of(model, data, touched[0], com0))


def fall_threshold(humanoid: HumanoidModel, azimuth: float, kind: str = "abrupt", *, high: float = 2000.0,
                   tolerance: float = 1.0, t_final: float = 6.0) -> tuple[float, float]:
    """``(largest safe, smallest falling)`` magnitude (N) in one direction, by bisection to ``tolerance`` N;
    ``(high, inf)`` when even ``high`` N is safe."""
    start = settled_state(humanoid)
    low = 0.0
    if not simulate_push(humanoid, Push(high, azimuth, kind=kind), t_final, start=start).fell:
        return high, math.inf
    while high - low > tolerance:
        middle = 0.5 * (low + high)
        if simulate_push(humanoid, Push(middle, azimuth, kind=kind), t_final, start=start).fell:
            high = middle
        else:
            low = middle
    return low, high


def direction_thresholds(humanoid: HumanoidModel, kind: str = "abrupt", azimuths=AZIMUTHS, **kwargs
                         ) -> dict[float, tuple[float, float]]:
    """:func:`fall_threshold` at each azimuth."""
    return {float(a): fall_threshold(humanoid, float(a), kind, **kwargs) for a in azimuths}


__all__ = ["AZIMUTHS", "KINDS", "Push", "PushOutcome", "apply_push", "direction_thresholds", "fall_of",
           "fall_threshold", "floor_contact", "simulate_push", "torso_body"]
