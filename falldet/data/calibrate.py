"""Calibration: find the push magnitudes where our robot starts to lift its foot and to fall.

For each fault type the fall threshold and the heel/toe-lift threshold are found by
bisection at several onsets and pre-push magnitudes. The data set draws the magnitude M
uniformly in [a, b], independently of the onset and pre-push that set the fall threshold F,
so the fraction that falls is exactly E[(b - F) / (b - a)] = (b - E F) / (b - a) while F
stays in [a, b]: half fall when the range's midpoint is the *mean* of F over the data set's
onsets and pre-pushes. Half of the safe ones lift when the lift threshold L sits mid-way in
[a, F]; so a = 2 L - F and b = 2 F - a, L and F the means over the cases (three onsets
across the data set's onset range, each with no pre-push and the largest: for a threshold
linear in the pre-push their mean is its mean over the data set's uniform pre-push). The
median of the cases (the rule before 2026-12-19) is the no-pre-push value wherever four of
the six agree; Romeo's thresholds drop with the pre-push by as much as its range is wide,
and its median-rule data set fell 0.63 / 0.60. The pre-push range is chosen to cause no fall
(and no lift) on its own: its maximum is a fraction of the abrupt lift threshold.

Resolution: a threshold off by d moves the fall fraction by d / (b - a), and b - a = 4 (F - L).
The bisections stop at 1 % of the search bound over 10 (5 N abrupt, 0.5 N incipient), enough
where the range is wide (biped4, Talos: 570 and 325 N abrupt); where it is narrow (Romeo's 12 N,
whose lift and fall thresholds are 2 % apart) a 5 N step puts the fall fraction anywhere in
0.1-0.9. So the bisections of a fault type are run again, finer, until their tolerance is at most
:data:`RESOLUTION` of the range they give (the fall bisection's midpoints are the same dyadic
sequence, so a finer run refines the coarse one's bracket), and the range is rounded to a 200th of
its width. Where the coarse tolerance is fine enough already nothing is run again.
"""

from __future__ import annotations

import copy
import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from joblib import delayed

from falldet.data.faults import DatasetConfig
from falldet.errors import ConfigError
from falldet.parallel import run_jobs
from falldet.robots.model import Robot
from falldet.sim.config import ScenarioConfig
from falldet.sim.scenario import simulate

