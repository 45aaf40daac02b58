"""Where runs execute: a local process pool or a Dask cluster, behind one tiny interface.

Both executors call the same :func:`wetshear.execution.runner.execute_run` in a worker and
return futures with ``done()`` / ``result()``; the scheduling loop
(:mod:`wetshear.execution.schedule`) does not know which one it drives, so the resume,
lock and chaining rules are the same.

``local``
    A ``ProcessPoolExecutor`` with the ``spawn`` start method (forking a process that has
    started numba/OpenMP threads is unsafe). ``jobs`` concurrent runs, each with
    ``max(1, cores // jobs)`` numba threads, so runs x threads <= cores. Pool workers turn
    SIGINT/SIGTERM into a clean stop (checkpoint, then return). With ``jobs = 1`` the run
    executes in a thread of the parent process instead (same function, no start-up cost).

``dask``
    A ``dask.distributed.Client``: connected to ``scheduler`` (``tcp://host:port``), or to
    a cluster object built from the campaign's ``executor.cluster`` (``slurm`` via
    ``dask-jobqueue``, ``local`` for a ``LocalCluster``), or a ``LocalCluster`` by default.
    Each task runs one run; its numba threads are ``WETSHEAR_THREADS_PER_RUN`` from the
    worker's environment (default 1). Workers must see the campaign output folder under the
    same path (a shared file system). Stopping uses the stop file (Dask tasks run in worker
    threads, which cannot install signal handlers).

SLURM with ``dask-jobqueue`` (``pip install 'wetshear[slurm]'``)::

    # campaign.yaml
    executor:
      kind: dask
      cluster: slurm
      options:                    # keyword arguments of dask_jobqueue.SLURMCluster
        queue: normal
        account: myproject
        cores: 16                 # per SLURM job
        processes: 16             # 16 single-threaded workers = 16 runs at a time per job
        memory: 32GB
        walltime: "24:00:00"
        job_script_prologue: ["source /path/to/wetshear/.venv/bin/activate"]
        jobs: 3                   # wetshear option: number of SLURM jobs to start (scale)

    # or start the cluster yourself and connect to its scheduler:
    #   from dask_jobqueue import SLURMCluster
    #   cluster = SLURMCluster(cores=16, processes=1, memory="32GB", walltime="24:00:00",
    #                          job_script_prologue=["export WETSHEAR_THREADS_PER_RUN=16"])
    #   cluster.scale(jobs=3); print(cluster.scheduler_address)
    #   $ wetshear run campaign.yaml --executor dask --scheduler tcp://...:8786
    # (processes=1 with WETSHEAR_THREADS_PER_RUN=16 runs one 16-thread run per node)

A job killed at its walltime (or by ``scancel``) loses at most one checkpoint interval of
the run it was advancing: Dask gives that run to another worker, or to the job that
replaces the dead one (wetshear keeps ``jobs`` SLURM jobs alive, see :func:`_keep_jobs`), and
it resumes from its last checkpoint in the same ``wetshear run`` (a lock left by a dead job
on another node is taken over once stale, ``wetshear.execution.lock.STALE_SECONDS`` without
heartbeat). Tested on a one-node SLURM in ``tests/execution/test_slurm.py``.
"""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

from wetshear.campaign.spec import ExecutorSpec, RunSpec


def available_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - macOS
        return os.cpu_count() or 1


def _init_local_worker() -> None:
    from wetshear.execution.runner import install_signal_handlers

    install_signal_handlers()


def _local_task(output: str, run: RunSpec, threads: int, stop_file: str) -> dict[str, Any]:
    from wetshear.execution.runner import execute_run

    return execute_run(output, run, threads, stop_file=stop_file)


class LocalExecutor:
    """A spawn-context process pool of ``jobs`` workers, ``threads`` numba threads each."""

    kind = "local"

    def __init__(self, jobs: int, threads: int):
        self.jobs, self.threads = int(jobs), int(threads)
        self.capacity = self.jobs
        self._pool = self._new_pool()

    def _new_pool(self) -> ProcessPoolExecutor:
        # BLAS libraries read their thread count when they load, in the worker: give them
        # the run's share (unless the user set it), so that numpy's OpenBLAS does not run
        # `cores` threads in each of `jobs` workers (it threads large dot products and
        # products; an oversubscribed N = 4000 suspension step ran 2.3x slower)
        for var in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ.setdefault(var, str(self.threads))
        return ProcessPoolExecutor(max_workers=self.jobs,
                                   mp_context=multiprocessing.get_context("spawn"),
                                   initializer=_init_local_worker)

    def describe(self) -> str:
        return f"local executor: {self.jobs} concurrent run(s) x {self.threads} thread(s)"

    def submit(self, output: Path, run: RunSpec, stop_file: Path):
        args = (_local_task, str(output), run, self.threads, str(stop_file))
        try:
            return self._pool.submit(*args)
        except BrokenProcessPool:
            # a worker was killed (e.g. out of memory): its runs were reported as failed;
            # carry on with a fresh pool
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = self._new_pool()
            return self._pool.submit(*args)

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)


