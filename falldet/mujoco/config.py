"""The ``mujoco`` group: how the MuJoCo model is built and stepped (pure dataclasses: no MuJoCo import).

Every number here is where the MuJoCo source differs from falldet's own simulator by
choice rather than by engine; docs/mujoco.md gives the reasons.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

from falldet.checks import Checked
from falldet.errors import ConfigError


class MujocoIntegrator(StrEnum):
    """``mujoco.integrator``: MuJoCo's fixed-step integrators usable with the split ``mj_step1`` / ``mj_step2``."""

    euler = "euler"  # semi-implicit Euler (MuJoCo's default)
    implicitfast = "implicitfast"  # implicit in the velocity-dependent forces, without their Coriolis part


class MujocoCone(StrEnum):
    """``mujoco.cone``: the friction cone's approximation."""

    elliptic = "elliptic"  # |f_t| <= mu f_n (in the plane: Coulomb's law exactly)
    pyramidal = "pyramidal"  # MuJoCo's default, four edges


@dataclass
class MujocoConfig(Checked):
    """``mujoco.*``: the MuJoCo model's contact, limits and step (defaults documented in docs/mujoco.md)."""

    #: s: MuJoCo's time step, also the control period (torques held over it)
    timestep: float = 0.001
    #: m: radius of the heel and toe spheres (lowest point on the heel / toe frame with the sole flat; as the foot
    #: pivots the frame rises r (1 - cos angle), at most 2 r, below monitor.liftoff_height)
    contact_radius: float = 0.001
    #: MuJoCo solref of the ground contact: (time constant s, damping ratio), a critically damped 5 ms spring
    solref: list[float] = field(default_factory=lambda: [0.005, 1.0])
    #: MuJoCo solimp of the ground contact: (d0, dwidth, width m, midpoint, power)
    solimp: list[float] = field(default_factory=lambda: [0.95, 0.99, 0.001, 0.5, 2.0])
    #: solref of the joint limits (falldet: a stiff one-sided spring with damping)
    solref_limit: list[float] = field(default_factory=lambda: [0.005, 1.0])
    cone: MujocoCone = MujocoCone.elliptic
    #: ratio of the frictional to the normal constraint impedance: > 1 lessens the soft contact's creep
    impratio: float = 10.0
    integrator: MujocoIntegrator = MujocoIntegrator.euler
    #: s: the robot settles on the soft ground (no push, controller on) before t = 0; then foot_x and t restart at 0
    settle_time: float = 1.0

    def check(self) -> None:
        """Reject settings MuJoCo cannot run, naming the setting."""
        positive = {"mujoco.timestep": self.timestep, "mujoco.contact_radius": self.contact_radius,
                    "mujoco.impratio": self.impratio}
        for key, value in positive.items():
            if not value > 0:
                raise ConfigError(f"{key} must be > 0, got {value}")
        if not self.settle_time >= 0:
            raise ConfigError(f"mujoco.settle_time must be >= 0, got {self.settle_time}")
        for key, n in (("solref", 2), ("solref_limit", 2), ("solimp", 5)):
            values = list(getattr(self, key))
            if len(values) != n:
                raise ConfigError(f"mujoco.{key} needs {n} values, got {values}")
        for key in ("solref", "solref_limit"):
            timeconst, ratio = getattr(self, key)
            if not timeconst >= 2 * self.timestep or not ratio > 0:
                raise ConfigError(f"mujoco.{key} = {list(getattr(self, key))}: the time constant must be >= 2 x "
                                  f"mujoco.timestep ({2 * self.timestep}) and the damping ratio > 0")
        d0, dwidth, width = self.solimp[:3]
        if not (0 < d0 < 1 and 0 < dwidth < 1 and width > 0):
            raise ConfigError(f"mujoco.solimp = {list(self.solimp)}: d0 and dwidth must be in (0, 1), width > 0")


__all__ = ["MujocoCone", "MujocoConfig", "MujocoIntegrator"]
