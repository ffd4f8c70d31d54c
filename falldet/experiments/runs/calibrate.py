"""``+experiment=calibrate`` and ``+experiment=mujoco_calibrate``: the lift and fall thresholds, bisected, and the
push ranges they propose (written into the run directory, never into conf/)."""

from __future__ import annotations

import math
import shlex
import time
from pathlib import Path

from falldet import CONF_DIR
from falldet.checks import check_all
from falldet.data.calibrate import PAPER_RANGES, calibrate, calibration_yaml
from falldet.data.faults import DatasetConfig
from falldet.data.store import write_text_atomic
from falldet.experiments.app.config import RunConfig


def calibration_overrides(proposal: DatasetConfig) -> list[str]:
    """The command-line overrides that apply calibrated ranges to one run (shell-quoted)."""
    ranges = {"dataset.abrupt.magnitude": proposal.abrupt.magnitude,
              "dataset.incipient.magnitude": proposal.incipient.magnitude,
              "dataset.intermittent.magnitude": proposal.intermittent.magnitude,
              "dataset.intermittent.first_magnitude": proposal.intermittent.first_magnitude,
              "dataset.prepush_magnitude": proposal.prepush_magnitude}
    horizons = {"dataset.t_final": proposal.t_final, "dataset.intermittent.t_final": proposal.intermittent.t_final}
    return ([shlex.quote(f"{key}=[{','.join(str(v) for v in values)}]") for key, values in ranges.items()]
            + [f"{key}={value}" for key, value in horizons.items()])  # the horizon the outcomes were judged over


def _print_ranges(proposal: DatasetConfig) -> None:
    """The proposed ranges beside the paper's."""
    print(f"{'range (N)':<12} {'ours':>16} {'paper':>10}")
    for kind in ("abrupt", "incipient"):
        low, high = getattr(proposal, kind).magnitude
        digits = max(0, math.ceil(-math.log10(max(high - low, 1e-9) / 100)))  # a narrow range keeps its decimals
        print(f"{kind:<12} {f'{low:.{digits}f}-{high:.{digits}f}':>16} {f'0-{PAPER_RANGES[kind]:.0f}':>10}")
    first = proposal.intermittent.first_magnitude
    print(f"{'first push':<12} {f'{first[0]:g}-{first[1]:g}':>16} {'':>10}  (intermittent; its second: abrupt's)")
    prepush = f"0-{proposal.prepush_magnitude[1]:.0f}"
    print(f"{'pre-push':<12} {prepush:>16} {'0-' + str(int(PAPER_RANGES['prepush'])):>10}")


def run_calibrate(cfg: RunConfig, run_dir: Path, config_yaml: str) -> None:
    """Measure the lift and fall thresholds; write the proposed ranges into the run directory, never into conf/."""
    check_all(cfg.scenario(), cfg.dataset)
    proposal, measured = calibrate(cfg.scenario(), cfg.dataset)
    target = run_dir / "calibrated.yaml"
    write_text_atomic(calibration_yaml(proposal, measured), target)
    _print_ranges(proposal)
    print(f"written to {target.resolve()}")
    print("use these ranges for one run with the overrides")
    print(f"  {' '.join(calibration_overrides(proposal))}")
    if cfg.robot.urdf:  # a user's own robot: copying over a packaged robot's ranges would change that robot's
        print(f"(for robot.urdf={cfg.robot.urdf}: pass these overrides with it; the packaged ranges stay)")
        return
    print("or make them the default by copying the file over the packaged ranges:")
    # a reduced robot's ranges are conf/dataset/NAME.yaml (its conf/robot/NAME.yaml selects them); biped4's the default
    name = cfg.robot.name
    ranges_file = CONF_DIR / "dataset" / ("calibrated.yaml" if name == "biped4" else f"{name}.yaml")
    print(f"  cp {shlex.quote(str(target.resolve()))} {shlex.quote(str(ranges_file))}")


def run_mujoco_calibrate(cfg: RunConfig, run_dir: Path, config_yaml: str) -> None:
    """The lift and fall thresholds in MuJoCo, bisected as ``+experiment=calibrate`` does in falldet."""
    from falldet.mujoco.simulate import mujoco_simulate_fn

    check_all(cfg.scenario(), cfg.dataset, cfg.mujoco)
    start = time.perf_counter()
    proposal, measured = calibrate(cfg.scenario(), cfg.dataset, simulator=mujoco_simulate_fn(cfg.mujoco))
    wall = time.perf_counter() - start
    target = run_dir / "calibrated.yaml"
    write_text_atomic(calibration_yaml(proposal, measured).replace("+experiment=calibrate",
                                                                   "+experiment=mujoco_calibrate"), target)
    print(f"{'MuJoCo (N)':<12} {'lift':>8} {'fall':>8}   median over onsets and pre-pushes")
    for kind in ("abrupt", "incipient"):
        rows = [m for m in measured if m.fault_type == kind]
        lift, fall = (sorted(getattr(m, key) for m in rows)[len(rows) // 2] for key in ("lift", "fall"))
        print(f"{kind:<12} {lift:8.1f} {fall:8.1f}")
    print(f"written to {target.resolve()} ({wall:.0f} s)")
