"""Benchmarks: time per step against panels, its floor, factorisation, sweep, memory, node.

All figures are measured in one run on this machine, so ratios compare like
with like.  A measured step is what the wave-load node does per elevation
sample: the incident-wave forcing, the step, the incident pressure and the
force on the body.  Its floor is what eq. (18) as written cannot avoid: one
scipy ``lu_solve`` with the N x N factors of D1 and the dense product with E.
The default (folded) step replaces both by one product with D1^-1 E, so its
ratio may fall below 1; the time of that single product is reported too.
Step and floor are timed in alternating blocks on one BLAS thread (latency,
not throughput), so that load from other jobs hits both alike.
"""

from __future__ import annotations

import json
import math
import os
import resource
import sys
import time

import numpy as np
import scipy.linalg as la
from threadpoolctl import threadpool_info, threadpool_limits

from . import bench_sweep
from .coefficients import DAMPING_ZONE, Case, solve_case
from .figures import paper_cases, paper_sweep
from .frequency_domain import FrequencyDomainModel, solve_frequency_domain
from .geometry import GridSpec
from .influence import influence_matrices
from .model import TimeDomainModel
from .wave_signals import elevation, jonswap, regular
from .waves import IncidentWave, intrinsic_frequency

#: Panel scales of the step table: 113 to 786 panels at w0 sqrt(R/g) = 1, Fn = 0.07.
SCALES = (0.35, 0.7, 1.0, 1.2, 1.5, 2.0, 2.8)

#: Steps of the long-run memory check.
LONG_RUN_STEPS = 100_000


def _timeit(func, repeats: int) -> np.ndarray:
    out = np.empty(repeats)
    for i in range(repeats):
        t0 = time.perf_counter()
        func()
        out[i] = time.perf_counter() - t0
    return out


