"""A log at any rate -> the model's samples, causally (docs/logs.md, "Resampling").

:func:`resample` puts each trajectory of a checked log (:func:`falldet.logs.tables.check_logs`)
on the model's sample instants, the multiples ``k T`` of its period ``T`` (the simulator's
logger samples at exactly these times) from the first at or after the log's first sample
to the last at or before its last one, by a zero-order hold: at each instant the last
sample at or before it (to :data:`TIME_TOLERANCE`, a clock's rounding, not information).
No later sample is read, so a decision at ``k T`` depends on nothing recorded after ``k T``,
as on the robot; interpolating between the samples around ``k T`` would read one from the
future. The hold makes a measurement at most one log interval old, which is what a
detector running at ``T`` beside a faster sensor sees.

:func:`add_joint_rates` computes missing joint rates from the held encoders the way
:class:`falldet.sim.blocks.sensors.Sensors` does (backward differences at ``T`` through the same
first-order low-pass, starting from rest), so a model trained with ``sensors=realistic``
gets the rates it learnt from; :func:`add_contact_modes` derives a missing true contact mode
from the true vertical forces. :func:`model_samples` is the whole chain to the table
:func:`falldet.learn.features.compute_features` reads (through the state estimate for
``realistic`` models).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pandas as pd

from falldet.learn.estimation import estimate_states
from falldet.robots.model import Robot
from falldet.schema import JOINT_NAMES, LOG_OPTIONAL_MEASURED_COLUMNS, ContactMode

#: A log sample up to this much later than an instant (s) still counts as at it: the rounding of a clock.
TIME_TOLERANCE = 1e-9
_ENCODERS = tuple(f"meas_{name}" for name in JOINT_NAMES)


def sample_instants(t: np.ndarray, period: float) -> np.ndarray:
    """The multiples of ``period`` from the first at or after ``t[0]`` to the last at or before ``t[-1]``."""
    first = math.ceil((t[0] - TIME_TOLERANCE) / period)
    last = math.floor((t[-1] + TIME_TOLERANCE) / period)
    return np.arange(first, last + 1) * period


def held_rows(t: np.ndarray, instants: np.ndarray) -> np.ndarray:
    """For each instant, the index of the last sample at or before it (zero-order hold)."""
    return np.searchsorted(t, instants + TIME_TOLERANCE, side="right") - 1


def resample(samples: pd.DataFrame, period: float, columns: Sequence[str]) -> pd.DataFrame:
    """``trajectory_id, t`` (the model's instants) and ``columns``, each trajectory held at its instants.

    ``samples`` is checked (finite, strictly increasing times per trajectory, rows of a
    trajectory contiguous). A trajectory shorter than one period gets no row.
    """
    t = samples["t"].to_numpy(dtype=float)
    values = samples[list(columns)].to_numpy(dtype=float)
    ids, times, rows = [], [], []
    for tid, index in samples.groupby("trajectory_id", sort=False).indices.items():
        instants = sample_instants(t[index], period)
        ids.append(np.full(instants.size, tid))
        times.append(instants)
        rows.append(index[held_rows(t[index], instants)])
    rows_all = np.concatenate(rows)
    out = pd.DataFrame(values[rows_all], columns=list(columns))
    out.insert(0, "t", np.concatenate(times))
    out.insert(0, "trajectory_id", np.concatenate(ids).astype(samples["trajectory_id"].dtype))
    return out


def filtered_rates(encoders: np.ndarray, period: float, cutoff: float) -> np.ndarray:
    """Joint rates of one trajectory's encoders (n, joints), as the Sensors block: 0 at the first sample, then
    ``r += alpha ((e_k - e_{k-1}) / T - r)`` with ``alpha = 1 - exp(-2 pi cutoff T)``."""
    alpha = 1.0 - math.exp(-2 * math.pi * cutoff * period)
    out = np.zeros_like(encoders, dtype=float)
    rates = [0.0] * encoders.shape[1]
    rows = encoders.tolist()
    for k in range(1, len(rows)):
        rates = [r + alpha * ((e - p) / period - r) for r, e, p in zip(rates, rows[k], rows[k - 1], strict=True)]
        out[k] = rates
    return out


def trajectory_rates(resampled: pd.DataFrame, encoders: Sequence[str], period: float, cutoff: float) -> np.ndarray:
    """(n, len(encoders)): each trajectory's :func:`filtered_rates` of the held ``encoders`` columns, from rest."""
    values = resampled[list(encoders)].to_numpy(dtype=float)
    rates = np.zeros_like(values)
    for index in resampled.groupby("trajectory_id", sort=False).indices.values():
        rates[index] = filtered_rates(values[index], period, cutoff)
    return rates


def add_joint_rates(resampled: pd.DataFrame, period: float, cutoff: float) -> pd.DataFrame:
    """The resampled log with the measured joint rates computed from its encoders, where the log has none."""
    if all(c in resampled.columns for c in LOG_OPTIONAL_MEASURED_COLUMNS):
        return resampled
    rates = trajectory_rates(resampled, _ENCODERS, period, cutoff)
    return resampled.assign(**{c: rates[:, j] for j, c in enumerate(LOG_OPTIONAL_MEASURED_COLUMNS)})


def add_contact_modes(resampled: pd.DataFrame) -> pd.DataFrame:
    """The resampled true state with a ``contact_mode`` from the vertical forces (a point touches when > 0 N),
    where the log has none."""
    if "contact_mode" in resampled.columns:
        return resampled.assign(contact_mode=resampled["contact_mode"].to_numpy().astype(np.int8))
    heel = resampled["f_heel_z"].to_numpy(dtype=float) > 0
    toe = resampled["f_toe_z"].to_numpy(dtype=float) > 0
    mode = np.select([heel & toe, heel, toe], [ContactMode.FLAT, ContactMode.HEEL, ContactMode.TOE],
                     ContactMode.FLIGHT).astype(np.int8)
    return resampled.assign(contact_mode=mode)


def model_samples(samples: pd.DataFrame, columns: Sequence[str], *, sensing: str, period: float, cutoff: float,
                  robot: Robot) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``(resampled log, the samples compute_features reads)``: held at the model's instants, rates or contact
    mode completed, and for ``realistic`` the state estimate of the measurements (as the run's features)."""
    resampled = resample(samples, period, columns)
    if sensing == "realistic":
        resampled = add_joint_rates(resampled, period, cutoff)
        return resampled, estimate_states(resampled, robot)
    resampled = add_contact_modes(resampled)
    return resampled, resampled


__all__ = [
    "TIME_TOLERANCE",
    "add_contact_modes",
    "add_joint_rates",
    "filtered_rates",
    "held_rows",
    "model_samples",
    "resample",
    "sample_instants",
    "trajectory_rates",
]
