"""The parallel back ends (falldet/parallel.py): real Dask LocalClusters on 127.0.0.1 against loky.

Data sets and a tiny experiment's results.json are identical whatever the back end; a
Dask worker killed mid-chunk leaves no half chunk that counts: the run completes (Dask
retries the chunk) or fails with a clear DatasetError, and the rerun completes with the
tables of an uninterrupted run.
"""

from __future__ import annotations

import json
import os
import signal
import threading
import time
from pathlib import Path

import dask
import distributed  # noqa: F401  (the test extra: a missing one fails, never skips)
import pandas as pd
import pytest

from falldet.checks import check_all
from falldet.data.faults import DatasetConfig
from falldet.data.generate import CHUNK_DELAY_ENV, generate_dataset
from falldet.data.store import read_dataset
from falldet.errors import ConfigError, DatasetError
from falldet.experiments.app import jobs
from falldet.parallel import Backend, ParallelConfig, parallel_backend
from falldet.sim.config import ScenarioConfig

#: 2 fault types x 4 trajectories, 4 chunks of 2.
SMALL = {"n_per_fault": 4, "chunk_size": 2, "t_final": 4.5}
DASK2 = ParallelConfig(backend=Backend.dask, n_jobs=2)


def small(root: Path) -> DatasetConfig:
    return DatasetConfig(**SMALL, root=str(root))


@pytest.fixture(scope="module")
def loky_reference(tmp_path_factory) -> tuple[str, pd.DataFrame, pd.DataFrame]:
    """The small data set from 2 loky workers: ``(key, trajectories, samples)``."""
    root = tmp_path_factory.mktemp("loky")
    with parallel_backend(ParallelConfig(backend=Backend.loky, n_jobs=2)):
        directory = generate_dataset(ScenarioConfig(), small(root), progress=False)
    return (directory.name, *read_dataset(directory))


def assert_same_tables(reference: tuple[str, pd.DataFrame, pd.DataFrame], directory: Path) -> None:
    key, trajectories, samples = reference
    assert directory.name == key  # the back end is not part of the cache key
    t2, s2 = read_dataset(directory)
    pd.testing.assert_frame_equal(trajectories, t2)
    pd.testing.assert_frame_equal(samples, s2)


def test_dask_local_cluster_and_scheduler_address_give_the_loky_tables(loky_reference, tmp_path) -> None:
    with parallel_backend(DASK2) as client:
        assert len(client.scheduler_info()["workers"]) == 2
        assert client.scheduler.address.startswith("tcp://127.0.0.1:")
        directory = generate_dataset(ScenarioConfig(), small(tmp_path / "local"), progress=False)
        # the same cluster reached through parallel.address, as a cluster job would
        address = client.scheduler.address
        with parallel_backend(ParallelConfig(backend=Backend.dask, address=address)) as remote:
            assert remote is not client and remote.scheduler.address == address
            remote_dir = generate_dataset(ScenarioConfig(), small(tmp_path / "remote"), progress=False)
    assert client.status == "closed"
    assert_same_tables(loky_reference, directory)
    assert_same_tables(loky_reference, remote_dir)
    assert not list(directory.glob("chunks/.*tmp*"))  # no temporary file left behind


@pytest.mark.slow  # minutes: a whole experiment per back end / launcher
def test_tiny_experiment_results_are_identical_under_both_back_ends(run_config, tmp_path) -> None:
    """results.json of +experiment=abrupt, value for value (the data set path aside: one root per back end)."""
    results = {}
    for backend in ("loky", "dask"):
        cfg = run_config("+experiment=abrupt", "dataset.n_per_fault=12", "dataset.chunk_size=3",
                         "dataset.t_final=6.0", "dataset.fault_types=[abrupt]", "fault_types=[abrupt]",
                         "eval.n_folds=2", "eval.tlt_step=0.3", f"dataset.root={tmp_path / backend}",
                         f"parallel.backend={backend}", "parallel.n_jobs=2")
        run_dir = tmp_path / f"run_{backend}"
        jobs.run_job(cfg, run_dir, "")
        results[backend] = json.loads((run_dir / "results.json").read_text())
    loky, dask_ = results["loky"], results["dask"]
    assert Path(loky.pop("dataset")).name == Path(dask_.pop("dataset")).name
    assert set(loky["detectors"]) == {"svm", "ward", "threshold", "capture_point", "edge_time", "cop_edge"}
    assert loky["detectors"]["svm"]["folds"][0]["n_fall"] > 0  # a real evaluation, not an empty table
    assert loky == dask_


def _kill_a_worker_mid_chunk(client, chunks: Path, killed: list[int], stop: threading.Event) -> None:
    """Once a chunk's samples are written but not its trajectories (a worker inside the test delay),
    SIGKILL a worker that is processing a task."""
    pids = client.run(os.getpid)
    while not stop.is_set():
        half = [p for p in chunks.glob("chunk_*.samples.parquet")
                if not p.with_name(p.name.replace(".samples.", ".trajectories.")).exists()]
        busy = [addr for addr, tasks in client.processing().items() if tasks]
        if half and busy:
            killed.append(pids[busy[0]])
            os.kill(pids[busy[0]], signal.SIGKILL)
            return
        time.sleep(0.05)


