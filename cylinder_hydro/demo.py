"""The demonstration run: wave_source and wave_load_node in one process, recorded.

What the product is for, in one short run as fast as the nodes go: an irregular (JONSWAP)
sea on the restrained cylinder, and a current that changes during the run. The load node
runs on simulated time: before each sample the demo publishes /clock with the sample's
time t_n = n / rate, as ``ros2 bag play --clock`` would, so that every output is stamped,
and recorded, at the time of its sample. The run is recorded to MCAP; the demo reads the
recording back and prints a summary table and writes a PNG of the node's forces beside
the linear answer they should match: the sum over the source's wave components of the
exciting force per unit amplitude (`cylinder_hydro.coefficients.exciting_force`, offline,
at each component's frequency and the current of the time) times its elevation. That
answer holds in each current once the waves of the change have passed; right after a
change it does not exist (the flow is not periodic), and the table compares each current
from the time the node's output comes from a model of that current on (its diagnostics).
The load node runs at a latency of one peak period for a sea (``--latency``): it then
forecasts little of the wave. rclpy is imported only here, so the rest of the command
line works without ROS.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass

import numpy as np


def demo_latency(args) -> float:
    """Return the load node's latency (s): ``--latency``, else a sea's peak period, else 0."""
    if args.latency is not None:
        return float(args.latency)
    return float(args.tp) if args.kind == "jonswap" else 0.0


def _nodes(args, bag_path):
    """Create the context, the two nodes and an executor for the demo."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from .ros.wave_load_node import WaveLoadNode
    from .ros.wave_source import WaveSource

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=args.domain_id)
    source = WaveSource(start_timer=False, context=context, parameter_overrides=[
        Parameter("kind", value=args.kind),
        Parameter("amplitude", value=args.amplitude),
        Parameter("frequency", value=args.frequency),
        Parameter("amplitude2", value=0.6 * args.amplitude),
        Parameter("frequency2", value=1.25 * args.frequency),
        Parameter("hs", value=args.hs),
        Parameter("tp", value=args.tp),
        Parameter("n_components", value=args.components),
        Parameter("rate", value=args.rate),
        Parameter("current_schedule", value=[float(v) for v in args.current_schedule]),
    ])
    irregular = args.kind != "regular"
    load = WaveLoadNode(block_on_build=True, context=context, parameter_overrides=[
        Parameter("use_sim_time", value=True),
        Parameter("time_step", value=1.0 / args.rate),
        Parameter("record_path", value=str(bag_path)),
        Parameter("drift_window", value=args.drift_window),
        Parameter("identification_window", value=8.0 if irregular else 6.0),
        Parameter("max_components", value=6 if irregular else 1),
        Parameter("latency", value=demo_latency(args)),
    ])
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(source)
    executor.add_node(load)
    return context, source, load, executor


