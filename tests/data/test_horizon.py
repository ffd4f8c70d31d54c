"""The horizon check on a real slow fall: Romeo's data-set trajectory 414 (an incipient push 0.2 % above its fall
threshold, with pre-push) is still toppling at biped4's 8 s horizon, so it is labelled safe and flagged; over
Romeo's own 10 s horizon it falls and nothing is flagged. A standing robot is not flagged, biped4 on the
compliant ground included (its sole settles tilted 0.009 rad)."""

from __future__ import annotations

from dataclasses import replace

import pandas as pd
import pytest
from omegaconf import OmegaConf

from falldet.data.horizon import UNSETTLED_PITCH, horizon_warning, unsettled_at_horizon
from falldet.sim.scenario import simulate

#: fault of Romeo's trajectory 414 (ideal data set, seed 0, 2026-12-19 ranges)
ROMEO_414 = ("robot=romeo", "fault.type=incipient", "fault.magnitude=19.764658", "fault.onset=2.999889",
             "fault.duration=1.0", "prepush.magnitude=46.581484")


def tables(cfg, trajectory_id: int = 414) -> tuple[pd.DataFrame, pd.DataFrame]:
    trajectory = simulate(cfg.scenario())
    row = pd.DataFrame({"trajectory_id": [trajectory_id], "fell": [trajectory.fell]})
    return row, trajectory.samples.assign(trajectory_id=trajectory_id)


@pytest.mark.parametrize(("t_final", "flagged"), [(8.0, True), (10.0, False)])
def test_a_fall_cut_short_by_the_horizon_is_flagged(compose_config, t_final: float, flagged: bool) -> None:
    cfg = OmegaConf.to_object(compose_config(*ROMEO_414, f"sim.t_final={t_final}"))
    trajectories, samples = tables(cfg)
    unsettled = unsettled_at_horizon(trajectories, samples)
    assert bool(trajectories["fell"].iloc[0]) is not flagged  # safe at 8 s, a fall by 10 s
    assert len(unsettled) == int(flagged)
    warning = horizon_warning(unsettled, t_final)
    if flagged:
        assert abs(unsettled["foot_angle"].iloc[0]) > 10 * UNSETTLED_PITCH  # well into its fall, not a wobble
        assert warning.startswith("1 safe-labelled trajectories end mid-fall") and "414 (" in warning
        assert "raise dataset.t_final" in warning
    else:
        assert warning is None


def test_a_standing_robot_is_not_flagged(compose_config) -> None:
    cfg = OmegaConf.to_object(compose_config("robot=biped4", "plant.contact=compliant", "fault.type=none",
                                             "prepush.magnitude=0", "sim.t_final=3"))
    cfg = replace(cfg, fault=replace(cfg.fault, magnitude=0.0))
    trajectories, samples = tables(cfg, 0)
    assert not trajectories["fell"].iloc[0] and unsettled_at_horizon(trajectories, samples).empty
