"""The one executor of parallel flights: campaigns, the main job, the crosswind job, the reproduction benchmark.

Entry point: :class:`FlightExecutor` (a local ``distributed`` cluster of single-threaded worker processes by
default, an existing Dask cluster by its address, or a given client; :meth:`FlightExecutor.run` submits jobs and
hands every outcome to a callback as it arrives). Dask is imported when an executor starts, not with this module.
"""

from __future__ import annotations


import os
import signal
import threading
from typing import Callable, Sequence




__all__ = ['FlightExecutor']


# -- the executor -------------------------------------------------------------------------------------------

class FlightExecutor:
    """The one executor of parallel flights (campaigns, the main job, the reproduction benchmark).

    ``FlightExecutor(workers=None, scheduler=None, client=None)``: a ``distributed.LocalCluster`` of
    ``workers`` single-threaded worker processes (default: one per core), or the Dask cluster at ``scheduler``
    (``tcp://host:8786``), or a given ``client``. Use as a context manager; :meth:`run` submits jobs and hands
    every outcome to a callback as it arrives.
    """

    def __init__(self, workers: int | None = None, scheduler: str | None = None, client=None):
        if workers is not None and workers < 1:
            raise ValueError(f"workers: expected an integer >= 1, got {workers}")
        self.workers, self.scheduler, self.client = workers, scheduler, client
        self._own = client is None
        self._cluster = None

    def __enter__(self) -> "FlightExecutor":
        if self.client is None:
            from dask.distributed import Client
            if self.scheduler:
                self.client = Client(self.scheduler)
            else:
                # the worker processes inherit an ignored SIGINT: Ctrl-C reaches this process, which cancels the
                # samples and closes the cluster, instead of a traceback from every worker
                ignore = threading.current_thread() is threading.main_thread()
                previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if ignore else None
                try:
                    self._cluster = self._local_cluster()
                finally:
                    if ignore:
                        signal.signal(signal.SIGINT, previous)
                self.client = Client(self._cluster)
        return self

    def _local_cluster(self):
        import dask
        from dask.distributed import LocalCluster
        with dask.config.set({"distributed.scheduler.allowed-failures": 1,
                              "distributed.worker.daemon": False, "logging.distributed": "error"}):
            return LocalCluster(n_workers=self.workers or os.cpu_count() or 1, threads_per_worker=1,
                                processes=True, dashboard_address=None,
                                # no dashboard; its HTTP server (health, metrics) on a free port,
                                # not the default 8787 (a warning when another cluster holds it)
                                scheduler_kwargs={"dashboard_address": "127.0.0.1:0"})

    def __exit__(self, *exc):
        if self._own:
            if self.client is not None:
                self.client.close()
            if self._cluster is not None:
                self._cluster.close()
            self.client = self._cluster = None
        return False

    @property
    def n_workers(self) -> int:
        return len(self.client.scheduler_info()["workers"]) if self.client is not None else 0

    def run(self, function: Callable, jobs: Sequence, on_done: Callable, keys: Sequence[str] | None = None) -> None:
        """Run ``function(job)`` for every job on the cluster; ``on_done(job, result, error)`` receives each
        outcome in completion order (``error``: the exception of a job that failed twice, else None). On Ctrl-C
        the remaining jobs are cancelled and KeyboardInterrupt propagates."""
        from dask.distributed import as_completed
        futures = {}
        for k, job in enumerate(jobs):
            key = f"{keys[k]}-{os.urandom(4).hex()}" if keys is not None else None
            fut = self.client.submit(function, job, pure=False, retries=1, key=key)
            futures[fut] = job
        try:
            for fut in as_completed(list(futures)):
                job = futures[fut]
                try:
                    result, error = fut.result(), None
                except Exception as exc:            # the job raised twice, or its worker died twice
                    result, error = None, exc
                on_done(job, result, error)
        except KeyboardInterrupt:
            self.client.cancel(list(futures))
            raise
