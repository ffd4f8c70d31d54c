"""The calibration rule against its aim, on a robot whose thresholds are known in closed form.

:func:`falldet.data.calibrate.calibrate` runs its real bisections and refinements here, but each trial asks a
stand-in simulator whose fall and lift thresholds are given functions of onset and pre-push, shaped as Romeo's
measured ones (lower with the largest pre-push at early onsets, the same without). The proposed ranges are then
drawn as the data set draws them (:func:`falldet.data.faults.sample_faults`, 20,000 per fault type), and the
fractions that fall, and that lift among the safe ones, are counted against the analytic thresholds: the aim is
one half each. The median of the cases (the no-pre-push value here) would leave three quarters to fall.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
import pytest
from omegaconf import OmegaConf

from falldet.data.calibrate import calibrate
from falldet.data.faults import sample_faults

#: Thresholds without pre-push (N) and how far the largest pre-push lowers them at the earliest onset (as a
#: fraction of the pre-push); the drop falls linearly to zero at the latest onset, as Romeo's abrupt fall did.
FALL = {"abrupt": 191.0, "incipient": 19.8}
LIFT_MARGIN = {"abrupt": 1.4, "incipient": 0.2}  # fall minus lift (N)
DROP = {"abrupt": 0.06, "incipient": 0.008}


@dataclass
class Outcome:
    fell: bool
    heel_lift: bool
    toe_lift: bool = False


def threshold(kind: str, onset: np.ndarray, prepush: np.ndarray, onsets: tuple[float, float]) -> np.ndarray:
    """The fall threshold (N) at an onset and pre-push: lower with the pre-push, most at the earliest onset."""
    lateness = np.clip((np.asarray(onset) - onsets[0]) / (onsets[1] - onsets[0]), 0.0, 1.0)
    return FALL[kind] - DROP[kind] * np.asarray(prepush) * (1.0 - lateness)


@pytest.fixture
def dataset(compose_config):
    return OmegaConf.to_object(compose_config("robot=romeo")).dataset


def test_the_ranges_make_half_fall_and_half_of_the_safe_lift(compose_config, dataset) -> None:
    cfg = OmegaConf.to_object(compose_config("robot=romeo"))
    onsets = {kind: tuple(getattr(dataset, kind).onset) for kind in FALL}

    def simulator(scenario, robot) -> Outcome:
        kind, magnitude = str(scenario.fault.type), scenario.fault.magnitude
        onset = max(scenario.fault.onset, onsets[kind][0])  # the pre-push's own calibration runs at 0.5 s
        fall = float(threshold(kind, onset, scenario.prepush.magnitude, onsets[kind]))
        return Outcome(fell=magnitude >= fall, heel_lift=magnitude >= fall - LIFT_MARGIN[kind])

    proposal, measured = calibrate(cfg.scenario(), dataset, simulator=simulator)
    assert {m.fault_type for m in measured} == set(FALL) and len(measured) == 12

    sample = copy.deepcopy(proposal)
    sample.n_per_fault, sample.fault_types = 20_000, list(FALL)
    for kind in FALL:
        draws = [d for d in sample_faults(sample) if str(d.fault_type) == kind]
        magnitude = np.array([d.magnitude for d in draws])
        fall = threshold(kind, np.array([d.onset for d in draws]), np.array([d.prepush_magnitude for d in draws]),
                         onsets[kind])
        fell = magnitude >= fall
        lifted = magnitude[~fell] >= fall[~fell] - LIFT_MARGIN[kind]
        assert fell.mean() == pytest.approx(0.5, abs=0.03), kind
        assert lifted.mean() == pytest.approx(0.5, abs=0.05), kind

        # the same draws in the median rule's range (median of the six cases: the no-pre-push threshold) fall more
        rows = [m for m in measured if m.fault_type == kind]
        median_fall, median_lift = np.median([m.fall for m in rows]), np.median([m.lift for m in rows])
        median_low = 2 * median_lift - median_fall
        median_high = 2 * median_fall - median_low
        low, high = getattr(proposal, kind).magnitude
        in_median_range = median_low + (magnitude - low) / (high - low) * (median_high - median_low)
        assert np.mean(in_median_range >= fall) > 0.56, kind
