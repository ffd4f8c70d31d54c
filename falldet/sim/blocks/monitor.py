"""FallMonitor: the paper's ground truth, located in time by witness functions.

A fall is any link other than the foot touching the ground (ankle, knee, hip or head
point reaching z = 0: each link is a segment between two of them) or the foot leaving
the ground (heel and toe both above ``liftoff_height``). It also records whether the
heel or the toe ever rose above ``lift_height``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from falldet.robots.model import Robot
from falldet.sim.engine.framework import Context, System

LINK_POINTS = ("ankle", "knee", "hip", "head")


@dataclass
class MonitorState:
    fell: bool = False
    t_fall: float = float("nan")
    cause: str = ""
    heel_lift: bool = False
    toe_lift: bool = False


class FallMonitor(System):
    """Watches the state; at the fall it records the time and (optionally) stops the simulation."""

    def __init__(self, robot: Robot, lift_height: float = 1e-3, liftoff_height: float = 5e-3,
                 stop_on_fall: bool = True, name: str = "monitor") -> None:
        super().__init__(name)
        self.model = robot.model
        self.nq = robot.model.nq
        self.link_ids = [robot.frame_ids[n] for n in LINK_POINTS]
        self.heel_id, self.toe_id = robot.frame_ids["heel"], robot.frame_ids["toe"]
        self.lift_height, self.liftoff_height = float(lift_height), float(liftoff_height)
        self.stop_on_fall = stop_on_fall
        self.state_port = self.declare_input_port("state", 2 * self.nq)
        names = tuple(f"{n}_ground" for n in LINK_POINTS) + ("foot_liftoff", "heel_lift", "toe_lift")
        self.declare_witnesses(names, self._witness_values, self._on_event, publish_only=True)

    def initial_discrete_state(self) -> MonitorState:
        return MonitorState()

    def create_scratch(self) -> pin.Data:
        """The context's Pinocchio work space (frame placements)."""
        return self.model.createData()

    def _witness_values(self, ctx: Context) -> np.ndarray:
        data = ctx.scratch
        q = self.state_port.value(ctx)[: self.nq]
        pin.forwardKinematics(self.model, data, q)
        out = np.empty(len(self.link_ids) + 3)
        for i, fid in enumerate(self.link_ids):
            out[i] = pin.updateFramePlacement(self.model, data, fid).translation[2]
        heel_z = pin.updateFramePlacement(self.model, data, self.heel_id).translation[2]
        toe_z = pin.updateFramePlacement(self.model, data, self.toe_id).translation[2]
        out[-3] = self.liftoff_height - min(heel_z, toe_z)
        out[-2] = self.lift_height - heel_z
        out[-1] = self.lift_height - toe_z
        return out

    def _on_event(self, ctx: Context, name: str) -> None:
        state: MonitorState = ctx.discrete
        if name == "heel_lift":
            state.heel_lift = True
        elif name == "toe_lift":
            state.toe_lift = True
        elif not state.fell:
            state.fell, state.t_fall, state.cause = True, ctx.time, name
            if self.stop_on_fall:
                ctx.stop_requested = True
