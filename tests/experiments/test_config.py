"""The app config composed in-process with Hydra's compose API, as ``python -m falldet.run OVERRIDES`` composes it.

Typed choices (enums) are rejected at compose time with the allowed values named and
arrive typed; every other bad setting is a :class:`~falldet.errors.FalldetError` raised
before anything is simulated; the enum switch leaves the data set key unchanged; the
calibration writes into the run directory only and prints overrides that work.
"""

from __future__ import annotations

import copy
import functools
import re
import shlex
import shutil
from enum import Enum
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from hydra import compose, initialize_config_dir
from hydra.errors import ConfigCompositionException
from omegaconf import DictConfig, OmegaConf

from falldet import CONF_DIR
from falldet.data.calibrate import Thresholds, calibration_yaml
from falldet.data.faults import PushDirection, sample_faults
from falldet.data.generate import dataset_key
from falldet.errors import ConfigError, URDFError
from falldet.experiments.app import jobs
from falldet.schema import FaultType
from falldet.sim.config import ContactModel, IntegrationMethod, fault_duration
from falldet.sim.contact.compliant import CompliantContact
from falldet.sim.contact.rigid import RigidContact
from falldet.sim.engine.steppers import TABLEAUS
from falldet.sim.scenario import build, make_contact, pulses

#: The enum-typed settings and their enums.
CHOICES: dict[str, type[Enum]] = {
    "fault.type": FaultType,
    "plant.contact": ContactModel,
    "sim.method": IntegrationMethod,
    "dataset.direction": PushDirection,
}
PACKAGED_RANGES = CONF_DIR / "dataset" / "calibrated.yaml"


def allowed(enum: type[Enum]) -> str:
    """The allowed values as OmegaConf lists them."""
    return "[" + ", ".join(member.value for member in enum) + "]"


def composition_error(compose_config, *overrides: str) -> str:
    """The text Hydra prints (without a traceback: a compact Hydra error) for overrides that do not compose."""
    with pytest.raises(ConfigCompositionException) as info:
        compose_config(*overrides)
    return f"{info.value}\n{info.value.__cause__}"


def run_job(cfg: DictConfig, run_dir: Path) -> None:
    """What ``falldet.run.main`` does with a composed config, minus Hydra's run directory and error printing."""
    jobs.run_job(OmegaConf.to_object(cfg), run_dir, OmegaConf.to_yaml(cfg))


def setting(cfg, dotted: str):
    return functools.reduce(getattr, dotted.split("."), cfg)


# ----------------------------------------------------------------------------- typed choices
@pytest.mark.parametrize("key", list(CHOICES))
def test_a_bad_choice_is_rejected_at_compose_time_naming_the_allowed_values(compose_config, key) -> None:
    message = composition_error(compose_config, "+experiment=simulate", f"{key}=bogus")
    assert f"Error merging override {key}=bogus" in message
    assert f"Invalid value 'bogus', expected one of {allowed(CHOICES[key])}" in message
    assert f"full_key: {key}\n" in message


def test_a_bad_dataset_fault_type_is_rejected_at_compose_time(compose_config) -> None:
    message = composition_error(compose_config, "+experiment=dataset", "dataset.fault_types=[abrupt,slow]")
    assert f"Invalid value 'slow', expected one of {allowed(FaultType)}" in message
    assert "full_key: dataset.fault_types[1]" in message


#: What a choice needs beside it to make a valid config.
COMPANIONS: dict[str, tuple[str, ...]] = {"dataset.direction=list": ("dataset.azimuths=[0,90]",)}


@pytest.mark.parametrize("key", list(CHOICES))
def test_every_choice_arrives_typed(run_config, key) -> None:
    assert type(setting(run_config(), key)) is CHOICES[key]  # the default too
    for member in CHOICES[key]:
        override = f"{key}={member.value}"
        assert setting(run_config(override, *COMPANIONS.get(override, ())), key) is member


def test_dataset_fault_types_arrive_typed_and_drive_the_sampling(run_config) -> None:
    cfg = run_config("dataset.fault_types=[incipient,abrupt]")
    assert cfg.dataset.fault_types == [FaultType.incipient, FaultType.abrupt]
    assert all(type(kind) is FaultType for kind in cfg.dataset.fault_types)
    draws = sample_faults(cfg.dataset)
    assert [d.fault_type for d in draws] == [FaultType.incipient] * 2 + [FaultType.abrupt] * 2
    assert all(d.duration == cfg.dataset.incipient.duration for d in draws[:2])  # getattr(cfg, kind) with an enum
    assert all(cfg.dataset.abrupt.magnitude[0] <= d.magnitude <= cfg.dataset.abrupt.magnitude[1] for d in draws[2:])


