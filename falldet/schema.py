"""The data set schema, defined once: joint names, table columns, contact modes, fault types.

Everything that crosses a layer boundary as a table (the simulator's logger, the
Parquet store, the learning side's features and windows, the run directory's
predictions) takes its names from here, so a log from another simulator or a real
robot converted to these columns runs through the same detectors.
Units are SI, angles in rad, time in s from the start of the simulation.
"""

from __future__ import annotations

from enum import IntEnum, StrEnum

#: Generalized coordinates, in order, as eq. (3) of the paper: the planar floating base, then the joints.
Q_NAMES: tuple[str, ...] = ("foot_x", "foot_z", "foot_angle", "ankle", "knee", "hip")
#: Generalized velocities, the same names with ``v_``.
V_NAMES: tuple[str, ...] = tuple(f"v_{name}" for name in Q_NAMES)
#: The actuated joints (the last three coordinates).
JOINT_NAMES: tuple[str, ...] = Q_NAMES[3:]
#: Index of the first actuated coordinate in q and v.
FIRST_ACTUATED = 3
#: The frames of the URDF the code relies on (contact points, fall-check points, push point).
REQUIRED_FRAMES: tuple[str, ...] = ("heel", "toe", "ankle", "knee", "hip", "head", "push")

TORQUE_COLUMNS: tuple[str, ...] = tuple(f"tau_{name}" for name in JOINT_NAMES)
EXTERNAL_FORCE_COLUMNS: tuple[str, ...] = ("f_ext_x", "f_ext_z")
#: Ground reaction on the foot at heel and toe, world frame (N).
CONTACT_FORCE_COLUMNS: tuple[str, ...] = ("f_heel_x", "f_heel_z", "f_toe_x", "f_toe_z")

#: One recorded sample, in the logger's order (without the trajectory id).
SAMPLE_COLUMNS: tuple[str, ...] = (
    "t", *Q_NAMES, *V_NAMES, *TORQUE_COLUMNS, *EXTERNAL_FORCE_COLUMNS, *CONTACT_FORCE_COLUMNS, "contact_mode",
)
#: What ``sensors=realistic`` measures (falldet/sim/blocks/sensors.py), logged after SAMPLE_COLUMNS: joint encoders
#: (rad), joint rates from filtered finite differences (rad/s), torso IMU pitch (rad) and pitch rate (rad/s),
#: heel and toe ground reaction in the foot frame (x along the sole, z normal to it, N). Absent with ideal sensors.
MEASURED_COLUMNS: tuple[str, ...] = (
    *(f"meas_{name}" for name in JOINT_NAMES), *(f"meas_v_{name}" for name in JOINT_NAMES),
    "meas_imu_pitch", "meas_imu_rate", "meas_f_heel_x", "meas_f_heel_z", "meas_f_toe_x", "meas_f_toe_z",
)
#: ``samples.parquet``: one row per recorded sample.
SAMPLES_COLUMNS: tuple[str, ...] = ("trajectory_id", *SAMPLE_COLUMNS)
#: The links whose mass and CoM the per-trajectory variation changes (the URDF's link names).
LINK_NAMES: tuple[str, ...] = ("foot", "shank", "thigh", "torso")
#: The drawn robot variation of each trajectory (``variability=randomized``; nominal values with ``none``):
#: mass scale and CoM offset along each link (m), foot friction coefficient, ground stiffness scale,
#: PD gain scales, initial lean (rad, added to the ankle angle with the sole flat).
VARIATION_COLUMNS: tuple[str, ...] = (
    *(f"var_mass_scale_{name}" for name in LINK_NAMES), *(f"var_com_offset_{name}" for name in LINK_NAMES),
    "var_friction", "var_stiffness_scale", "var_kp_scale", "var_kd_scale", "var_lean",
)
#: ``trajectories.parquet``: one row per trajectory.
TRAJECTORY_COLUMNS: tuple[str, ...] = (
    "trajectory_id", "fault_type", "magnitude", "onset", "duration", "prepush_magnitude",
    "fell", "t_fall", "heel_lift", "toe_lift", "seed",
    # intermittent faults: the first push (onset/magnitude above are the second); NaN for the other fault types
    "first_onset", "first_magnitude",
    *VARIATION_COLUMNS,
)
#: The eight push directions of the tables and scales (degrees): forward, then every 45 degrees to the robot's left.
SECTOR_AZIMUTHS: tuple[float, ...] = tuple(45.0 * k for k in range(8))
#: ``trajectories.parquet`` of a whole 3D robot (``robot.model=whole``), after TRAJECTORY_COLUMNS: the push's azimuth
#: (degrees: 0 forward, 90 to the robot's left), the fall's (the azimuth of the CoM's horizontal shift from the
#: start at the fall; NaN when it stood) and the first geom on the floor ("" when it stood). All or none.
TRAJECTORY_3D_COLUMNS: tuple[str, ...] = ("azimuth", "fall_azimuth", "fall_geom")
#: The feet of a whole 3D robot, in this order everywhere (columns, soles, legs).
FEET: tuple[str, ...] = ("left", "right")
#: A foot's columns in a 3D samples table: the floor's wrench on the sole (world axes, N and N m about the sole
#: plate's centre), whether it carries load (1/0), and its sole's four bottom corners' horizontal positions (m,
#: counter-clockwise seen from above, from the rear right corner in the foot's frame).
FOOT_COLUMNS: tuple[str, ...] = tuple(
    f"{{foot}}_{name}" for name in ("fx", "fy", "fz", "mx", "my", "mz", "loaded",
                                    *(f"c{k}_{axis}" for k in range(4) for axis in "xy")))
