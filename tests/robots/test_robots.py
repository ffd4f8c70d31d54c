"""The packaged robots through the ``robot`` config group: each reduced humanoid's file is what the reduce job
writes, each stands undisturbed for 10 s on both grounds with its own gains, and each lifts its heel between its
calibrated lift and fall thresholds and falls above them, on both grounds."""

from __future__ import annotations

import re
from dataclasses import replace

import numpy as np
import pytest
from omegaconf import OmegaConf

from falldet import CONF_DIR
from falldet.robots.packaged import packaged_robots
from falldet.robots.reduce.robot_yaml import robot_config_yaml
from falldet.schema import JOINT_NAMES
from falldet.sim.config import ContactModel, ControllerConfig, tuned_gains
from falldet.sim.scenario import simulate

REDUCED = [name for name in packaged_robots() if name != "biped4"]
#: Largest joint deviation from the reference while standing 10 s: rigid ground (exact equilibrium), and the
#: compliant one, where the sole settles pitched by the lever-rule loads and the foot-flat term answers it
#: (measured: iCub 1.1e-3, Talos 8.7e-4, G1 4.7e-4, Romeo 2e-5 rad; biped4 2.5e-3). The issue asked 1e-3 on both;
#: the compliant offset is k_foot * pitch / kp at the ankle by statics (checked below), not drift, and with
#: ``controller.foot_pitch_reference=rest`` (the foot regulated to the pitch it rests at) it is gone.
STANDING_TOLERANCE = {ContactModel.rigid: 1e-9, ContactModel.compliant: 1.5e-3}


def test_the_four_humanoids_are_packaged() -> None:
    assert set(REDUCED) == {"talos", "g1", "icub", "romeo"}


@pytest.mark.parametrize("name", REDUCED)
def test_robot_file_is_what_the_reduce_job_writes(compose_config, name: str) -> None:
    """conf/robot/NAME.yaml equals a fresh one (so it cannot go stale) and the group selects it."""
    cfg = OmegaConf.to_object(compose_config(f"robot={name}"))
    command = f"python -m falldet.run +experiment=reduce reduce.source={name}"
    calibrated = (CONF_DIR / "dataset" / f"{name}.yaml").is_file()
    expected = robot_config_yaml(name, cfg.robot.load(), command, tuned_gains(ControllerConfig()),
                                 ControllerConfig().q_ref, calibrated=calibrated)
    assert (CONF_DIR / "robot" / f"{name}.yaml").read_text() == expected
    defaults = OmegaConf.to_object(compose_config())
    if calibrated:  # its own push ranges, not biped4's
        assert list(cfg.dataset.abrupt.magnitude) != list(defaults.dataset.abrupt.magnitude)
    assert cfg.robot.name == name and list(cfg.controller.q_ref) == [0.0, 0.0, 0.0]
    assert defaults.robot.name == "biped4"
    assert list(cfg.controller.kp) != list(defaults.controller.kp)  # its own gains, not biped4's


def stand(compose_config, name: str, contact: ContactModel, *overrides: str):
    """10 s undisturbed (no pre-push, no fault): the config and the trajectory."""
    cfg = OmegaConf.to_object(compose_config(f"robot={name}", f"plant.contact={contact}", "fault.type=none",
                                             "prepush.magnitude=0", "sim.t_final=10", *overrides))
    cfg = replace(cfg, fault=replace(cfg.fault, magnitude=0.0))
    trajectory = simulate(cfg.scenario())
    assert not trajectory.fell and trajectory.samples["t"].iloc[-1] == pytest.approx(10.0, abs=0.03)
    return cfg, trajectory


@pytest.mark.parametrize("contact", list(ContactModel))
@pytest.mark.parametrize("name", REDUCED)
def test_each_robot_stands_ten_seconds(compose_config, name: str, contact: ContactModel) -> None:
    cfg, trajectory = stand(compose_config, name, contact)
    joints = trajectory.samples[list(JOINT_NAMES)].to_numpy() - np.asarray(cfg.controller.q_ref)
    assert np.abs(joints).max() < STANDING_TOLERANCE[contact]
    if contact == ContactModel.compliant:
        # Statics of the joint rows: the ground's forces act on the foot only, so they do not enter them, and
        # gravity is compensated; what is left is kp (q_ref - q) + k_foot * foot pitch = 0 at the ankle and
        # q = q_ref at knee and hip. The sole settles pitched (heel and toe sink by their lever-rule loads), so
        # the ankle settles k_foot * pitch / kp off its reference: the whole of the compliant offset.
        settled, pitch = joints[-1], trajectory.samples["foot_angle"].iloc[-1]
        c = cfg.controller
        assert abs(pitch) > 1e-5  # the sole is pitched: the check below is not 0 = 0
        assert settled[0] == pytest.approx(c.k_foot * pitch / c.kp[0], abs=1e-9)
        assert np.abs(settled[1:]).max() < 1e-7


