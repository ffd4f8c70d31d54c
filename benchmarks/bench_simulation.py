"""Wall time of one 10 s standing trajectory with an abrupt push: falldet rigid, compliant, MuJoCo, falldet.mujoco.

The three simulators take turns within each repeat (rigid, compliant, MuJoCo, rigid, ...), so
load from other processes hits them alike; the table gives medians, the integrator's work
(steps, rejected steps, derivative evaluations, Jacobians) and the ratios rigid / MuJoCo and
compliant / rigid, with the load average before and after.

MuJoCo simulates the same URDF (loaded by MuJoCo's own URDF compiler, with heel and toe
contact spheres and a floor added) at 1 ms with the same PD law evaluated in Python at
every step: what a user would write instead. ``falldet.mujoco`` is the MuJoCo source of the log
format (docs/mujoco.md): the MJCF built from the Pinocchio model, falldet's own controller, fall check
and pushes run around ``mj_step1`` / ``mj_step2`` at 1 ms, after its 1 s settling on the soft ground
(included in its time). Prints a table of medians over repeats.

``--baseline REV`` times falldet at another git revision too, in the same run: the
revision is checked out with ``git worktree add`` into a temporary directory, and each
side runs in its own subprocess (``PYTHONPATH`` set to its tree), alternating side by
side for every repeat so that machine load hits both alike; the table gives both medians
and their ratio. Revisions from before the layout move (``falldet/scenario.py``,
``falldet/config.py``, e.g. e8d6d0b) work too.

    python benchmarks/bench_simulation.py [--repeats 5] [--magnitude 600] [--baseline e8d6d0b]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CONTACTS = ("rigid", "compliant")


def _scenario_api():
    """ScenarioConfig and simulate of whichever falldet is importable (the layout moved in fa84a61, and the
    scenario's config left sim/scenario.py for sim/config.py on 2026-12-24)."""
    try:
        from falldet.sim import scenario
    except ImportError:  # before the move: falldet/config.py and falldet/scenario.py
        from falldet import config, scenario
        return config.ScenarioConfig, scenario.simulate
    try:
        from falldet.sim.config import ScenarioConfig
    except ImportError:
        ScenarioConfig = scenario.ScenarioConfig
    return ScenarioConfig, scenario.simulate


def run_falldet(contact: str, magnitude: float, t_final: float) -> tuple[float, str]:
    ScenarioConfig, simulate = _scenario_api()
    cfg = ScenarioConfig()
    cfg.plant.contact = contact
    cfg.fault.magnitude = magnitude
    cfg.sim.t_final = t_final
    start = time.perf_counter()
    traj = simulate(cfg)
    elapsed = time.perf_counter() - start
    stats = traj.simulator.stats
    jacobians = getattr(stats, "jacobians", 0)  # older revisions (--baseline) have no Rosenbrock
    work = f"steps {stats.steps} rej {stats.rejected} evals {stats.derivative_evals} jac {jacobians}"
    return elapsed, f"{traj.summary_line()} | {work}"


def build_mujoco():
    import mujoco

    from falldet.robots.packaged import DEFAULT_URDF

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
    c = _scenario_api()[0]().controller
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


def run_falldet_mujoco(magnitude: float, t_final: float) -> tuple[float, str]:
    """The MuJoCo source (falldet.mujoco) on the same scenario as :func:`run_falldet`."""
    from falldet.mujoco.simulate import simulate_mujoco

    ScenarioConfig = _scenario_api()[0]
    cfg = ScenarioConfig()
    cfg.fault.magnitude = magnitude
    cfg.sim.t_final = t_final
    start = time.perf_counter()
    traj = simulate_mujoco(cfg)
    return time.perf_counter() - start, f"{traj.summary_line()} | steps {traj.steps}"


# --------------------------------------------------------------------------- one side, in its own process
def worker(contact: str, magnitude: float, t_final: float, inner: int) -> None:
    """Print, as one JSON line, the wall times of ``inner`` trajectories after a warm-up one."""
    import falldet

    run_falldet(contact, magnitude, t_final)  # warm-up: imports, first-call costs
    runs = [run_falldet(contact, magnitude, t_final) for _ in range(inner)]
    print(json.dumps({"times": [t for t, _ in runs], "outcome": runs[-1][1], "package": falldet.__file__}))


def time_tree(tree: Path, contact: str, args: argparse.Namespace) -> tuple[list[float], str]:
    """Run :func:`worker` with ``tree``'s falldet (PYTHONPATH and working directory set to it)."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    command = [sys.executable, str(Path(__file__).resolve()), "--worker", contact, "--magnitude", str(args.magnitude),
               "--t-final", str(args.t_final), "--inner", str(args.inner)]
    done = subprocess.run(command, cwd=tree, env=env, capture_output=True, text=True, check=True)
    report = json.loads(done.stdout.strip().splitlines()[-1])
    if not Path(report["package"]).resolve().is_relative_to(tree.resolve()):
        raise RuntimeError(f"the worker for {tree} imported falldet from {report['package']}")
    return report["times"], report["outcome"]


def compare(args: argparse.Namespace) -> None:
    """This tree against ``args.baseline``, alternating subprocesses repeat by repeat."""
    revision = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", args.baseline], check=True,
                              capture_output=True, text=True).stdout.strip()
    with tempfile.TemporaryDirectory(prefix="bench-baseline-") as tmp:
        baseline = Path(tmp) / revision
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(baseline), revision], check=True,
                       capture_output=True)
        try:
            trees = {"this tree": ROOT, revision: baseline}
            times = {(name, contact): [] for name in trees for contact in CONTACTS}
            outcomes = {}
            for _ in range(args.repeats):
                for contact in CONTACTS:
                    for name, tree in trees.items():
                        runs, outcomes[name, contact] = time_tree(tree, contact, args)
                        times[name, contact].extend(runs)
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(baseline)], check=True)
    n = args.repeats * args.inner
    print(f"one {args.t_final:g} s trajectory, abrupt push {args.magnitude:g} N at 3 s; {n} runs per cell "
          f"({args.repeats} alternating processes x {args.inner})")
    print(f"{'falldet':<10} {'this tree s':>11} {revision + ' s':>11} {'ratio':>6}  outcome (this tree | {revision})")
    for contact in CONTACTS:
        new, old = (statistics.median(times[name, contact]) for name in trees)
        print(f"{contact:<10} {new:11.4f} {old:11.4f} {new / old:6.3f}  "
              f"{outcomes['this tree', contact]} | {outcomes[revision, contact]}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--magnitude", type=float, default=600.0)
    parser.add_argument("--t-final", type=float, default=10.0)
    parser.add_argument("--baseline", metavar="REV", help="also time falldet at this git revision, side by side")
    parser.add_argument("--inner", type=int, default=3, help="trajectories per subprocess with --baseline")
    parser.add_argument("--worker", choices=CONTACTS, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(args.worker, args.magnitude, args.t_final, args.inner)
        return
    if args.baseline:
        compare(args)
        return
    runners = {
        "falldet rigid": lambda: run_falldet("rigid", args.magnitude, args.t_final),
        "falldet compliant": lambda: run_falldet("compliant", args.magnitude, args.t_final),
        "mujoco 1 ms + Python PD": lambda: run_mujoco(args.magnitude, args.t_final),
        "falldet.mujoco (1 ms)": lambda: run_falldet_mujoco(args.magnitude, args.t_final),
    }
    for runner in runners.values():  # warm-up: imports, first-call costs
        runner()
    load_before = os.getloadavg()[0]
    times: dict[str, list[float]] = {name: [] for name in runners}
    outcomes: dict[str, str] = {}
    for _ in range(args.repeats):  # interleaved: each repeat runs every simulator once
        for name, runner in runners.items():
            elapsed, outcomes[name] = runner()
            times[name].append(elapsed)
    load_after = os.getloadavg()[0]
    median = {name: statistics.median(t) for name, t in times.items()}
    reference, rigid = median["mujoco 1 ms + Python PD"], median["falldet rigid"]
    print(f"one {args.t_final:g} s trajectory, abrupt push {args.magnitude:g} N at 3 s, {args.repeats} interleaved "
          f"repeats; load average {load_before:.1f} before, {load_after:.1f} after ({os.cpu_count()} cores)")
    print(f"{'simulator':<26} {'median s':>9} {'min s':>8} {'/ mujoco':>8} {'/ rigid':>8}  outcome")
    for name, t in times.items():
        print(f"{name:<26} {median[name]:9.4f} {min(t):8.4f} {median[name] / reference:8.2f} "
              f"{median[name] / rigid:8.2f}  {outcomes[name]}")


if __name__ == "__main__":
    main()
