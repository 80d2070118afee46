"""Soak benchmark: a long run of `WaveLoadEstimator` with flat memory and step time.

``cylinder-hydro soak`` steps the estimator ``steps`` times (100,000 by default:
83 minutes of simulated time at 20 samples per second) with a regular wave of
amplitude 0.1 m at 3 rad/s (intrinsic) in a current of 0.2 m/s, identified
from the stream as the node does, and prints at ``reports`` evenly spaced
points the resident set size (MiB) and the mean and largest step time (ms) of
the steps since the previous point. A leak shows as a growing RSS, a slowdown
as a growing step time. Progress goes to stderr.

With ``record`` (``--record PATH``), the samples go through a `WaveLoadNode` instead, in a
private rclpy context and without an executor (its elevation callback called directly,
each sample with the next publication sequence number), which publishes and records to
PATH as in a run; the recording is then read back and every sample, wrench and drift
message counted against what the node produced. Recording and counting need the ``ros``
extra.
"""

from __future__ import annotations

import math
import resource
import sys
import time
from dataclasses import dataclass

import numpy as np

from .loads import EstimatorConfig, WaveLoadEstimator
from .wave_signals import elevation, regular

AMPLITUDE, FREQUENCY, CURRENT = 0.1, 3.0, 0.2  # m, rad/s (intrinsic), m/s


def rss_mib() -> float:
    """Return the resident set size of this process (MiB), from /proc or getrusage."""
    try:
        with open("/proc/self/statm") as statm:
            pages = int(statm.read().split()[1])
        return pages * resource.getpagesize() / 2**20
    except (OSError, ValueError, IndexError):  # not Linux: the peak instead
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**10


@dataclass(frozen=True)
class Report:
    """One row of the soak output.

    Attributes
    ----------
    step : int
        Steps done.
    sim_time : float
        Simulated time (s).
    rss : float
        Resident set size (MiB).
    mean_ms, max_ms : float
        Mean and largest wall time of one step since the previous report (ms).
    """

    step: int
    sim_time: float
    rss: float
    mean_ms: float
    max_ms: float


@dataclass(frozen=True)
class RecordingCount:
    """What a soak's recording holds against what the node produced.

    Attributes
    ----------
    path : str
        The recording.
    size_mib : float
        Its size (MiB).
    truncated : bool
        Whether it lacks its summary (it must not: the node closed it).
    counts : dict of str to (int, int)
        Per topic (elevation, first-order and drift wrenches, loss marks): messages
        recorded, messages produced.
    """

    path: str
    size_mib: float
    truncated: bool
    counts: dict[str, tuple[int, int]]

    @property
    def complete(self) -> bool:
        """Whether the file is closed and every message produced is in it."""
        return not self.truncated and all(r == p for r, p in self.counts.values())


class _NodeStepper:
    """Steps a recording `WaveLoadNode` as `WaveLoadEstimator.step` is called in the soak."""

    def __init__(self, config: EstimatorConfig, record: str):
        import rclpy
        from rclpy.parameter import Parameter
        from std_msgs.msg import Float64

        from .ros.wave_load_node import DECLARED, WaveLoadNode

        self._float64 = Float64
        self.context = rclpy.Context()
        rclpy.init(context=self.context, args=[])
        values = {**config.to_parameters(), "record_path": record}
        self.node = WaveLoadNode(
            block_on_build=True, context=self.context,
            parameter_overrides=[Parameter(k, value=v) for k, v in values.items()
                                 if k in DECLARED],
        )
        self.samples = self.wrenches = self.drifts = 0

    def step(self, eta: float, current: float):
        if self.samples == 0:
            self.node._on_current(self._float64(data=current))
        self.samples += 1
        self.node._on_sample(self._float64(data=eta),
                             {"publication_sequence_number": self.samples})
        out = self.node.last_output
        self.wrenches += out.diagnostics.ready  # published once the estimate is ready
        self.drifts += out.drift is not None
        return out

    def close(self) -> None:
        import rclpy

        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def count_recording(path: str, samples: int, wrenches: int, drifts: int) -> RecordingCount:
    """Count a soak recording's messages against those produced; see `RecordingCount`."""
    import os

    from .recording import open_bag
    from .topics import DRIFT, ELEVATION, FIRST_ORDER, LOST_SUFFIX

    produced = {f"/{ELEVATION}": samples, f"/{FIRST_ORDER}": wrenches,
                f"/{DRIFT}": drifts, f"/{ELEVATION}/{LOST_SUFFIX}": 0}
    with open_bag(path) as bag:
        recorded = {c.topic: c.message_count for c in bag.channels}
        truncated = bag.truncated
    counts = {topic: (recorded.get(topic, 0), n) for topic, n in produced.items()}
    return RecordingCount(path, os.path.getsize(path) / 2**20, truncated, counts)