def test_the_choices_reach_the_simulation(run_config) -> None:
    assert {m.value for m in IntegrationMethod} == set(TABLEAUS)  # the enum offers exactly the simulator's methods
    cfg = run_config("sim.method=bosh3", "plant.contact=compliant", "fault.type=incipient")
    scenario = cfg.scenario()
    assert build(scenario).stepper.tableau is TABLEAUS["bosh3"]
    assert isinstance(make_contact(scenario), CompliantContact)
    assert isinstance(make_contact(run_config().scenario()), RigidContact)
    assert fault_duration(scenario.fault) == 1.0 and len(pulses(scenario)) == 2
    assert fault_duration(run_config().fault) == 0.075
    assert len(pulses(run_config("fault.type=none").scenario())) == 1  # the pre-push only
    both = sample_faults(run_config("dataset.direction=both", "dataset.n_per_fault=50").dataset)
    assert {np.sign(d.magnitude) for d in both} == {-1.0, 1.0}
    forward = sample_faults(run_config("dataset.n_per_fault=50").dataset)
    assert all(d.magnitude > 0 for d in forward)


@pytest.mark.parametrize("overrides", [(), ("plant.contact=compliant", "sim.method=bosh3", "dataset.direction=both",
                                           "dataset.fault_types=[incipient]")])
def test_enum_choices_leave_the_dataset_key_unchanged(compose_config, overrides) -> None:
    """The key (hence the cached data set) is that of the same config with plain strings, as before the enums."""
    typed = OmegaConf.to_object(compose_config("+experiment=dataset", *overrides))
    plain = copy.deepcopy(typed)
    plain.plant.contact, plain.sim.method = str(typed.plant.contact), str(typed.sim.method)
    plain.dataset.direction = str(typed.dataset.direction)
    plain.dataset.fault_types = [str(kind) for kind in typed.dataset.fault_types]
    assert type(plain.plant.contact) is str and type(plain.dataset.fault_types[0]) is str
    assert type(typed.plant.contact) is ContactModel and type(typed.dataset.fault_types[0]) is FaultType
    assert dataset_key(typed.scenario(), typed.dataset) == dataset_key(plain.scenario(), plain.dataset)


def test_incipient_compliant_simulation_writes_plain_strings(compose_config, tmp_path) -> None:
    """``fault.type=incipient plant.contact=compliant`` runs; ``fault_type`` is a plain string column in Parquet."""
    cfg = compose_config("+experiment=simulate", "fault.type=incipient", "fault.magnitude=20", "fault.onset=0.2",
                         "fault.duration=0.5", "prepush.magnitude=30", "plant.contact=compliant", "sim.t_final=1.0")
    run_job(cfg, tmp_path)
    path = tmp_path / "dataset" / "trajectories.parquet"
    column_type = pq.read_schema(path).field("fault_type").type
    assert pa.types.is_string(column_type) or pa.types.is_large_string(column_type)
    trajectories = pd.read_parquet(path)
    assert trajectories.iloc[0].duration == 0.5 and trajectories.iloc[0].prepush_magnitude == 30
    assert type(trajectories.iloc[0].fault_type) is str and trajectories.iloc[0].fault_type == "incipient"
    assert "type: incipient" in (tmp_path / "dataset" / "config.yaml").read_text()


