"""A data set's limits and repairs: a read-only cache, a broken merged table, absurd counts, late onsets."""

from __future__ import annotations

import errno
import logging
import re
import shutil
from pathlib import Path

import pandas as pd
import pytest
from helpers.cli import run_main

import falldet.data.lock as lock_module
from falldet.data.faults import DatasetConfig
from falldet.data.generate import generate_dataset
from falldet.data.store import read_dataset
from falldet.errors import DatasetError
from falldet.sim.config import ScenarioConfig

SMALL = {"n_per_fault": 2, "chunk_size": 2, "t_final": 4.5}


def small(root: Path, **kw) -> DatasetConfig:
    return DatasetConfig(**{**SMALL, "root": str(root), **kw})


@pytest.fixture(scope="module")
def complete(tmp_path_factory) -> Path:
    """A complete tiny data set (2 + 2 trajectories)."""
    return generate_dataset(ScenarioConfig(), small(tmp_path_factory.mktemp("complete")), progress=False)


def read_only(monkeypatch) -> None:
    """Make creating a lock file fail as on a read-only filesystem.

    The tests run as root, which ignores permission bits (``chmod -R a-w`` would change nothing), so the
    lock's file creation is made to raise ``OSError(EROFS)``, what a read-only mount raises.
    """
    def refuse(path: Path, text: str) -> bool:
        raise OSError(errno.EROFS, "Read-only file system", str(path))

    monkeypatch.setattr(lock_module, "_create_exclusive", refuse)


def test_a_complete_data_set_on_a_read_only_root_is_read_without_the_lock(complete, monkeypatch) -> None:
    read_only(monkeypatch)
    again = generate_dataset(ScenarioConfig(), small(complete.parent), progress=False)
    assert again == complete
    read_dataset(again)


def test_a_missing_data_set_on_a_read_only_root_is_one_line(monkeypatch, capsys, tmp_path) -> None:
    read_only(monkeypatch)
    status, _, err = run_main(monkeypatch, capsys, tmp_path, "+experiment=dataset", f"dataset.root={tmp_path}",
                              *(f"dataset.{k}={v}" for k, v in SMALL.items()))
    assert status == 2
    assert err.strip().count("\n") == 0 and "is not writable" in err and f"dataset.root={tmp_path}" in err


@pytest.mark.parametrize("name", ["samples.parquet", "trajectories.parquet"])
def test_a_truncated_merged_table_is_rebuilt_from_the_chunks(complete, tmp_path, caplog, name) -> None:
    trajectories, samples = read_dataset(complete)
    copy = tmp_path / complete.name
    shutil.copytree(complete, copy)
    path = copy / name
    path.write_bytes(path.read_bytes()[:-100])
    with caplog.at_level("WARNING"):
        again = generate_dataset(ScenarioConfig(), small(tmp_path), progress=False)
    assert again == copy
    assert "rebuilt from the chunks" in caplog.text and name in caplog.text
    assert "simulating" not in caplog.text  # the chunks were intact: nothing simulated again
    t2, s2 = read_dataset(again)
    pd.testing.assert_frame_equal(trajectories, t2)
    pd.testing.assert_frame_equal(samples, s2)


def test_an_absurd_count_is_refused_before_anything_is_created(monkeypatch, capsys, tmp_path) -> None:
    root = tmp_path / "cache"
    status, _, err = run_main(monkeypatch, capsys, tmp_path, "+experiment=dataset", f"dataset.root={root}",
                              "dataset.n_per_fault=1000000000000")
    assert status == 2 and err.strip().count("\n") == 0
    assert "dataset.n_per_fault must be <= 10000000" in err and "got 1000000000000" in err
    assert not root.exists()


def test_a_data_set_larger_than_the_free_space_is_refused(monkeypatch, tmp_path) -> None:
    import falldet.data.generate as generate

    monkeypatch.setattr(generate.shutil, "disk_usage", lambda path: shutil._ntuple_diskusage(10**9, 10**9, 10**6))
    with pytest.raises(DatasetError, match=r"needs about .* GB and dataset.root=.* has 0.001 GB free"):
        generate_dataset(ScenarioConfig(), small(tmp_path / "cache", n_per_fault=1000), progress=False)
    assert not (tmp_path / "cache").exists()


@pytest.mark.parametrize(("kw", "line"), [
    ({"t_final": 3.0}, r"dataset.abrupt.onset reaches 3.5 s, at or after dataset.t_final=3.0 s"),
    ({"fault_types": ["incipient"], "t_final": 3.5}, r"dataset.incipient.onset reaches 3.5 s"),
])
def test_an_onset_after_the_horizon_is_a_warning(tmp_path, kw, line, caplog) -> None:
    """A data set whose pushes can come after its horizon is made (short horizons are a quick test set), with a
    warning naming the range; a single simulation's push after sim.t_final is an error (below)."""
    with caplog.at_level(logging.WARNING, logger="falldet.data.generate"):
        generate_dataset(ScenarioConfig(), small(tmp_path, **kw), progress=False)
    assert any(re.search(line, r.getMessage()) and "never happen" in r.getMessage() for r in caplog.records)


def test_a_single_push_after_sim_t_final_is_one_line(monkeypatch, capsys, tmp_path) -> None:
    status, _, err = run_main(monkeypatch, capsys, tmp_path, "+experiment=simulate", "fault.onset=5.0",
                              "sim.t_final=4.0")
    assert status == 2 and err.strip().count("\n") == 0
    assert "fault.onset=5.0 s is at or after sim.t_final=4.0 s" in err


def test_unknown_trajectory_ids_are_plain_numbers_in_the_message(complete, tmp_path) -> None:
    """numpy scalars are not shown as ``np.int64(7)`` (their repr inside a list)."""
    copy = tmp_path / "copy"
    shutil.copytree(complete, copy)
    samples = pd.read_parquet(copy / "samples.parquet")
    samples["trajectory_id"] = samples["trajectory_id"] + 7
    samples.to_parquet(copy / "samples.parquet", index=False)
    with pytest.raises(DatasetError) as info:
        read_dataset(copy)
    assert "np." not in str(info.value) and "trajectory ids not in trajectories.parquet: [7, 8" in str(info.value)
