"""The models of a `WaveLoadEstimator`: a cache, a bounded build queue and the switch.

A model is keyed by (U, w): current (m/s, a multiple of the resolution) and tuning
frequency (rad/s). Building one (assembly, factorisation, for a free body the fit of its
added mass and damping, and the second-order force's operators) takes 0.2-1 s, many
samples, so it runs in a worker while the model in use keeps stepping: a worker *process*
for the estimator (:func:`model_worker`), since a build in a thread of the stepping
process holds the interpreter lock through its Python parts and stalls the steps (tens
of ms on a loaded 2-core machine, docs/robustness.md); the built model is pickled back
(about 5 MB, a few ms).

Builds. At most one build is in flight: asked for at sample n, it has the samples up to
n + ``delay_steps`` (its *ready* sample), and the model is used from there on, waited for
there if the worker is late; it is never used earlier, even when done, so the outputs
are a function of the samples alone (``cylinder-hydro check`` recomputes a recording).
A target asked for while a build is in flight is queued; a newer target replaces the
queued one (never the running build), and the queued one is submitted at the ready
sample of the running one. While a pending slot warms up (below), builds wait in the
queue too, until its blend starts, unless the current has moved on from it (below). The
worker therefore never holds more than one job,
and a current that keeps changing costs at most one build per ``delay_steps`` samples
and, while switching, about one per switch. Built
models are cached (the last ``cache_size``, those in use kept), so a current returning to
a value costs no build (a *cache hit*).

Switch. A *slot* is a model being stepped (its state, ramp, motion), made from a built
model by ``make_slot`` on the stepping thread: it shares the built model's matrices and
factors and owns its state, so making one is cheap (no assembly, no factorisation). The
pool steps at most two slots: the *active* one, whose force is output, and a *pending*
one, which starts from rest, ramps the wave in, settles and is then blended into the
output (:meth:`blend_weight`), after which it becomes the active one. A pending slot
runs to the end of its blend, but for two cases: a target that returns to the active
model's current drops it, and one of another current that is *settled* (the filtered
current has reached the measured one and stayed: after a step, not during a ramp or in
noise) replaces it while it still warms up, not yet blended in: the target's build
starts then, and its model takes the pending slot once ready. A step of the current is
so taken by the model of the current it steps to, the filtered current's way there left
behind, instead of one switch after the other. A new pending slot takes the target's
model if it is ready, else the ready model of the same tuning nearest to the target and
nearer than the active one, so a ramp is followed in steps rather than never.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from concurrent.futures import Executor, Future, ProcessPoolExecutor, ThreadPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any

Key = tuple[float, float]

_worker: ProcessPoolExecutor | None = None
_worker_lock = threading.Lock()


#: Seconds between the worker's checks that the process it builds for is still alive.
PARENT_POLL_S = 0.5


def _watch_parent(parent: int) -> None:
    """Exit the worker as soon as its parent ``parent`` (pid) is gone.

    A parent killed by SIGKILL runs no clean-up, and the worker would wait for jobs
    forever (it holds both ends of its queue's pipe, so it never reads an end of file):
    an orphan of about 100 MB per killed node. Polling the parent's pid, rather than
    PR_SET_PDEATHSIG, works on every POSIX system, and is not fired by the exit of the
    parent's thread that happened to start the worker.
    """
    while os.getppid() == parent:
        time.sleep(PARENT_POLL_S)
    os._exit(1)


def _init_worker(parent: int) -> None:
    """Worker initializer: one BLAS thread and a watch on the parent ``parent`` (pid).

    One BLAS thread, as the node steps, so that builds repeat to the bit.
    """
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1, user_api="blas")
    threading.Thread(target=_watch_parent, args=(parent,), name="parent-watch",
                     daemon=True).start()


def _import_models() -> None:
    """Import the model code: the worker's first job, before the first build needs it."""
    from . import loads  # noqa: F401


def model_worker() -> ProcessPoolExecutor:
    """Return the process's model-build worker: one 'spawn' process, shared, made on first use.

    Spawned, never forked: a fork would copy the parent's threads' locks and a live
    rclpy/DDS context. One process serves every estimator of the interpreter; it is
    started, and imports the model code (1-4 s on a loaded machine), as soon as the
    first estimator is made, so that the first build does not wait for it. Builds of
    several estimators queue in it. A worker that died is replaced at the next call; a
    worker whose parent died exits within :data:`PARENT_POLL_S`.
    """
    global _worker
    with _worker_lock:
        if _worker is None or getattr(_worker, "_broken", False):
            _worker = ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"),
                                          initializer=_init_worker,
                                          initargs=(os.getpid(),))
            _worker.submit(_import_models)
        return _worker


