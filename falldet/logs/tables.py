"""Logs in (docs/logs.md): read a robot's or another simulator's recordings, check them, and convert a data set.

A log path is a Parquet or CSV table, or a folder of them (each holding one trajectory or
several), with the columns of :mod:`falldet.schema`'s ``LOG_*`` constants; beside the tables
an optional outcomes table (``outcomes.parquet`` or ``outcomes.csv`` in the folder, or a path
given explicitly) lets the run score itself. :func:`read_logs` reads them as they are, and
:func:`check_logs` refuses, with one line naming file, trajectory, column and row, what the
detectors cannot run on: a missing column, time not strictly increasing, NaN or infinite
values, a rate below :data:`~falldet.schema.MIN_LOG_RATE_HZ`, a hole in the recording.
:func:`samples_to_logs` and :func:`outcomes_of` turn a falldet data set into logs (what a log
looks like). Resampling to a model's period is :mod:`falldet.logs.resample`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from falldet.errors import DatasetError
from falldet.logs.plausibility import check_plausible, log_row
from falldet.robots.model import Robot
from falldet.robots.packaged import packaged_robots, packaged_urdf
from falldet.schema import (
    DATASET_FAULT_TYPES,
    LOG_INDEX_COLUMNS,
    LOG_MEASURED_COLUMNS,
    LOG_OPTIONAL_MEASURED_COLUMNS,
    LOG_OPTIONAL_TRUE_STATE_COLUMNS,
    LOG_OUTCOME_COLUMNS,
    LOG_ROBOT_COLUMN,
    LOG_TRUE_STATE_COLUMNS,
    MEASURED_COLUMNS,
    MIN_LOG_RATE_HZ,
    ContactMode,
)

#: The file types a log may be.
LOG_SUFFIXES: tuple[str, ...] = (".parquet", ".csv")
#: The outcomes table's name in a folder of logs (``outcomes.parquet`` or ``outcomes.csv``).
OUTCOMES_STEM = "outcomes"
#: The longest interval between two samples of a log, in model periods: a longer hole would be bridged by holding
#: one sample for several periods.
MAX_GAP_PERIODS = 2.0
#: Which columns a model of each sensing reads from a log: required, optional.
SENSING_COLUMNS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "realistic": (LOG_MEASURED_COLUMNS, LOG_OPTIONAL_MEASURED_COLUMNS),
    "ideal": (LOG_TRUE_STATE_COLUMNS, LOG_OPTIONAL_TRUE_STATE_COLUMNS),
}


@dataclass(frozen=True)
class LogSet:
    """The logs as read: ``samples`` (every table's rows, in file order, plus ``_file`` and ``_row``: where each
    row comes from), the files, the outcomes table (None without one), the robot the logs name (None) and what
    their times are."""

    samples: pd.DataFrame
    files: tuple[Path, ...]
    outcomes: pd.DataFrame | None
    robot: str | None
    #: what ``t`` is: ``publication`` (when each measurement was published, as a data set's rows) or
    #: ``acquisition`` (when it was taken: detect adds the model's sensor delay, docs/logs.md "Time")
    stamps: str = "publication"

    @property
    def trajectory_ids(self) -> np.ndarray:
        """The trajectories, in the order they first appear."""
        return pd.unique(self.samples["trajectory_id"])


#: Every column a log table may carry that falldet reads; others are left unread.
LOG_COLUMNS: tuple[str, ...] = (*LOG_INDEX_COLUMNS, *LOG_MEASURED_COLUMNS, *LOG_OPTIONAL_MEASURED_COLUMNS,
                                *LOG_TRUE_STATE_COLUMNS, *LOG_OPTIONAL_TRUE_STATE_COLUMNS, LOG_ROBOT_COLUMN)


def _read_table(path: Path, columns: Sequence[str] | None = None) -> pd.DataFrame:
    """One Parquet or CSV table, only ``columns`` of it if given (DatasetError naming the file when it cannot be
    read)."""
    try:
        if path.suffix == ".parquet":
            return pd.read_parquet(path, columns=list(columns) if columns is not None else None)
        return pd.read_csv(path, usecols=list(columns) if columns is not None else None)
    except Exception as exc:  # pyarrow / the CSV parser raise many types on a corrupt or empty file
        raise DatasetError(f"cannot read the log {path}: {type(exc).__name__}: {exc}") from None


def _header(path: Path) -> list[str]:
    """A table's column names, read without its body (the CSV header line, the Parquet schema)."""
    try:
        if path.suffix == ".parquet":
            import pyarrow.parquet as pq

            return list(pq.read_schema(path).names)
        return [str(c) for c in pd.read_csv(path, nrows=0).columns]
    except Exception as exc:  # an empty, truncated or non-table file
        raise DatasetError(f"cannot read the log {path}: {type(exc).__name__}: {exc}") from None