#: The columns every 3D samples table has (after the trajectory id), in order; the joints follow by their URDF
#: names: ``q_<joint>`` (rad), ``v_<joint>`` (rad/s), ``tau_<joint>`` (N m, the actuator's). World frame, z up,
#: the robot facing +x at the start. The base: the root link's position, orientation (quaternion x, y, z, w),
#: linear velocity and angular velocity (world axes); the CoM, its velocity and the angular momentum about it
#: (world axes); the trunk (the push body, ``torso``): orientation and angular velocity; the push (N).
HUMANOID_SAMPLE_COLUMNS: tuple[str, ...] = (
    "t",
    *(f"base_{n}" for n in ("x", "y", "z", "qx", "qy", "qz", "qw", "vx", "vy", "vz", "wx", "wy", "wz")),
    "com_x", "com_y", "com_z", "vcom_x", "vcom_y", "vcom_z", "L_com_x", "L_com_y", "L_com_z",
    *(f"trunk_{n}" for n in ("qx", "qy", "qz", "qw", "wx", "wy", "wz")),
    "f_ext_x", "f_ext_y",
    *(c.format(foot=foot) for foot in FEET for c in FOOT_COLUMNS),
)
#: ``samples.parquet`` of a whole 3D robot: its required columns (the joints' follow).
HUMANOID_SAMPLES_COLUMNS: tuple[str, ...] = ("trajectory_id", *HUMANOID_SAMPLE_COLUMNS)
#: What a whole 3D robot measures (``sensors=realistic``), after its truth: the IMU on its link (orientation in the
#: world, quaternion x, y, z, w; angular rate and specific force, both in the IMU's frame: rad/s, m/s^2) and each
#: foot's 6-axis sensor (the floor's wrench on the sole in the sole's frame, about its centre: N, N m); every
#: joint's encoder and filtered rate follow as ``meas_q_<joint>``, ``meas_v_<joint>``. NaN before the first
#: published sample (``sensors.delay``).
HUMANOID_MEASURED_COLUMNS: tuple[str, ...] = (
    *(f"meas_imu_{n}" for n in ("qx", "qy", "qz", "qw", "wx", "wy", "wz", "ax", "ay", "az")),
    *(f"meas_{foot}_{n}" for foot in FEET for n in ("fx", "fy", "fz", "mx", "my", "mz")),
)
#: The trajectory columns the learning side needs (labels, selection, outcomes).
OUTCOME_COLUMNS: tuple[str, ...] = ("trajectory_id", "fault_type", "onset", "fell", "t_fall")