PAPER_RANGES = {"abrupt": 320.0, "incipient": 46.0, "prepush": 159.0}
#: What calibration simulates with: ``simulator(scenario, robot)`` -> anything with ``fell``, ``heel_lift`` and
#: ``toe_lift`` (falldet's :func:`~falldet.sim.scenario.simulate` by default; the MuJoCo source passes its own).
Simulator = Callable[[ScenarioConfig, Robot], object]
#: The bisections' tolerance as a fraction of the range they give (the fall fraction within 0.5 +- 0.025 by it).
RESOLUTION = 1 / 40
#: How many times a fault type's bisections are refined, at most (each round shrinks the tolerance to fit).
MAX_REFINEMENTS = 3
#: Intermittent faults, two abrupt-type pushes: the second (the fault) in the abrupt range, the first a safe push
#: between these fractions of the mean abrupt fall threshold (biped4's hand-set 324-514 N is 0.53-0.85 of 610 N).
FIRST_PUSH = (0.5, 0.85)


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

    The bisections run on the active :func:`falldet.parallel.parallel_backend` (sequential outside one).
    ``simulator`` runs each trial (falldet's simulator by default; it must pickle for parallel back ends).
    """
    upper = {"abrupt": 5000.0, "incipient": 500.0}
    scenario = copy.deepcopy(scenario)
    scenario.sim.t_final = dataset.t_final  # the outcomes over the data set's horizon (see _outcome)
    abrupt_lift_at_rest = thresholds_at(scenario, "abrupt", 0.5, 0.0, dataset.abrupt.duration,
                                        upper["abrupt"], upper["abrupt"] * 1e-3, simulator).lift
    prepush_max = prepush_fraction * abrupt_lift_at_rest
    cases = []  # (fault type, onset, pre-push, duration)
    for kind in ("abrupt", "incipient"):
        ranges = getattr(dataset, kind)
        onsets = np.linspace(ranges.onset[0], ranges.onset[1], 3)
        cases += [(kind, float(onset), prepush, ranges.duration)
                  for onset, prepush in itertools.product(onsets, (0.0, prepush_max))]
    tolerance = {kind: tol_fraction * upper[kind] / 10 for kind in upper}
    measured = _measure(scenario, cases, upper, tolerance, simulator)
    for _ in range(MAX_REFINEMENTS):  # finer where the range is narrow for the tolerance (module docstring)
        coarse = {kind for kind in upper if tolerance[kind] > RESOLUTION * _width(measured, kind)}
        if not coarse:
            break
        tolerance.update({kind: max(RESOLUTION * _width(measured, kind), upper[kind] * 1e-7) for kind in coarse})
        refined = iter(_measure(scenario, [c for c in cases if c[0] in coarse], upper, tolerance, simulator))
        measured = [next(refined) if m.fault_type in coarse else m for m in measured]
    proposal = copy.deepcopy(dataset)
    proposal.prepush_magnitude = [0.0, round(prepush_max, 1)]
    for kind in ("abrupt", "incipient"):
        low, high = _range(measured, kind)
        digits = max(1, math.ceil(-math.log10(max(high - low, 1e-9) / 200)))
        getattr(proposal, kind).magnitude = [round(low, digits), round(high, digits)]
    proposal.intermittent.magnitude, proposal.intermittent.first_magnitude = intermittent_ranges(
        proposal.abrupt.magnitude, float(np.mean([m.fall for m in measured if m.fault_type == "abrupt"])))
    return proposal, measured


def intermittent_ranges(abrupt: list[float], abrupt_fall: float) -> tuple[list[float], list[float]]:
    """The intermittent fault's second-push range (the abrupt one) and first-push range (:data:`FIRST_PUSH`)."""
    digits = max(1, math.ceil(-math.log10(max(abrupt[1] - abrupt[0], 1e-9) / 200)))
    return list(abrupt), [round(fraction * abrupt_fall, digits) for fraction in FIRST_PUSH]


def _measure(scenario: ScenarioConfig, cases: list[tuple[str, float, float, float]], upper: dict[str, float],
             tolerance: dict[str, float], simulator: Simulator = simulate) -> list[Thresholds]:
    """The thresholds of each case (fault type, onset, pre-push, duration), in their order, in parallel."""
    return list(run_jobs([delayed(thresholds_at)(scenario, kind, onset, prepush, duration, upper[kind],
                                                 tolerance[kind], simulator)
                          for kind, onset, prepush, duration in cases]))


def _range(measured: list[Thresholds], kind: str) -> tuple[float, float]:
    """The rule's magnitude range [a, b] of a fault type from the means of its thresholds (module docstring)."""
    rows = [m for m in measured if m.fault_type == kind]
    fall = float(np.mean([m.fall for m in rows]))
    lift = float(np.mean([m.lift for m in rows]))
    low = max(0.0, 2 * lift - fall)
    return low, 2 * fall - low


def _width(measured: list[Thresholds], kind: str) -> float:
    low, high = _range(measured, kind)
    return high - low


def calibration_yaml(proposal: DatasetConfig, measured: list[Thresholds]) -> str:
    """The ``conf/dataset/calibrated.yaml`` text: the ranges, with the measurements as comments."""
    lines = ["# @package dataset", "# Written by `python -m falldet.run +experiment=calibrate`.",
             "# Ranges from the means of the thresholds over the cases (falldet/data/calibrate.py).",
             "# Measured thresholds (N): fault_type onset prepush -> lift fall"]
    for m in measured:
        lines.append(f"#   {m.fault_type:9s} {m.onset:4.2f} s {m.prepush:6.1f} -> {m.lift:7.1f} {m.fall:7.1f}")
    lines += [f"abrupt:\n  magnitude: {proposal.abrupt.magnitude}",
              f"incipient:\n  magnitude: {proposal.incipient.magnitude}",
              f"intermittent:\n  magnitude: {proposal.intermittent.magnitude}\n"
              f"  first_magnitude: {proposal.intermittent.first_magnitude}\n"
              f"  t_final: {proposal.intermittent.t_final}",
              f"t_final: {proposal.t_final}  # s, the horizon the outcomes above were judged over",
              f"prepush_magnitude: {proposal.prepush_magnitude}", ""]
    return "\n".join(lines)
