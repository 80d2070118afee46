"""`check_recording`: recompute a recorded wave_load_node run offline and compare.

The recording's estimator parameters (the node's parameter record,
`EstimatorConfig.from_parameters`; a parameter not recorded takes its default from
:data:`cylinder_hydro.parameters.ESTIMATOR`) build a `WaveLoadEstimator`, which is fed the recorded
inputs in the recorded order: each ``wave_elevation`` message is one step, with the
latest ``current_speed`` message before it (0 m/s before any, as the node starts) and its
publish time (the node's clock at its receipt) as the arrival time. The recomputed outputs
are compared with the recorded ones, message by message:

- ``first_order``: ``wave_force/first_order``, [force.x, force.z] (N), one per sample
  once the estimate is ready;
- ``drift``: ``wave_force/drift`` (N), one per sample once its window is full;
- ``motion/pose`` (m) and ``motion/twist`` (m/s): [x, z] of the body's position and
  velocity, one per sample with a wrench for a free body.

Samples the node never received (gaps in the publication sequence numbers, marked by the
node on ``wave_elevation/lost``, std_msgs/UInt64, the count lost before the next sample)
are counted in `CheckResult.lost_samples`; a recording with lost samples does not pass,
as its outputs are not those of the stream that was published.

The node's outputs depend on the samples only, not on its worker threads' timing
(``build_delay``, :mod:`cylinder_hydro.loads`), so a faithful recording is reproduced to
the last bit on the same machine and libraries; on others, to round-off.

Limitation: a node whose estimator parameters changed during the run rebuilt its
estimator at an instant the recording does not mark; such a run is checked against its
last parameters only and does not pass.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import Any

import numpy as np

from cylinder_hydro.loads import EstimatorConfig, WaveLoadEstimator
from cylinder_hydro.parameters import ESTIMATOR, NODE_ONLY, defaults
from cylinder_hydro.recording.reader import Bag, BagError
from cylinder_hydro.topics import CURRENT, DRIFT, ELEVATION, FIRST_ORDER, LOST_SUFFIX, POSE, TWIST

NODE_ONLY_PARAMETERS = tuple(NODE_ONLY)
"""wave_load_node parameters that are not the estimator's (no effect on the numbers)."""

# Output name -> (topic relative to the node's namespace, unit, fields of [x, z]).
OUTPUTS = {
    "first_order": (FIRST_ORDER, "N", ("wrench.force.x", "wrench.force.z")),
    "drift": (DRIFT, "N", ("wrench.force.x", "wrench.force.z")),
    "motion/pose": (POSE, "m", ("pose.position.x", "pose.position.z")),
    "motion/twist": (TWIST, "m/s", ("twist.linear.x", "twist.linear.z")),
}


@dataclass(frozen=True)
class OutputDeviation:
    """Recorded against recomputed values of one output.

    Attributes
    ----------
    name : str
        ``"first_order"``, ``"drift"``, ``"motion/pose"`` or ``"motion/twist"``.
    unit : str
        Unit of the values and deviations.
    recorded : np.ndarray of shape (n, 2)
        Recorded [x, z] values, in message order.
    recomputed : np.ndarray of shape (m, 2)
        Recomputed [x, z] values, in step order.
    """

    name: str
    unit: str
    recorded: np.ndarray
    recomputed: np.ndarray

    @property
    def counts_match(self) -> bool:
        """Whether as many values were recomputed as were recorded."""
        return len(self.recorded) == len(self.recomputed)

    @property
    def difference(self) -> np.ndarray:
        """Recomputed minus recorded, shape (min(n, m), 2), in the output's unit."""
        n = min(len(self.recorded), len(self.recomputed))
        return self.recomputed[:n] - self.recorded[:n]

    @property
    def max_abs(self) -> float:
        """Largest absolute deviation of a component (unit); 0 without values."""
        d = self.difference
        return float(np.max(np.abs(d))) if d.size else 0.0

    @property
    def rms(self) -> float:
        """Root-mean-square deviation over components and messages (unit)."""
        d = self.difference
        return float(np.sqrt(np.mean(d**2))) if d.size else 0.0

    @property
    def scale(self) -> float:
        """Largest absolute recorded component (unit); 0 without values."""
        return float(np.max(np.abs(self.recorded))) if self.recorded.size else 0.0

    @property
    def relative(self) -> float:
        """`max_abs` / `scale`, or `max_abs` itself when the recorded values are all 0."""
        return self.max_abs / self.scale if self.scale > 0.0 else self.max_abs

    def passes(self, tolerance: float) -> bool:
        """Whether the counts match and `relative` <= tolerance."""
        return self.counts_match and self.relative <= tolerance


