"""One parallel setting for everything that fans out: ``parallel.backend``, ``parallel.address``, ``parallel.n_jobs``
(at most the machine's cores unless ``parallel.oversubscribe=true``).

Every fan-out in falldet (data set chunks, calibration bisections, folds, the TLT and
feature-selection jobs) goes through :func:`run_jobs`, which runs joblib ``delayed``
jobs on whatever :func:`parallel_backend` made active. A job enters it once:

- ``loky`` (default): ``parallel.n_jobs`` local worker processes (joblib's loky pool);
- ``dask``: a ``distributed.Client`` (futures, and joblib's Dask back end), connected to the
  scheduler at ``parallel.address`` (``tcp://host:port``; the workers must have falldet
  installed and see the data set root on a shared filesystem) or, when the address is
  empty, to a ``distributed.LocalCluster`` on 127.0.0.1 with ``parallel.n_jobs`` worker
  processes of one thread each, closed again on exit.

Under Dask, :func:`run_jobs` submits Dask futures itself
rather than going through joblib's Dask back end: that back end hangs for ever when a
worker dies and Dask gives up on a task (joblib 1.6), where a future raises
``KilledWorker``, which callers turn into a clear error. Inside the back end, joblib's
own default is also set (loky with ``n_jobs``, or Dask), for any library ``Parallel()``.
Outside any :func:`parallel_backend`, jobs run sequentially in-process, so the library
functions stay usable on their own. Results do not depend on the back end: every job is
seeded from its own arguments.

This module is a shared base like ``model``, ``schema`` and ``errors``: any layer may
import it. It imports only the standard library at import time; joblib and Dask are
imported when a back end is entered, so ``falldet.run`` starts without them and the
main install does not need Dask.
"""

from __future__ import annotations

import logging
import os
import threading
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

from falldet.checks import Checked, check_all
from falldet.errors import ConfigError

log = logging.getLogger(__name__)

#: Seconds to wait for a Dask scheduler at ``parallel.address`` (and for its first worker).
CONNECT_TIMEOUT_S = 30.0
_state = threading.local()  # the Dask client of the innermost parallel_backend in this thread (as joblib's own)


class Backend(StrEnum):
    """``parallel.backend``: where the fan-outs run."""

    loky = "loky"  # local processes (joblib's default pool)
    dask = "dask"  # a Dask cluster (parallel.address) or a local one


@dataclass
class ParallelConfig(Checked):
    """``parallel.*``: the back end and its number of workers (never part of a data set's cache key)."""

    backend: Backend = Backend.loky
    #: Dask scheduler ``tcp://host:port``; "" starts a LocalCluster on 127.0.0.1 (dask only).
    address: str = ""
    #: loky: worker processes (-1: all cores); dask: LocalCluster workers (ignored with an address).
    n_jobs: int = 2
    #: Allow ``n_jobs`` above the machine's cores (:func:`max_local_workers`); off, more is an error.
    oversubscribe: bool = False

    def check(self) -> None:
        """Clear errors for settings that cannot work (OmegaConf already checks the backend choice)."""
        backend = Backend(self.backend)
        if self.n_jobs == 0 or self.n_jobs < -1:
            raise ConfigError(f"parallel.n_jobs must be a number of workers (>= 1) or -1 for all cores, got "
                              f"{self.n_jobs}")
        cap = max_local_workers()
        if self.n_jobs > cap and not self.oversubscribe and not self.address:
            raise ConfigError(f"parallel.n_jobs={self.n_jobs} is more than this machine's {cap} cores: set "
                              f"parallel.n_jobs <= {cap} (-1: all cores), or parallel.oversubscribe=true to start "
                              f"{self.n_jobs} workers anyway")
        if self.address and backend is not Backend.dask:
            raise ConfigError(f"parallel.address={self.address!r} needs parallel.backend=dask, got {backend.value}")
        if self.address and not self.address.startswith(("tcp://", "tls://", "inproc://", "ucx://")):
            raise ConfigError(f"parallel.address must be a Dask scheduler address such as tcp://host:8786, "
                              f"got {self.address!r}")


def max_local_workers() -> int:
    """The most local workers ``parallel.n_jobs`` may ask for without ``parallel.oversubscribe``: the machine's
    cores (``os.cpu_count()``), at least 2 so that the default runs anywhere."""
    return max(os.cpu_count() or 1, 2)