def _read_log(file: Path) -> pd.DataFrame:
    """A log table's columns that falldet reads, after its header shows the index columns and one sensing's (or,
    with joint columns ``meas_q_<joint>``, a whole robot's: :mod:`falldet.logs.whole_logs`)."""
    header = _header(file)
    missing = [c for c in LOG_INDEX_COLUMNS if c not in header]
    if missing:
        raise DatasetError(f"log {file} lacks columns {missing} (a log has {list(LOG_INDEX_COLUMNS)} and the "
                           "measured signals, docs/logs.md)")
    if any(c.startswith("meas_q_") for c in header):  # a whole robot's log: its sensors named by its URDF
        return _read_table(file, [c for c in header if c in (*LOG_INDEX_COLUMNS, LOG_ROBOT_COLUMN)
                                  or c.startswith("meas_")])
    lacking = {kind: [c for c in required if c not in header] for kind, (required, _) in SENSING_COLUMNS.items()}
    if all(lacking.values()):
        raise DatasetError(f"log {file} lacks the columns of either sensing: {lacking['realistic']} of "
                           f"sensors=realistic, {lacking['ideal']} of sensors=ideal (docs/logs.md)")
    return _read_table(file, [c for c in header if c in LOG_COLUMNS])


def log_files(path: str | Path) -> tuple[list[Path], Path | None]:
    """The log tables of a path (a file, or a folder's ``*.parquet`` / ``*.csv``) and the folder's outcomes table."""
    path = Path(path)
    if path.is_file():
        if path.suffix not in LOG_SUFFIXES:
            raise DatasetError(f"detect.logs={path}: a log is a {' or '.join(LOG_SUFFIXES)} file, or a folder of them")
        return [path], None
    if not path.is_dir():
        raise DatasetError(f"detect.logs={path}: no such file or folder")
    tables = sorted(p for p in path.iterdir() if p.is_file() and p.suffix in LOG_SUFFIXES)
    outcomes = [p for p in tables if p.stem == OUTCOMES_STEM]
    if len(outcomes) > 1:
        raise DatasetError(f"detect.logs={path}: two outcomes tables {[p.name for p in outcomes]}; keep one")
    logs = [p for p in tables if p.stem != OUTCOMES_STEM]
    if not logs:
        raise DatasetError(f"detect.logs={path}: the folder holds no {' or '.join(LOG_SUFFIXES)} log")
    return logs, outcomes[0] if outcomes else None


def _robot_of(frame: pd.DataFrame, path: Path) -> str | None:
    """The one robot a table names in its ``robot`` column (None without the column)."""
    if LOG_ROBOT_COLUMN not in frame.columns:
        return None
    names = pd.unique(frame[LOG_ROBOT_COLUMN].astype(str))
    if len(names) != 1:
        raise DatasetError(f"log {path}: column '{LOG_ROBOT_COLUMN}' names {len(names)} robots {list(names)[:5]}; "
                           "one per table")
    return str(names[0])


