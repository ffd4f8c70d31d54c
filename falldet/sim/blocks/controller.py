"""PDController: the standing controller of Section II.B.

Joint-space PD about a standing posture with gravity compensation, plus two ankle
terms: one that moves the CoM back over its reference point inside the support
polygon, and one that pushes the foot back flat when it rotates. Torques saturate.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from falldet.errors import ConfigError
from falldet.robots.model import Robot
from falldet.schema import FIRST_ACTUATED, JOINT_NAMES
from falldet.sim.engine.framework import Context, System


class ControllerScratch:
    """A controller context's Pinocchio work space and its last torque, keyed on the state (as bytes).

    The witness check after a step and the last integration stage see the same state,
    so the second evaluation (gravity, CoM: the costly part) is spared.
    """

    __slots__ = ("data", "key", "tau")

    def __init__(self, model: pin.Model) -> None:
        self.data = model.createData()
        self.key = b""
        self.tau: list[float] = []


class PDController(System):
    """tau = g(q) + Kp (q_ref - q) - Kd v  + ankle CoM and foot-flat feedback, clipped to the limits.

    The foot-flat term is ``k_foot (pitch - foot_pitch_ref) + d_foot pitch_rate``: it pushes the foot back to
    ``foot_pitch_ref`` (0, level, unless the scenario asks for the pitch the sole rests at)."""

    def __init__(self, robot: Robot, q_ref: np.ndarray, kp: np.ndarray, kd: np.ndarray, torque_limit: np.ndarray,
                 com_x_ref: float, k_com: float, d_com: float, k_foot: float, d_foot: float,
                 gravity_compensation: bool = True, enabled: bool = True, name: str = "controller",
                 foot_pitch_ref: float = 0.0) -> None:
        super().__init__(name)
        self.model = robot.model
        self.q_ref = np.asarray(q_ref, dtype=float)
        self.kp, self.kd = np.asarray(kp, dtype=float), np.asarray(kd, dtype=float)
        self.limit = np.asarray(torque_limit, dtype=float)
        self.n_joints = len(JOINT_NAMES)
        if np.any(self.limit <= 0):
            raise ConfigError(f"controller torque limits must be > 0, got {self.limit.tolist()}")
        self.com_x_ref, self.k_com, self.d_com = float(com_x_ref), float(k_com), float(d_com)
        self.k_foot, self.d_foot = float(k_foot), float(d_foot)
        self.foot_pitch_ref = float(foot_pitch_ref)  # rad: the pitch the foot-flat term pushes the foot back to
        self.gravity_compensation = gravity_compensation
        self._ref, self._kp, self._kd = self.q_ref.tolist(), self.kp.tolist(), self.kd.tolist()
        self._limit = self.limit.tolist()
        self.enabled = enabled
        self.nq = robot.model.nq
        self._weight = robot.gravity * robot.mass  # N
        self.state_port = self.declare_input_port("state", 2 * self.nq)
        self.declare_output_port("tau", self.n_joints, self._calc_tau)

    def create_scratch(self) -> ControllerScratch:
        return ControllerScratch(self.model)

    def _calc_tau(self, ctx: Context, out: np.ndarray) -> None:
        if not self.enabled:
            out[:] = 0.0
            return
        x = self.state_port.value(ctx)
        memo: ControllerScratch = ctx.scratch
        key = x.tobytes()
        if key == memo.key:
            out[:] = memo.tau
            return
        data, nq, j0 = memo.data, self.nq, FIRST_ACTUATED
        # three joints: plain floats are several times cheaper than numpy here (the hot path)
        xs = x.tolist()
        (kp_a, kp_k, kp_h), (kd_a, kd_k, kd_h), (r_a, r_k, r_h) = self._kp, self._kd, self._ref
        q_a, q_k, q_h = xs[j0:nq]
        v_a, v_k, v_h = xs[nq + j0:]
        tau_a = kp_a * (r_a - q_a) - kd_a * v_a
        tau_k = kp_k * (r_k - q_k) - kd_k * v_k
        tau_h = kp_h * (r_h - q_h) - kd_h * v_h
        # the ankle terms act on the foot's pitch (q[2]) and the base's horizontal position (q[0])
        tau_a += self.k_foot * (xs[2] - self.foot_pitch_ref) + self.d_foot * xs[nq + 2]
        if self.gravity_compensation or self.k_com or self.d_com:
            # one Pinocchio pass, the CoM Jacobian, gives the CoM terms and the gravity torque: in a uniform
            # field the potential is m g z_com, so G(q) = m g dz_com/dq (the RNEA's G(q) to round-off)
            J = pin.jacobianCenterOfMass(self.model, data, x[:nq])
            if self.gravity_compensation:
                w = self._weight
                g_a, g_k, g_h = J[2, j0:].tolist()
                tau_a += w * g_a
                tau_k += w * g_k
                tau_h += w * g_h
            if self.k_com or self.d_com:
                vcom_x = float(J[0] @ x[nq:])
                com_error = float(data.com[0][0]) - xs[0] - self.com_x_ref
                tau_a -= self.k_com * com_error + self.d_com * (vcom_x - xs[nq])
        l_a, l_k, l_h = self._limit
        memo.key = key
        memo.tau = [min(max(tau_a, -l_a), l_a), min(max(tau_k, -l_k), l_k), min(max(tau_h, -l_h), l_h)]
        out[:] = memo.tau
