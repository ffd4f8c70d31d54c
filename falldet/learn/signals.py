"""The raw signals a raw-signal detector (the 1D CNN) reads instead of features: which columns, from which table.

With ideal sensing the true states and ground forces (:data:`falldet.schema.LOG_TRUE_STATE_COLUMNS`:
q, v, heel and toe forces), with ``sensors=realistic`` the measured columns alone
(:data:`falldet.schema.MEASURED_COLUMNS`: encoders, their rates, the IMU, the force sensors):
no hand-made feature and no state estimator in between. :func:`raw_signals` cuts them out of
the samples table (the windows are then made from it as from the feature table, on the same
rows); :class:`SignalSelector` picks the same columns from one sample online.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

import numpy as np
import pandas as pd

from falldet.errors import ConfigError, DatasetError
from falldet.schema import LOG_TRUE_STATE_COLUMNS, MEASURED_COLUMNS

#: Where each sensing's signals come from online: the plant's state and contact forces, or the Sensors block.
SIGNAL_SOURCES: dict[str, tuple[str, ...]] = {"ideal": LOG_TRUE_STATE_COLUMNS, "realistic": MEASURED_COLUMNS}


def signal_columns(sensing: str) -> tuple[str, ...]:
    """The raw-signal columns of a sensing kind (``sensors.kind``)."""
    if sensing not in SIGNAL_SOURCES:
        raise ConfigError(f"sensors.kind must be one of {list(SIGNAL_SOURCES)}, got {sensing!r}")
    return SIGNAL_SOURCES[sensing]


def whole_signal_columns(columns: Sequence[str], sensing: str) -> tuple[str, ...]:
    """A whole 3D robot's raw signals among a samples table's ``columns``: with ``sensors=realistic`` every measured
    column (``meas_*``: the IMU, the feet's 6-axis sensors, every encoder and rate); ideal, their truth: the trunk's
    orientation and angular velocity, the base's, the feet's wrenches, every joint's angle and rate."""
    signal_columns(sensing)  # ConfigError for an unknown sensing
    if sensing == "realistic":
        return tuple(c for c in columns if c.startswith("meas_"))
    base = [f"{part}_{n}" for part in ("trunk", "base") for n in ("qx", "qy", "qz", "qw", "wx", "wy", "wz")]
    feet = [c for c in columns if re.fullmatch(r"(left|right)_[fm][xyz]", c)]
    joints = [c for c in columns if c.startswith(("q_", "v_"))]
    return tuple([*base, *feet, *joints])


def raw_signals(samples: pd.DataFrame, sensing: str) -> pd.DataFrame:
    """``trajectory_id, t`` and the signal columns of ``sensing``, from a samples table in the data set schema."""
    columns = signal_columns(sensing)
    missing = [c for c in columns if c not in samples.columns]
    if missing:
        raise DatasetError(f"a raw-signal detector with sensors={sensing} reads {list(columns)}, "
                           f"but the samples lack {missing}" + (" (a data set made with ideal sensors)"
                                                                  if sensing == "realistic" else ""))
    return samples[["trajectory_id", "t", *columns]]


class SignalSelector:
    """One sample of a source's signals (in :data:`SIGNAL_SOURCES` order) -> the named ones, in the order given."""

    def __init__(self, names: Sequence[str], sensing: str) -> None:
        source = signal_columns(sensing)
        unknown = [n for n in names if n not in source]
        if unknown or not names:
            raise ConfigError(f"signals {unknown or list(names)} are not among the {sensing} signals {list(source)}")
        self.names = tuple(names)
        self._index = np.array([source.index(n) for n in names])

    def __call__(self, row: np.ndarray) -> np.ndarray:
        return np.asarray(row, dtype=float)[self._index]


__all__ = ["SIGNAL_SOURCES", "SignalSelector", "raw_signals", "signal_columns", "whole_signal_columns"]