# ----------------------------------------------------------------------------- clear errors
@pytest.mark.parametrize(("override", "error", "message"), [
    ("fault.magnitud=3", ConfigCompositionException, "Key 'magnitud' not in 'FaultConfig'"),
    ("fault.duration=-1", ConfigError, "fault.duration must be >= 0, got -1.0"),
    ("controller.torque_limit=[0,100,100]", ConfigError, "controller.torque_limit must be > 0"),
    ("robot.urdf=/nonexistent/robot.urdf", URDFError, "URDF file not found: /nonexistent/robot.urdf"),
    ("fault.type=sideways", ConfigCompositionException,
     "Invalid value 'sideways', expected one of [abrupt, incipient, intermittent, none]"),
    ("sim.t_final=-2", ConfigError, "sim.t_final must be > 0"),
    ("sim.atol=0", ConfigError, "sim.atol must be > 0, got 0.0"),
    ("sim.rtol=-1e-3", ConfigError, "sim.rtol must be >= 0, got -0.001"),
    ("plant.stiffness=-5", ConfigError, "plant.stiffness must be > 0, got -5.0"),
    ("plant.tangential_damping=-1", ConfigError, "plant.tangential_damping must be >= 0, got -1.0"),
])
def test_bad_config_is_a_clear_error(compose_config, tmp_path, override, error, message) -> None:
    with pytest.raises(error) as info:
        run_job(compose_config("+experiment=simulate", override), tmp_path)
    assert message in f"{info.value}\n{info.value.__cause__}"
    assert not (tmp_path / "dataset").exists()  # refused before anything was simulated


@pytest.mark.parametrize(("override", "error", "message"), [
    ("dataset.n_per_fault=-5", ConfigError, "dataset.n_per_fault must be >= 1, got -5"),
    ("dataset.abrupt.magnitude=[500,100]", ConfigError, "dataset.abrupt.magnitude: range min 500.0 > max 100.0"),
    ("dataset.fault_types=[abrupt,slow]", ConfigCompositionException,
     "Invalid value 'slow', expected one of [abrupt, incipient, intermittent, none]"),
    ("dataset.fault_types=[abrupt,none]", ConfigError,
     "dataset.fault_types must be a non-empty list of ['abrupt', 'incipient', 'intermittent'], got ['abrupt', 'none']"),
    ("dataset.fault_types=[]", ConfigError,
     "dataset.fault_types must be a non-empty list of ['abrupt', 'incipient', 'intermittent']"),
    ("dataset.seed=-1", ConfigError, "dataset.seed must be >= 0, got -1"),
    ("parallel.n_jobs=0", ConfigError, "parallel.n_jobs must be a number of workers (>= 1) or -1 for all cores, got 0"),
    ("dataset.prepush_magnitude=[0,1,2]", ConfigError,
     "dataset.prepush_magnitude needs 2 values [min, max], got [0.0, 1.0, 2.0]"),
    ("controller.kp=[1,2]", ConfigError, "controller.kp needs 3 values (ankle, knee, hip), got [1.0, 2.0]"),
])
@pytest.mark.parametrize("experiment", ["dataset", "calibrate"])
def test_bad_dataset_overrides(compose_config, tmp_path, experiment, override, error, message) -> None:
    root = tmp_path / "datasets"
    with pytest.raises(error) as info:
        run_job(compose_config(f"+experiment={experiment}", override, f"dataset.root={root}"), tmp_path)
    assert message in f"{info.value}\n{info.value.__cause__}"
    assert not root.exists() and not (tmp_path / "calibrated.yaml").exists()  # refused before any simulation


# ----------------------------------------------------------------------------- calibration output
def check_calibration_output(compose_config, out: str, run_dir: Path, tmp_path: Path) -> None:
    """calibrated.yaml in the run dir, conf/ untouched, and both printed ways of using it give its ranges."""
    target = run_dir / "calibrated.yaml"
    written = OmegaConf.load(target)
    lines = out.splitlines()
    assert f"written to {target.resolve()}" in lines
    overrides = shlex.split(lines[lines.index("use these ranges for one run with the overrides") + 1])
    copy_command = shlex.split(lines[-1])
    assert copy_command == ["cp", str(target.resolve()), str(PACKAGED_RANGES)]

    via_overrides = compose_config("+experiment=abrupt", *overrides).dataset
    conf_copy = shutil.copytree(CONF_DIR, tmp_path / "conf_copy")  # do what the cp command says, on a copy
    shutil.copyfile(target, conf_copy / "dataset" / "calibrated.yaml")
    with initialize_config_dir(config_dir=str(conf_copy), version_base=None):
        via_copy = compose(config_name="config", overrides=["+experiment=abrupt"]).dataset
    for dataset in (via_overrides, via_copy):
        assert dataset.abrupt.magnitude == written.abrupt.magnitude
        assert dataset.incipient.magnitude == written.incipient.magnitude
        assert dataset.prepush_magnitude == written.prepush_magnitude
        assert dataset.intermittent.magnitude == written.intermittent.magnitude
        assert dataset.intermittent.first_magnitude == written.intermittent.first_magnitude
        assert dataset.t_final == written.t_final and dataset.intermittent.t_final == written.intermittent.t_final


