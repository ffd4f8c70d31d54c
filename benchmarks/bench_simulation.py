"""Wall time of one 10 s standing trajectory with an abrupt push: falldet rigid, compliant, MuJoCo.

MuJoCo simulates the same URDF (loaded by MuJoCo's own URDF compiler, with heel and toe
contact spheres and a floor added) at 1 ms with the same PD law evaluated in Python at
every step: what a user would write instead. Prints a table of medians over repeats.

    python benchmarks/bench_simulation.py [--repeats 5] [--magnitude 600]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from falldet import DEFAULT_URDF
from falldet.sim.scenario import ScenarioConfig, simulate


def run_falldet(contact: str, magnitude: float, t_final: float) -> tuple[float, str]:
    cfg = ScenarioConfig()
    cfg.plant.contact = contact
    cfg.fault.magnitude = magnitude
    cfg.sim.t_final = t_final
    start = time.perf_counter()
    traj = simulate(cfg)
    return time.perf_counter() - start, traj.summary_line()


def build_mujoco():
    import mujoco

    spec = mujoco.MjSpec.from_file(str(DEFAULT_URDF))
    for geom in spec.geoms:  # the URDF's own collision shapes: off; heel and toe spheres make the contact
        geom.contype = 0
        geom.conaffinity = 0
    radius = 0.01
    for name in ("heel", "toe"):
        body = spec.body(name)
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[radius, 0, 0], pos=[0, 0, radius],
                      friction=[0.8, 0.005, 0.0001], contype=1, conaffinity=1)
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[10, 10, 0.1], contype=1, conaffinity=1)
    spec.compiler.boundmass = 1e-6  # the massless links that carry the planar base's prismatic joints
    spec.compiler.boundinertia = 1e-9
    spec.option.timestep = 0.001
    model = spec.compile()
    return mujoco, model


def run_mujoco(magnitude: float, t_final: float) -> tuple[float, str]:
    mujoco, model = build_mujoco()
    data = mujoco.MjData(model)
    c = ScenarioConfig().controller
    q_ref, kp, kd, limit = (np.asarray(a, dtype=float) for a in (c.q_ref, c.kp, c.kd, c.torque_limit))
    data.qpos[3:] = q_ref
    torso = model.body("torso").id
    knee, hip = model.body("thigh").id, torso  # body origins sit on the knee and hip joints
    mujoco.mj_forward(model, data)
    onset, duration = 3.0, 0.075
    steps = int(round(t_final / model.opt.timestep))
    fell = False
    start = time.perf_counter()
    for _ in range(steps):
        q, v = data.qpos, data.qvel
        tau = kp * (q_ref - q[3:]) - kd * v[3:] + data.qfrc_bias[3:]  # PD + gravity/Coriolis compensation
        mujoco.mj_subtreeVel(model, data)
        com_x, vcom_x = data.subtree_com[0][0], data.subtree_linvel[0][0]
        tau[0] += c.k_foot * q[2] + c.d_foot * v[2] - c.k_com * (com_x - q[0] - c.com_x_ref) - c.d_com * (vcom_x - v[0])
        data.qfrc_applied[3:] = np.clip(tau, -limit, limit)
        data.xfrc_applied[torso, 0] = magnitude if onset <= data.time < onset + duration else 0.0
        mujoco.mj_step(model, data)
        head_z = data.xpos[hip][2] + 0.8225 * data.xmat[hip][8]  # the head frame, fused into the torso by MuJoCo
        if min(data.xpos[knee][2], data.xpos[hip][2], head_z) <= 0.0:
            fell = True
            break
    return time.perf_counter() - start, f"fell={fell} t={data.time:.3f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--magnitude", type=float, default=600.0)
    parser.add_argument("--t-final", type=float, default=10.0)
    args = parser.parse_args()
    runners = {
        "falldet rigid": lambda: run_falldet("rigid", args.magnitude, args.t_final),
        "falldet compliant": lambda: run_falldet("compliant", args.magnitude, args.t_final),
        "mujoco 1 ms + Python PD": lambda: run_mujoco(args.magnitude, args.t_final),
    }
    results = {}
    for name, runner in runners.items():
        times, outcome = [], ""
        for _ in range(args.repeats):
            elapsed, outcome = runner()
            times.append(elapsed)
        results[name] = (statistics.median(times), min(times), outcome)
    reference = results["mujoco 1 ms + Python PD"][0]
    print(f"one {args.t_final:g} s trajectory, abrupt push {args.magnitude:g} N at 3 s, {args.repeats} repeats")
    print(f"{'simulator':<26} {'median s':>9} {'min s':>8} {'ratio':>7}  outcome")
    for name, (median, best, outcome) in results.items():
        print(f"{name:<26} {median:9.3f} {best:8.3f} {median / reference:7.2f}  {outcome}")


if __name__ == "__main__":
    main()