@dataclass(frozen=True)
class CheckResult:
    """Outcome of `check_recording`.

    Attributes
    ----------
    steps : int
        Elevation samples stepped.
    time_step : float
        The recorded ``time_step`` (s): sample n is at t = n time_step.
    outputs : dict of str to OutputDeviation
        The compared outputs: ``first_order`` always; ``drift`` and the motion when
        recorded or recomputed.
    notes : tuple of str
        Parameters taken at their defaults (not recorded) or ignored (unknown).
    drift_steps : np.ndarray of shape (k,)
        Step index of each recomputed drift value.
    lost_samples : int
        Elevation samples published but never received by the node (its gap marks).
    gaps : int
        Places where samples were lost.
    first_steps : np.ndarray of shape (m,)
        Step index of each recomputed first-order value (the ready steps).
    """

    steps: int
    time_step: float
    outputs: dict[str, OutputDeviation]
    notes: tuple[str, ...] = ()
    drift_steps: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    lost_samples: int = 0
    gaps: int = 0
    first_steps: np.ndarray = field(default_factory=lambda: np.zeros(0, int))

    def passes(self, tolerance: float) -> bool:
        """Whether no sample was lost and every output passes (`OutputDeviation.passes`)."""
        return self.lost_samples == 0 and all(o.passes(tolerance) for o in self.outputs.values())


def _field(message: Any, path: str) -> float:
    for name in path.split("."):
        message = getattr(message, name)
    return float(message)


def _topics(bag: Bag) -> tuple[str, str, dict[str, str]]:
    """Return the elevation topic, the current topic and the output topics of a recording."""
    elevations = [c.topic for c in bag.channels
                  if PurePosixPath(c.topic).name == ELEVATION]
    if len(elevations) != 1:
        raise BagError(f"{bag.path}: {len(elevations)} {ELEVATION} topics, expected one "
                       "(not a wave_load_node recording?)")
    namespace = str(PurePosixPath(elevations[0]).parent).rstrip("/")
    outputs = {name: f"{namespace}/{topic}" for name, (topic, _, _) in OUTPUTS.items()}
    return elevations[0], f"{namespace}/{CURRENT}", outputs


def estimator_config(parameters: dict[str, Any]) -> tuple[EstimatorConfig, tuple[str, ...]]:
    """Return the estimator config of recorded node parameters, and notes on what was odd.

    Parameters
    ----------
    parameters : dict
        The node's recorded parameters (`Bag.parameters`).

    Returns
    -------
    (EstimatorConfig, tuple of str)
        The config; notes naming parameters not recorded (defaults used) and recorded
        ones this version does not know (ignored).

    Raises
    ------
    ValueError
        If a recorded value is invalid for the estimator.
    """
    known = {k: v for k, v in parameters.items() if k in ESTIMATOR}
    unknown = sorted(set(parameters) - set(ESTIMATOR) - set(NODE_ONLY_PARAMETERS))
    default = defaults(ESTIMATOR)
    config = EstimatorConfig.from_parameters({**default, **known})
    notes = []
    missing = [n for n in ESTIMATOR if n not in known]
    if missing:
        notes.append("not recorded, defaults used: "
                     + ", ".join(f"{n} = {default[n]!r}" for n in missing))
    if unknown:
        notes.append(f"recorded but not estimator parameters here, ignored: {', '.join(unknown)}")
    return config, tuple(notes)


def check_recording(bag: Bag) -> CheckResult:
    """Recompute a wave_load_node recording offline; see the module docstring.

    Parameters
    ----------
    bag : Bag
        An open, complete bag (`open_bag`) recorded by wave_load_node.

    Returns
    -------
    CheckResult
        Recorded and recomputed outputs; judge them with `CheckResult.passes`.

    Raises
    ------
    BagError
        If the bag is truncated, damaged, holds no parameter record or no single
        elevation topic.
    ValueError
        If the recorded parameters are invalid for the estimator.
    """
    if bag.truncated:
        raise BagError(f"{bag.truncation}: a cut recording cannot be checked")
    parameters = bag.parameters
    if not parameters:
        raise BagError(f"{bag.path}: no wave_load_node parameter record: not a node recording")
    elevation, current_topic, output_topics = _topics(bag)
    lost_topic = f"{elevation}/{LOST_SUFFIX}"
    config, notes = estimator_config(parameters)
    by_topic = {topic: name for name, topic in output_topics.items()}
    recorded: dict[str, list[list[float]]] = {name: [] for name in OUTPUTS}
    recomputed: dict[str, list[list[float]]] = {name: [] for name in OUTPUTS}
    drift_steps, first_steps = [], []
    current = 0.0
    steps = lost = gaps = 0
    topics = [elevation, current_topic, lost_topic, *output_topics.values()]
    with WaveLoadEstimator(config) as estimator:
        for message in bag.messages(topics):
            if message.topic == lost_topic:
                lost += message.message.data
                gaps += 1
            elif message.topic == current_topic:
                current = message.message.data
            elif message.topic == elevation:
                out = estimator.step(message.message.data, current,
                                     received=message.publish_time_ns * 1e-9)
                ready = out.diagnostics.ready
                if ready:
                    recomputed["first_order"].append(list(out.first_order))
                    first_steps.append(steps)
                if out.drift is not None:
                    recomputed["drift"].append(list(out.drift))
                    drift_steps.append(steps)
                if ready and out.motion is not None:
                    recomputed["motion/pose"].append(list(out.motion.position))
                    recomputed["motion/twist"].append(list(out.motion.velocity))
                steps += 1
            else:
                name = by_topic[message.topic]
                _, _, paths = OUTPUTS[name]
                recorded[name].append([_field(message.message, p) for p in paths])
    outputs = {
        name: OutputDeviation(
            name, unit,
            np.array(recorded[name], float).reshape(-1, 2),
            np.array(recomputed[name], float).reshape(-1, 2),
        )
        for name, (_, unit, _) in OUTPUTS.items()
        if name == "first_order" or recorded[name] or recomputed[name]
    }
    return CheckResult(steps, config.time_step, outputs, notes, np.array(drift_steps, int),
                       lost, gaps,
                       np.array(first_steps, int))