class InProcessExecutor:
    """``jobs = 1``: the run executes in a thread of the parent (no worker start-up cost;
    numba's thread count is per calling thread). SIGINT/SIGTERM reach the parent, whose stop
    file stops the run cleanly."""

    kind = "local"
    capacity = 1

    def __init__(self, threads: int):
        from concurrent.futures import ThreadPoolExecutor

        self.jobs, self.threads = 1, int(threads)
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="wetshear-run")

    def describe(self) -> str:
        return f"local executor: 1 run at a time x {self.threads} thread(s), in-process"

    def submit(self, output: Path, run: RunSpec, stop_file: Path):
        return self._pool.submit(_local_task, str(output), run, self.threads, str(stop_file))

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)


def _dask_task(output: str, run: RunSpec, stop_file: str) -> dict[str, Any]:
    from wetshear.execution.runner import execute_run

    threads = int(os.environ.get("WETSHEAR_THREADS_PER_RUN", "1"))
    return execute_run(output, run, threads, stop_file=stop_file)


class DaskExecutor:
    """Runs as tasks of a ``dask.distributed`` client (see the module docstring)."""

    kind = "dask"
    capacity = 10**9  # Dask queues tasks itself

    def __init__(self, scheduler: str | None = None, spec: ExecutorSpec | None = None,
                 client=None):
        from dask.distributed import Client

        self._owned = []
        if client is not None:
            self.client = client
        elif scheduler:
            self.client = Client(scheduler)
            self._owned = [self.client]
        else:
            cluster = _make_cluster(spec or ExecutorSpec(kind="dask"))
            self.client = Client(cluster)
            self._owned = [self.client, cluster]
        self._n = 0

    def describe(self) -> str:
        return f"dask executor: scheduler {self.client.scheduler.address}"

    def submit(self, output: Path, run: RunSpec, stop_file: Path):
        self._n += 1
        # pure=False and a unique key: a resubmitted run must execute again, not be cached
        return self.client.submit(_dask_task, str(output), run, str(stop_file), pure=False,
                                  key=f"wetshear-{run.run_id}-{os.getpid()}-{self._n}")

    def close(self) -> None:
        for obj in self._owned:
            obj.close()


def _make_cluster(spec: ExecutorSpec):
    options = dict(spec.options)
    if spec.cluster == "slurm":
        try:
            from dask_jobqueue import SLURMCluster
        except ImportError:
            from wetshear.errors import InputError

            raise InputError("the slurm cluster needs dask-jobqueue", key="executor.cluster",
                             value="slurm", hint="pip install 'wetshear[slurm]'") from None
        jobs = int(options.pop("jobs", 1))
        cluster = SLURMCluster(**options)
        cluster.scale(jobs=jobs)
        _keep_jobs(cluster, jobs)
        return cluster
    from dask.distributed import LocalCluster

    options.setdefault("threads_per_worker", 1)
    options.setdefault("processes", True)
    return LocalCluster(**options)


KEEP_JOBS_SECONDS = 10.0  # how often a SLURM cluster wetshear started re-checks its jobs


def _keep_jobs(cluster, jobs: int, every: float = KEEP_JOBS_SECONDS) -> None:
    """Replace the cluster's SLURM jobs that ended (walltime, ``scancel``, node failure).

    ``SLURMCluster.scale(jobs=N)`` starts N jobs once; one that ends is not replaced, so
    once all have ended the runs still queued in Dask have no worker and ``wetshear run``
    waits for ever. Calling ``scale`` again makes the cluster start a new job for every
    one that left (``SpecCluster._correct_state``, once the scheduler has dropped the dead
    worker, ``distributed.deploy.lost-worker-timeout``). Runs on the cluster's event loop;
    stopped when the cluster closes."""
    from tornado.ioloop import PeriodicCallback

    def check() -> None:
        if cluster.status.name in ("closing", "closed"):
            callback.stop()
        else:
            cluster.scale(jobs=jobs)

    callback = PeriodicCallback(check, every * 1000.0)
    cluster.loop.add_callback(callback.start)


def make_executor(kind: str, *, jobs: int | None, n_runs: int, scheduler: str | None,
                  spec: ExecutorSpec, client=None):
    """The executor for ``kind`` (``local`` or ``dask``). Local: ``jobs`` defaults to
    ``min(n_runs, cores)`` and threads per run to ``max(1, cores // jobs)``."""
    if kind == "dask":
        return DaskExecutor(scheduler=scheduler or spec.scheduler, spec=spec, client=client)
    cores = available_cores()
    jobs = max(1, int(jobs or spec.jobs or min(max(n_runs, 1), cores)))
    if jobs == 1:
        return InProcessExecutor(threads=cores)
    return LocalExecutor(jobs=jobs, threads=max(1, cores // jobs))
