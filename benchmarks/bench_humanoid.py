"""The whole-body humanoid standing in MuJoCo: the controlled 10 s against MuJoCo's bare ``mj_step`` loop.

    python benchmarks/bench_humanoid.py [--robots g1 talos] [--repeats 5] [--seconds 10]

Per robot: the model's build time, then the median wall time over ``--repeats`` of 10 s of simulation with
(a) a bare ``mj_step`` loop on the same model with the controls fixed at the posture (no controller; it
falls), (b) the standing controller (:func:`falldet.mujoco.humanoid.support.run_standing`: PD actuators, the
gravity-and-support feed-forward every 0.02 s), and their ratio; and the standing run's largest joint
deviation. Issue 28's target: (b) within 2x of (a).
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from falldet.mujoco.humanoid.model import build_humanoid
from falldet.mujoco.humanoid.support import run_standing, settled_state


def bare(humanoid, seconds: float) -> float:
    data = mujoco.MjData(humanoid.model)
    data.qpos[:] = humanoid.q_ref
    data.ctrl[:] = humanoid.q_ref[humanoid.qpos_index]
    start = time.perf_counter()
    for _ in range(round(seconds / humanoid.model.opt.timestep)):
        mujoco.mj_step(humanoid.model, data)
    return time.perf_counter() - start


def controlled(humanoid, start_state: np.ndarray, seconds: float) -> tuple[float, float]:
    data = mujoco.MjData(humanoid.model)
    data.qpos[:] = start_state
    start = time.perf_counter()
    worst = run_standing(humanoid, data, seconds, 0.02)
    return time.perf_counter() - start, worst


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", nargs="+", default=["g1", "talos"])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--seconds", type=float, default=10.0)
    args = parser.parse_args()
    print("| robot | build (s) | bare mj_step loop (s) | standing controller (s) | ratio | largest deviation (rad) |")
    print("|---|---|---|---|---|---|")
    for name in args.robots:
        start = time.perf_counter()
        humanoid = build_humanoid(name)
        built = time.perf_counter() - start
        rest = settled_state(humanoid)
        bare_s = [bare(humanoid, args.seconds) for _ in range(args.repeats)]
        runs = [controlled(humanoid, rest, args.seconds) for _ in range(args.repeats)]
        b, c = float(np.median(bare_s)), float(np.median([r[0] for r in runs]))
        print(f"| {name} | {built:.2f} | {b:.3f} | {c:.3f} | {c / b:.2f} | {max(r[1] for r in runs):.2e} |")


if __name__ == "__main__":
    main()