def _alternating(funcs, repeats: int, blocks: int = 8) -> list[np.ndarray]:
    """Time each of ``funcs`` ``repeats`` times (s), in alternating blocks."""
    per = max(1, repeats // blocks)
    out = [[] for _ in funcs]
    for _ in range(blocks):
        for f, acc in zip(funcs, out, strict=True):
            acc.append(_timeit(f, per))
    return [np.concatenate(a) for a in out]


def rss_mb() -> float:
    """Return the resident set size (MB) of this process (Linux /proc; else the peak)."""
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    except (OSError, ValueError, IndexError):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _wave_step(model: TimeDomainModel, wave: IncidentWave):
    """One bare BEM step: incident forcing, step, incident pressure, force (N/m)."""
    forcing = np.zeros(model.grid.size)
    clock = [0]
    dt = model.spec.dt

    def one_step():
        t = clock[0] * dt
        clock[0] += 1
        forcing[:] = 0.0
        model.incident_forcing(wave, t, 1.0, forcing)
        p = model.step(forcing) + model.incident_pressure(wave, t)
        return model.pressure.integrate(p)

    return one_step


def _case(scale: float) -> Case:
    return Case.nondimensional(1.0, 0.07, grid=GridSpec().scaled(scale))


def step_figures(scale: float, repeats: int = 2000) -> dict:
    """Step (median, p99, us) and its floors at one resolution; assembly and factorisation (ms).

    Keys: panels; median_us, p99_us (default folded path); floor_us (lu_solve + E r);
    ratio = median / floor; matvec_us (one product with D1^-1 E); lu_path_median_us
    (the same step solving with E and the LU factors); assemble_ms (the whole model,
    including factorisation and fold); factorise_ms (lu_factor of D1); fold_ms
    (D1^-1 E from the factors); model_mb (dense N x N arrays held by the stepper).
    """
    case = _case(scale)
    t0 = time.perf_counter()
    model = TimeDomainModel(case.model_spec())
    assemble = time.perf_counter() - t0
    lu_model = TimeDomainModel(case.model_spec(), step_path="lu")
    n = model.grid.size
    st = model.stepper
    r = np.random.default_rng(0).standard_normal(n)
    y = np.empty(n)
    wave = case.incident_wave(0.1)
    step, lu_step = _wave_step(model, wave), _wave_step(lu_model, wave)
    for _ in range(50):  # warm caches
        step()
        lu_step()

    def floor():
        la.lu_solve(st.lu, st.E @ r, check_finite=False)

    def matvec():
        np.dot(st.folded, r, out=y)

    steps, floors, matvecs, lu_steps = _alternating((step, floor, matvec, lu_step), repeats)
    D, E = influence_matrices(model.grid)
    D1 = D - E @ model.operators.P[0].toarray()
    factor = _timeit(lambda: la.lu_factor(D1), 5)
    fold = _timeit(lambda: la.lu_solve(st.lu, E, check_finite=False), 5)
    held = sum(a.nbytes for a in (st.E, st.lu[0], st.folded))
    med, fl = np.median(steps) * 1e6, np.median(floors) * 1e6
    return {"panels": n, "median_us": med, "p99_us": np.percentile(steps, 99) * 1e6,
            "floor_us": fl, "ratio": med / fl, "matvec_us": np.median(matvecs) * 1e6,
            "lu_path_median_us": np.median(lu_steps) * 1e6,
            "assemble_ms": assemble * 1e3, "factorise_ms": np.median(factor) * 1e3,
            "fold_ms": np.median(fold) * 1e3, "model_mb": held / 2**20}


def one_case(repeats: int = 3) -> dict:
    """Wall time (s, median) of one case on the time-domain and the frequency-domain path.

    Fn = 0.07, w0 sqrt(R/g) = 1, default resolution and run, both with the frequency
    path's damping zones; the two are timed in alternating blocks.  Keys: panels,
    time_s, frequency_s, ratio (time / frequency).
    """
    case = Case.nondimensional(1.0, 0.07, damping_zone=DAMPING_ZONE)
    panels = FrequencyDomainModel(case).grid.size
    td, fd = _alternating((lambda: solve_case(case), lambda: solve_frequency_domain(case)),
                          repeats, blocks=repeats)
    return {"panels": panels, "time_s": float(np.median(td)),
            "frequency_s": float(np.median(fd)), "ratio": float(np.median(td) / np.median(fd))}


def long_run(scale: float = 1.0, steps: int = LONG_RUN_STEPS) -> dict:
    """RSS (MB) before and after ``steps`` node steps at one resolution, and the step rate."""
    case = _case(scale)
    model = TimeDomainModel(case.model_spec())
    step = _wave_step(model, case.incident_wave(0.1))
    for _ in range(1000):
        step()
    before = rss_mb()
    t0 = time.perf_counter()
    for _ in range(steps):
        step()
    elapsed = time.perf_counter() - t0
    after = rss_mb()
    return {"panels": model.grid.size, "steps": steps, "rss_before_mb": before,
            "rss_after_mb": after, "growth_mb": after - before,
            "mean_us": elapsed / steps * 1e6}


#: The node section: a wave of 0.1 m at w0 = 3.13 rad/s (w0 sqrt(R/g) = 1), a 6-tone
#: JONSWAP sea (Hs 0.2 m, Tp 2 s), or with ``max_components`` 50 an irregular one of 200
#: random-phase tones (the same spectrum, 0.45-1.75 of the peak), in U = 0.2 m/s, default
#: EstimatorConfig (20 Hz, identified wave, drift on, default grid); steps after
#: warm-up, then timed. Latency 2 s is one peak period. The regular wave's encounter
#: frequency, 3.33 rad/s, is 37.7 samples per period: its models take 2 BEM steps per
#: sample at the default min_steps_per_period (40), 1 in the cases at 8, beside them; the
#: 50-tone sea's models too, as most of them are tuned near its peak.
NODE_CASES = (
    ("fixed regular", {"body": "fixed"}),
    ("fixed regular, 1 BEM step per sample", {"body": "fixed", "min_steps_per_period": 8.0}),
    ("free regular", {"body": "free"}),
    ("free regular, 1 BEM step per sample", {"body": "free", "min_steps_per_period": 8.0}),
    ("fixed JONSWAP 6 tones", {"body": "fixed", "max_components": 6}),
    ("fixed regular, refit every sample", {"body": "fixed", "identification_interval": 0.05}),
    ("fixed irregular 50 tones", {"body": "fixed", "max_components": 50}),
    ("fixed irregular 50 tones, 1 BEM step per sample", {"body": "fixed",
                                                         "max_components": 50,
                                                         "min_steps_per_period": 8.0}),
    ("fixed irregular 50 tones, latency Tp", {"body": "fixed", "max_components": 50,
                                              "latency": 2.0}),
    ("free irregular 50 tones", {"body": "free", "max_components": 50}),
)
NODE_WARMUP, NODE_STEPS = 1500, 2000
#: The bare BEM step's entry among the node cases (:func:`node_cases`).
BEM_STEP = "bare BEM step (fixed regular's model)"
_NODE_U = 0.2


def _node_elevation(config, n: int, current: float = _NODE_U) -> np.ndarray:
    t = np.arange(n) * config.time_step
    wp = 2 * np.pi / 2.0
    comps = regular(0.1, 3.13) if config.max_components == 1 else \
        jonswap(0.2, 2.0, n_components=6, seed=1) if config.max_components < 50 else \
        jonswap(0.2, 2.0, n_components=200, w_min=0.45 * wp, w_max=1.75 * wp, seed=1)
    return elevation(comps, t, current)


def _node_run(est, eta: np.ndarray, currents: np.ndarray) -> tuple[np.ndarray, list]:
    """Step ``est`` through the samples; (latency of each step (s), outputs).

    Worker results due at a sample are waited for before its step, outside the timing
    (:meth:`WaveLoadEstimator.wait_for_workers`): stepping far faster than real time,
    the worker would otherwise not have the ``build_delay`` a live stream gives it.
    """
    times, outs = np.empty(len(eta)), []
    for i, (e, u) in enumerate(zip(eta, currents, strict=True)):
        est.wait_for_workers()
        t0 = time.perf_counter()
        outs.append(est.step(e, u))
        times[i] = time.perf_counter() - t0
    return times, outs


def node_cases(cases=NODE_CASES, warmup: int = NODE_WARMUP, steps: int = NODE_STEPS,
               blocks: int = 8) -> dict:
    """Estimator step latency (median, p99, us) and real-time factor of each node case.

    All cases' estimators are warmed up, then timed in alternating blocks of
    ``steps / blocks`` samples, so that load from other jobs on the machine hits every
    case alike and their ratios compare like with like.  The bare BEM step
    (:func:`_wave_step`) of the first case's model, on a copy of it, is timed in the
    same blocks: the entry :data:`BEM_STEP`, and each case's ``bem_ratio`` is its
    median over that one's.
    """
    from .loads import EstimatorConfig, WaveLoadEstimator

    per = max(1, steps // blocks)
    runs = []
    for name, overrides in cases:
        config = EstimatorConfig(**overrides)
        est = WaveLoadEstimator(config)
        eta = _node_elevation(config, warmup + per * blocks)
        _node_run(est, eta[:warmup], np.full(warmup, _NODE_U))
        runs.append((name, config, est, eta, [], []))
    spec = runs[0][2]._pool.active.model.spec
    bare = TimeDomainModel(spec)
    bare_step = _wave_step(bare, IncidentWave.regular(
        0.1, intrinsic_frequency(spec.omega_e, spec.current, spec.g, spec.fs_condition),
        spec.current, spec.g, spec.fs_condition))
    for _ in range(warmup):
        bare_step()
    bare_times = []
    try:
        for b in range(blocks):
            for _, _, est, eta, times, outs in runs:
                chunk = eta[warmup + b * per : warmup + (b + 1) * per]
                t, o = _node_run(est, chunk, np.full(len(chunk), _NODE_U))
                times.append(t)
                outs.extend(o)
            bare_times.append(_timeit(bare_step, per))
    finally:
        for run in runs:
            run[2].close()
    timed = np.concatenate(bare_times)
    bem = float(np.median(timed))
    out = {BEM_STEP: {"panels": bare.grid.size, "median_us": bem * 1e6,
                      "p99_us": float(np.percentile(timed, 99)) * 1e6,
                      "max_us": float(timed.max()) * 1e6,
                      "realtime_factor": runs[0][1].time_step / bem, "bem_ratio": 1.0,
                      "substeps": 1, "ready": True}}
    for name, config, est, _, times, outs in runs:
        timed = np.concatenate(times)
        med = float(np.median(timed))
        active = est._pool.active
        out[name] = {"panels": active.model.grid.size if active is not None else 0,
                     "median_us": med * 1e6, "p99_us": float(np.percentile(timed, 99)) * 1e6,
                     "max_us": float(timed.max()) * 1e6,
                     "realtime_factor": config.time_step / med, "bem_ratio": med / bem,
                     "substeps": active.substeps if active is not None else 0,
                     "ready": bool(outs[-1].diagnostics.ready)}
    return out


#: The cases of :func:`node_sustained`, a subset of :data:`NODE_CASES`.
SUSTAINED_CASES = ("fixed regular", "fixed irregular 50 tones",
                   "fixed irregular 50 tones, latency Tp")


def node_sustained(cases=SUSTAINED_CASES, warmup: int = NODE_WARMUP,
                   steps: int = NODE_STEPS, repeats: int = 2) -> dict:
    """Time the estimator's sustained rate when samples come faster than it steps.

    A replay or a burst: each case's samples stepped back to back, the wall time of
    ``steps`` of them after ``warmup``, with the worker jobs (decompositions, predictor
    fits, builds) they wait for at the samples their results are due
    (:class:`~cylinder_hydro.incident_wave.DelayedJob`) included, where
    :func:`node_cases` times the stepping path alone. Each case is timed ``repeats``
    times, in alternating order, on one stream; the best is kept (us per sample and the
    multiple of real time at the node's sample rate).
    """
    from .loads import EstimatorConfig, WaveLoadEstimator

    named = dict(NODE_CASES)
    best = {name: math.inf for name in cases}
    for r in range(repeats):
        for name in (cases if r % 2 == 0 else cases[::-1]):
            config = EstimatorConfig(**named[name])
            eta = _node_elevation(config, warmup + steps)
            with WaveLoadEstimator(config) as est:
                for e in eta[:warmup]:
                    est.step(float(e), _NODE_U)
                t0 = time.perf_counter()
                for e in eta[warmup:]:
                    est.step(float(e), _NODE_U)
                best[name] = min(best[name], (time.perf_counter() - t0) / steps)
    dt = EstimatorConfig().time_step
    return {name: {"per_sample_us": t * 1e6, "realtime_factor": dt / t}
            for name, t in best.items()}


def _estimator(config, worker: str):
    """Return a `WaveLoadEstimator` building its models in ``worker``, "process" or "thread".

    "thread" is the alternative the estimator does not use, a build thread of the
    stepping process, measured beside the worker process.
    """
    from concurrent.futures import ThreadPoolExecutor

    from .loads import WaveLoadEstimator

    est = WaveLoadEstimator(config)
    if worker == "thread":
        thread = est._pool._thread = ThreadPoolExecutor(1)  # shut down by est.close()
        est._pool._worker = lambda: thread
    elif worker != "process":
        raise ValueError(f"worker must be 'process' or 'thread', got {worker!r}")
    return est


def node_switch(body: str = "fixed", before: int = 600, after: int = 1200,
                worker: str = "process") -> dict:
    """Switch the current U 0 -> 0.2 m/s mid-run, with the default ``build_delay``.

    The worker's build time (wall, while the estimator steps) is compared with the
    budget round(build_delay / time_step) time_step that a real-time stream gives it;
    the step latencies are taken from the sample of the change until the new model
    alone is stepped (build, warm-up, blend). No step stalls by more than one sample
    when build_s <= budget_s and max_step_us <= time_step. ``worker`` as `_estimator`.
    """
    from .loads import EstimatorConfig

    config = EstimatorConfig(body=body)
    n = before + after
    currents = np.where(np.arange(n) < before, 0.0, _NODE_U)
    eta = _node_elevation(config, n, 0.0)  # the sea does not change, the current does
    with _estimator(config, worker) as est:
        times, outs = _node_run(est, eta, currents)
        new = [f.result().seconds for k, f in est._pool._models.items() if k[0] == _NODE_U]
    span = [i for i in range(before, n)
            if outs[i].diagnostics.switching or outs[i].diagnostics.model_current != _NODE_U]
    end = (span[-1] + 2) if span else before + 1
    window = times[before:end]
    budget = round(config.build_delay / config.time_step) * config.time_step
    done = outs[-1].diagnostics.model_current == _NODE_U and not outs[-1].diagnostics.switching
    return {"body": body, "worker": worker,
            "build_s": max(new) if new else float("nan"), "budget_s": budget,
            "switch_steps": int(end - before), "switched": bool(done),
            "max_step_us": float(window.max()) * 1e6,
            "median_step_us": float(np.median(window)) * 1e6,
            "time_step_us": config.time_step * 1e6}


def node_noisy_current(body: str = "fixed", steps: int = 2000, noise: float = 0.1,
                       worker: str = "process") -> dict:
    """Step through a noisy current, U = 0.2 m/s +- ``noise`` uniform at every sample.

    The step latencies of the whole run (first model included) against the sample
    period, with the builds and cache hits the noise cost (default ``build_delay`` and
    current filter). ``worker`` as `_estimator`.
    """
    from .loads import EstimatorConfig

    config = EstimatorConfig(body=body)
    currents = _NODE_U + np.random.default_rng(0).uniform(-noise, noise, steps)
    eta = _node_elevation(config, steps, _NODE_U)
    with _estimator(config, worker) as est:
        times, outs = _node_run(est, eta, currents)
    d = outs[-1].diagnostics
    return {"body": body, "worker": worker, "noise_m_s": noise, "steps": steps,
            "answered": len(outs),
            "builds": d.builds, "cache_hits": d.cache_hits,
            "max_step_us": float(times.max()) * 1e6,
            "median_step_us": float(np.median(times)) * 1e6,
            "time_step_us": config.time_step * 1e6}


def node_realtime_builds(body: str = "fixed", worker: str = "process", steps: int = 500,
                         every: int = 80) -> dict:
    """Step at real time (one sample per ``time_step``) through a build every ``every`` samples.

    The current steps up 0.05 m/s every ``every`` samples (unfiltered), so that a model
    is built, taken into use and blended in again and again while the stream runs at its
    own pace, as it does in the node. Each step is classed by what the model worker
    does meanwhile: a build running, a build late at its ready sample (the step waits
    for it), or nothing. Largest step of each class (us), their counts, the builds'
    wall times (s) and the budget ``build_delay``; the steps longer than ``time_step``
    (each answered late, none lost); ``worker`` as `_estimator`.
    """
    from .loads import EstimatorConfig

    config = EstimatorConfig(body=body, current_time_constant=0.0)
    dt = config.time_step
    currents = 0.05 * (np.arange(steps) // every)
    eta = _node_elevation(config, steps, 0.0)
    times, kinds = np.empty(steps), np.zeros(steps, int)  # 0 idle, 1 running, 2 late
    with _estimator(config, worker) as est:
        pool = est._pool
        time.sleep(5.0)  # the worker's start-up (the node's first model comes later)
        due = time.perf_counter()
        for i, (e, u) in enumerate(zip(eta, currents, strict=True)):
            job = pool._models.get(pool._last)
            if job is not None and not job.done():
                kinds[i] = 2 if pool._ready_at[pool._last] <= i else 1
            t0 = time.perf_counter()
            est.step(e, u)
            times[i] = time.perf_counter() - t0
            due += dt
            time.sleep(max(0.0, due - time.perf_counter()))
        builds = [f.result().seconds for f in pool._models.values() if f.exception() is None]
    out = {"body": body, "worker": worker, "steps": steps, "builds": len(builds),
           "build_s_max": max(builds), "budget_s": round(config.build_delay / dt) * dt,
           "time_step_us": dt * 1e6}
    out["over_period_steps"] = int(np.sum(times > dt))  # answered late: queued, not lost
    for kind, name in enumerate(("idle", "running", "late")):
        sel = times[kinds == kind]
        out[f"{name}_steps"] = int(sel.size)
        out[f"{name}_max_us"] = float(sel.max()) * 1e6 if sel.size else 0.0
    return out


def node_callback_case(body: str, warmup: int = NODE_WARMUP, steps: int = NODE_STEPS,
                       blocks: int = 8):
    """Latency of the ROS node's elevation callback (median, p99, us), or None without rclpy.

    The whole callback of :class:`~cylinder_hydro.ros.wave_load_node.WaveLoadNode` per
    sample: the estimator step, the wrench (and motion) messages and their publishing,
    the diagnostics once a second; called directly on a node in a private context, no
    executor, no subscriber. Discovery is kept on this host when the environment does
    not say otherwise: the measurement needs no peer.

    Beside it, in alternating blocks of ``steps / blocks`` calls, the floors rclpy sets:
    a callback that only stamps and publishes the two wrenches on the node's publishers
    (``publish_floor_median_us``), and one that does nothing (``empty_median_us``); and
    the time rclpy's executor takes to hand one queued sample to a callback that does
    nothing (``dispatch_median_us``, :func:`_executor_dispatch`), which a live node
    adds to every callback; and the same for rclpy's C++ EventsExecutor
    (``events_dispatch_median_us``, None without it), with whether it can call a
    callback that takes the message's info, as the node's does for the publisher's
    sequence numbers (``events_message_info``).
    """
    try:
        import rclpy
        from rclpy.parameter import Parameter
        from std_msgs.msg import Float64

        from .ros.wave_load_node import WaveLoadNode, _stamp, _wrench
    except ImportError:
        return None
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    context = rclpy.Context()
    rclpy.init(context=context, args=[])
    try:
        node = WaveLoadNode(context=context,
                            parameter_overrides=[Parameter("body", value=body)])
        node._on_current(Float64(data=_NODE_U))
        eta = _node_elevation(node.estimator.config, warmup + steps)
        times, inner = np.empty(len(eta)), np.empty(len(eta))
        force = np.array([1.0, -2.0])

        def publish_only():  # the stamp and the two publications every sample needs
            stamp = _stamp(node.get_clock().now().nanoseconds)
            node._pub_first.publish(_wrench(node._msg_first, stamp, node.frame_id, force))
            node._pub_drift.publish(_wrench(node._msg_drift, stamp, node.frame_id, force))

        def empty():
            pass

        per = max(1, steps // blocks)
        floors = ([], [])
        for i, e in enumerate(eta):
            if i >= warmup and (i - warmup) % per == 0:
                for f, acc in zip((publish_only, empty), floors, strict=True):
                    acc.append(_timeit(f, per))
            node.estimator.wait_for_workers()
            msg = Float64(data=float(e))
            t0 = time.perf_counter()
            node._on_sample(msg, {"publication_sequence_number": i + 1})
            times[i] = time.perf_counter() - t0
            inner[i] = node.last_output.diagnostics.latency
        ready = node.last_output is not None and node.last_output.diagnostics.ready
        dt = node.estimator.config.time_step
        node.destroy_node()
        dispatch = _executor_dispatch(context, steps)
        events = _executor_dispatch(context, steps, "events")
        events_info = _events_message_info(context)
    finally:
        rclpy.shutdown(context=context)
    timed = times[warmup:]
    med = float(np.median(timed))
    # The estimator's own share of the same calls, and what the messages add to it.
    return {"median_us": med * 1e6, "p99_us": float(np.percentile(timed, 99)) * 1e6,
            "max_us": float(timed.max()) * 1e6, "realtime_factor": dt / med,
            "estimator_median_us": float(np.median(inner[warmup:])) * 1e6,
            "ros_median_us": float(np.median(timed - inner[warmup:])) * 1e6,
            "publish_floor_median_us": float(np.median(np.concatenate(floors[0]))) * 1e6,
            "empty_median_us": float(np.median(np.concatenate(floors[1]))) * 1e6,
            "dispatch_median_us": dispatch * 1e6,
            "events_dispatch_median_us": None if events is None else events * 1e6,
            "events_message_info": events_info,
            "ready": bool(ready)}


def _executor(context, kind: str):
    """Return a new rclpy executor in ``context``, or None where rclpy has not its kind.

    ``kind`` is "single" (SingleThreadedExecutor, the node's) or "events"
    (rclpy.experimental's EventsExecutor).
    """
    from rclpy.executors import SingleThreadedExecutor

    if kind == "single":
        return SingleThreadedExecutor(context=context)
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:
        return None
    return EventsExecutor(context=context)


def _loopback(context, executor, name: str, callback, depth: int):
    """Make a node in ``context`` subscribed to its own Float64 topic ``name`` on ``executor``.

    Keep-all to ``depth`` both ways; returns (node, publisher) once the publisher sees
    the subscription (or after 10 s).
    """
    import rclpy
    from rclpy.qos import HistoryPolicy, QoSProfile
    from std_msgs.msg import Float64

    node = rclpy.create_node(name, context=context)
    qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=depth)
    node.create_subscription(Float64, name, callback, qos)
    pub = node.create_publisher(Float64, name, qos)
    executor.add_node(node)
    deadline = time.monotonic() + 10.0
    while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)
    return node, pub


def _executor_dispatch(context, messages: int, kind: str = "single",
                       block: int = 250) -> float | None:
    """Time (s) per message an rclpy executor takes to hand queued Float64s to an empty callback.

    A node in ``context`` publishes ``block`` messages to its own subscription (keep all),
    waits until they are delivered, then times the ``spin_once`` calls that take them all
    to the callback, per message, the median over ``messages / block`` blocks. This is
    what a live node's executor adds to each sample before the callback runs, whatever
    the callback does. ``kind`` is the executor (:func:`_executor`); None without it, NaN
    when not every message reached the callback within a minute.
    """
    from std_msgs.msg import Float64

    executor = _executor(context, kind)
    if executor is None:
        return None
    taken, node = [0], None

    def callback(_msg):
        taken[0] += 1

    try:
        node, pub = _loopback(context, executor, "bench_dispatch", callback, block)
        deadline = time.monotonic()
        out, msg = [], Float64(data=0.0)
        for _ in range(max(1, messages // block)):
            start = taken[0]
            for _ in range(block):
                pub.publish(msg)
            time.sleep(0.05)  # delivered before the timing
            t0 = time.perf_counter()
            while taken[0] < start + block and time.monotonic() < deadline + 60.0:
                executor.spin_once(timeout_sec=0.0)
            out.append((time.perf_counter() - t0) / block)
            if taken[0] < start + block:
                return math.nan
        return float(np.median(out))
    finally:
        executor.shutdown()
        if node is not None:
            node.destroy_node()


def _events_message_info(context) -> bool | None:
    """Return whether rclpy's EventsExecutor calls a callback taking (message, info).

    None without that executor. rclpy 7.1.6 (Jazzy) raises SystemError from
    ``spin_once`` instead.
    """
    from std_msgs.msg import Float64

    executor = _executor(context, "events")
    if executor is None:
        return None
    seen, node = [], None
    try:
        node, pub = _loopback(context, executor, "bench_message_info",
                              lambda _msg, info: seen.append(info), 1)
        deadline = time.monotonic() + 10.0
        pub.publish(Float64(data=0.0))
        while not seen and time.monotonic() < deadline:
            try:
                executor.spin_once(timeout_sec=0.01)
            except SystemError:
                return False
        return bool(seen) and "publication_sequence_number" in seen[0]
    finally:
        executor.shutdown()
        if node is not None:
            node.destroy_node()


def node_worker_jobs(repeats: int = 3) -> dict:
    """Wall time (s) of the per-refit worker jobs of an irregular sea, and their budget.

    The 50-tone decomposition of a 20 s window and the elevation predictors' fit (the
    robust and the sharp one, 40 s of samples, the horizon of a model tuned to the 2 s
    peak), each the largest of ``repeats`` runs on this thread. A step waits for neither
    when each takes less than its budget, the ``build_delay`` of samples that a real-time
    stream gives it.
    """
    from .incident_filter import (
        PREDICTOR_SPREAD,
        PREDICTOR_WINDOW,
        ROBUST_FLOOR,
        SHARP_FLOOR,
        band,
        fit_predictors,
        kernel_span,
    )
    from .loads import EstimatorConfig
    from .wave_analysis import decompose_window

    config = EstimatorConfig(max_components=50)
    dt, wp = config.time_step, 2 * np.pi / 2.0
    eta = _node_elevation(config, round(PREDICTOR_WINDOW / dt), 0.0)
    window = eta[-round(config.identification_window / dt):]
    horizon = kernel_span(wp, 0.0, config.radius, config.gravity, dt)

    def decomposition():
        decompose_window(window, dt, 0.0, config.max_components)

    def predictor():
        fit_predictors(eta, horizon, dt, PREDICTOR_SPREAD * wp, band(wp, 0.0, config.gravity)[1],
                       (ROBUST_FLOOR, SHARP_FLOOR))

    return {"decomposition_s": float(max(_timeit(decomposition, repeats))),
            "predictor_fit_s": float(max(_timeit(predictor, repeats))),
            "budget_s": round(config.build_delay / dt) * dt}


def node_figures() -> dict:
    """Measure the node section: :data:`NODE_CASES`, the ROS callback, current switch, noise."""
    cases = node_cases()
    print("  node: estimator cases measured", file=sys.stderr)
    callback = {}
    for body in ("fixed", "free"):
        figures = node_callback_case(body)
        if figures is not None:
            callback[f"ROS callback, {body} regular"] = figures
    print("  node: ROS callback measured" if callback else "  node: no rclpy, callback skipped",
          file=sys.stderr)
    # Thread and process side by side, alternating, so that load hits both alike.
    switch = [node_switch(body, worker=w) for body in ("fixed", "free")
              for w in ("thread", "process")]
    print("  node: current switch measured", file=sys.stderr)
    noisy = [node_noisy_current(body, worker=w) for body in ("fixed", "free")
             for w in ("thread", "process")]
    print("  node: noisy current measured", file=sys.stderr)
    realtime = [node_realtime_builds(body, w) for body in ("fixed", "free")
                for w in ("thread", "process")]
    print("  node: real-time builds measured", file=sys.stderr)
    jobs = node_worker_jobs()
    print("  node: worker jobs measured", file=sys.stderr)
    sustained = node_sustained()
    print("  node: sustained rate measured", file=sys.stderr)
    return {"cases": cases, "callback": callback, "switch": switch, "noisy_current": noisy,
            "realtime_builds": realtime, "worker_jobs": jobs, "sustained": sustained}


def sweep_seconds(workers: int, points: int) -> float:
    """Wall time (s) of the paper's Figs. 3-10 sweep on ``workers`` processes."""
    t0 = time.perf_counter()
    paper_sweep(points, workers, progress=False)
    return time.perf_counter() - t0


def machine() -> dict:
    """CPU model and core count, and the BLAS libraries numpy/scipy load (threadpoolctl)."""
    model = ""
    try:
        with open("/proc/cpuinfo") as fh:
            model = next((ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")),
                         "")
    except OSError:
        pass
    blas = [{k: i.get(k) for k in ("internal_api", "version", "num_threads", "architecture")}
            for i in threadpool_info() if i.get("user_api") == "blas"]
    return {"cpu": model, "cores": os.cpu_count(), "blas": blas}


def run(scales=SCALES, sample_rate: float = 20.0, sweep_points: int = 0,
        long_run_steps: int = LONG_RUN_STEPS, node_section: bool = True) -> dict:
    """Collect every figure; the sweep only when ``sweep_points`` > 0."""
    rows = []
    with threadpool_limits(1):
        for s in scales:
            rows.append(step_figures(s))
            print(f"  {rows[-1]['panels']} panels measured", file=sys.stderr)
        paper = step_figures(1.0)
        case = one_case()
        print("  one case on both paths measured", file=sys.stderr)
        memory = long_run(1.0, long_run_steps) if long_run_steps else None
        node = node_figures() if node_section else None
    keys = ("panels", "median_us", "p99_us", "floor_us", "ratio", "matvec_us",
            "lu_path_median_us")
    out = {
        "step": [{k: r[k] for k in keys} for r in rows],
        "realtime_factor": (1.0 / sample_rate) / (paper["median_us"] * 1e-6),
        "realtime_panels": paper["panels"],
        "realtime_step_us": paper["median_us"],
        "sample_rate_hz": sample_rate,
        "factorise_ms": {str(r["panels"]): r["factorise_ms"] for r in rows},
        "fold_ms": {str(r["panels"]): r["fold_ms"] for r in rows},
        "assemble_ms": {str(r["panels"]): r["assemble_ms"] for r in rows},
        "model_mb": {str(r["panels"]): r["model_mb"] for r in rows},
        "one_case": case,
        "sweep_s": {},
    }
    if memory is not None:
        out["long_run"] = memory
    if node is not None:
        out["node"] = node
    if sweep_points:
        cores = os.cpu_count() or 1
        out["sweep_cases"] = len(paper_cases(sweep_points))
        out["sweep_s"]["1"] = sweep_seconds(1, sweep_points)
        print("  sweep on 1 process measured", file=sys.stderr)
        out["sweep_s"][str(cores)] = sweep_seconds(cores, sweep_points)
    out["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    if sweep_points:
        out["peak_rss_worker_mb"] = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    out["machine"] = machine()
    return out


def main(args) -> int:
    """Print the benchmark figures as a table or, with --json, one JSON object."""
    res = run(sweep_points=args.sweep_points, sample_rate=args.sample_rate)
    res["tables"] = bench_sweep.run(args.sweep_cases, args.sweep_workers, args.peer_python)
    if args.json:
        json.dump(res, sys.stdout)
        print()
        return 0
    print(f"{'panels':>7} {'median us':>10} {'p99 us':>9} {'floor us':>9} {'ratio':>6}"
          f" {'G.r us':>7} {'lu path us':>11} {'factorise ms':>13} {'fold ms':>8}"
          f" {'assemble ms':>12} {'N^2 MB':>7}")
    for row in res["step"]:
        n = str(row["panels"])
        print(f"{row['panels']:7d} {row['median_us']:10.1f} {row['p99_us']:9.1f}"
              f" {row['floor_us']:9.1f} {row['ratio']:6.2f} {row['matvec_us']:7.1f}"
              f" {row['lu_path_median_us']:11.1f} {res['factorise_ms'][n]:13.2f}"
              f" {res['fold_ms'][n]:8.2f} {res['assemble_ms'][n]:12.1f} {res['model_mb'][n]:7.2f}")
    print(f"real-time factor at {res['sample_rate_hz']:g} Hz, {res['realtime_panels']} panels:"
          f" {res['realtime_factor']:.0f} ({res['realtime_step_us']:.1f} us per step)")
    if "long_run" in res:
        lr = res["long_run"]
        print(f"long run, {lr['steps']} steps at {lr['panels']} panels: RSS"
              f" {lr['rss_before_mb']:.1f} -> {lr['rss_after_mb']:.1f} MB"
              f" ({lr['growth_mb']:+.1f} MB), {lr['mean_us']:.1f} us per step")
    if "node" in res:
        print(f"{'node case':38s} {'panels':>6} {'BEM/sample':>10} {'median us':>10}"
              f" {'p99 us':>9} {'max us':>9} {'real-time factor':>17} {'/ BEM step':>11}")
        for name, c in res["node"]["cases"].items():
            print(f"{name:38s} {c['panels']:6d} {c['substeps']:10d} {c['median_us']:10.1f}"
                  f" {c['p99_us']:9.1f} {c['max_us']:9.1f} {c['realtime_factor']:17.0f}"
                  f" {c['bem_ratio']:11.2f}")
        for name, c in res["node"]["callback"].items():
            print(f"{name:38s} {'':6s} {c['median_us']:10.1f} {c['p99_us']:9.1f}"
                  f" {c['max_us']:9.1f} {c['realtime_factor']:17.0f}"
                  f"  (estimator {c['estimator_median_us']:.1f}, messages"
                  f" {c['ros_median_us']:.1f})")
            print(f"  rclpy floors beside it: stamp and two wrenches published"
                  f" {c['publish_floor_median_us']:.1f} us, empty callback"
                  f" {c['empty_median_us']:.2f} us, executor hand-over of one sample"
                  f" {c['dispatch_median_us']:.1f} us")
            if c["events_dispatch_median_us"] is not None:
                print(f"  rclpy's EventsExecutor: hand-over {c['events_dispatch_median_us']:.1f}"
                      f" us; calls a callback taking the message info:"
                      f" {c['events_message_info']}")
        for sw in res["node"]["switch"]:
            print(f"current switch 0 -> {_NODE_U} m/s, {sw['body']} body, build {sw['worker']}:"
                  f" {sw['build_s']:.3f} s (budget {sw['budget_s']:.2f} s), largest step"
                  f" {sw['max_step_us']:.0f} us over {sw['switch_steps']} steps"
                  f" (one sample {sw['time_step_us']:.0f} us)")
        for nc in res["node"]["noisy_current"]:
            print(f"current {_NODE_U} +- {nc['noise_m_s']} m/s noise, {nc['body']} body, build"
                  f" {nc['worker']}:"
                  f" {nc['answered']}/{nc['steps']} samples answered, {nc['builds']} builds,"
                  f" {nc['cache_hits']} cache hits, largest step {nc['max_step_us']:.0f} us"
                  f" (median {nc['median_step_us']:.0f}; one sample"
                  f" {nc['time_step_us']:.0f} us)")
        for rt in res["node"]["realtime_builds"]:
            print(f"real time, a build every 4 s, {rt['body']} body, build {rt['worker']}:"
                  f" largest step {rt['running_max_us']:.0f} us while building"
                  f" ({rt['running_steps']} steps), {rt['idle_max_us']:.0f} us otherwise"
                  f" ({rt['idle_steps']}), {rt['late_max_us']:.0f} us waiting for a late build"
                  f" ({rt['late_steps']}); {rt['over_period_steps']}/{rt['steps']} steps"
                  f" over the sample period; {rt['builds']} builds, longest"
                  f" {rt['build_s_max']:.2f} s (budget {rt['budget_s']:.2f} s)")
        jobs = res["node"]["worker_jobs"]
        print(f"irregular sea, worker jobs per refit: 50-tone decomposition"
              f" {jobs['decomposition_s']:.3f} s, predictor fit {jobs['predictor_fit_s']:.3f} s"
              f" (budget {jobs['budget_s']:.2f} s each)")
        for name, c in res["node"]["sustained"].items():
            print(f"sustained, samples back to back, worker jobs waited for: {name}"
                  f" {c['per_sample_us']:.0f} us per sample ({c['realtime_factor']:.0f}x"
                  f" real time)")
    oc = res["one_case"]
    print(f"one case (Fn 0.07, w0 sqrt(R/g) 1, {oc['panels']} panels): time domain"
          f" {oc['time_s']:.3f} s, frequency domain {oc['frequency_s']:.3f} s,"
          f" ratio {oc['ratio']:.1f}")
    for jobs, secs in res["sweep_s"].items():
        print(f"Figs. 3-10 sweep ({res['sweep_cases']} cases) on {jobs} process(es): {secs:.1f} s")
    bench_sweep.report(res["tables"])
    print(f"peak RSS: {res['peak_rss_mb']:.0f} MB"
          + (f" (workers {res['peak_rss_worker_mb']:.0f} MB)" if "peak_rss_worker_mb" in res
             else ""))
    mach = res["machine"]
    blas = ", ".join(f"{b['internal_api']} {b['version']} ({b['architecture']})"
                     for b in mach["blas"])
    print(f"machine: {mach['cpu']}, {mach['cores']} cores; BLAS: {blas}")
    return 0
