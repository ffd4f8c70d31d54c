"""``+experiment=push3d`` (one push of a whole 3D humanoid in MuJoCo) and ``+experiment=calibrate3d`` (its fall
thresholds by direction); docs/robots3d.md."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from falldet.checks import check_all
from falldet.experiments.app.config import RunConfig


def run_push3d(cfg: RunConfig, run_dir: Path, config_yaml: str) -> None:
    """Push the humanoid once from rest and print the outcome."""
    from falldet.mujoco.humanoid.model import build_humanoid
    from falldet.mujoco.humanoid.push import Push, simulate_push

    h = cfg.humanoid3d
    check_all(h)
    humanoid = build_humanoid(str(h.robot))
    outcome = simulate_push(humanoid, Push(h.magnitude, h.direction, h.onset, str(h.kind)), h.t_final)
    if outcome.fell:
        print(f"fell=True t_fall={outcome.t_fall:.3f} s first_contact={outcome.geom} "
              f"fall_direction={outcome.fall_azimuth:.1f} deg")
    else:
        print(f"fell=False (stood {h.t_final:g} s)")


def run_calibrate3d(cfg: RunConfig, run_dir: Path, config_yaml: str) -> pd.DataFrame:
    """Bisect the fall threshold of both push kinds at every azimuth; ``thresholds.csv`` in the run dir, printed."""
    from falldet.mujoco.humanoid.model import build_humanoid
    from falldet.mujoco.humanoid.push import fall_threshold

    h = cfg.humanoid3d
    check_all(h)
    humanoid = build_humanoid(str(h.robot))
    rows = []
    for kind, tolerance, high in (("abrupt", h.tolerance_abrupt, 1500.0), ("incipient", h.tolerance_incipient, 300.0)):
        for azimuth in h.azimuths:
            safe, falls = fall_threshold(humanoid, float(azimuth), kind, tolerance=tolerance, high=high,
                                         t_final=h.t_final)
            rows.append({"robot": str(h.robot), "kind": kind, "azimuth": float(azimuth), "largest_safe": safe,
                         "smallest_fall": falls})
    table = pd.DataFrame(rows)
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    table.to_csv(run_dir / "thresholds.csv", index=False)
    print(table.to_string(index=False, float_format=lambda v: f"{v:.1f}"))
    print(f"run dir: {run_dir.resolve()}")
    return table


__all__ = ["run_calibrate3d", "run_push3d"]