#: A log (``+experiment=detect detect.logs=PATH``, docs/logs.md): a table, or a folder of tables, one row per
#: sample of a robot's or another simulator's recording. ``t`` in s, strictly increasing per trajectory.
LOG_INDEX_COLUMNS: tuple[str, ...] = ("trajectory_id", "t")
#: The lowest sample rate a log may have (Hz): the paper's 0.03 s sample period.
MIN_LOG_RATE_HZ = 33.0
#: The measured signals a log needs for a model trained with ``sensors=realistic``: the joint encoders,
#: the torso IMU's pitch and rate, the heel and toe forces in the foot frame.
LOG_MEASURED_COLUMNS: tuple[str, ...] = tuple(c for c in MEASURED_COLUMNS if not c.startswith("meas_v_"))
#: Optional in a log: the measured joint rates (computed from the encoders when absent).
LOG_OPTIONAL_MEASURED_COLUMNS: tuple[str, ...] = tuple(c for c in MEASURED_COLUMNS if c.startswith("meas_v_"))
#: What a log carries instead for a model trained with ideal sensing: the true state and ground forces.
LOG_TRUE_STATE_COLUMNS: tuple[str, ...] = (*Q_NAMES, *V_NAMES, *CONTACT_FORCE_COLUMNS)
#: Optional beside the true state: the contact mode (derived from the true vertical forces when absent).
LOG_OPTIONAL_TRUE_STATE_COLUMNS: tuple[str, ...] = ("contact_mode",)
#: Optional in a log: the robot it was recorded on (a packaged robot's name, or its URDF's robot name), one value
#: per table; ``+experiment=detect`` refuses a model trained for another robot.
LOG_ROBOT_COLUMN = "robot"
#: The optional outcomes table beside a log, so the run can score itself (as ``trajectories.parquet``).
LOG_OUTCOME_COLUMNS: tuple[str, ...] = OUTCOME_COLUMNS
#: ``declarations.parquet`` of ``+experiment=detect``: one row per trajectory and resampled sample fed to the
#: detector: the decision value (NaN until the first full window; <= 0 faulty), the latched declaration, and the
#: trajectory's declaration time (NaN: never), repeated on each of its rows.
DECLARATION_COLUMNS: tuple[str, ...] = ("trajectory_id", "t", "decision", "declared", "t_declare")
#: ``predictions.parquet`` of a run directory: one row per detector, fold and test trajectory. ``ttf_at_declare``
#: is the predicted time to fall (s) at the declaration, with ``eval.ttf=true``, of the falling trajectories declared
#: in time (TP); NaN elsewhere and without ``eval.ttf``.
PREDICTION_COLUMNS: tuple[str, ...] = (
    "detector", "fold", "trajectory_id", "fault_type", "fell", "onset", "t_fall", "t_declare", "outcome",
    "ttf_at_declare",
)


class ContactMode(IntEnum):
    """Which foot points touch the ground: the ``contact_mode`` column (the paper's flat / heel / toe rotation)."""

    FLAT = 0  # heel and toe on the ground
    HEEL = 1  # rotating about the heel, toe lifted
    TOE = 2  # rotating about the toe, heel lifted
    FLIGHT = 3  # foot off the ground

    @classmethod
    def of_contacts(cls, heel_on: bool, toe_on: bool) -> ContactMode:
        """The mode in which exactly these points touch the ground."""
        if heel_on:
            return cls.FLAT if toe_on else cls.HEEL
        return cls.TOE if toe_on else cls.FLIGHT


class FaultType(StrEnum):
    """The ``fault_type`` column and the ``fault.type`` setting."""

    abrupt = "abrupt"  # a short push (0.075 s)
    incipient = "incipient"  # a long, weaker push (1 s)
    intermittent = "intermittent"  # two short pushes in separate windows; the second is the fault that may fell
    none = "none"  # no fault: only the pre-push


#: Fault types a data set can hold (``none`` is for single simulations).
DATASET_FAULT_TYPES: tuple[str, ...] = (FaultType.abrupt.value, FaultType.incipient.value, FaultType.intermittent.value)
#: Fault types whose fault starts with a push at ``onset`` (for intermittent faults, the second push):
#: before it nothing is faulty (labels), a declaration is an early alarm (metrics), the identifier calls
#: the push window abrupt.
PUSH_FAULT_TYPES: tuple[str, ...] = (FaultType.abrupt.value, FaultType.intermittent.value)
