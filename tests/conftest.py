"""Shared fixtures: the real Pinocchio robot and a quick scenario config."""

from __future__ import annotations

import copy

import pytest

from falldet.model import Robot
from falldet.sim.scenario import ScenarioConfig


@pytest.fixture(scope="session")
def robot() -> Robot:
    return Robot.from_urdf()


@pytest.fixture
def make_cfg():
    """A scenario config with dotted-key overrides, e.g. make_cfg(**{"fault.magnitude": 600})."""

    def make(**overrides) -> ScenarioConfig:
        cfg = copy.deepcopy(ScenarioConfig())
        for dotted, value in overrides.items():
            group, key = dotted.split(".")
            setattr(getattr(cfg, group), key, value)
        return cfg

    return make
