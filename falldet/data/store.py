"""Dataset directories: ``trajectories.parquet``, ``samples.parquet`` and the config that made them.

Files are written to a temporary name and renamed, so a crash never leaves a
half-written table under the real name; reading checks the schema and names the
file and column at fault.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from falldet.errors import DatasetError
from falldet.schema import (
    HUMANOID_SAMPLES_COLUMNS,
    MEASURED_COLUMNS,
    SAMPLES_COLUMNS,
    TRAJECTORY_3D_COLUMNS,
    TRAJECTORY_COLUMNS,
)


def is_whole_robot(columns) -> bool:
    """A samples table (or its column names) of a whole 3D robot (:data:`HUMANOID_SAMPLES_COLUMNS`)."""
    return "base_qw" in columns


def required_sample_columns(columns) -> tuple[str, ...]:
    """The columns a samples table with these columns must have: a whole 3D robot's or the planar schema's."""
    return HUMANOID_SAMPLES_COLUMNS if is_whole_robot(columns) else SAMPLES_COLUMNS


def trajectory_columns(columns) -> list[str]:
    """The columns a trajectories table is stored with: TRAJECTORY_COLUMNS, then a whole 3D robot's
    TRAJECTORY_3D_COLUMNS when it has them (all or none)."""
    present = [c for c in TRAJECTORY_3D_COLUMNS if c in columns]
    if present and len(present) != len(TRAJECTORY_3D_COLUMNS):
        raise DatasetError(f"trajectories table has some of the 3D columns {list(TRAJECTORY_3D_COLUMNS)} but not "
                           f"{[c for c in TRAJECTORY_3D_COLUMNS if c not in columns]}")
    return list(TRAJECTORY_COLUMNS) + present


def sample_columns(samples: pd.DataFrame) -> list[str]:
    """The columns a samples table is stored with: SAMPLES_COLUMNS, then MEASURED_COLUMNS if it has them; a whole
    3D robot's: HUMANOID_SAMPLES_COLUMNS, then its joint and measured columns in the order they came.

    The measured columns (``sensors=realistic``) come all or none; some without the others is an error.
    """
    if is_whole_robot(samples.columns):
        return [*HUMANOID_SAMPLES_COLUMNS, *(c for c in samples.columns if c not in HUMANOID_SAMPLES_COLUMNS)]
    present = [c for c in MEASURED_COLUMNS if c in samples.columns]
    if present and len(present) != len(MEASURED_COLUMNS):
        missing = [c for c in MEASURED_COLUMNS if c not in samples.columns]
        raise DatasetError(f"samples table has some measured columns but lacks {missing}")
    return list(SAMPLES_COLUMNS) + present


def write_table_atomic(frame: pd.DataFrame, path: Path) -> None:
    """Write a Parquet file via a temporary file and an atomic rename."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    pq.write_table(pa.Table.from_pandas(frame, preserve_index=False), tmp)
    os.replace(tmp, path)


def write_tables_streamed(frames: Iterable[pd.DataFrame], path: Path) -> None:
    """Write frames (same columns and dtypes) one after another into one Parquet file, atomically.

    Only one frame is in memory at a time, so a data set of any size is assembled from its
    chunks in bounded memory; the file reads back as the frames' concatenation.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    writer: pq.ParquetWriter | None = None
    try:
        for i, frame in enumerate(frames):
            table = pa.Table.from_pandas(frame, preserve_index=False)
            if writer is None:
                writer = pq.ParquetWriter(tmp, table.schema)
            elif not table.schema.equals(writer.schema):
                raise DatasetError(f"{path}: part {i} has columns/types {table.schema} unlike the first part's "
                                   f"{writer.schema}")
            writer.write_table(table)
        if writer is None:
            raise DatasetError(f"{path}: nothing to write")
        writer.close()
        writer = None
        os.replace(tmp, path)
    finally:
        if writer is not None:
            writer.close()
        tmp.unlink(missing_ok=True)


def write_text_atomic(text: str, path: Path) -> None:
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)


def read_table(path: Path, columns: tuple[str, ...]) -> pd.DataFrame:
    """Read a Parquet file and check that it has the expected columns."""
    path = Path(path)
    if not path.is_file():
        raise DatasetError(f"missing file: {path}")
    try:
        frame = pq.read_table(path).to_pandas()
    except Exception as exc:  # pyarrow raises ArrowInvalid / OSError on truncated or corrupt files
        raise DatasetError(f"corrupted or truncated Parquet file {path}: {exc}") from exc
    missing = [c for c in columns if c not in frame.columns]
    if missing:
        raise DatasetError(f"{path} lacks columns {missing}")
    return frame


def write_dataset(directory: Path, trajectories: pd.DataFrame, samples: pd.DataFrame, config_yaml: str) -> Path:
    """Write a dataset directory (the schema in docs/ARCHITECTURE.md, "Contracts")."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    for name, frame, columns in (("trajectories", trajectories, TRAJECTORY_COLUMNS),
                                 ("samples", samples, required_sample_columns(samples.columns))):
        missing = [c for c in columns if c not in frame.columns]
        if missing:
            raise DatasetError(f"{name} table lacks columns {missing}")
    write_table_atomic(samples[sample_columns(samples)], directory / "samples.parquet")
    write_text_atomic(config_yaml, directory / "config.yaml")
    write_table_atomic(trajectories[trajectory_columns(trajectories.columns)], directory / "trajectories.parquet")
    return directory


def read_dataset(directory: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Read (trajectories, samples) of a dataset directory, checking both schemas."""
    directory = Path(directory)
    if not directory.is_dir():
        raise DatasetError(f"dataset directory not found: {directory}")
    trajectories = read_table(directory / "trajectories.parquet", TRAJECTORY_COLUMNS)
    samples = read_table(directory / "samples.parquet", ())
    missing = [c for c in required_sample_columns(samples.columns) if c not in samples.columns]
    if missing:
        raise DatasetError(f"{directory / 'samples.parquet'} lacks columns {missing}")
    sample_columns(samples)  # measured columns all or none
    trajectory_columns(trajectories.columns)
    unknown = set(samples["trajectory_id"].unique()) - set(trajectories["trajectory_id"])
    if unknown:
        raise DatasetError(f"{directory}/samples.parquet has trajectory ids not in trajectories.parquet: "
                           f"{[int(i) for i in sorted(unknown)[:5]]}")
    return trajectories, samples
