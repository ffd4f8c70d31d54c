"""The whole-body humanoid standing in MuJoCo: the controlled 10 s against MuJoCo's bare ``mj_step`` loop.

    python benchmarks/bench_humanoid.py [--robots g1 talos] [--repeats 5] [--seconds 10]
    python benchmarks/bench_humanoid.py --pushes 800 [--robots g1] [--n-jobs 2] [--seed 0]

Per robot: the model's build time, then the median wall time over ``--repeats`` of 10 s of simulation with
(a) a bare ``mj_step`` loop on the same model with the controls fixed at the posture (no controller; it
falls), (b) the standing controller (:func:`falldet.mujoco.humanoid.support.run_standing`: PD actuators, the
gravity-and-support feed-forward every 0.02 s), and their ratio; and the standing run's largest joint
deviation; then (c) one data set trajectory of the same length without a push (the whole robot's simulate
function: the fall check every step, the recording at 33 Hz), ideal and realistic, against (a). The target:
within 2x of (a).

``--pushes N``: instead, N seeded pushes of the first robot, half abrupt and half incipient, azimuth uniform
in [0, 360), magnitude uniform in [0.5, 1.5] times the robot's forward threshold of its kind (``--abrupt``,
``--incipient``, N), each simulated for 6 s (onset 1 s) on ``--n-jobs`` loky workers: the wall time, and the
fraction that fell per 45-degree sector.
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


def data_set_trajectory(name: str, seconds: float, sensing: str) -> float:
    """Wall time of one data set trajectory of ``seconds`` without a push (no fall: the whole horizon): the whole
    robot's simulate function with its fall check every step and the recording at 33 Hz."""
    from falldet.mujoco.humanoid.simulate import simulate_humanoid
    from falldet.robots.config import RobotConfig, RobotModel
    from falldet.schema import FaultType
    from falldet.sim.blocks.sensors import SensorKind, SensorsConfig
    from falldet.sim.config import ScenarioConfig

    cfg = ScenarioConfig(robot=RobotConfig(name=name, model=RobotModel.whole),
                         sensors=SensorsConfig(kind=SensorKind(sensing)))
    cfg.fault.type, cfg.sim.t_final = FaultType.none, seconds
    start = time.perf_counter()
    simulate_humanoid(cfg)
    return time.perf_counter() - start


def push_outcomes(name: str, pushes: list[tuple[float, float, str]]) -> list[bool]:
    """Whether each ``(magnitude, azimuth, kind)`` push of robot ``name`` falls (one worker's share)."""
    from falldet.mujoco.humanoid.push import Push, simulate_push

    humanoid = build_humanoid(name)
    start = settled_state(humanoid)
    return [simulate_push(humanoid, Push(m, a, kind=k), 6.0, start=start).fell for m, a, k in pushes]


def many_pushes(args) -> None:
    from joblib import Parallel, delayed

    rng = np.random.default_rng(args.seed)
    n = args.pushes
    kinds = np.where(np.arange(n) < n // 2, "abrupt", "incipient")
    base = np.where(kinds == "abrupt", args.abrupt, args.incipient)
    magnitude = base * rng.uniform(0.5, 1.5, n)
    azimuth = rng.uniform(0.0, 360.0, n)
    pushes = list(zip(magnitude.tolist(), azimuth.tolist(), kinds.tolist(), strict=True))
    chunks = [pushes[i::args.n_jobs] for i in range(args.n_jobs)]
    start = time.perf_counter()
    results = Parallel(n_jobs=args.n_jobs, backend="loky")(delayed(push_outcomes)(args.robots[0], c) for c in chunks)
    wall = time.perf_counter() - start
    fell = np.empty(n, dtype=bool)
    for i, chunk in enumerate(results):
        fell[i::args.n_jobs] = chunk
    print(f"{n} pushes of {args.robots[0]} (seed {args.seed}), {args.n_jobs} workers: {wall:.1f} s wall, "
          f"{wall / n * args.n_jobs * 1000:.0f} ms per push per worker; {fell.mean():.2f} fell")
    print("| sector (deg) | pushes | fell |")
    print("|---|---|---|")
    sector = np.floor(((azimuth + 22.5) % 360.0) / 45.0).astype(int)
    for k in range(8):
        mask = sector == k
        print(f"| {45 * k} | {int(mask.sum())} | {fell[mask].mean():.2f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", nargs="+", default=["g1", "talos"])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--pushes", type=int, default=0)
    parser.add_argument("--n-jobs", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--abrupt", type=float, default=70.3, help="the robot's forward abrupt threshold (N)")
    parser.add_argument("--incipient", type=float, default=8.2, help="the robot's forward incipient threshold (N)")
    args = parser.parse_args()
    if args.pushes:
        many_pushes(args)
        return
    print("| robot | build (s) | bare mj_step loop (s) | standing controller (s) | ratio | data set trajectory, "
          "ideal (s) | ratio | realistic (s) | ratio | largest deviation (rad) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name in args.robots:
        start = time.perf_counter()
        humanoid = build_humanoid(name)
        built = time.perf_counter() - start
        rest = settled_state(humanoid)
        bare_s = [bare(humanoid, args.seconds) for _ in range(args.repeats)]
        runs = [controlled(humanoid, rest, args.seconds) for _ in range(args.repeats)]
        b, c = float(np.median(bare_s)), float(np.median([r[0] for r in runs]))
        data_set_trajectory(name, 1.0, "ideal")  # the model built and settled once, as a data set's worker does
        ideal = float(np.median([data_set_trajectory(name, args.seconds, "ideal") for _ in range(args.repeats)]))
        real = float(np.median([data_set_trajectory(name, args.seconds, "realistic") for _ in range(args.repeats)]))
        print(f"| {name} | {built:.2f} | {b:.3f} | {c:.3f} | {c / b:.2f} | {ideal:.3f} | {ideal / b:.2f} | "
              f"{real:.3f} | {real / b:.2f} | {max(r[1] for r in runs):.2e} |")


if __name__ == "__main__":
    main()