def _spin_until(executor, condition, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise RuntimeError(f"{what} within {timeout} s")
        executor.spin_once(timeout_sec=0.02)


def _run(args, bag_path):
    """Run the nodes for the demo's samples; return (load node's latencies (s), wall s)."""
    import rclpy
    from builtin_interfaces.msg import Time
    from rosgraph_msgs.msg import Clock
    from threadpoolctl import threadpool_limits

    from .ros.interface import CLOCK_QOS
    from .topics import CLOCK, ELEVATION

    context, source, load, executor = _nodes(args, bag_path)
    clock = source.create_publisher(Clock, CLOCK, CLOCK_QOS)
    # BLAS on one thread, as wave_load_node's main() runs it (docs/benchmarks.md).
    limits = threadpool_limits(limits=1, user_api="blas")
    try:
        _spin_until(executor, lambda: load.count_publishers(ELEVATION) >= 1
                    and source.count_subscribers(ELEVATION) >= 1
                    and clock.get_subscription_count() >= 1, 30.0,
                    "wave_source and wave_load_node did not connect")
        n_samples = round(args.duration * args.rate)
        step_ns = round(1e9 / args.rate)
        start = time.perf_counter()
        for n in range(n_samples):
            t_ns = n * step_ns
            msg = Clock(clock=Time(sec=t_ns // 10**9, nanosec=t_ns % 10**9))

            def has_time(msg=msg, t_ns=t_ns):
                if load.get_clock().now().nanoseconds == t_ns:
                    return True
                clock.publish(msg)
                return False

            _spin_until(executor, has_time, 10.0, f"the load node did not take t = {t_ns} ns")
            source.publish_next()
            _spin_until(executor, lambda n=n: load.samples >= n + 1, 10.0,
                        f"sample {n} was not processed")
        wall = time.perf_counter() - start
        end = time.monotonic() + 0.3  # the last outputs reach the recording node's peers
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        latencies = np.array(load.latencies)
    finally:
        limits.unregister()
        executor.shutdown()
        load.destroy_node()  # closes the recording
        source.destroy_node()
        rclpy.try_shutdown(context=context)
    return latencies, wall


@dataclass(frozen=True)
class Series:
    """The demo's recording, on its sample-time axis (s).

    Attributes
    ----------
    t_eta, eta : np.ndarray
        Elevation sample times (s, the log times) and values (m).
    t_current, current : np.ndarray
        Current message times (s) and speeds (m/s).
    t_first, first : np.ndarray
        First-order wrench stamps (s) and [Fx, Fz] (N), from the first ready sample on.
    t_drift, drift : np.ndarray
        Drift wrench stamps (s) and [Fx, Fz] (N).
    clock : np.ndarray
        Recorded /clock times (s).
    t_model, model_current : np.ndarray
        Diagnostics stamps (s) and the current of the model output then (m/s, NaN
        before a model).
    """

    t_eta: np.ndarray
    eta: np.ndarray
    t_current: np.ndarray
    current: np.ndarray
    t_first: np.ndarray
    first: np.ndarray
    t_drift: np.ndarray
    drift: np.ndarray
    clock: np.ndarray
    t_model: np.ndarray
    model_current: np.ndarray


def read_series(bag_path) -> Series:
    """Read the demo's recording back (times in s)."""
    from .recording import open_bag
    from .topics import CLOCK, CURRENT, DIAGNOSTICS, DRIFT, ELEVATION, FIRST_ORDER

    def stamp(m):
        return m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec

    def forces(messages):
        return np.array([[m.wrench.force.x, m.wrench.force.z] for m in messages]).reshape(-1, 2)

    with open_bag(bag_path) as bag:
        eta = list(bag.messages([f"/{ELEVATION}"]))
        current = list(bag.messages([f"/{CURRENT}"]))
        first = [m.message for m in bag.messages([f"/{FIRST_ORDER}"])]
        drift = [m.message for m in bag.messages([f"/{DRIFT}"])]
        clock = [m.message.clock for m in bag.messages([CLOCK])]
        diagnostics = [m.message for m in bag.messages([f"/{DIAGNOSTICS}"])]
    model = [float({kv.key: kv.value for kv in d.status[0].values}["model current (m/s)"])
             for d in diagnostics]
    return Series(
        t_eta=np.array([1e-9 * m.log_time_ns for m in eta]),
        eta=np.array([m.message.data for m in eta]),
        t_current=np.array([1e-9 * m.log_time_ns for m in current]),
        current=np.array([m.message.data for m in current]),
        t_first=np.array([stamp(m) for m in first]),
        first=forces(first),
        t_drift=np.array([stamp(m) for m in drift]),
        drift=forces(drift),
        clock=np.array([c.sec + 1e-9 * c.nanosec for c in clock]),
        t_model=np.array([stamp(d) for d in diagnostics]),
        model_current=np.array(model),
    )


def settled_from(s: Series, t0: float, u: float, resolution: float) -> float | None:
    """Return the first time (s) from t0 on at which the output's model is of current u.

    The model of a new current is built, warmed up and blended in after the filtered
    current has reached it (:mod:`cylinder_hydro.model_pool`); before that the output
    is the old current's model's. ``resolution`` is the node's current resolution (m/s).
    None when no model of u is output after t0.
    """
    on = (s.t_model >= t0) & (np.abs(s.model_current - u) <= resolution * (1 + 1e-9))
    return float(s.t_model[on][0]) if on.any() else None


def linear_answer(components, schedule, t, length: float = 1.0, **physics):
    """Return the linear force [Fx, Fz] (N) of a restrained cylinder at times t (s).

    Sum over the components of Re[X(w0, U) a exp(i theta(t))], X the offline exciting
    force (N/m per m, the frequency-domain path, :mod:`cylinder_hydro.frequency_domain`)
    at the component's intrinsic frequency w0 and the current U of
    each segment of ``schedule``, theta the component's phase as the source makes it
    (:func:`cylinder_hydro.wave_signals.schedule_elevation`); also the elevation
    (m) this sum stands for, to compare with the recorded one.

    Parameters
    ----------
    components : list of WaveComponent
        The source's waves.
    schedule : CurrentSchedule
        The source's current.
    t : np.ndarray
        Sample times (s).
    length : float
        Cylinder length (m).
    **physics
        radius (m), g (m/s^2), rho (kg/m^3), as the load node's.

    Returns
    -------
    (np.ndarray of shape (n, 2), np.ndarray of shape (n,))
        The force (N) and the elevation (m).
    """
    from .coefficients import Case
    from .frequency_domain import solve_frequency_domain
    from .physics import WATER

    radius, g = physics.get("radius", WATER.hull.radius), physics.get("g", WATER.g)
    speeds = sorted({u for _, u in schedule.segments})
    cases = [Case.nondimensional(c.w0 * np.sqrt(radius / g), u / np.sqrt(g * radius),
                                 radius=radius, g=g, rho=physics.get("rho", WATER.rho))
             for u in speeds for c in components]
    # The harmonic solve: no run, no fit, a few hundredths of a second a case.
    X = np.array([solve_frequency_domain(c).exciting for c in cases])
    X = X.reshape(len(speeds), len(components), 2)
    u_t = np.asarray(schedule.speed(t), float)
    x_t = np.asarray(schedule.displacement(t), float)
    force, eta = np.zeros((len(t), 2)), np.zeros(len(t))
    for i, u in enumerate(speeds):
        on = u_t == u
        for j, c in enumerate(components):
            # The source's phase-continuous wave (wave_signals.schedule_elevation): it keeps
            # its wavenumber k = w0^2 / g, its phase is w0 t + k X(t) + p.
            e = c.amplitude * np.exp(1j * (c.w0 * t[on] + c.w0**2 / g * x_t[on] + c.phase))
            eta[on] += e.real
            force[on] += (X[i, j][None, :] * e[:, None]).real * length
    return force, eta


def _figure(path, s: Series, t_lin, linear, changes, takeovers, title):
    """Plot the run to ``path``: elevation and current, forces beside the linear answer, drift.

    ``changes`` are the current's change times (s), ``takeovers`` the (time s, current
    m/s) from which the output comes from a model of each later current.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 1, sharex=True, figsize=(9, 8.5),
                             gridspec_kw={"height_ratios": [1, 1.3, 1.3, 0.9]})
    ax = axes[0]
    ax.plot(s.t_eta, s.eta, color="k", lw=0.8)
    ax.set_ylabel("elevation (m)")
    twin = ax.twinx()
    twin.step(s.t_current, s.current, where="post", color="C2")
    twin.set_ylabel("current (m/s)", color="C2")
    for k, (ax, name) in enumerate(zip(axes[1:3], ("Fx (sway)", "Fz (heave)"), strict=True)):
        ax.plot(t_lin, linear[:, k], color="0.6", lw=2.2, label="linear answer (offline)")
        ax.plot(s.t_first, s.first[:, k], color=f"C{k}", lw=0.9, label="wave_load_node")
        ax.set_ylabel(f"{name} (N)")
        ax.legend(loc="lower left", fontsize=8, ncol=2)
    ax = axes[3]
    if len(s.drift):
        ax.plot(s.t_drift, s.drift[:, 0], label="Fx drift")
        ax.plot(s.t_drift, s.drift[:, 1], label="Fz drift")
        ax.legend(loc="lower left", fontsize=8, ncol=2)
    ax.set_ylabel("drift (N)")
    ax.set_xlabel("t (s), sample time (the stamps)")
    for ax in axes:
        for t_change in changes:
            ax.axvline(t_change, color="C2", ls=":", lw=1)
    if len(s.t_first):
        axes[1].axvline(s.t_first[0], color="k", ls="--", lw=0.8)
        axes[1].annotate(" first wrench", (s.t_first[0], axes[1].get_ylim()[1]),
                         va="top", fontsize=8)
    for t_in, u in takeovers:
        for ax in axes[1:3]:
            ax.axvline(t_in, color="C2", ls="--", lw=0.8)
        axes[1].annotate(f" model of {u:g} m/s", (t_in, axes[1].get_ylim()[1]),
                         va="top", fontsize=8, color="C2")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _free_path(directory, stem, suffix):
    path = directory / f"{stem}{suffix}"
    k = 1
    while path.exists():
        path = directory / f"{stem}_{k}{suffix}"
        k += 1
    return path


def _rms(x):
    return float(np.sqrt(np.mean(np.square(x)))) if len(x) else float("nan")


def main(args) -> int:
    """Run the demo with the parsed ``cylinder-hydro demo`` arguments; return the exit status."""
    try:
        import rclpy  # noqa: F401
    except ImportError:
        print("cylinder-hydro demo: rclpy is not importable (install the 'ros' extra)",
              file=sys.stderr)
        return 2
    from pathlib import Path

    from .loads import EstimatorConfig
    from .ros.wave_source import make_signal

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print(f"cylinder-hydro demo: writing to {out.resolve()}", flush=True)
    bag_path = _free_path(out, "demo", ".mcap")
    schedule_values = [float(v) for v in args.current_schedule]
    latencies, wall = _run(args, bag_path)
    dt = 1.0 / args.rate
    s = read_series(bag_path)
    start_ref = time.perf_counter()
    components, schedule = make_signal({
        "kind": args.kind, "amplitude": args.amplitude, "frequency": args.frequency,
        "phase": 0.0, "amplitude2": 0.6 * args.amplitude, "frequency2": 1.25 * args.frequency,
        "phase2": 0.0, "hs": args.hs, "tp": args.tp, "gamma": 3.3,
        "n_components": args.components, "seed": 0, "current": 0.0,
        "current_schedule": schedule_values, "current_interpolation": "step",
    })
    t_source = np.arange(len(s.eta)) * dt  # t_n as the source computes it
    linear, eta_lin = linear_answer(components, schedule, t_source)
    wall_ref = time.perf_counter() - start_ref
    changes = [t0 for t0, _ in schedule.segments[1:]]
    png = _free_path(out, "demo_forces", ".png")
    title = (f"cylinder-hydro demo: {args.kind} sea"
             + (f" (Hs {args.hs} m, Tp {args.tp} s, {args.components} components)"
                if args.kind == "jonswap" else "")
             + ", current " + " -> ".join(f"{u:g}" for _, u in schedule.segments) + " m/s")
    resolution = EstimatorConfig().current_resolution
    settled = [settled_from(s, t0, u, resolution) for t0, u in schedule.segments]
    _figure(png, s, s.t_eta, linear, changes,
            [(t, u) for t, (t0, u) in zip(settled, schedule.segments, strict=True)
             if t is not None and t0 > 0], title)

    gaps = np.diff(s.t_eta)
    rows = [
        ("samples", f"{len(s.eta)}"),
        ("simulated time (s)", f"{len(s.eta) * dt:.2f}"),
        ("wall time of the node run (s)", f"{wall:.2f}"),
        ("real-time factor", f"{len(s.eta) * dt / wall:.1f}"),
        ("sample spacing in the recording (s)",
         f"{gaps.min():.6g} to {gaps.max():.6g}" if len(gaps) else "-"),
        ("/clock messages recorded", f"{len(s.clock)}"),
        ("first wrench at (s)", f"{s.t_first[0]:.2f}" if len(s.t_first) else "none"),
        ("wrenches published", f"{len(s.first)}"),
        ("linear answer, offline (s wall)", f"{wall_ref:.2f}"),
        ("its elevation vs the recorded, max (m)", f"{np.max(np.abs(eta_lin - s.eta)):.2g}"),
    ]
    rows.append(("latency of the load node (s)", f"{demo_latency(args):g}"))
    index = np.round(s.t_first / dt).astype(int)
    bounds = [t0 for t0, _ in schedule.segments] + [np.inf]
    for (t0, u), t1, lo in zip(schedule.segments, bounds[1:], settled, strict=True):
        end = min(t1, len(s.eta) * dt)
        if lo is None or lo >= end:
            rows.append((f"U = {u:g} m/s from t = {t0:g} s: node vs linear",
                         f"its model not in use by t = {end:g} s"))
            continue
        on = (s.t_first >= lo) & (s.t_first < t1)
        if on.any():
            lo = max(lo, float(s.t_first[on][0]))
        node, lin = s.first[on], linear[index[on]]
        label = f"U = {u:g} m/s, its model in use, t in [{lo:g}, {end:g}) s"
        if not on.any():
            rows.append((f"{label}: node vs linear", "no wrench there"))
            continue
        for k, name in enumerate(("Fx", "Fz")):
            rows.append((f"{label}: {name} rms node / linear (N)",
                         f"{_rms(node[:, k]):.4g} / {_rms(lin[:, k]):.4g}, rms difference "
                         f"{_rms(node[:, k] - lin[:, k]) / _rms(lin[:, k]):.0%} of linear"))
    if len(s.drift):
        rows += [("drift at the end, Fx / Fz (N)", f"{s.drift[-1, 0]:.4g} / {s.drift[-1, 1]:.4g}")]
    else:
        rows += [("drift", "not published (window not full or not available)")]
    rows += [
        ("step latency median / p99 (ms)",
         f"{1e3 * np.median(latencies):.3f} / {1e3 * np.percentile(latencies, 99):.3f}"),
        ("step budget (ms)", f"{1e3 * dt:.1f}"),
        ("recording", str(bag_path)),
        ("figure", str(png)),
    ]
    width = max(len(k) for k, _ in rows)
    for key, value in rows:
        print(f"{key:<{width}}  {value}")
    return 0
