"""Data sets: seeded sampling, determinism across workers, atomic chunks, resume after SIGKILL."""

from __future__ import annotations

import shutil
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from falldet.data.faults import DatasetConfig, sample_faults
from falldet.data.generate import dataset_key, generate_dataset
from falldet.data.store import read_dataset, read_table
from falldet.errors import DatasetError
from falldet.parallel import ParallelConfig, parallel_backend
from falldet.sim.config import ScenarioConfig

SMALL = {"n_per_fault": 3, "chunk_size": 2, "t_final": 4.5}


def small(root: Path, **kw) -> DatasetConfig:
    return DatasetConfig(**{**SMALL, "root": str(root), **kw})


def test_sampling_is_seeded_and_in_range() -> None:
    cfg = DatasetConfig(n_per_fault=200)
    draws = sample_faults(cfg)
    assert draws == sample_faults(cfg)
    assert draws != sample_faults(replace(cfg, seed=1))
    for kind in ("abrupt", "incipient"):
        ranges = getattr(cfg, kind)
        d = [x for x in draws if x.fault_type == kind]
        mags, onsets = np.array([x.magnitude for x in d]), np.array([x.onset for x in d])
        assert len(d) == 200 and all(x.duration == ranges.duration for x in d)
        assert ranges.magnitude[0] <= mags.min() and mags.max() <= ranges.magnitude[1]
        assert ranges.onset[0] <= onsets.min() and onsets.max() <= ranges.onset[1]
        assert mags.std() > 0.2 * (ranges.magnitude[1] - ranges.magnitude[0])  # spread, not constant
    prepush = np.array([x.prepush_magnitude for x in draws])
    assert prepush.min() >= 0 and prepush.max() <= cfg.prepush_magnitude[1]
    both = sample_faults(replace(cfg, direction="both"))
    assert {np.sign(x.magnitude) for x in both} == {-1.0, 1.0}


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> tuple[pd.DataFrame, pd.DataFrame, Path]:
    root = tmp_path_factory.mktemp("ref")
    directory = generate_dataset(ScenarioConfig(), small(root), progress=False)
    trajectories, samples = read_dataset(directory)
    return trajectories, samples, directory


def test_same_seed_same_data_whatever_the_number_of_workers(reference, tmp_path) -> None:
    trajectories, samples, directory = reference
    with parallel_backend(ParallelConfig(n_jobs=2)):  # the reference ran sequentially
        other = generate_dataset(ScenarioConfig(), small(tmp_path), progress=False)
    assert other.name == directory.name  # the number of workers is not part of the cache key
    t2, s2 = read_dataset(other)
    pd.testing.assert_frame_equal(trajectories, t2)
    pd.testing.assert_frame_equal(samples, s2)
    assert len(trajectories) == 6 and set(trajectories.fault_type) == {"abrupt", "incipient"}
    assert trajectories.fault_type.map(type).eq(str).all()  # plain strings, not the FaultType enum
    assert samples.groupby("trajectory_id")["t"].min().eq(0).all()


def file_stamps(directory: Path) -> dict[str, tuple[int, int, int]]:
    """Every file under ``directory`` with its inode, size and mtime: an atomic rewrite changes the inode."""
    return {str(p.relative_to(directory)): (p.stat().st_ino, p.stat().st_size, p.stat().st_mtime_ns)
            for p in sorted(directory.rglob("*")) if p.is_file()}


def test_second_run_reuses_the_cache(reference) -> None:
    """A cache hit simulates nothing and writes nothing: no chunk or table is created, rewritten or touched."""
    _, _, directory = reference
    before = file_stamps(directory)
    assert "samples.parquet" in before and "chunks/chunk_00000.samples.parquet" in before
    again = generate_dataset(ScenarioConfig(), small(directory.parent), progress=False)
    assert again == directory
    assert file_stamps(directory) == before


def test_cache_key_follows_what_determines_the_data(reference, tmp_path) -> None:
    _, _, directory = reference
    scenario = ScenarioConfig()
    scenario.controller.kp = [900.0, 600.0, 400.0]
    base = dataset_key(ScenarioConfig(), small(tmp_path))
    assert base == directory.name
    assert dataset_key(scenario, small(tmp_path)) != base
    assert dataset_key(ScenarioConfig(), small(tmp_path, seed=7)) != base


def test_corrupted_chunk_is_named_and_regenerated(reference, tmp_path, caplog) -> None:
    trajectories, samples, directory = reference
    copy = tmp_path / directory.name
    shutil.copytree(directory, copy)
    chunk = copy / "chunks" / "chunk_00001.samples.parquet"
    chunk.write_bytes(chunk.read_bytes()[:200])  # truncated
    with pytest.raises(DatasetError, match="chunk_00001.samples.parquet"):
        read_table(chunk, ("t",))
    for final in ("trajectories.parquet", "samples.parquet"):
        (copy / final).unlink()
    with caplog.at_level("WARNING"):
        again = generate_dataset(ScenarioConfig(), small(tmp_path), progress=False)
    assert "chunk 1 is unusable" in caplog.text and "chunk_00001.samples.parquet" in caplog.text
    t2, s2 = read_dataset(again)
    pd.testing.assert_frame_equal(trajectories, t2)
    pd.testing.assert_frame_equal(samples, s2)


def test_truncated_dataset_file_is_a_clear_error(reference, tmp_path) -> None:
    _, _, directory = reference
    copy = tmp_path / "broken"
    shutil.copytree(directory, copy)
    path = copy / "samples.parquet"
    path.write_bytes(path.read_bytes()[:-100])
    with pytest.raises(DatasetError, match="corrupted or truncated Parquet file .*samples.parquet"):
        read_dataset(copy)


def test_resume_after_sigkill_equals_uninterrupted_run(reference, tmp_path) -> None:
    trajectories, samples, _ = reference
    args = [sys.executable, "-m", "falldet.run", "+experiment=dataset", f"dataset.root={tmp_path}",
            "parallel.n_jobs=1", *(f"dataset.{k}={v}" for k, v in SMALL.items())]
    proc = subprocess.Popen(args, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and not list(tmp_path.glob("*/chunks/chunk_00000.trajectories.parquet")):
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)  # halfway: at least one chunk written, not all
    proc.wait()
    [directory] = [p for p in tmp_path.iterdir() if (p / "chunks").is_dir()]
    done = sorted(p.name for p in (directory / "chunks").glob("*.trajectories.parquet"))
    assert 1 <= len(done) < 3, done
    assert not (directory / "trajectories.parquet").exists()
    result = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert f"dataset: {directory.resolve()}" in result.stdout
    t2, s2 = read_dataset(directory)
    pd.testing.assert_frame_equal(trajectories, t2)
    pd.testing.assert_frame_equal(samples, s2)
