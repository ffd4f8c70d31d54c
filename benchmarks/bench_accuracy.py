"""Integrator tolerance against accuracy: the default tolerances vs a 1e-9 reference.

For a few abrupt and incipient pushes around the thresholds, prints the wall time,
derivative evaluations, the fall-time error and the largest joint-angle error of the
recorded samples, for each tolerance.

    python benchmarks/bench_accuracy.py
"""

from __future__ import annotations

import time

import numpy as np

from falldet.robots.model import Robot
from falldet.sim.config import ScenarioConfig
from falldet.sim.scenario import simulate

CASES = [(520, "abrupt", 3.0), (580, "abrupt", 2.7), (700, "abrupt", 3.3),
         (55, "incipient", 2.5), (62, "incipient", 3.0), (75, "incipient", 2.2)]
TOLERANCES = [(1e-9, 1e-11), (1e-5, 1e-6), (1e-4, 1e-5), (1e-3, 1e-4)]


def main() -> None:
    robot = Robot.from_urdf()
    reference: dict = {}
    print(f"{'rtol':>7} {'atol':>7} {'wall s':>7} {'evals':>7} {'max |dt_fall| ms':>17} {'max |dq| rad':>13} "
          f"{'outcomes':>9}")
    for rtol, atol in TOLERANCES:
        wall, evals, dt, dq, same = 0.0, 0, 0.0, 0.0, 0
        for magnitude, kind, onset in CASES:
            cfg = ScenarioConfig()
            cfg.fault.type, cfg.fault.magnitude, cfg.fault.onset = kind, magnitude, onset
            cfg.prepush.magnitude, cfg.sim.t_final, cfg.sim.rtol, cfg.sim.atol = 120.0, 8.0, rtol, atol
            start = time.perf_counter()
            traj = simulate(cfg, robot)
            wall += time.perf_counter() - start
            evals += traj.simulator.stats.derivative_evals
            angles = traj.samples[["foot_angle", "ankle", "knee", "hip"]].to_numpy()
            key = (magnitude, kind)
            if key not in reference:
                reference[key] = (traj.fell, traj.t_fall, angles)
            ref_fell, ref_t, ref_angles = reference[key]
            same += traj.fell == ref_fell
            if traj.fell and ref_fell:
                dt = max(dt, abs(traj.t_fall - ref_t))
            n = min(len(angles), len(ref_angles))
            dq = max(dq, float(np.abs(angles[:n] - ref_angles[:n]).max()))
        print(f"{rtol:7.0e} {atol:7.0e} {wall:7.2f} {evals:7d} {dt * 1e3:17.2f} {dq:13.1e} {same:>4}/{len(CASES)}")


if __name__ == "__main__":
    main()
