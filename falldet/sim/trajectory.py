"""One simulated trajectory, whichever engine ran it, and the protocol every simulate function satisfies.

Data generation (:mod:`falldet.data.generate`) takes a :class:`SimulateFn`, so falldet's Pinocchio plant and
the MuJoCo source produce data sets, chunks and resumes through one path.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

import pandas as pd


@dataclass
class Trajectory:
    """One simulated trajectory: its outcome (the fall monitor's), its samples table (SAMPLE_COLUMNS, then the
    measured columns under realistic sensing) and what the engine left to inspect."""

    fell: bool
    t_fall: float
    heel_lift: bool
    toe_lift: bool
    cause: str
    samples: pd.DataFrame
    simulator: Any = None  # falldet's Simulator (its contexts and step statistics); None for another engine
    steps: int | None = None  # the engine's fixed steps (MuJoCo's mj_step calls); None for adaptive stepping
    #: the trajectories-table columns an engine adds (a whole 3D robot's schema.TRAJECTORY_3D_COLUMNS)
    extra_columns: dict[str, Any] = field(default_factory=dict)

    def summary_line(self) -> str:
        t_fall = f"{self.t_fall:.3f} s ({self.cause})" if self.fell else "-"
        return f"fell={self.fell} t_fall={t_fall} heel_lift={self.heel_lift} toe_lift={self.toe_lift}"


class SimulateFn(Protocol):
    """Simulate one trajectory of ``cfg`` on ``robot`` from ``q0`` (default: the standing posture), the
    controller believing ``controller_robot`` (default: ``robot``)."""

    def __call__(self, cfg: Any, robot: Any = None, *, q0: Any = None, controller_robot: Any = None) -> Trajectory:
        ...
