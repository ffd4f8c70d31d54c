"""Pushes from any direction: the azimuth draws, the per-direction magnitude scale, the planar robots' sagittal
limit and the planar sign of a backward push."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from falldet.data.faults import DatasetConfig, FaultRanges, PushDirection, direction_factor, sample_faults
from falldet.data.generate import generate_dataset
from falldet.errors import ConfigError
from falldet.sim.config import ScenarioConfig
from falldet.sim.scenario import simulate

SCALE = [1.0, 1.2, 1.6, 1.5, 1.3, 1.5, 1.7, 1.2]


def test_any_direction_draws_a_uniform_azimuth_after_the_forward_draws() -> None:
    forward = sample_faults(DatasetConfig(n_per_fault=400))
    around = sample_faults(DatasetConfig(n_per_fault=400, direction=PushDirection.any))
    azimuths = np.array([d.azimuth for d in around])
    assert azimuths.min() >= 0.0 and azimuths.max() < 360.0
    counts, _ = np.histogram(azimuths, bins=8, range=(0.0, 360.0))
    assert counts.min() > 0.6 * len(azimuths) / 8  # every octant drawn about as often (800 draws)
    for a, b in zip(forward, around, strict=True):  # the azimuth comes last: the other draws are forward's
        assert (a.magnitude, a.onset, a.prepush_magnitude) == (b.magnitude, b.onset, b.prepush_magnitude)
        assert a.azimuth == 0.0


def test_a_list_of_azimuths_draws_among_them() -> None:
    draws = sample_faults(DatasetConfig(n_per_fault=100, direction=PushDirection.list, azimuths=[90.0, -90.0]))
    assert {d.azimuth for d in draws} == {90.0, 270.0}  # degrees taken modulo 360


def test_the_direction_scale_multiplies_each_directions_magnitudes() -> None:
    base = DatasetConfig(n_per_fault=200, direction=PushDirection.any)
    scaled = replace(base, abrupt=replace(base.abrupt, direction_scale=SCALE))
    for a, b in zip(sample_faults(base), sample_faults(scaled), strict=True):
        if a.fault_type != "abrupt":
            assert b.magnitude == a.magnitude  # incipient has no scale here
            continue
        k = int(a.azimuth // 45.0)
        w = a.azimuth / 45.0 - k
        factor = (1 - w) * SCALE[k] + w * SCALE[(k + 1) % 8]  # linear between the two neighbouring azimuths
        assert b.magnitude == pytest.approx(a.magnitude * factor, rel=1e-12)
        assert b.prepush_magnitude == pytest.approx(a.prepush_magnitude * factor, rel=1e-12)
    assert direction_factor(SCALE, 90.0) == 1.6 and direction_factor(SCALE, 337.5) == pytest.approx(1.1)
    assert direction_factor([], 123.0) == 1.0


@pytest.mark.parametrize("kwargs,message", [
    ({"direction": PushDirection.list}, "dataset.azimuths (degrees) go with dataset.direction=list"),
    ({"azimuths": [90.0]}, "dataset.azimuths (degrees) go with dataset.direction=list"),
    ({"direction": PushDirection.list, "azimuths": [float("nan")]}, "dataset.azimuths must be finite degrees"),
    ({"abrupt": FaultRanges([1.0, 2.0], [2.5, 3.5], 0.075, [1.0, 2.0])}, "dataset.abrupt.direction_scale needs 8"),
    ({"incipient": FaultRanges([1.0, 2.0], [2.5, 3.5], 1.0, [1.0] * 7 + [0.0])}, "dataset.incipient.direction_scale"),
])
def test_bad_directions_are_one_clear_error(kwargs, message) -> None:
    with pytest.raises(ConfigError) as info:
        DatasetConfig(**kwargs).check()
    assert message in str(info.value)


def test_a_planar_robot_is_pushed_in_its_sagittal_plane_only(tmp_path) -> None:
    scenario = ScenarioConfig()
    scenario.fault.direction = 90.0
    with pytest.raises(ConfigError, match=r"fault.direction=90: robot=biped4 is planar .* robot=g1_3d"):
        scenario.check()
    dataset = DatasetConfig(n_per_fault=2, direction=PushDirection.any, root=str(tmp_path / "datasets"))
    with pytest.raises(ConfigError, match=r"dataset.direction=any pushes from the side, but robot=biped4 is planar"):
        generate_dataset(ScenarioConfig(), dataset, progress=False)
    assert not (tmp_path / "datasets").exists()  # refused before anything is written


def test_a_backward_push_by_its_direction_is_the_negative_magnitudes() -> None:
    """fault.direction=180 on a planar robot: the same trajectory as the magnitudes' signs flipped."""
    by_direction, by_sign = ScenarioConfig(), ScenarioConfig()
    for cfg in (by_direction, by_sign):
        cfg.fault.onset, cfg.sim.t_final, cfg.prepush.magnitude = 0.5, 2.0, 50.0
    by_direction.fault.magnitude, by_direction.fault.direction = 700.0, 180.0
    by_sign.fault.magnitude, by_sign.prepush.magnitude = -700.0, -50.0
    a, b = simulate(by_direction), simulate(by_sign)
    assert a.samples["f_ext_x"].min() == -700.0
    assert a.samples.equals(b.samples) and (a.fell, a.t_fall) == (b.fell, b.t_fall)