def read_logs(path: str | Path, outcomes: str | Path | None = None) -> LogSet:
    """Read every log table of ``path`` and the outcomes (``outcomes``, else the folder's ``outcomes.*``).

    Checks only what reading needs: the index columns, integer trajectory ids, a trajectory
    in one file only, one robot. The content is checked by :func:`check_logs`.
    """
    files, found = log_files(path)
    frames, robots, owner = [], {}, {}
    for file in files:
        frame = _read_log(file)
        if frame.empty:
            raise DatasetError(f"log {file} has no rows")
        if not pd.api.types.is_integer_dtype(frame["trajectory_id"]):
            raise DatasetError(f"log {file}: trajectory_id must be integers, got {frame['trajectory_id'].dtype}")
        for tid in pd.unique(frame["trajectory_id"]).tolist():
            if tid in owner:
                raise DatasetError(f"trajectory {tid} is in two logs, {owner[tid].name} and {file.name}")
            owner[tid] = file
        robots[file] = _robot_of(frame, file)
        frames.append(frame.assign(_file=file.name, _row=np.arange(len(frame))))
    named = {r for r in robots.values() if r is not None}
    if len(named) > 1:
        raise DatasetError(f"the logs name {len(named)} robots {sorted(named)}; run detect once per robot")
    samples = pd.concat(frames, ignore_index=True, sort=False)
    table = outcomes if outcomes is not None else found
    return LogSet(samples, tuple(files), read_outcomes(table) if table is not None else None,
                  named.pop() if named else None)


def read_outcomes(path: str | Path) -> pd.DataFrame:
    """The outcomes table (:data:`~falldet.schema.LOG_OUTCOME_COLUMNS`): one row per trajectory."""
    path = Path(path)
    if not path.is_file() or path.suffix not in LOG_SUFFIXES:
        raise DatasetError(f"outcomes {path}: no such {' or '.join(LOG_SUFFIXES)} file")
    frame = _read_table(path)
    missing = [c for c in LOG_OUTCOME_COLUMNS if c not in frame.columns]
    if missing:
        raise DatasetError(f"outcomes {path} lacks columns {missing}")
    frame = frame[list(LOG_OUTCOME_COLUMNS)].copy()
    if frame["trajectory_id"].duplicated().any():
        dup = frame.loc[frame["trajectory_id"].duplicated(), "trajectory_id"].tolist()[:5]
        raise DatasetError(f"outcomes {path}: trajectories {dup} have more than one row")
    fell = frame["fell"].astype(str).str.lower().map({"true": True, "false": False, "1": True, "0": False})
    if fell.isna().any():
        bad = frame.loc[fell.isna(), "fell"].tolist()[:3]
        raise DatasetError(f"outcomes {path}: fell must be true or false, got {bad}")
    frame["fell"] = fell.astype(bool)
    unknown = sorted(set(frame["fault_type"].astype(str)) - set(DATASET_FAULT_TYPES))
    if unknown:
        raise DatasetError(f"outcomes {path}: fault_type must be one of {list(DATASET_FAULT_TYPES)}, got {unknown}")
    onset = pd.to_numeric(frame["onset"], errors="coerce").to_numpy(dtype=float)
    if not np.isfinite(onset).all():
        bad = frame.loc[~np.isfinite(onset), "trajectory_id"].tolist()[:5]
        raise DatasetError(f"outcomes {path}: trajectories {bad} have no finite onset")
    t_fall = pd.to_numeric(frame["t_fall"], errors="coerce").to_numpy(dtype=float)
    text = np.isnan(t_fall) & frame["t_fall"].notna().to_numpy()
    if text.any():
        i = _first_bad(text)
        raise DatasetError(f"outcomes {path}: t_fall must be a number of seconds (empty or NaN when it did not fall), "
                           f"got {frame['t_fall'].iat[i]!r} for trajectory {frame['trajectory_id'].iat[i]}")
    frame["t_fall"] = t_fall
    bad = frame["fell"].to_numpy() & ~np.isfinite(t_fall)
    if bad.any():
        raise DatasetError(f"outcomes {path}: falling trajectories {frame.loc[bad, 'trajectory_id'].tolist()[:5]} "
                           "have no finite t_fall")
    return frame


