"""Simulated data sets: one trajectory as a one-row data set, and the parallel, cached,
resumable generation of a data set of pushed trajectories.

Every trajectory is simulated by a :class:`~falldet.sim.trajectory.SimulateFn` (falldet's own
:func:`~falldet.sim.scenario.simulate` by default; the experiments layer passes MuJoCo's), so every engine's
data sets are drawn, chunked, cached and resumed by this one path. The simulate function must pickle for
the parallel workers: a module-level function or a :func:`functools.partial` of one.

The data set lives in ``<root>/<key>/`` where ``key`` hashes everything that determines
the data (scenario config, data set config without ``n_jobs`` and ``root``, the variability config, the
simulate function with the arguments a partial binds, and the source of every module the simulation
imports with the URDF: :mod:`falldet.data.key`). Trajectories are simulated in chunks on the active
:func:`falldet.parallel.parallel_backend` (loky or Dask workers); each chunk is written
atomically to ``chunks/`` (samples first, the trajectories file last marks it complete),
so a killed run or worker loses at most the chunks in flight and a rerun simulates only
what is missing. A chunk that does not read back is reported by name and simulated
again. The final ``samples.parquet`` is streamed from the chunk files, one chunk in
memory at a time. A lock file that holds on NFS (:mod:`falldet.data.lock`) makes jobs on
several machines sharing ``dataset.root`` simulate a missing data set once.
"""

from __future__ import annotations

import errno
import hashlib
import json
import logging
import os
import shutil
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
from joblib import delayed
from tqdm import tqdm

from falldet.checks import check_all
from falldet.data.draws import simulate_draw, trajectory_row
from falldet.data.faults import DatasetConfig, FaultDraw, horizon, sample_faults
from falldet.data.key import code_version, engine_identity
from falldet.data.lock import SharedFileLock
from falldet.data.store import (
    read_table,
    required_sample_columns,
    sample_columns,
    trajectory_columns,
    write_dataset,
    write_table_atomic,
    write_tables_streamed,
    write_text_atomic,
)
from falldet.data.variability import VariabilityConfig
from falldet.errors import ConfigError, DatasetError
from falldet.schema import (
    HUMANOID_SAMPLES_COLUMNS,
    MEASURED_COLUMNS,
    SAMPLES_COLUMNS,
    TRAJECTORY_COLUMNS,
    FaultType,
)
from falldet.sim.config import ScenarioConfig
from falldet.sim.scenario import simulate
from falldet.sim.trajectory import SimulateFn

log = logging.getLogger(__name__)
#: Test hook: seconds a worker sleeps between writing a chunk's samples and its trajectories file (the
#: window in which a killed worker leaves a half chunk); unset or 0 in normal use.
CHUNK_DELAY_ENV = "FALLDET_TEST_CHUNK_DELAY_S"
#: The most trajectories per fault type a data set may ask for (docs/scaling.md, "Limits").
MAX_PER_FAULT = 10_000_000


def dataset_key(scenario: ScenarioConfig, dataset: DatasetConfig, variability: VariabilityConfig | None = None,
                simulate_fn: SimulateFn = simulate) -> str:
    """The data set's cache key: a hash of everything that determines its data (module docstring)."""
    robot = scenario.robot.load()
    scenario_identity = {k: asdict(v) for k, v in vars(scenario).items() if k not in ("fault", "prepush")}
    # ideal sensors: no block, so their settings do not matter; the seed is set per trajectory (draw_scenario)
    sensors = scenario_identity.get("sensors", {})
    scenario_identity["sensors"] = ({"kind": "ideal"} if sensors.get("kind") == "ideal" else
                                    {k: v for k, v in sensors.items() if k != "seed"})
    identity = {
        "scenario": scenario_identity,
        "dataset": {k: v for k, v in asdict(dataset).items() if k not in ("n_jobs", "root")},
        "variability": asdict(variability or VariabilityConfig()),
        "engine": engine_identity(simulate_fn),
        "code": code_version(simulate_fn, scenario.robot.source_urdf() if scenario.robot.whole else robot.urdf_path),
    }
    return hashlib.sha256(json.dumps(identity, sort_keys=True, default=str).encode()).hexdigest()[:12]


def simulate_to_dataset(cfg: ScenarioConfig, directory: Path, config_yaml: str,
                        simulate_fn: SimulateFn = simulate) -> str:
    """Simulate one trajectory, write it as a one-trajectory data set directory, return the summary line."""
    check_onset(cfg)
    traj = simulate_fn(cfg)
    samples = traj.samples.copy()
    samples.insert(0, "trajectory_id", 0)
    write_dataset(directory, pd.DataFrame([trajectory_row(cfg, traj)]), samples, config_yaml)
    return f"{traj.summary_line()}  ->  {directory}"


