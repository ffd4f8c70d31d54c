"""The packaged robots through the ``robot`` config group: each reduced humanoid's file is what the reduce job
writes, and each stands undisturbed for 10 s on both grounds with its own gains."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from omegaconf import OmegaConf

from falldet import CONF_DIR, packaged_robots
from falldet.experiments.robot_config import robot_config_yaml
from falldet.schema import JOINT_NAMES
from falldet.sim.scenario import ContactModel, simulate

REDUCED = [name for name in packaged_robots() if name != "biped4"]
#: Largest joint deviation from the reference while standing 10 s: rigid ground (exact equilibrium), and the
#: compliant one, where the sole settles pitched by the lever-rule loads and the foot-flat term answers it
#: (measured: iCub 1.1e-3, Talos 8.7e-4, G1 4.7e-4, Romeo 2e-5 rad).
STANDING_TOLERANCE = {ContactModel.rigid: 1e-9, ContactModel.compliant: 1.5e-3}


def test_the_four_humanoids_are_packaged() -> None:
    assert set(REDUCED) == {"talos", "g1", "icub", "romeo"}


@pytest.mark.parametrize("name", REDUCED)
def test_robot_file_is_what_the_reduce_job_writes(compose_config, name: str) -> None:
    """conf/robot/NAME.yaml equals a fresh one (so it cannot go stale) and the group selects it."""
    cfg = OmegaConf.to_object(compose_config(f"robot={name}"))
    command = f"python -m falldet.run +experiment=reduce reduce.source={name}"
    calibrated = (CONF_DIR / "dataset" / f"{name}.yaml").is_file()
    expected = robot_config_yaml(name, cfg.robot.load(), command, calibrated=calibrated)
    assert (CONF_DIR / "robot" / f"{name}.yaml").read_text() == expected
    defaults = OmegaConf.to_object(compose_config())
    if calibrated:  # its own push ranges, not biped4's
        assert list(cfg.dataset.abrupt.magnitude) != list(defaults.dataset.abrupt.magnitude)
    assert cfg.robot.name == name and list(cfg.controller.q_ref) == [0.0, 0.0, 0.0]
    assert defaults.robot.name == "biped4"
    assert list(cfg.controller.kp) != list(defaults.controller.kp)  # its own gains, not biped4's


@pytest.mark.parametrize("contact", list(ContactModel))
@pytest.mark.parametrize("name", REDUCED)
def test_each_robot_stands_ten_seconds(compose_config, name: str, contact: ContactModel) -> None:
    cfg = OmegaConf.to_object(compose_config(f"robot={name}", f"plant.contact={contact}", "fault.type=none",
                                             "prepush.magnitude=0", "sim.t_final=10"))
    cfg = replace(cfg, fault=replace(cfg.fault, magnitude=0.0))
    trajectory = simulate(cfg.scenario())
    assert not trajectory.fell and trajectory.samples["t"].iloc[-1] == pytest.approx(10.0, abs=0.03)
    deviation = np.abs(trajectory.samples[list(JOINT_NAMES)].to_numpy() - np.asarray(cfg.controller.q_ref)).max()
    assert deviation < STANDING_TOLERANCE[contact]


def test_data_set_keys_name_the_robot(compose_config) -> None:
    """Each robot's data set has its own cache key (its name, its URDF's bytes and its gains enter it)."""
    from falldet.data.generate import dataset_key

    keys = set()
    for name in packaged_robots():
        cfg = OmegaConf.to_object(compose_config(f"robot={name}"))
        keys.add(dataset_key(cfg.scenario(), cfg.dataset, cfg.variability))
    assert len(keys) == len(packaged_robots())