def test_calibrate_writes_into_the_run_dir_only(compose_config, monkeypatch, tmp_path, capsys) -> None:
    """The job's output around :func:`calibrate` (replaced by a stand-in: the real one takes ~20 s, see below)."""
    packaged = PACKAGED_RANGES.read_bytes()

    def stand_in(scenario, dataset):
        proposal = copy.deepcopy(dataset)
        proposal.abrupt.magnitude, proposal.incipient.magnitude = [401.5, 820.5], [44.0, 78.5]
        proposal.prepush_magnitude = [0.0, 200.5]
        return proposal, [Thresholds("abrupt", 2.5, 0.0, 500.0, 610.0), Thresholds("incipient", 2.0, 0.0, 52.0, 61.0)]

    monkeypatch.setattr("falldet.experiments.runs.calibrate.calibrate", stand_in)
    cfg = compose_config("+experiment=calibrate")
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    run_job(cfg, run_dir)
    proposal, measured = stand_in(None, OmegaConf.to_object(cfg).dataset)
    assert (run_dir / "calibrated.yaml").read_text() == calibration_yaml(proposal, measured)
    assert PACKAGED_RANGES.read_bytes() == packaged
    out = capsys.readouterr().out
    assert re.search(r"^abrupt +402-820 +0-320$", out, re.MULTILINE)
    check_calibration_output(compose_config, out, run_dir, tmp_path)


def test_calibrating_a_reduced_robot_points_at_its_own_ranges(compose_config, monkeypatch, tmp_path, capsys) -> None:
    """robot=romeo: a narrow range is printed with its decimals and the copy goes to conf/dataset/romeo.yaml; with
    robot.urdf (a user's robot) no copy over packaged ranges is offered."""
    def stand_in(scenario, dataset):
        proposal = copy.deepcopy(dataset)
        proposal.abrupt.magnitude, proposal.incipient.magnitude = [187.89, 192.85], [19.427, 19.972]
        return proposal, [Thresholds("abrupt", 2.5, 0.0, 189.8, 191.2)]

    monkeypatch.setattr("falldet.experiments.runs.calibrate.calibrate", stand_in)
    for overrides, copy_target in ((["robot=romeo"], CONF_DIR / "dataset" / "romeo.yaml"),
                                   ([f"robot.urdf={CONF_DIR.parent / 'urdf' / 'reduced' / 'romeo.urdf'}"], None)):
        run_dir = tmp_path / str(len(overrides[0]))
        run_dir.mkdir()
        run_job(compose_config("+experiment=calibrate", *overrides), run_dir)
        out = capsys.readouterr().out
        assert re.search(r"^abrupt +187.89-192.85 +0-320$", out, re.MULTILINE)
        assert re.search(r"^incipient +19.427-19.972 +0-46$", out, re.MULTILINE)
        copies = [line for line in out.splitlines() if line.strip().startswith("cp ")]
        if copy_target is None:
            assert copies == [] and "the packaged ranges stay" in out
        else:
            assert shlex.split(copies[0])[-1] == str(copy_target)


@pytest.mark.slow
def test_real_calibration_writes_into_the_run_dir_only(compose_config, tmp_path, capsys) -> None:
    packaged = PACKAGED_RANGES.read_bytes()
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    run_job(compose_config("+experiment=calibrate", "parallel.n_jobs=1"), run_dir)
    assert PACKAGED_RANGES.read_bytes() == packaged
    check_calibration_output(compose_config, capsys.readouterr().out, run_dir, tmp_path)


def test_tradeoff_fpr_bounds_are_rates_in_0_1(monkeypatch, capsys, tmp_path) -> None:
    """A bound outside [0, 1] is one line naming tradeoff.max_fpr, before any data set is made."""
    from helpers.cli import run_main

    status, _, err = run_main(monkeypatch, capsys, tmp_path, "+experiment=tradeoff", "tradeoff.max_fpr=[0.0,2.0]",
                              f"dataset.root={tmp_path / 'data'}")
    assert status == 2 and err.strip().count("\n") == 0
    assert "tradeoff.max_fpr must be a non-empty list of rates in [0, 1], got [0.0, 2.0]" in err
    assert not (tmp_path / "data").exists()