def simulate_chunk(scenario: ScenarioConfig, dataset: DatasetConfig, draws: list[FaultDraw], directory: Path,
                   index: int, variability: VariabilityConfig | None = None, simulate_fn: SimulateFn = simulate) -> int:
    """Simulate one chunk (the parallel job) and write it atomically (samples first; the trajectories file marks
    completion)."""
    robot = scenario.robot.load()
    rows, samples = [], []
    for draw in draws:
        row, traj = simulate_draw(scenario, dataset, draw, robot, variability, simulate_fn)
        rows.append(row)
        s = traj.samples
        s.insert(0, "trajectory_id", draw.trajectory_id)
        samples.append(s)
    write_table_atomic(pd.concat(samples, ignore_index=True), directory / f"chunk_{index:05d}.samples.parquet")
    delay = float(os.environ.get(CHUNK_DELAY_ENV) or 0.0)
    if delay > 0:
        time.sleep(delay)
    write_table_atomic(pd.DataFrame(rows), directory / f"chunk_{index:05d}.trajectories.parquet")
    return index


def _chunk_ok(directory: Path, index: int, expected_ids: list[int]) -> bool:
    """A chunk counts only if both files read back with the right columns and ids."""
    traj_file = directory / f"chunk_{index:05d}.trajectories.parquet"
    if not traj_file.exists():
        return False
    try:
        trajectories = read_table(traj_file, TRAJECTORY_COLUMNS)
        samples = read_table(directory / f"chunk_{index:05d}.samples.parquet", ("trajectory_id",))
        missing = [c for c in required_sample_columns(samples.columns) if c not in samples.columns]
        if missing:
            raise DatasetError(f"chunk {index}'s samples lack columns {missing}")
    except DatasetError as exc:
        log.warning("chunk %d is unusable and will be simulated again: %s", index, exc)
        return False
    if sorted(trajectories["trajectory_id"]) != expected_ids or not set(samples["trajectory_id"]) <= set(expected_ids):
        log.warning("chunk %d holds the wrong trajectories and will be simulated again", index)
        return False
    return True


@contextmanager
def dataset_lock(root: Path, key: str) -> Iterator[None]:
    """An exclusive lock per data set, so parallel jobs (a sweep, on one machine or several sharing ``root``
    over NFS) do not simulate the same data twice: :class:`~falldet.data.lock.SharedFileLock`.

    A root where the lock cannot be created (a read-only filesystem, no write permission) is a DatasetError.
    """
    lock = SharedFileLock(root / f".{key}.lockfile")  # not .lock: the former flock files, left empty, are ignored
    try:
        root.mkdir(parents=True, exist_ok=True)
        lock.acquire()
    except OSError as exc:
        if exc.errno not in (errno.EROFS, errno.EACCES, errno.EPERM):
            raise
        raise DatasetError(f"dataset.root={root} is not writable ({exc.strerror or exc}) and the data set {key} is "
                           "not complete there: set dataset.root to a writable directory") from exc
    try:
        yield
    finally:
        lock.release()


def generate_dataset(scenario: ScenarioConfig, dataset: DatasetConfig, config_yaml: str = "",
                     progress: bool = True, variability: VariabilityConfig | None = None,
                     simulate_fn: SimulateFn = simulate) -> Path:
    """Return the data set directory, simulating with ``simulate_fn`` whatever is not already cached.

    Checks the configs first (nothing is created on bad settings; the caller checks what a partial
    binds, e.g. MuJoCo's settings). A complete data set is returned without the lock (so a read-only
    cache can be read); otherwise, after the size limits (:func:`check_limits`), it holds the data set's
    lock throughout: a second process asking for the same data waits, then finds it cached.
    """
    variability = variability or VariabilityConfig()
    check_all(scenario, dataset, variability)
    check_limits(dataset)
    check_robot_model(scenario, dataset, variability)
    root = Path(dataset.root)
    key = dataset_key(scenario, dataset, variability, simulate_fn)
    if not final_tables_problem(root / key, dataset):
        return root / key
    check_disk_space(scenario, dataset, root / key)
    with dataset_lock(root, key):
        return _generate_locked(scenario, dataset, root / key, config_yaml, progress, variability, simulate_fn)


def check_limits(dataset: DatasetConfig) -> None:
    """What a data set's config may ask for besides its own check (kept out of :mod:`falldet.data.faults`,
    whose source is part of the data set key): a bounded count; and a warning when a draw's onset can come
    after the end of its trajectory's horizon."""
    if dataset.n_per_fault > MAX_PER_FAULT:
        raise ConfigError(f"dataset.n_per_fault must be <= {MAX_PER_FAULT} trajectories per fault type, got "
                          f"{dataset.n_per_fault}")
    for kind in dataset.fault_types:
        latest, t_final = float(getattr(dataset, str(kind)).onset[1]), horizon(dataset, kind)
        if latest >= t_final:  # a warning: short horizons that end before any push are a quick way to test
            name = "dataset.intermittent.t_final" if kind == FaultType.intermittent else "dataset.t_final"
            log.warning("dataset.%s.onset reaches %s s, at or after %s=%s s: those pushes come after the end of "
                        "their trajectories and never happen; lower the onset range or raise %s",
                        kind, latest, name, t_final, name)


