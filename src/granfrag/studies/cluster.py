"""Where a study runs: a local Dask cluster of worker processes, or a running scheduler's workers.

Locally, each worker is a separate process (a nanny restarts it when it dies) running one task at
a time, and each run uses ``threads`` numba threads, so that workers x threads <= the cores this
process may use (:func:`plan_local`): on 2 cores, two 1-thread runs side by side, or one 2-thread
run.  Each run sets its numba thread count with ``numba.set_num_threads``
(:func:`granfrag.studies.runner.set_threads`; its scenario's ``run.threads`` says the same).
``NUMBA_NUM_THREADS`` is left alone: numba refuses a new value in a process that has started its
threads, and a nanny's environment settings also reach the process that started it.

A worker that dies while running a task is retried once: the local scheduler gets
``distributed.scheduler.allowed-failures = 1`` (the task is rescheduled after the first death and
fails with ``KilledWorker`` after the second).  Dask's ``retries=`` on submit does not apply to a
dead worker, only to a task that raises, and the study's task never raises for a run's outcome.
A remote scheduler keeps its own setting (start it with
``DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES=1`` for the same rule).

With ``--scheduler ADDRESS`` the workers are whatever was started against it; start them one
task per core (``dask worker ADDRESS --nworkers <cores> --nthreads 1``) and runs of 1 thread (the
default there), and put the study's output folder on a file system they all share.
"""
from __future__ import annotations

import os
from dataclasses import dataclass


def usable_cores() -> int:
    """Cores this process may run on (its affinity mask, else the CPU count)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


@dataclass(frozen=True)
class Plan:
    """How the runs are spread: ``workers`` processes x ``threads`` numba threads each."""

    workers: int
    threads: int
    cores: int
    address: str | None = None

    @property
    def oversubscribed(self) -> bool:
        return self.address is None and self.workers * self.threads > self.cores

    def describe(self) -> str:
        if self.address is not None:
            return (f"Dask scheduler {self.address}: {self.workers} task slots on its workers, "
                    f"{self.threads} numba thread{'s' if self.threads != 1 else ''} per run")
        text = (f"local Dask cluster: {self.workers} worker process{'es' if self.workers != 1 else ''}"
                f" x {self.threads} numba thread{'s' if self.threads != 1 else ''} = "
                f"{self.workers * self.threads} of {self.cores} cores")
        if self.oversubscribed:
            text += " (oversubscribed: runs will slow each other)"
        return text


def plan_local(runs: int, workers: int | None = None, threads: int | None = None,
               cores: int | None = None) -> Plan:
    """Workers and threads per worker for ``runs`` runs on ``cores`` cores.

    Neither given: one 1-thread worker per core (at most one per run), the cores left over shared
    out as threads.  One given: the other fills the cores.  Both given: taken as they are."""
    cores = cores or usable_cores()
    runs = max(1, runs)
    if workers is None and threads is None:
        workers = min(cores, runs)
        threads = max(1, cores // workers)
    elif workers is None:
        workers = max(1, min(runs, cores // threads))
    elif threads is None:
        threads = max(1, cores // workers)
    return Plan(int(workers), int(threads), cores)


def local_client(plan: Plan):
    """A :class:`distributed.Client` on a new local cluster of ``plan.workers`` processes."""
    import dask
    from distributed import Client, LocalCluster

    try:
        import bokeh  # noqa: F401
        dashboard = ":0"
    except ImportError:
        dashboard = None
    with dask.config.set({"distributed.scheduler.allowed-failures": 1}):
        cluster = LocalCluster(n_workers=plan.workers, threads_per_worker=1, processes=True,
                               dashboard_address=dashboard)
    try:
        return Client(cluster)
    except BaseException:  # no client: no one else would close the workers
        cluster.close()
        raise


def remote_client(address: str, threads: int | None):
    """(client, plan) for the scheduler at ``address``; the plan counts its task slots."""
    from distributed import Client

    client = Client(address)
    slots = sum(client.nthreads().values())  # task slots of the workers connected now
    return client, Plan(slots, threads or 1, usable_cores(), address)