def run(steps: int = 100_000, reports: int = 20, rate: float = 20.0, progress=None,
        record: str | None = None):
    """Step the estimator (or, recording, the node) ``steps`` times; return the reports.

    Parameters
    ----------
    steps : int
        Elevation samples (>= reports).
    reports : int
        Report rows (>= 1).
    rate : float
        Samples per second (Hz): the time step is 1 / rate.
    progress : callable, optional
        Called with each `Report` as it is made.
    record : str, optional
        Record through a `WaveLoadNode` to this ``.mcap`` file or bag directory.

    Returns
    -------
    (list of Report, RecordingCount or None)
        The reports; the recording's count when recording.

    Raises
    ------
    ValueError
        For steps < reports or reports < 1.
    """
    if reports < 1 or steps < reports:
        raise ValueError(f"need steps >= reports >= 1, got steps={steps}, reports={reports}")
    dt = 1.0 / rate
    comps = regular(AMPLITUDE, FREQUENCY)
    config = EstimatorConfig(time_step=dt, identification_window=6.0, drift_window=10.0)
    ends = np.linspace(0, steps, reports + 1).round().astype(int)[1:]
    out, durations, k = [], [], 0
    est = (WaveLoadEstimator(config, block_on_build=True) if record is None
           else _NodeStepper(config, record))
    try:
        for n in range(steps):
            eta = elevation(comps, n * dt, CURRENT)
            start = time.perf_counter()
            result = est.step(eta, CURRENT)
            durations.append(time.perf_counter() - start)
            if not np.all(np.isfinite(result.first_order)):
                raise RuntimeError(f"non-finite force at step {n}")
            if n + 1 == ends[k]:
                d = np.array(durations)
                out.append(Report(n + 1, (n + 1) * dt, rss_mib(), 1e3 * d.mean(),
                                  1e3 * d.max()))
                durations.clear()
                if progress is not None:
                    progress(out[-1])
                k += 1
    finally:
        est.close()
    if record is None:
        return out, None
    return out, count_recording(record, est.samples, est.wrenches, est.drifts)


def main(args) -> int:
    """Run the soak for ``args.steps`` steps; print the table and a summary; return 0."""
    total = args.steps
    wall0 = time.perf_counter()

    def progress(r: Report) -> None:
        elapsed = time.perf_counter() - wall0
        eta_s = elapsed * (total - r.step) / r.step
        print(f"soak: {r.step}/{total} steps ({100 * r.step / total:.0f} %), "
              f"{elapsed:.0f} s elapsed, ~{eta_s:.0f} s left", file=sys.stderr, flush=True)
        print(f"{r.step:>9} {r.sim_time:>11.1f} {r.rss:>9.1f} {r.mean_ms:>9.3f} "
              f"{r.max_ms:>9.3f}", flush=True)

    print(f"{'step':>9} {'sim time s':>11} {'RSS MiB':>9} {'mean ms':>9} {'max ms':>9}")
    rows, recording = run(total, args.reports, progress=progress, record=args.record)
    # Past the first report (identification, model build, warm-up): growth should be nil.
    settled = rows[1:] if len(rows) > 2 else rows
    rss = [r.rss for r in settled]
    means = [r.mean_ms for r in settled]
    print(f"RSS after first report: {rss[0]:.1f} MiB -> {rss[-1]:.1f} MiB "
          f"(max {max(rss):.1f}); mean step time {means[0]:.3f} -> {means[-1]:.3f} ms "
          f"(spread {min(means):.3f}-{max(means):.3f}); wall "
          f"{time.perf_counter() - wall0:.0f} s; real-time factor "
          f"{rows[-1].sim_time / max(time.perf_counter() - wall0, 1e-9):.1f}")
    if recording is not None:
        counted = ", ".join(f"{name} {got}/{made}" for name, (got, made)
                            in recording.counts.items())
        print(f"recording {recording.path}: {recording.size_mib:.1f} MiB, "
              f"{'closed' if not recording.truncated else 'TRUNCATED'}; recorded/produced: "
              f"{counted}; {'nothing lost' if recording.complete else 'MESSAGES MISSING'}")
    if not all(math.isfinite(v) for v in rss + means):
        return 1
    return 0 if recording is None or recording.complete else 1
