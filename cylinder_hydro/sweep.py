"""Run many independent cases, serially or on a dask.distributed cluster, with progress on stderr.

Each case factorises its own D1, so cases are independent and a cluster scales with
workers. Every case runs with BLAS held to one thread, on one process as on a worker: a
case is thousands of small (N ~ 300) products, for which threads cost more in
synchronisation than they gain (docs/benchmarks.md), and workers must not oversubscribe
their cores. The same code on the same inputs gives the same floats, so a sweep's
results do not depend on where its cases ran.

A case that raises is reported (its label and the error, on stderr and as a `Failure`
in its place) and the sweep goes on. A worker that dies takes its case with it; the
scheduler runs the case again on another worker (dask's ``allowed-failures``, 3 by
default), and only a case that kills every worker it is given becomes a `Failure`.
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


def _run_one(func: Callable, item):
    """Return func(item), or the error text for a `Failure`, with BLAS on one thread."""
    try:
        with threadpool_limits(1):
            return True, func(item)
    except Exception as exc:  # reported as the case's failure; the sweep goes on
        return False, f"{type(exc).__name__}: {exc}"


def run_all(
    func: Callable,
    items: Sequence,
    workers: int = 1,
    scheduler: str | None = None,
    label: Callable[[object], str] = str,
    progress: bool = True,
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
    """
    if workers < 0:
        raise ValueError(f"workers must be at least 1 (or 0 for all cores), not {workers}")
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
        for i, item in enumerate(items):
            finish(i + 1, i, *_run_one(func, item))
        return results
    for done, (i, ok, value) in enumerate(_on_cluster(func, items, workers, scheduler), 1):
        finish(done, i, ok, value)
    return results


def _on_cluster(func: Callable, items: Sequence, workers: int, scheduler: str | None):
    """Yield (index, ok, result or error text) of every item as the cluster finishes it."""
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise ValueError(_DASK_HINT) from None
    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=min(workers, len(items)), threads_per_worker=1,
                               processes=True, host="127.0.0.1", dashboard_address=None)
    client = Client(cluster if cluster is not None else scheduler)
    try:
        # pure=False: equal items are distinct cases, each computed and reported.
        futures = client.map(_run_one, [func] * len(items), items, pure=False)
        index = {fut.key: i for i, fut in enumerate(futures)}
        for fut in as_completed(futures):
            i = index[fut.key]
            if fut.status == "error":  # the task itself failed: its workers died
                exc = fut.exception()
                yield i, False, f"{type(exc).__name__}: {exc}"
            else:
                yield (i, *fut.result())
            fut.release()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
