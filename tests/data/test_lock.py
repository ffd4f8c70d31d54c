"""The shared-filesystem lock (falldet/data/lock.py) with real processes: one data set simulated once,
a live holder's heartbeat keeps waiters off, a stale lock (dead pid, or a frozen heartbeat) is taken over."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import textwrap
from pathlib import Path

import pandas as pd
import pytest

from falldet.data.generate import CHUNK_DELAY_ENV
from falldet.data.lock import SharedFileLock
from falldet.errors import DatasetError

GENERATE = textwrap.dedent("""
    import logging, sys
    from falldet.data.faults import DatasetConfig
    from falldet.data.generate import generate_dataset
    from falldet.sim.config import ScenarioConfig
    logging.basicConfig(level=logging.INFO, stream=sys.stdout, format="%(name)s %(message)s")
    d = generate_dataset(ScenarioConfig(), DatasetConfig(n_per_fault=2, chunk_size=2, t_final=4.5,
                         fault_types=["abrupt"], root=sys.argv[1]), progress=False)
    print("DIR", d)
""")

#: Holds the lock ``argv[2]`` s, then writes ``<lock>.done`` just before it releases: a waiter that finds the
#: marker on acquiring waited for the release (no clock compared).
HOLD = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    from falldet.data.lock import SharedFileLock
    with SharedFileLock(sys.argv[1], heartbeat_s=0.1, stale_s=1.5, poll_s=0.05):
        print("HELD", flush=True)
        time.sleep(float(sys.argv[2]))
        Path(sys.argv[1] + ".done").touch()
""")


def test_two_processes_asking_for_the_same_data_set_simulate_it_once(tmp_path) -> None:
    env = {**os.environ, CHUNK_DELAY_ENV: "2.0"}  # generation takes > 2 s, so the second process has to wait
    procs = [subprocess.Popen([sys.executable, "-c", GENERATE, str(tmp_path)], stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True, env=env) for _ in range(2)]
    outputs = [p.communicate(timeout=240)[0] for p in procs]
    assert [p.returncode for p in procs] == [0, 0], outputs
    simulated = [out.count("simulating 1 of 1 chunks") for out in outputs]
    assert sorted(simulated) == [0, 1], outputs  # one simulated, the other waited and found it cached
    dirs = {line.split()[1] for out in outputs for line in out.splitlines() if line.startswith("DIR ")}
    assert len(dirs) == 1
    [directory] = dirs
    assert len(pd.read_parquet(Path(directory) / "trajectories.parquet")) == 2
    assert not list(tmp_path.glob(".*.lock*"))  # released, no private link files left


def test_a_live_holder_keeps_the_lock_past_stale_s_thanks_to_its_heartbeat(tmp_path) -> None:
    lock = tmp_path / "x.lock"
    holder = subprocess.Popen([sys.executable, "-c", HOLD, str(lock), "3.0"], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().startswith("HELD")
        # the holder beats every 0.1 s: 15 beats per stale_s, a margin no loaded machine eats
        with SharedFileLock(lock, heartbeat_s=0.1, stale_s=1.5, poll_s=0.05, timeout_s=60):
            released_first = Path(f"{lock}.done").exists()
        holder.communicate(timeout=60)
    finally:
        holder.kill()
    assert released_first  # waited for the release (3 s held) although stale_s is 1.5 s
    assert holder.returncode == 0


def test_a_dead_holders_lock_is_taken_over_at_once(tmp_path) -> None:
    lock = tmp_path / "x.lock"
    holder = subprocess.Popen([sys.executable, "-c", HOLD, str(lock), "60"], stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline().startswith("HELD")
    holder.kill()  # SIGKILL: no release, the lock file stays with a dead pid
    holder.wait(timeout=10)
    assert json.loads(lock.read_text())["pid"] == holder.pid
    # timeout_s far below stale_s: acquiring at all proves the dead pid was seen, not a frozen heartbeat
    with SharedFileLock(lock, stale_s=600.0, heartbeat_s=1.0, poll_s=0.05, timeout_s=60):
        assert json.loads(lock.read_text())["pid"] == os.getpid()
    assert not lock.exists()


def test_a_frozen_heartbeat_from_another_host_is_taken_over_after_stale_s(tmp_path) -> None:
    lock = tmp_path / "x.lock"
    lock.write_text(json.dumps({"host": "node-that-crashed", "pid": 1, "token": "t", "acquired": 0.0,
                                "heartbeat": 0.0, "beats": 7}))
    with pytest.raises(DatasetError, match="timed out after 1 s waiting for the lock .*node-that-crashed"):
        with SharedFileLock(lock, stale_s=5.0, heartbeat_s=1.0, poll_s=0.05, timeout_s=1.0):
            pass
    # not taken before stale_s (above: a waiter with a longer stale_s gave up); taken once it is stale
    with SharedFileLock(lock, stale_s=1.5, heartbeat_s=0.5, poll_s=0.05, timeout_s=20):
        assert json.loads(lock.read_text())["host"] == socket.gethostname()


def test_bad_lock_settings_are_refused(tmp_path) -> None:
    with pytest.raises(ValueError, match="need 0 < heartbeat_s < stale_s"):
        SharedFileLock(tmp_path / "x.lock", heartbeat_s=5.0, stale_s=1.0)


def test_an_empty_lock_file_is_not_broken_before_stale_s(tmp_path) -> None:
    """An empty file may be a lock being written (the O_EXCL fallback): it counts as held until it is stale."""
    lock = tmp_path / "x.lock"
    lock.write_text("")
    with pytest.raises(DatasetError, match="timed out after 1 s waiting for the lock"):  # held while fresh
        with SharedFileLock(lock, stale_s=5.0, heartbeat_s=1.0, poll_s=0.05, timeout_s=1.0):
            pass
    with SharedFileLock(lock, stale_s=1.0, heartbeat_s=0.5, poll_s=0.05, timeout_s=20):  # broken once stale
        assert json.loads(lock.read_text())["host"] == socket.gethostname()
