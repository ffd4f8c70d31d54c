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
from falldet.schema import MEASURED_COLUMNS, SAMPLES_COLUMNS, TRAJECTORY_COLUMNS


def sample_columns(samples: pd.DataFrame) -> list[str]:
    """The columns a samples table is stored with: SAMPLES_COLUMNS, then MEASURED_COLUMNS if it has them.

    The measured columns (``sensors=realistic``) come all or none; some without the others is an error.
    """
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
                                 ("samples", samples, SAMPLES_COLUMNS)):
        missing = [c for c in columns if c not in frame.columns]
        if missing:
            raise DatasetError(f"{name} table lacks columns {missing}")
    write_table_atomic(samples[sample_columns(samples)], directory / "samples.parquet")
    write_text_atomic(config_yaml, directory / "config.yaml")
    write_table_atomic(trajectories[list(TRAJECTORY_COLUMNS)], directory / "trajectories.parquet")
    return directory


def read_dataset(directory: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Read (trajectories, samples) of a dataset directory, checking both schemas."""
    directory = Path(directory)
    if not directory.is_dir():
        raise DatasetError(f"dataset directory not found: {directory}")
    trajectories = read_table(directory / "trajectories.parquet", TRAJECTORY_COLUMNS)
    samples = read_table(directory / "samples.parquet", SAMPLES_COLUMNS)
    sample_columns(samples)  # measured columns all or none
    unknown = set(samples["trajectory_id"].unique()) - set(trajectories["trajectory_id"])
    if unknown:
        raise DatasetError(f"{directory}/samples.parquet has trajectory ids not in trajectories.parquet: "
                           f"{[int(i) for i in sorted(unknown)[:5]]}")
    return trajectories, samples
