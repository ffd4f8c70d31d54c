"""Synthetic but physically plausible feature data for the learning-side tests.

A linear inverted pendulum stands on a foot (heel at -0.05 m, toe at 0.216 m from the
ankle) with an ankle-strategy controller whose centre of pressure saturates at the heel
or toe. A pre-push at t = 0 and an abrupt (0.075 s) or incipient (1 s) push on the
body; it falls when the CoM leaves [-0.15, 0.35] m. Recorded every 0.03 s like the
simulator's logger; samples stop at the fall. All trajectories run at once in numpy.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

HEEL, TOE = -0.05, 0.216
MASS, HEIGHT, G = 75.0, 1.0, 9.81
PERIOD = 0.03
FEATURES = ("p_com_x", "v_com_x", "cop_x", "toe_minus_com_x")


def make_dataset(
    n_per_type: int = 20,
    *,
    fault_types: tuple[str, ...] = ("abrupt", "incipient"),
    seed: int = 0,
    t_end: float = 10.0,
    noise: float = 2e-3,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(features_df, trajectories): per-sample columns ``trajectory_id, t`` + FEATURES, trajectories schema."""
    rng = np.random.default_rng(seed)
    kinds = np.repeat(np.array(fault_types), n_per_type)
    n = kinds.size
    abrupt = kinds == "abrupt"
    onset = np.where(abrupt, rng.uniform(2.5, 3.5, n), rng.uniform(2.0, 3.5, n))
    duration = np.where(abrupt, 0.075, 1.0)
    # Magnitudes straddling the critical push so that roughly half fall.
    magnitude = np.where(abrupt, rng.uniform(0.0, 1000.0, n), rng.uniform(0.0, 260.0, n))
    prepush = rng.uniform(0.0, 150.0, n)
    omega2 = G / HEIGHT
    dt = 0.001
    sub = round(PERIOD / dt)
    n_rec = int(round(t_end / PERIOD)) + 1
    x = np.zeros(n)
    xd = np.zeros(n)
    t_fall = np.full(n, np.nan)
    heel_lift = np.zeros(n, dtype=bool)
    toe_lift = np.zeros(n, dtype=bool)
    rec = np.full((n_rec, n, 3), np.nan)
    for k in range(n_rec):
        t = k * PERIOD
        p = np.clip(x + 1.2 * x + 0.6 * xd, HEEL, TOE)
        rec[k, :, 0], rec[k, :, 1], rec[k, :, 2] = x, xd, p
        rec[k, ~np.isnan(t_fall) & (t_fall < t), :] = np.nan
        if k == n_rec - 1:
            break
        for j in range(sub):
            tj = t + j * dt
            force = np.where(tj < 0.075, prepush, 0.0) + np.where((tj >= onset) & (tj < onset + duration), magnitude, 0)
            p = np.clip(x + 1.2 * x + 0.6 * xd, HEEL, TOE)
            alive = np.isnan(t_fall)
            toe_lift |= alive & (p >= TOE)
            heel_lift |= alive & (p <= HEEL)
            xdd = omega2 * (x - p) + force / MASS
            xd = xd + dt * xdd
            x = x + dt * xd
            fallen = alive & ((x > 0.35) | (x < -0.15))
            t_fall[fallen] = tj + 0.5 * dt  # between substeps: never on the sample grid
    t_grid = np.arange(n_rec) * PERIOD
    frames = []
    for i in range(n):
        ok = np.isfinite(rec[:, i, 0])
        if np.isfinite(t_fall[i]):
            ok &= t_grid <= t_fall[i]
        xs, vs, ps = (rec[ok, i, c] + noise * rng.standard_normal(ok.sum()) for c in range(3))
        frames.append(
            pd.DataFrame(
                {
                    "trajectory_id": i,
                    "t": t_grid[ok],
                    "p_com_x": xs,
                    "v_com_x": vs,
                    "cop_x": ps,
                    "toe_minus_com_x": TOE - xs,
                }
            )
        )
    trajectories = pd.DataFrame(
        {
            "trajectory_id": np.arange(n),
            "fault_type": kinds,
            "magnitude": magnitude,
            "onset": onset,
            "duration": duration,
            "prepush_magnitude": prepush,
            "fell": np.isfinite(t_fall),
            "t_fall": t_fall,
            "heel_lift": heel_lift,
            "toe_lift": toe_lift,
            "seed": seed,
        }
    )
    return pd.concat(frames, ignore_index=True), trajectories