class ModelPool:
    """Cache of built models, one build in flight, the active and the pending slot.

    Parameters
    ----------
    build : callable
        ``build(key)`` returns the built model of ``key`` (run in the worker; picklable
        for a process); ValueError when no model exists for it.
    make_slot : callable
        ``make_slot(key, built)`` returns a slot to step (on the stepping thread, cheap).
        A slot has ``key``, ``age`` (s forced), ``ramp_s`` (s).
    delay_steps : int
        Samples a build is given before its model is used (>= 0).
    cache_size : int
        Built models kept (>= 2).
    settle_periods, blend_periods : float
        Periods of the tuning frequency a pending slot runs after its ramp before it is
        blended in, and over which it is blended.
    worker : callable, optional
        ``worker()`` returns the executor builds are submitted to (:func:`model_worker`
        for the estimator); by default a thread of the pool's own.
    """

    def __init__(self, build: Callable[[Key], Any], make_slot: Callable[[Key, Any], Any],
                 delay_steps: int, cache_size: int, settle_periods: float,
                 blend_periods: float, worker: Callable[[], Executor] | None = None):
        self._build = build
        self._make_slot = make_slot
        self._delay = int(delay_steps)
        self._cache_size = cache_size
        self._settle, self._blend = settle_periods, blend_periods
        self._thread = None
        if worker is None:
            self._thread = ThreadPoolExecutor(1, thread_name_prefix="wave-load-model")
            worker = lambda: self._thread  # noqa: E731
        self._worker = worker
        self._models: OrderedDict[Key, Future] = OrderedDict()
        self._ready_at: dict[Key, int] = {}  # first sample a key's model may be used
        self._in_flight: Key | None = None
        self._last: Key | None = None  # the latest build submitted
        self._queued: Key | None = None
        self._target: Key | None = None
        self.failed: dict[Key, str] = {}
        self.active = None
        self.pending = None
        self.builds = 0  # builds submitted
        self.cache_hits = 0  # target changes to a model already built or being built

    # -- keys -------------------------------------------------------------------------

    def key_for(self, U: float, w_peak: float, tolerance: float) -> Key:
        """Return the key for current U (m/s) and peak w_peak (rad/s), reusing close tunings.

        A tuning frequency w of a model in use, pending or cached for U is kept while
        |w_peak - w| <= tolerance w.
        """
        active = self.active  # the usual case, checked first as the loop below would
        if active is not None and active.key[0] == U \
                and abs(w_peak - active.key[1]) <= tolerance * active.key[1]:
            return active.key
        candidates = [k for k in self._models if k[0] == U and k not in self.failed]
        for slot in (self.pending, self.active):
            if slot is not None and slot.key[0] == U:
                candidates.insert(0, slot.key)
        for key in candidates:
            if abs(w_peak - key[1]) <= tolerance * key[1]:
                return key
        return (U, w_peak)

    @property
    def switching(self) -> bool:
        """Whether the target is not the active model (being built, warmed up or blended)."""
        return self._target is not None and (
            self.active is None or self.active.key != self._target)

    # -- builds -----------------------------------------------------------------------

    def _submit(self, key: Key, n: int) -> None:
        last = self._models.get(self._last)
        if last is not None:
            last.exception()  # one job at a time: wait if the previous build is late
        self._last = key
        self._models[key] = self._worker().submit(self._build, key)
        self._ready_at[key] = n + self._delay
        self._in_flight = key
        self.builds += 1
        in_use = {key, *(s.key for s in (self.active, self.pending) if s is not None)}
        for old in [k for k in self._models if k not in in_use]:
            if len(self._models) <= self._cache_size:
                break
            del self._models[old], self._ready_at[old]

    def _schedule(self, target: Key, n: int, overtaken: bool) -> None:
        """Ask for the target's model: cached, queued, or submitted when the worker is free.

        ``overtaken``: whether the pending slot gives way to the target (:meth:`update`).
        """
        flight = self._in_flight
        if flight is not None and n >= self._ready_at.get(flight, n):
            self._in_flight = None  # its samples are over: the next build may start
        if target != self._target:
            self._target = target
            if self._built_or_active(target):
                self.cache_hits += 1
        if self._built_or_active(target):
            self._queued = None  # the target needs no build: a queued one is not wanted
            if target in self._models:
                self._models.move_to_end(target)
        else:
            self._queued = target  # replaces an older queued target
        if self._queued is not None and self._in_flight is None and self._may_build(overtaken):
            key, self._queued = self._queued, None
            self._submit(key, n)

    def _built_or_active(self, key: Key) -> bool:
        return key in self._models or (self.active is not None and self.active.key == key)

    def _may_build(self, overtaken: bool) -> bool:
        """Whether a build may start.

        So it may with no pending slot, one already being blended in, or one that gives
        way to the target (``overtaken``). A pending slot otherwise runs to its end, so
        a model built during its warm-up could only be used after it; the newest target
        waits in the queue until the blend starts.
        """
        pending = self.pending
        return pending is None or self.blend_weight(pending) > 0.0 or overtaken

    def _overtaken(self, target: Key, settled: bool) -> bool:
        """Whether the pending slot, still warming up, gives way to ``target``.

        So it does when the target is of another current and ``settled``: after a step,
        the pending model is of a current the filtered one passed on its way.
        """
        pending = self.pending
        return (settled and pending is not None and pending.key[0] != target[0]
                and self.blend_weight(pending) == 0.0)

    def due(self, n: int) -> Future | None:
        """Return the latest build if sample n may wait for it (its samples are over)."""
        last = self._last
        if last is not None and last in self._models and n >= self._ready_at[last]:
            return self._models[last]
        return None

    def _ready(self, key: Key, n: int) -> Any | None:
        """Return the built model of ``key`` if usable at sample n (waiting for it), else None.

        A failed build is recorded in `failed` and dropped from the cache; one lost with
        its worker process is dropped too, and asked for again (a new worker) while it is
        the target.
        """
        fut = self._models.get(key)
        if fut is None or n < self._ready_at[key]:
            return None
        try:
            built = fut.result()
        except (ValueError, BrokenProcessPool) as error:
            if isinstance(error, ValueError):
                self.failed[key] = str(error)
            else:
                self._target = None  # the next update schedules the target afresh
            del self._models[key], self._ready_at[key]
            if self._in_flight == key:
                self._in_flight = None
            return None
        self._models.move_to_end(key)
        return built

    # -- the switch -------------------------------------------------------------------

    def update(self, target: Key, n: int, warnings: list[str], settled: bool = False) -> None:
        """Ask for the model of ``target`` at sample n; start a pending slot if one is ready.

        Parameters
        ----------
        target : tuple
            (U m/s, w rad/s) wanted.
        n : int
            Sample index.
        warnings : list of str
            Gets a message when no model exists for the target.
        settled : bool
            Whether the current of the target has stopped moving
            (:meth:`~cylinder_hydro.input_gate.InputGate.current_settled`): a pending
            slot of another current, still warming up, then gives way to the target's
            model.
        """
        if target in self.failed:
            warnings.append(f"no model for U = {target[0]} m/s: {self.failed[target]}")
            return
        overtaken = self._overtaken(target, settled)
        self._schedule(target, n, overtaken)
        active = self.active
        if active is not None and active.key == target:
            self.pending = None
            return
        if self.pending is not None:
            # Overtaken by a step of the current, not blended in yet: the target's model
            # takes its place once ready (the output is still the active model's alone).
            if overtaken:
                built = self._ready(target, n)
                if built is not None:
                    self.pending = self._make_slot(target, built)
            return
        for key in self._candidates(target):
            built = self._ready(key, n)
            if key == target and key in self.failed:
                warnings.append(f"model for U = {key[0]} m/s, w = {key[1]:.4g} rad/s: "
                                f"{self.failed[key]}")
            if built is None:
                continue
            slot = self._make_slot(key, built)
            if active is None:
                self.active = slot
            else:
                self.pending = slot
            return

    def _candidates(self, target: Key) -> list[Key]:
        """Return the target, then the models of its tuning nearer to it than the active one.

        Without an active model, any model of the tuning: some force rather than none.
        """
        active = self.active
        d_active = math.inf if active is None else abs(active.key[0] - target[0])
        nearer = sorted((k for k in self._models if k != target and k[1] == target[1]
                         and abs(k[0] - target[0]) < d_active),
                        key=lambda k: abs(k[0] - target[0]))
        return [target, *nearer]

    def blend_weight(self, slot) -> float:
        """Weight in [0, 1] of a pending slot's output in the blend, from its age."""
        period = 2 * math.pi / slot.key[1]
        settle = slot.ramp_s + self._settle * period
        return min(max((slot.age - settle) / (self._blend * period), 0.0), 1.0)

    def time_to_take_over(self, slot) -> float:
        """Time (s, at least 0) until a pending slot's blend ends and it alone is stepped."""
        period = 2 * math.pi / slot.key[1]
        return max(slot.ramp_s + (self._settle + self._blend) * period - slot.age, 0.0)

    def switch_note(self, n: int, dt: float) -> str:
        """Describe the switch under way at sample n, time step dt (s), for a warning.

        With a pending slot: the sample time (s) until it alone is stepped (end of its
        blend); with the target's build in flight: the time until its ready sample.
        """
        slot = self.pending
        if slot is not None:
            return (f"switching: the model for {slot.key[0]:.6g} m/s takes over in "
                    f"{self.time_to_take_over(slot):.3g} s")
        key = self._target
        if key is not None and key == self._in_flight:
            left = (self._ready_at[key] - n) * dt
            return (f"switching: the model for {key[0]:.6g} m/s is built, ready in "
                    f"{max(left, 0.0):.3g} s, then warmed up")
        return "switching"

    def promote(self) -> None:
        """Make the pending slot the active one (its blend is complete)."""
        self.active, self.pending = self.pending, None

    def close(self) -> None:
        """Drop the builds not started; a running one finishes unused (a shared worker goes on)."""
        for fut in self._models.values():
            fut.cancel()
        if self._thread is not None:
            self._thread.shutdown(wait=False, cancel_futures=True)