def format_report(result: CheckResult, tolerance: float) -> list[str]:
    """Return the lines of a check's report: one per output, then the verdict.

    Parameters
    ----------
    result : CheckResult
        What `check_recording` returned.
    tolerance : float
        Largest relative deviation (`OutputDeviation.relative`) accepted.
    """
    lines = [f"{result.steps} elevation samples stepped "
             f"(time step {result.time_step:g} s)"]
    lines += [f"note: {note}" for note in result.notes]
    lines.append(f"{'output':<13} {'recorded':>8} {'recomputed':>10} {'largest dev.':>13} "
                 f"{'rms dev.':>11} {'relative':>9}  unit")
    for o in result.outputs.values():
        lines.append(
            f"{o.name:<13} {len(o.recorded):>8} {len(o.recomputed):>10} {o.max_abs:>13.3e} "
            f"{o.rms:>11.3e} {o.relative:>9.2e}  {o.unit}"
            + ("" if o.passes(tolerance) else "  FAIL")
        )
    failed = [o.name for o in result.outputs.values() if not o.passes(tolerance)]
    if result.lost_samples:
        lines.append(f"FAIL: {result.lost_samples} elevation samples lost before the node "
                     f"(at {result.gaps} places in the publication sequence)")
    if failed:
        lines.append(f"FAIL: {', '.join(failed)} beyond the relative tolerance {tolerance:g}"
                     " or with a different count")
    elif not result.lost_samples:
        lines.append(f"ok: every output within the relative tolerance {tolerance:g}")
    return lines


def plot_check(result: CheckResult, path: str | Path) -> Path:
    """Write a PNG of recorded against recomputed forces, and their deviation.

    Parameters
    ----------
    result : CheckResult
        What `check_recording` returned.
    path : str or Path
        The PNG file to write.

    Returns
    -------
    Path
        The file written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    dt = result.time_step
    first = result.outputs["first_order"]
    drift = result.outputs.get("drift")
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 7))
    t_first = dt * result.first_steps
    n_first = min(len(t_first), len(first.recorded))
    for k, (ax, label) in enumerate(zip(axes[:2], ("Fx", "Fz"), strict=True)):
        ax.plot(t_first[:n_first], first.recorded[:n_first, k], color="C0",
                lw=2.5, alpha=0.5, label=f"{label} first order, recorded")
        ax.plot(t_first, first.recomputed[:, k], "--",
                color="C0", lw=1, label=f"{label} first order, recomputed")
        if drift is not None and len(drift.recomputed):
            t_drift = dt * result.drift_steps
            n = min(len(t_drift), len(drift.recorded))
            ax.plot(t_drift[:n], drift.recorded[:n, k], color="C1", lw=2.5, alpha=0.5,
                    label=f"{label} drift, recorded")
            ax.plot(t_drift, drift.recomputed[:, k], "--", color="C1", lw=1,
                    label=f"{label} drift, recomputed")
        ax.set_ylabel(f"{label} (N)")
        ax.legend(loc="lower left", fontsize=7)
    d = first.difference
    axes[2].plot(t_first[:len(d)], d[:, 0], label="Fx")
    axes[2].plot(t_first[:len(d)], d[:, 1], label="Fz")
    axes[2].set_ylabel("recomputed - recorded (N)")
    axes[2].set_xlabel("t (s), sample time")
    axes[2].legend(loc="lower left", fontsize=7)
    fig.suptitle("cylinder-hydro check: recorded vs recomputed wave forces")
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main(args: Any) -> int:
    """Run ``cylinder-hydro check``: print the report, write the PNG, return the status.

    Parameters
    ----------
    args : argparse.Namespace
        ``file`` (bag path), ``tolerance`` (relative, > 0), ``plot`` (PNG path or None).

    Returns
    -------
    int
        0 when every output is within the tolerance, 1 when one is not, 2 when the bag
        cannot be read or is not a complete node recording (one line on stderr).
    """
    import sys

    from cylinder_hydro.recording.reader import open_bag

    try:
        with open_bag(args.file) as bag:
            result = check_recording(bag)
    except BagError as error:
        print(f"cylinder-hydro check: error: {error}", file=sys.stderr)
        return 2
    for line in format_report(result, args.tolerance):
        print(line)
    if args.plot:
        print(f"figure: {plot_check(result, args.plot)}")
    return 0 if result.passes(args.tolerance) else 1