def _n_workers(n_jobs: int) -> int:
    return (os.cpu_count() or 1) if n_jobs == -1 else n_jobs


@contextmanager
def dask_client(cfg: ParallelConfig) -> Iterator[object]:
    """A ``distributed.Client`` on ``cfg.address``, or on a LocalCluster it starts and closes (127.0.0.1)."""
    try:
        import distributed  # noqa: F401
    except ImportError as exc:
        raise ConfigError("parallel.backend=dask needs Dask: pip install 'falldet[dask]' "
                          f"(dask and distributed), got ImportError: {exc}") from exc
    quiet = logging.getLogger("distributed")  # its INFO lines (every worker start and stop) would drown the job's
    level = quiet.level
    quiet.setLevel(max(level, logging.WARNING))
    try:
        with _connect(cfg) as client:
            yield client
    finally:
        quiet.setLevel(level)


@contextmanager
def _connect(cfg: ParallelConfig) -> Iterator[object]:
    from distributed import Client, LocalCluster

    if cfg.address:
        try:
            client = Client(cfg.address, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise ConfigError(f"parallel.address={cfg.address!r}: no Dask scheduler answered within "
                              f"{CONNECT_TIMEOUT_S:.0f} s ({exc})") from exc
        try:
            log.info("Dask scheduler %s: %d workers", cfg.address, len(client.scheduler_info()["workers"]))
            yield client
        finally:
            client.close()
        return
    cluster = LocalCluster(n_workers=_n_workers(cfg.n_jobs), threads_per_worker=1, processes=True,
                           host="127.0.0.1", dashboard_address=None, silence_logs=logging.WARNING)
    try:
        client = Client(cluster, set_as_default=False)
        try:
            log.info("Dask LocalCluster %s: %d workers", cluster.scheduler_address, len(cluster.workers))
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


@contextmanager
def parallel_backend(cfg: ParallelConfig | None = None) -> Iterator[object | None]:
    """Make ``cfg``'s back end the one every ``joblib.Parallel()`` inside uses; yields the Dask client or None."""
    cfg = cfg if cfg is not None else ParallelConfig()
    check_all(cfg)
    import joblib

    if Backend(cfg.backend) is Backend.loky:
        with joblib.parallel_config(backend="loky", n_jobs=cfg.n_jobs):
            yield None
        return
    outer = getattr(_state, "client", None)
    with dask_client(cfg) as client, joblib.parallel_config(backend="dask", client=client,
                                                            wait_for_workers_timeout=CONNECT_TIMEOUT_S):
        _state.client = client
        try:
            yield client
        finally:
            _state.client = outer


def active_client() -> Any | None:
    """The Dask client of the innermost :func:`parallel_backend` of this thread, None under loky or outside."""
    return getattr(_state, "client", None)


Job = tuple[Callable[..., Any], tuple[Any, ...], dict[str, Any]]  # what joblib.delayed(f)(*args, **kwargs) makes


def run_jobs(jobs: Iterable[Job], *, ordered: bool = True) -> Iterator[Any]:
    """The jobs' results on the active back end: in the jobs' order, or (``ordered=False``) as they finish.

    loky (or none active): ``joblib.Parallel`` with the active ``n_jobs`` (sequential
    outside a back end). Dask: one future per job, its arguments inside the task (so a
    retry on another worker has them); a job whose workers all died
    raises ``distributed.KilledWorker`` (see :func:`is_dask_error`); pending futures are
    cancelled if the caller stops early or fails.
    """
    client = active_client()
    if client is None:
        from joblib import Parallel

        yield from Parallel(return_as="generator" if ordered else "generator_unordered")(jobs)
        return
    from distributed import as_completed

    # Arguments travel inside each task (not scattered): a scattered object lives on one worker and is lost
    # with it, so a retried task would find its data "already forgotten".
    futures = [client.submit(func, *args, pure=False, **kwargs) for func, args, kwargs in jobs]
    try:
        for future in futures if ordered else as_completed(futures, loop=client.loop):
            yield future.result()
    finally:
        client.cancel(futures)


def is_dask_error(exc: BaseException) -> bool:
    """Whether ``exc`` is Dask's report of a worker that died running a task (``KilledWorker``)."""
    return type(exc).__name__ == "KilledWorker" and type(exc).__module__.startswith("distributed")


__all__ = ["Backend", "ParallelConfig", "active_client", "dask_client", "is_dask_error", "max_local_workers",
           "parallel_backend", "run_jobs"]