def required_columns(logs: LogSet, sensing: str) -> tuple[str, ...]:
    """The columns a model of ``sensing`` (``realistic`` or ``ideal``) reads and these logs carry.

    Missing columns are a DatasetError naming them, and the other sensing's columns when the
    logs carry those instead (a model trained for another sensing).
    """
    required, optional = SENSING_COLUMNS[sensing]
    columns = logs.samples.columns
    missing = [c for c in required if c not in columns]
    if missing:
        other = "ideal" if sensing == "realistic" else "realistic"
        instead = all(c in columns for c in SENSING_COLUMNS[other][0])
        raise DatasetError(
            f"the logs lack columns {missing}, which this model needs (trained with sensors={sensing}: "
            f"{list(required)})" + (f"; the logs carry the columns of sensors={other} instead: use a model trained "
                                    f"with sensors={other}" if instead else ""))
    present = [c for c in optional if c in columns]
    if present and len(present) != len(optional):
        raise DatasetError(f"the logs have {present} but not {[c for c in optional if c not in columns]}: "
                           "give all of these or none")
    return (*required, *present)


def _first_bad(mask: np.ndarray) -> int:
    return int(np.flatnonzero(mask)[0])


def check_values(samples: pd.DataFrame, columns: Sequence[str]) -> None:
    """Every value of ``t`` and ``columns`` is a finite number (DatasetError naming column and row)."""
    for column in ("t", *columns):
        values = pd.to_numeric(samples[column], errors="coerce").to_numpy(dtype=float)
        bad = ~np.isfinite(values)
        if bad.any():
            i = _first_bad(bad)
            raw = samples[column].iat[i]
            shown = repr(raw) if isinstance(raw, str) else str(raw)
            raise DatasetError(f"{log_row(samples, i)}: column {column} is {shown}, not a finite number "
                               f"({int(bad.sum())} such values in the logs)")
        if not pd.api.types.is_numeric_dtype(samples[column]):  # text that reads as numbers is still text
            raise DatasetError(f"{log_row(samples, 0)}: column {column} holds {samples[column].dtype} values (e.g. "
                               f"{samples[column].iat[0]!r}), not numbers: write it as a numeric column")


def check_modes(samples: pd.DataFrame) -> None:
    """A log's ``contact_mode``, if it has one, holds the codes of :class:`~falldet.schema.ContactMode` only."""
    if "contact_mode" not in samples.columns:
        return
    values = samples["contact_mode"].to_numpy(dtype=float)
    bad = ~np.isin(values, [int(m) for m in ContactMode])
    if bad.any():
        i = _first_bad(bad)
        raise DatasetError(f"{log_row(samples, i)}: contact_mode is {values[i]:g}, not one of "
                           f"{[f'{int(m)} ({m.name.lower()})' for m in ContactMode]}")


def check_times(samples: pd.DataFrame, period: float) -> None:
    """Per trajectory: ``t`` strictly increasing, at least two samples, a rate of at least MIN_LOG_RATE_HZ, and no
    interval longer than MAX_GAP_PERIODS model periods."""
    t = samples["t"].to_numpy(dtype=float)
    for tid, rows in samples.groupby("trajectory_id", sort=False).indices.items():
        if rows.size < 2:
            raise DatasetError(f"trajectory {tid} has {rows.size} sample; a log needs a rate, so two at least")
        if np.any(np.diff(rows) != 1):
            raise DatasetError(f"trajectory {tid}: its rows are not contiguous in log {samples['_file'].iat[rows[0]]}")
        dt = np.diff(t[rows])
        if np.any(dt <= 0):
            i = rows[1 + _first_bad(dt <= 0)]
            what = "repeats" if t[i] == t[i - 1] else "goes backwards"
            raise DatasetError(f"{log_row(samples, i)}: time {what} (t = {float(t[i])!r} s after "
                               f"{float(t[i - 1])!r} s); t must strictly increase")
        rate = 1.0 / float(np.median(dt))
        if rate < MIN_LOG_RATE_HZ:
            raise DatasetError(f"trajectory {tid} is sampled at {rate:.4g} Hz (median interval {np.median(dt):.4g} s), "
                               f"below the {MIN_LOG_RATE_HZ:g} Hz a log needs")
        if dt.max() > MAX_GAP_PERIODS * period + 1e-9:
            i = rows[1 + int(np.argmax(dt))]
            raise DatasetError(f"{log_row(samples, i)}: a hole of {dt.max():.4g} s in the recording, longer than "
                               f"{MAX_GAP_PERIODS:g} model periods ({MAX_GAP_PERIODS * period:.4g} s)")


