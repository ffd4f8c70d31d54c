"""Which paths are ROS 2 bags (docs/logs.md, "ROS 2 bags"), and the trajectory id each bag stands for.

``detect.logs`` may be a bag directory (with its metadata.yaml), a bare ``.mcap`` / ``.db3`` storage file, or a
folder of bags (one trajectory per bag); :func:`bag_paths` tells these apart from log tables
(:mod:`falldet.logs.tables`) without opening anything, so the CLI picks the reader before rosbags is imported.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Sequence
from pathlib import Path

from falldet.errors import DatasetError
from falldet.logs.tables import LOG_SUFFIXES, OUTCOMES_STEM

log = logging.getLogger(__name__)

#: Files that are a bag by themselves (rosbag2 storage files without their metadata.yaml).
BAG_FILE_SUFFIXES: tuple[str, ...] = (".mcap", ".db3")


def is_bag(path: Path) -> bool:
    """A rosbag2 directory (with metadata.yaml) or a bare ``.mcap`` / ``.db3`` storage file."""
    return (path.is_dir() and (path / "metadata.yaml").is_file()) or (path.is_file()
                                                                     and path.suffix in BAG_FILE_SUFFIXES)


def bag_paths(path: str | Path) -> list[Path] | None:
    """The bags of ``detect.logs``: the path itself, or a folder's bags (sorted); None when it holds none (tables).

    A folder with both bags and log tables is a DatasetError (one kind of log per run).
    """
    path = Path(path)
    if is_bag(path):
        return [path]
    if not path.is_dir():
        return None
    bags = sorted(p for p in path.iterdir() if is_bag(p))
    if not bags:
        return None
    tables = [p.name for p in path.iterdir() if p.is_file() and p.suffix in LOG_SUFFIXES and p.stem != OUTCOMES_STEM]
    if tables:
        raise DatasetError(f"detect.logs={path}: the folder holds both ROS 2 bags ({bags[0].name}, ...) and log tables "
                           f"({tables[0]}, ...); keep one kind")
    return bags


def trajectory_ids(bags: Sequence[Path], *, outcomes: str | Path | None = None) -> list[int]:
    """Each bag's trajectory id: the number its name ends with (``trajectory_00012`` -> 12) when every bag has a
    distinct one, else the bags' rank in name order (0, 1, ...) with a warning saying so. With an outcomes table
    (``outcomes``) the rank is refused: the table's rows would be matched to bags by a guess (DatasetError)."""
    names = [p.stem if p.is_file() else p.name for p in bags]
    found = [re.search(r"(\d+)$", name) for name in names]
    ids = [int(m.group(1)) if m else None for m in found]
    if None not in ids and len(set(ids)) == len(ids):
        return [int(i) for i in ids]  # type: ignore[arg-type]
    bare = [n for n, i in zip(names, ids, strict=True) if i is None]
    shared = sorted({n for n, i in zip(names, ids, strict=True) if i is not None and ids.count(i) > 1})
    why = (f"bags {bare[:3]} carry no number at the end of their names" if bare
           else f"bags {shared[:3]} end with the same number")
    if outcomes is not None:
        raise DatasetError(f"{why}, so the rows of the outcomes table {outcomes} cannot be matched to them: name each "
                           "bag after its trajectory id (trajectory_00012 for trajectory 12)")
    log.warning("%s: the %d bags get trajectory ids by name order (0 = %s ... %d = %s); name each bag after its "
                "trajectory id (trajectory_00012) to choose them", why, len(bags), names[0], len(bags) - 1, names[-1])
    return list(range(len(bags)))


__all__ = ["BAG_FILE_SUFFIXES", "bag_paths", "is_bag", "trajectory_ids"]