@pytest.mark.parametrize("allowed_failures", [3, 0], ids=["dask-retries", "no-retry"])
def test_killed_worker_leaves_no_half_chunk_and_the_rerun_equals_an_uninterrupted_run(
        loky_reference, tmp_path, monkeypatch, allowed_failures) -> None:
    monkeypatch.setenv(CHUNK_DELAY_ENV, "1.5")  # the workers inherit it: a 1.5 s window between the two files
    dataset = small(tmp_path)
    killed: list[int] = []
    stop = threading.Event()
    with dask.config.set({"distributed.scheduler.allowed-failures": allowed_failures}), \
            parallel_backend(DASK2) as client:
        chunks = tmp_path / loky_reference[0] / "chunks"
        killer = threading.Thread(target=_kill_a_worker_mid_chunk, args=(client, chunks, killed, stop), daemon=True)
        killer.start()
        try:
            if allowed_failures == 0:
                with pytest.raises(DatasetError, match="a Dask worker died .* run again to simulate only the missing"):
                    generate_dataset(ScenarioConfig(), dataset, progress=False)
                assert not (chunks.parent / "samples.parquet").exists()
                done = list(chunks.glob("*.trajectories.parquet"))
                assert len(done) < 4  # the killed chunk is not complete
            else:
                directory = generate_dataset(ScenarioConfig(), dataset, progress=False)
                assert_same_tables(loky_reference, directory)  # Dask ran the killed chunk again
        finally:
            stop.set()
            killer.join(timeout=10)
        assert killed, "no worker was killed: the test did not exercise a death mid-chunk"
        monkeypatch.delenv(CHUNK_DELAY_ENV)
    # the rerun (a new cluster) simulates the missing chunks only and equals the uninterrupted run
    with parallel_backend(DASK2):
        directory = generate_dataset(ScenarioConfig(), dataset, progress=False)
    assert_same_tables(loky_reference, directory)


def test_bad_parallel_settings_are_clear_errors(monkeypatch) -> None:
    with pytest.raises(ConfigError, match="parallel.address='tcp://127.0.0.1:8786' needs parallel.backend=dask"):
        check_all(ParallelConfig(address="tcp://127.0.0.1:8786"))
    with pytest.raises(ConfigError, match="parallel.n_jobs must be .* got -3"):
        check_all(ParallelConfig(n_jobs=-3))
    with pytest.raises(ConfigError, match="must be a Dask scheduler address such as tcp://host:8786, got '127"):
        check_all(ParallelConfig(backend=Backend.dask, address="127.0.0.1:8786"))
    monkeypatch.setattr("falldet.parallel.CONNECT_TIMEOUT_S", 2.0)
    start = time.perf_counter()
    with pytest.raises(ConfigError, match=r"parallel.address='tcp://127.0.0.1:9': no Dask scheduler answered "
                                          r"within 2 s"):
        with parallel_backend(ParallelConfig(backend=Backend.dask, address="tcp://127.0.0.1:9")):
            pass
    assert time.perf_counter() - start < 30  # a hang guard (15x the 2 s timeout), not a budget


def test_outside_a_back_end_fan_outs_run_in_process() -> None:
    """Library calls without parallel_backend stay sequential (joblib's default), inside one they fan out."""
    from joblib import Parallel, delayed

    assert set(Parallel()(delayed(os.getpid)() for _ in range(4))) == {os.getpid()}
    with parallel_backend(ParallelConfig(n_jobs=2)):
        pids = set(Parallel()(delayed(os.getpid)() for _ in range(8)))
    assert os.getpid() not in pids


def test_the_backend_is_a_typed_choice_and_the_old_keys_are_gone(compose_config) -> None:
    from hydra.errors import ConfigCompositionException
    from omegaconf import OmegaConf

    cfg = OmegaConf.to_object(compose_config("parallel.backend=dask", "parallel.n_jobs=3",
                                             "parallel.oversubscribe=true"))
    assert cfg.parallel == ParallelConfig(backend=Backend.dask, n_jobs=3, oversubscribe=True)
    for override, message in (("parallel.backend=spark", "Invalid value 'spark', expected one of [loky, dask]"),
                              ("dataset.n_jobs=2", "Key 'n_jobs' not in 'DatasetConfig'"),
                              ("eval.n_jobs=2", "Key 'n_jobs' not in 'EvalConfig'")):
        with pytest.raises(ConfigCompositionException) as info:
            compose_config(override)
        assert message in f"{info.value} {info.value.__cause__}"


def test_n_jobs_is_capped_at_the_cores_unless_oversubscribed(monkeypatch, capsys, tmp_path) -> None:
    """100 workers on a machine with fewer cores is one line naming the cap and the way round it."""
    from helpers.cli import run_main

    cores = max(os.cpu_count() or 1, 2)
    status, _, err = run_main(monkeypatch, capsys, tmp_path, "+experiment=dataset", f"parallel.n_jobs={cores + 98}")
    assert status == 2 and err.strip().count("\n") == 0
    assert f"parallel.n_jobs={cores + 98} is more than this machine's {cores} cores" in err
    assert "parallel.oversubscribe=true" in err
    ParallelConfig(n_jobs=cores + 98, oversubscribe=True)  # allowed when asked for
    ParallelConfig(backend=Backend.dask, address="tcp://127.0.0.1:8786", n_jobs=cores + 98)  # ignored: a cluster
    ParallelConfig(n_jobs=cores)