def named_robot(name: str | None) -> Robot | None:
    """The packaged robot the logs name (None for no name, or a robot falldet does not ship)."""
    return Robot.from_urdf(packaged_urdf(name)) if name in packaged_robots() else None


def check_logs(logs: LogSet, sensing: str, period: float, robot: Robot | None = None) -> tuple[str, ...]:
    """All checks of the logs for a model of ``sensing`` and sample period ``period``; the columns it reads.

    The plausibility checks (:mod:`falldet.logs.plausibility`) compare the values with ``robot``, by default
    the packaged robot the logs name (without one, only the checks that need no robot run).
    """
    columns = required_columns(logs, sensing)
    check_values(logs.samples, columns)
    if "contact_mode" in columns:
        check_modes(logs.samples)
    check_times(logs.samples, period)
    check_plausible(logs.samples, robot if robot is not None else named_robot(logs.robot), sensing)
    if logs.outcomes is not None:
        known = logs.outcomes["trajectory_id"].to_numpy()
        missing = np.setdiff1d(logs.trajectory_ids, known)
        if missing.size:
            raise DatasetError(f"the outcomes table has no row for trajectories {missing[:5].tolist()}"
                               f"{' ...' if missing.size > 5 else ''} of the logs")
    return columns


# ----------------------------------------------------------------------------- a data set as logs
def samples_to_logs(samples: pd.DataFrame, sensing: str = "realistic", *, robot: str | None = None) -> pd.DataFrame:
    """A data set's samples table as a log: ``trajectory_id, t`` and the columns a model of ``sensing`` reads.

    ``realistic``: the measured columns (joint rates included), without the leading rows that
    carry no measurement yet (the sensors publish one sample late); ``ideal``: the true state,
    ground forces and contact mode. ``robot`` adds the ``robot`` column.
    """
    if sensing not in SENSING_COLUMNS:
        raise DatasetError(f"sensing must be one of {list(SENSING_COLUMNS)}, got {sensing!r}")
    required, optional = SENSING_COLUMNS[sensing]
    columns = [*LOG_INDEX_COLUMNS, *required, *(c for c in optional if c in samples.columns)]
    missing = [c for c in columns if c not in samples.columns]
    if missing:
        raise DatasetError(f"the samples lack columns {missing} (sensors={sensing} logs)")
    out = samples[columns]
    if sensing == "realistic":
        out = out[np.isfinite(samples[list(MEASURED_COLUMNS)].to_numpy(dtype=float)).all(axis=1)]
    out = out.reset_index(drop=True)
    return out.assign(**{LOG_ROBOT_COLUMN: robot}) if robot is not None else out


def outcomes_of(trajectories: pd.DataFrame) -> pd.DataFrame:
    """A data set's trajectories table as a log's outcomes table (:data:`~falldet.schema.LOG_OUTCOME_COLUMNS`)."""
    missing = [c for c in LOG_OUTCOME_COLUMNS if c not in trajectories.columns]
    if missing:
        raise DatasetError(f"the trajectories table lacks columns {missing}")
    return trajectories[list(LOG_OUTCOME_COLUMNS)].reset_index(drop=True)


__all__ = [
    "LOG_COLUMNS",
    "LOG_SUFFIXES",
    "MAX_GAP_PERIODS",
    "OUTCOMES_STEM",
    "SENSING_COLUMNS",
    "LogSet",
    "check_logs",
    "check_modes",
    "check_times",
    "check_values",
    "log_files",
    "named_robot",
    "outcomes_of",
    "read_logs",
    "read_outcomes",
    "required_columns",
    "samples_to_logs",
]
