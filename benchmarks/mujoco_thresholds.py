"""Fine lift and fall thresholds of one push in MuJoCo and falldet (rigid, compliant), side by side.

``+experiment=calibrate`` and ``+experiment=mujoco_calibrate`` bisect to 5 N (abrupt) and 0.5 N
(incipient) over several onsets and pre-pushes; this bisects one onset without a pre-push to ``--tol``
of each upper bound (default 1e-4: 0.5 N abrupt, 0.05 N incipient), with the same
:func:`falldet.data.calibrate.thresholds_at` and each simulator, over the data set's 8 s horizon.

    python benchmarks/mujoco_thresholds.py [--onset 3.0] [--tol 1e-4] [--n-jobs 1]
"""

from __future__ import annotations

import argparse
import copy
import functools
import time

from joblib import Parallel, delayed

from falldet.data.calibrate import thresholds_at
from falldet.mujoco.config import MujocoConfig
from falldet.mujoco.simulate import simulate_mujoco
from falldet.sim.config import ScenarioConfig
from falldet.sim.scenario import simulate

UPPER = {"abrupt": 5000.0, "incipient": 500.0}
DURATION = {"abrupt": 0.075, "incipient": 1.0}


def measure(source: str, kind: str, onset: float, tol: float) -> tuple[str, str, float, float, float]:
    """(source, kind, lift, fall, wall s) of one bisection."""
    scenario = ScenarioConfig()
    scenario.sim.t_final = 8.0
    simulator = simulate
    if source == "mujoco":
        simulator = functools.partial(simulate_mujoco, settings=MujocoConfig())
    else:
        scenario.plant.contact = source
    start = time.perf_counter()
    found = thresholds_at(copy.deepcopy(scenario), kind, onset, 0.0, DURATION[kind], UPPER[kind], tol * UPPER[kind],
                          simulator=simulator)
    return source, kind, found.lift, found.fall, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--onset", type=float, default=3.0)
    parser.add_argument("--tol", type=float, default=1e-4, help="bisection tolerance, fraction of the upper bound")
    parser.add_argument("--n-jobs", type=int, default=1)
    args = parser.parse_args()
    jobs = [delayed(measure)(source, kind, args.onset, args.tol) for kind in UPPER
            for source in ("mujoco", "rigid", "compliant")]
    rows = Parallel(n_jobs=args.n_jobs)(jobs)
    print(f"onset {args.onset:g} s, no pre-push, 8 s horizon, tolerance {args.tol:g} of [0, upper]")
    print(f"{'fault':<10} {'simulator':<10} {'lift N':>8} {'fall N':>8} {'wall s':>7}")
    for source, kind, lift, fall, wall in rows:
        print(f"{kind:<10} {source:<10} {lift:8.2f} {fall:8.2f} {wall:7.1f}")


if __name__ == "__main__":
    main()