@pytest.mark.parametrize("name", packaged_robots())
def test_without_the_foot_flat_term_the_compliant_stance_is_an_exact_equilibrium(compose_config, name: str) -> None:
    """The settled compliant ground (each point sunk by its load) with the joints at their reference is a rest
    state: without the foot-flat term nothing moves in 10 s, so the offsets above are the controller's, not drift."""
    cfg, trajectory = stand(compose_config, name, ContactModel.compliant, "controller.k_foot=0")
    joints = trajectory.samples[list(JOINT_NAMES)].to_numpy() - np.asarray(cfg.controller.q_ref)
    assert np.abs(joints).max() < 1e-9
    assert np.ptp(trajectory.samples["foot_angle"].to_numpy()) < 1e-9


@pytest.mark.parametrize("contact", list(ContactModel))
@pytest.mark.parametrize("name", packaged_robots())
def test_with_the_rest_pitch_reference_each_robot_stands_at_its_reference(compose_config, name: str,
                                                                          contact: ContactModel) -> None:
    """``controller.foot_pitch_reference=rest`` regulates the foot to the pitch its sole settles at: the issue's
    1e-3 rad is then met on both grounds with the foot-flat term on (to round-off), and on the compliant ground the
    sole holds the lever-rule pitch the flat reference's statics start from (so the reference is not zero there)."""
    cfg, trajectory = stand(compose_config, name, contact, "controller.foot_pitch_reference=rest")
    joints = trajectory.samples[list(JOINT_NAMES)].to_numpy() - np.asarray(cfg.controller.q_ref)
    assert np.abs(joints).max() < 1e-9
    pitch = trajectory.samples["foot_angle"].to_numpy()
    assert np.ptp(pitch) < 1e-9
    if contact == ContactModel.compliant and name != "romeo":  # Romeo's CoM is 0.06 mrad from the sole's balance
        assert abs(pitch[-1]) > 1e-3
    else:
        assert abs(pitch[-1]) < 1e-4


def calibrated_thresholds(name: str) -> tuple[float, float]:
    """The abrupt lift and fall thresholds (N) that ``+experiment=calibrate robot=NAME`` measured at onset 3 s
    without pre-push, read from the comments of the robot's checked-in ranges (conf/dataset/NAME.yaml)."""
    path = CONF_DIR / "dataset" / ("calibrated.yaml" if name == "biped4" else f"{name}.yaml")
    found = re.search(r"^#\s+abrupt\s+3\.00 s\s+0\.0 ->\s+(\S+)\s+(\S+)$", path.read_text(), re.MULTILINE)
    assert found, f"{path}: no abrupt 3.00 s 0.0 line"
    return float(found[1]), float(found[2])


@pytest.mark.parametrize(("contact", "reference"), [(ContactModel.rigid, "flat"), (ContactModel.compliant, "flat"),
                                                    (ContactModel.compliant, "rest")])
@pytest.mark.parametrize("name", packaged_robots())
def test_each_robot_lifts_its_heel_and_falls_at_its_thresholds(compose_config, name: str,
                                                                contact: ContactModel, reference: str) -> None:
    """An abrupt push at 3 s a quarter of the way from the lift to the fall threshold lifts the heel, and on the rigid
    ground, where the thresholds were bisected, without a fall; one half the gap above the fall threshold fells
    the robot. The compliant ground's thresholds are within 11 % of the rigid ones (bisected, lift / fall:
    biped4 +4 / 0 %, Talos -6 / -11 %, iCub -5 / -5 %, Romeo -3 / -3 %, G1 -2 / -4 %), closer than Romeo's gap
    allows one push that lifts without a fall on both grounds, so there the lift push need not stay standing. The
    same holds with the foot regulated to its rest pitch (``controller.foot_pitch_reference=rest``)."""
    lift, fall = calibrated_thresholds(name)
    outcomes = []
    for magnitude in (lift + 0.25 * (fall - lift), fall + 0.5 * (fall - lift)):
        cfg = OmegaConf.to_object(compose_config(f"robot={name}", f"plant.contact={contact}", "fault.type=abrupt",
                                                 "fault.onset=3.0", "prepush.magnitude=0", "sim.t_final=8",
                                                 f"controller.foot_pitch_reference={reference}"))
        cfg = replace(cfg, fault=replace(cfg.fault, magnitude=magnitude))
        trajectory = simulate(cfg.scenario())
        outcomes.append((trajectory.heel_lift, trajectory.fell))
    (lifted, fell_at_lift), (_, fell_at_fall) = outcomes
    assert lifted and fell_at_fall
    if contact == ContactModel.rigid:
        assert not fell_at_lift


def test_data_set_keys_name_the_robot(compose_config) -> None:
    """Each robot's data set has its own cache key (its name, its URDF's bytes and its gains enter it)."""
    from falldet.data.generate import dataset_key

    keys = set()
    for name in packaged_robots():
        cfg = OmegaConf.to_object(compose_config(f"robot={name}"))
        keys.add(dataset_key(cfg.scenario(), cfg.dataset, cfg.variability))
    assert len(keys) == len(packaged_robots())