def check_robot_model(scenario: ScenarioConfig, dataset: DatasetConfig, variability: VariabilityConfig) -> None:
    """What the robot's model can be pushed with: a planar robot only in its sagittal plane; a whole 3D robot
    without the planar robot variation."""
    if dataset.sideways and not scenario.robot.whole:
        raise ConfigError(f"dataset.direction={dataset.direction} pushes from the side, but robot={scenario.robot.name}"
                          " is planar (sagittal plane only): use the whole robot (robot=g1_3d, robot=talos_3d) or "
                          "dataset.direction=forward|both")
    if scenario.robot.whole and variability.kind != "none":
        raise ConfigError(f"variability={variability.kind} varies the planar robot's links; the whole 3D robot "
                          f"robot.model=whole takes variability=none")


def check_onset(scenario: ScenarioConfig) -> None:
    """One trajectory's push (``fault.onset``) must come before the end of the simulation (``sim.t_final``)."""
    if scenario.fault.type != FaultType.none and float(scenario.fault.onset) >= float(scenario.sim.t_final):
        raise ConfigError(f"fault.onset={float(scenario.fault.onset)} s is at or after sim.t_final="
                          f"{float(scenario.sim.t_final)} s: the push would never happen; lower fault.onset or "
                          "raise sim.t_final")


def estimated_bytes(scenario: ScenarioConfig, dataset: DatasetConfig) -> int:
    """An upper estimate of a data set's size on disk: every trajectory to its horizon at the record period,
    8 bytes a value, twice (the chunks and the merged table)."""
    columns = len(SAMPLES_COLUMNS) + (len(MEASURED_COLUMNS) if scenario.sensors.kind != "ideal" else 0)
    if scenario.robot.whole:  # the core columns, every joint's three (Talos: 44 joints) and their measurements
        columns = len(HUMANOID_SAMPLES_COLUMNS) + 3 * 50 + (100 if scenario.sensors.kind != "ideal" else 0)
    rows = sum(horizon(dataset, kind) / scenario.sim.record_period + 1 for kind in dataset.fault_types)
    return int(2 * 8 * columns * rows * dataset.n_per_fault)


def check_disk_space(scenario: ScenarioConfig, dataset: DatasetConfig, directory: Path) -> None:
    """Refuse a data set that would not fit in the free space of its root (what it has written already counts)."""
    root = Path(dataset.root)
    existing = root
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    free = shutil.disk_usage(existing).free
    written = sum(p.stat().st_size for p in directory.rglob("*") if p.is_file()) if directory.is_dir() else 0
    need = estimated_bytes(scenario, dataset) - written
    if need > free:
        raise DatasetError(f"dataset.n_per_fault={dataset.n_per_fault}: the data set needs about "
                           f"{need / 1e9:.3g} GB and dataset.root={root} has {free / 1e9:.3g} GB free; lower "
                           "dataset.n_per_fault or set dataset.root to a larger disk")


def final_tables_problem(directory: Path, dataset: DatasetConfig) -> str:
    """"" when the merged tables read back (their footers, columns and number of trajectories: no data is
    read), else what is wrong with them."""
    expected = {"trajectories.parquet": (TRAJECTORY_COLUMNS, len(dataset.fault_types) * dataset.n_per_fault),
                "samples.parquet": (None, None)}
    for name, (columns, n_rows) in expected.items():
        path = directory / name
        if not path.is_file():
            return f"{path} is missing"
        try:
            metadata = pq.read_metadata(path)
        except Exception as exc:  # pyarrow raises ArrowInvalid / OSError on a truncated or corrupt footer
            return f"{path} does not read ({exc})"
        names = metadata.schema.names
        missing = [c for c in (columns or required_sample_columns(names)) if c not in names]
        if missing:
            return f"{path} lacks columns {missing}"
        if n_rows is not None and metadata.num_rows != n_rows:
            return f"{path} has {metadata.num_rows} trajectories, not {n_rows}"
    return ""


