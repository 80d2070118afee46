"""Run many independent cases, serially or on a dask.distributed cluster, with progress on stderr.

Each case factorises its own matrices, so cases are independent and a cluster scales with
workers. Every case runs with BLAS held to one thread, on one process as on a worker: a
case is small dense algebra (N ~ 300), for which threads cost more in synchronisation
than they gain (docs/benchmarks.md), and workers must not oversubscribe their cores. The
same code on the same inputs gives the same floats, so a sweep's results do not depend on
where its cases ran.

On a cluster the cases travel in batches, a few per worker (:func:`batch_size`): a task
costs the scheduler, the worker and the client a few milliseconds whatever it computes
(docs/sweeps.md), as much as a short case. A case that raises is reported (its label and
the error, on stderr and as a `Failure` in its place) and the sweep goes on. A worker that
dies takes its batch with it; the scheduler runs the batch again on another worker (dask's
``allowed-failures``, 3 by default), and only cases that kill every worker they are given
become `Failure`s.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from threadpoolctl import threadpool_limits

#: What to install when dask is missing (the ``sweep`` extra of setup.py).
_DASK_HINT = "sweeps on a cluster need dask.distributed: pip install 'dask[distributed]'"

#: dask settings of a local cluster's workers (docs/sweeps.md).  dask starts workers with
#: MALLOC_TRIM_THRESHOLD_=65536, which also fixes glibc's mmap threshold: every (N, N)
#: temporary is then mapped and faulted in afresh, 1.6 times a case's CPU time.  Its
#: statistical profiler samples the computing thread every 10 ms and its event loop ticks
#: every 20 ms: each takes the GIL from the case, which waits for them the longer the
#: more the cores are shared.
_LOCAL_WORKER_CONFIG = {
    "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
}


@dataclass(frozen=True)
class Failure:
    """A case that raised instead of giving a result.

    Attributes
    ----------
    label : str
        The case, as the sweep's ``label`` names it.
    error : str
        The exception's type and message.
    """

    label: str
    error: str


def _attempt(func: Callable, item) -> tuple[bool, object]:
    """Return (True, func(item)), or (False, the error text) for a `Failure`."""
    try:
        return True, func(item)
    except Exception as exc:  # reported as the case's failure; the sweep goes on
        return False, f"{type(exc).__name__}: {exc}"


def _run_batch(func: Callable, items: Sequence) -> list[tuple[bool, object]]:
    """Return `_attempt` of every item, with BLAS on one thread (limited once per batch)."""
    with threadpool_limits(1):
        return [_attempt(func, item) for item in items]


def batch_size(cases: int, workers: int) -> int:
    """Return the cases per task of a sweep on ``workers`` workers: four tasks per worker.

    Enough tasks that a slow or lost worker leaves the others work to take over, few
    enough that the per-task cost of dask is paid a handful of times per worker.
    """
    return max(1, -(-cases // (4 * max(1, workers))))


def run_all(
    func: Callable,
    items: Sequence,
    workers: int = 1,
    scheduler: str | None = None,
    label: Callable[[object], str] = str,
    progress: bool = True,
    batch: int | None = None,
) -> list:
    """Return [func(item) for item in items], a `Failure` where func raised.

    Parameters
    ----------
    func : callable
        The case's computation; with a cluster it and the items must pickle.
    items : sequence
        The cases.
    workers : int
        1: on this process, in order. More: a local dask cluster of that many worker
        processes, one thread each, on the loopback interface. 0: one worker per core.
    scheduler : str, optional
        Address of a running dask scheduler (e.g. ``tcp://10.0.0.5:8786``); its workers
        compute the cases, and ``workers`` is ignored.
    label : callable
        Name of a case in the progress lines and failures.
    progress : bool
        One line per finished case on stderr (when there is more than one case).
    batch : int, optional
        Cases per task on a cluster (default :func:`batch_size` of the cases and workers).
    """
    if workers < 0:
        raise ValueError(f"workers must be at least 1 (or 0 for all cores), not {workers}")
    if batch is not None and batch < 1:
        raise ValueError(f"batch must be at least 1, not {batch}")
    workers = (os.cpu_count() or 1) if workers == 0 else workers
    show = progress and len(items) > 1
    start = time.perf_counter()
    results: list = [None] * len(items)

    def finish(done: int, i: int, ok: bool, value) -> None:
        results[i] = value if ok else Failure(label(items[i]), value)
        if show:
            state = "" if ok else f"  FAILED {value}"
            elapsed = time.perf_counter() - start
            print(f"[{done}/{len(items)}] {label(items[i])}  {elapsed:.1f} s{state}",
                  file=sys.stderr)

    if scheduler is None and (workers == 1 or len(items) <= 1):
        with threadpool_limits(1):
            for i, item in enumerate(items):
                finish(i + 1, i, *_attempt(func, item))
        return results
    cluster = _on_cluster(func, items, workers, scheduler, batch)
    for done, (i, ok, value) in enumerate(cluster, 1):
        finish(done, i, ok, value)
    return results


def _on_cluster(func: Callable, items: Sequence, workers: int, scheduler: str | None,
                batch: int | None):
    """Yield (index, ok, result or error text) of every item as the cluster finishes it."""
    try:
        import dask
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise ValueError(_DASK_HINT) from None
    cluster = None
    if scheduler is None:
        with dask.config.set(_LOCAL_WORKER_CONFIG):
            cluster = LocalCluster(n_workers=min(workers, len(items)), threads_per_worker=1,
                                   processes=True, host="127.0.0.1", dashboard_address=None)
    client = Client(cluster if cluster is not None else scheduler)
    try:
        size = batch or batch_size(len(items), sum(client.nthreads().values()))
        starts = range(0, len(items), size)
        # pure=False: equal batches are distinct cases, each computed and reported.
        futures = client.map(_run_batch, [func] * len(starts),
                             [items[s:s + size] for s in starts], pure=False)
        first = {fut.key: s for s, fut in zip(starts, futures, strict=True)}
        for fut in as_completed(futures):
            s = first[fut.key]
            if fut.status == "error":  # the task itself failed: its workers died
                exc = fut.exception()
                error = f"{type(exc).__name__}: {exc}"
                outcomes = [(False, error)] * len(items[s:s + size])
            else:
                outcomes = fut.result()
            for k, (ok, value) in enumerate(outcomes):
                yield s + k, ok, value
            fut.release()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
