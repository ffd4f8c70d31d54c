"""Calibration: find the push magnitudes where our robot starts to lift its foot and to fall.

For each fault type the fall threshold and the heel/toe-lift threshold are found by
bisection at several onsets and pre-push magnitudes. With a uniform magnitude range
[a, b], half the trajectories fall when the fall threshold F sits mid-range, and half of
the safe ones lift when the lift threshold L sits mid-way in [a, F]; so
a = 2 L - F and b = 2 F - a. The pre-push range is chosen to cause no fall (and no
lift) on its own: its maximum is a fraction of the abrupt lift threshold.
"""

from __future__ import annotations

import copy
import itertools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from joblib import delayed

from falldet.data.faults import DatasetConfig
from falldet.errors import ConfigError
from falldet.model import Robot
from falldet.parallel import run_jobs
from falldet.sim.scenario import ScenarioConfig, simulate

PAPER_RANGES = {"abrupt": 320.0, "incipient": 46.0, "prepush": 159.0}
#: What calibration simulates with: ``simulator(scenario, robot)`` -> anything with ``fell``, ``heel_lift`` and
#: ``toe_lift`` (falldet's :func:`~falldet.sim.scenario.simulate` by default; the MuJoCo source passes its own).
Simulator = Callable[[ScenarioConfig, Robot], object]


@dataclass
class Thresholds:
    fault_type: str
    onset: float
    prepush: float
    lift: float
    fall: float


def _outcome(scenario: ScenarioConfig, kind: str, magnitude: float, onset: float, prepush: float,
             duration: float, robot: Robot, simulator: Simulator = simulate) -> tuple[bool, bool]:
    cfg = copy.deepcopy(scenario)
    cfg.fault.type, cfg.fault.magnitude, cfg.fault.onset, cfg.fault.duration = kind, magnitude, onset, duration
    cfg.prepush.magnitude = prepush
    # horizon: the scenario's sim.t_final, which calibrate() sets to the data set's own dataset.t_final (what the
    # data set simulates), so a slow fall counts here exactly when it counts there (a 605 N push falls 3.24 s after
    # it: past the former onset + duration + 3 s)
    traj = simulator(cfg, robot)
    return traj.fell, traj.heel_lift or traj.toe_lift


def bisect(predicate, low: float, high: float, tol: float) -> float:
    """Smallest magnitude in [low, high] where ``predicate`` turns true (to ``tol``)."""
    if predicate(low):
        return low
    if not predicate(high):
        raise ConfigError(f"no threshold below {high}: raise the search bound")
    while high - low > tol:
        mid = 0.5 * (low + high)
        low, high = (low, mid) if predicate(mid) else (mid, high)
    return high


def thresholds_at(scenario: ScenarioConfig, kind: str, onset: float, prepush: float, duration: float,
                  upper: float, tol: float, simulator: Simulator = simulate) -> Thresholds:
    robot = scenario.robot.load()
    fall = bisect(lambda f: _outcome(scenario, kind, f, onset, prepush, duration, robot, simulator)[0], 0.0, upper,
                  tol)
    lift = bisect(lambda f: _outcome(scenario, kind, f, onset, prepush, duration, robot, simulator)[1], 0.0, fall,
                  tol)
    return Thresholds(kind, onset, prepush, lift, fall)


def calibrate(scenario: ScenarioConfig, dataset: DatasetConfig, *, prepush_fraction: float = 0.5,
              tol_fraction: float = 0.01, simulator: Simulator = simulate) -> tuple[DatasetConfig, list[Thresholds]]:
    """Proposed ranges (a copy of ``dataset`` with new magnitudes) and the measured thresholds.

    ``simulator`` runs each trial (falldet's simulator by default; it must pickle for parallel back ends).
    The bisections run on the active :func:`falldet.parallel.parallel_backend` (sequential outside one).
    """
    upper = {"abrupt": 5000.0, "incipient": 500.0}
    scenario = copy.deepcopy(scenario)
    scenario.sim.t_final = dataset.t_final  # the outcomes over the data set's horizon (see _outcome)
    abrupt_lift_at_rest = thresholds_at(scenario, "abrupt", 0.5, 0.0, dataset.abrupt.duration,
                                        upper["abrupt"], upper["abrupt"] * 1e-3, simulator).lift
    prepush_max = prepush_fraction * abrupt_lift_at_rest
    jobs = []
    for kind in ("abrupt", "incipient"):
        ranges = getattr(dataset, kind)
        onsets = np.linspace(ranges.onset[0], ranges.onset[1], 3)
        for onset, prepush in itertools.product(onsets, (0.0, prepush_max)):
            jobs.append(delayed(thresholds_at)(scenario, kind, float(onset), prepush, ranges.duration,
                                               upper[kind], tol_fraction * upper[kind] / 10, simulator))
    measured: list[Thresholds] = list(run_jobs(jobs))
    proposal = copy.deepcopy(dataset)
    proposal.prepush_magnitude = [0.0, round(prepush_max, 1)]
    for kind in ("abrupt", "incipient"):
        rows = [m for m in measured if m.fault_type == kind]
        fall = float(np.median([m.fall for m in rows]))
        lift = float(np.median([m.lift for m in rows]))
        low = max(0.0, 2 * lift - fall)
        getattr(proposal, kind).magnitude = [round(low, 1), round(2 * fall - low, 1)]
    return proposal, measured


def calibration_yaml(proposal: DatasetConfig, measured: list[Thresholds]) -> str:
    """The ``conf/dataset/calibrated.yaml`` text: the ranges, with the measurements as comments."""
    lines = ["# @package dataset", "# Written by `python -m falldet.run +experiment=calibrate`.",
             "# Measured thresholds (N): fault_type onset prepush -> lift fall"]
    for m in measured:
        lines.append(f"#   {m.fault_type:9s} {m.onset:4.2f} s {m.prepush:6.1f} -> {m.lift:7.1f} {m.fall:7.1f}")
    lines += [f"abrupt:\n  magnitude: {proposal.abrupt.magnitude}",
              f"incipient:\n  magnitude: {proposal.incipient.magnitude}",
              f"prepush_magnitude: {proposal.prepush_magnitude}", ""]
    return "\n".join(lines)