def _generate_locked(scenario: ScenarioConfig, dataset: DatasetConfig, directory: Path, config_yaml: str,
                     progress: bool, variability: VariabilityConfig, simulate_fn: SimulateFn) -> Path:
    final = directory / "trajectories.parquet"
    if final.exists():  # written last: the data set was complete once
        problem = final_tables_problem(directory, dataset)
        if not problem:
            return directory
        log.warning("the merged tables of %s will be rebuilt from the chunks: %s", directory, problem)
    chunks_dir = directory / "chunks"
    chunks_dir.mkdir(parents=True, exist_ok=True)
    draws = sample_faults(dataset)
    chunks = [draws[i: i + dataset.chunk_size] for i in range(0, len(draws), dataset.chunk_size)]
    todo = [i for i, chunk in enumerate(chunks)
            if not _chunk_ok(chunks_dir, i, [d.trajectory_id for d in chunk])]
    if todo:
        log.info("simulating %d of %d chunks into %s", len(todo), len(chunks), directory)
        _simulate_chunks(scenario, dataset, chunks, todo, chunks_dir.resolve(), progress, variability, simulate_fn)
    trajectories = pd.concat([pd.read_parquet(chunks_dir / f"chunk_{i:05d}.trajectories.parquet")
                              for i in range(len(chunks))], ignore_index=True)
    write_tables_streamed((_stored(pd.read_parquet(chunks_dir / f"chunk_{i:05d}.samples.parquet"))
                           for i in range(len(chunks))), directory / "samples.parquet")
    write_text_atomic(config_yaml, directory / "config.yaml")
    write_table_atomic(trajectories[trajectory_columns(trajectories.columns)], final)
    write_text_atomic(data_report(trajectories), directory / "report.txt")
    plot_report(trajectories, directory / "report.png")
    return directory


def _stored(samples: pd.DataFrame) -> pd.DataFrame:
    """A chunk's samples in the stored column order (the measured columns last, when the sensors are realistic)."""
    return samples[sample_columns(samples)]


def _simulate_chunks(scenario: ScenarioConfig, dataset: DatasetConfig, chunks: list[list[FaultDraw]],
                     todo: list[int], chunks_dir: Path, progress: bool, variability: VariabilityConfig,
                     simulate_fn: SimulateFn) -> None:
    """The missing chunks on the active back end; a Dask worker that died (beyond Dask's retries) is a clear error."""
    from falldet.parallel import is_dask_error, run_jobs

    jobs = (delayed(simulate_chunk)(scenario, dataset, chunks[i], chunks_dir, i, variability, simulate_fn)
            for i in todo)
    bar = tqdm(total=sum(len(chunks[i]) for i in todo), unit="traj", desc="simulating", disable=not progress)
    try:
        for index in run_jobs(jobs, ordered=False):
            bar.update(len(chunks[index]))
    except Exception as exc:
        if not is_dask_error(exc):
            raise
        raise DatasetError(f"a Dask worker died while simulating chunks of {chunks_dir.parent} ({exc}); the "
                           "complete chunks are kept: run again to simulate only the missing ones") from exc
    finally:
        bar.close()


def data_report(trajectories: pd.DataFrame) -> str:
    """Fall fraction and heel/toe-lift fraction of the safe trajectories, per fault type."""
    lines = []
    for kind, group in trajectories.groupby("fault_type"):
        safe = group[~group["fell"]]
        fall_fraction = group["fell"].mean()
        lift = (safe["heel_lift"] | safe["toe_lift"]).mean() if len(safe) else float("nan")
        to_fall = (group["t_fall"] - group["onset"])[group["fell"]]
        t_fall = group["t_fall"][group["fell"]]
        lines.append(f"{kind}: n={len(group)} fall fraction {fall_fraction:.2f}, heel/toe lift among safe "
                     f"{lift:.2f}, t_fall median {t_fall.median():.2f} s [{t_fall.min():.2f}, {t_fall.max():.2f}], "
                     f"onset-to-fall median {to_fall.median():.2f} s [{to_fall.min():.2f}, {to_fall.max():.2f}]")
        for name, value in (("fall fraction", fall_fraction), ("lift fraction of safe", lift)):
            if not 0.4 <= value <= 0.6:
                lines.append(f"  warning: {kind} {name} {value:.2f} is outside 40-60 %")
    return "\n".join(lines) + "\n"


def plot_report(trajectories: pd.DataFrame, path: Path) -> Path:
    """Histograms of t_fall and of the time from onset to fall, per fault type."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 3.5), layout="constrained")
    axes = fig.subplots(1, 2)
    for kind, group in trajectories.groupby("fault_type"):
        fell = group[group["fell"]]
        axes[0].hist(fell["t_fall"], bins=20, alpha=0.6, label=f"{kind} ({len(fell)}/{len(group)} fell)")
        axes[1].hist(fell["t_fall"] - fell["onset"], bins=20, alpha=0.6, label=kind)
    axes[0].set(xlabel="t_fall (s)", ylabel="trajectories", title="fall time")
    axes[1].set(xlabel="t_fall - onset (s)", title="onset to fall")
    axes[0].legend()
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=100)
    tmp.replace(path)
    return path
