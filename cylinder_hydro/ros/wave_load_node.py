"""``wave_load_node``: wave loads on the cylinder from a stream of incident-wave elevation.

Topics (names relative to the node's namespace):

- subscribes ``wave_elevation`` (std_msgs/Float64, m): one sample per ``time_step``, each
  sample one or more BEM steps (``min_steps_per_period``; reliable, keep-all,
  `interface.ELEVATION_QOS`); samples lost on the way are counted from the publication
  sequence numbers (`sequence.SequenceGaps`),
  reported as ERROR diagnostics and marked in the recording;
- subscribes ``current_speed`` (std_msgs/Float64, m/s): the latest value is used; 0 until
  one arrives;
- publishes ``wave_force/first_order`` (geometry_msgs/WrenchStamped, N, frame
  ``frame_id``): the first-order wave force on the whole length, force.x along the
  current and the waves, force.z up; torques zero (the force passes through the axis);
  one message per elevation sample once the estimate is ready (the wave identified and
  the model past its ramp), none before;
- publishes ``wave_force/drift`` (geometry_msgs/WrenchStamped, N): the mean second-order
  force over ``drift_window`` seconds of ready samples, once that window is full and only
  if the second-order force is available (:mod:`cylinder_hydro.drift`);
- publishes ``diagnostics`` (diagnostic_msgs/DiagnosticArray): one status with the step
  latency, current, tau, identified wave and warnings, once a second of samples, at
  every step with an error, at every step whose warnings differ from the step before's
  (one appears, changes or clears: a warning that stands, unchanged, is published once
  a second with the rest), at every step that publishes no wrench (the message
  says why; its value ``first_order`` is ``withheld``), and at a step longer than the
  sample period (at most once a second of samples; the samples are queued and each
  answered, late); level ERROR when an input was
  replaced, clamped or refused or samples were lost, WARN for the other warnings
  (docs/robustness.md lists the cases); status name ``<fully qualified node name>:
  wave load estimator``, hardware_id the fully qualified node name;
- with ``body: free`` only, ``motion/pose`` (geometry_msgs/PoseStamped, m): the body's
  sway (pose.position.x) and heave (pose.position.z) from its rest position, orientation
  identity (no roll), and ``motion/twist`` (geometry_msgs/TwistStamped, m/s): their
  rates in twist.linear.x and twist.linear.z; one each per sample with a wrench. The
  first-order wrench of a free body includes the radiation force of its motion.

Every output is stamped with the time of the sample it belongs to
(:mod:`cylinder_hydro.ros.time_base`): with ``use_sim_time``, the /clock time at that
sample's receipt; without, the first sample's receipt plus n ``time_step``. With
``record_path`` set, every input and output message, a ``/clock`` message
(rosgraph_msgs/Clock) with each sample's time, and the parameters are written to an MCAP
file (rosbag2 layout, :class:`cylinder_hydro.recording.BagWriter`), each sample's input
and outputs together, closed at a stop by SIGINT or SIGTERM (`spin.run`); log times are
on the same time base (an input at the time of the sample it applies to), publish times
the node's clock at receipt or publication. A record path that cannot be written is one
line and exit status 2. Estimator parameters changed at run time are validated together
(e.g. draft below 2 radius) and rebuild the estimator, which then starts again from rest
(and at sample 0 of its time base); invalid ones are refused with the reason, at
start-up too (the node then exits with status 1). Bad samples never stop the node and
never reach a wrench (docs/robustness.md).
"""

from __future__ import annotations

import argparse
import itertools
import math
import statistics
import sys
from collections import deque

from builtin_interfaces.msg import Time as TimeMsg
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64, UInt64
from threadpoolctl import threadpool_limits

from cylinder_hydro import topics
from cylinder_hydro.loads import EstimatorConfig, StepOutput, WaveLoadEstimator, finite_pair
from cylinder_hydro.parameters import ESTIMATOR, WAVE_LOAD_NODE
from cylinder_hydro.ros import spin
from cylinder_hydro.ros.interface import (
    CLOCK_QOS,
    CURRENT_QOS,
    ELEVATION_QOS,
    OUTPUT_QOS,
    declare_parameters,
    parameter_help,
)
from cylinder_hydro.ros.sequence import SequenceGaps
from cylinder_hydro.ros.time_base import TimeBase

NODE_NAME = "wave_load_node"
_LOST = "elevation samples lost"  # the ERROR diagnostic of a sequence gap
_OVERRUN = "step longer than the sample period"  # its WARN diagnostic

DECLARED = tuple(WAVE_LOAD_NODE)
ESTIMATOR_PARAMETERS = tuple(n for n in DECLARED if n in ESTIMATOR)


def _stamp(ns: int) -> TimeMsg:
    """Return the stamp of the time ``ns`` >= 0 (ns), as rclpy's Time(ns).to_msg() does."""
    sec, nanosec = divmod(ns, 1_000_000_000)
    return TimeMsg(sec=sec, nanosec=nanosec)


def _wrench(msg: WrenchStamped, stamp, frame_id: str, force) -> WrenchStamped:
    """Fill ``msg`` with the force [Fx, Fz] (N) and return it."""
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.wrench.force.x = float(force[0])
    msg.wrench.force.z = float(force[1])
    return msg


class WaveLoadNode(Node):
    """The wave-load node; see the module docstring for topics and parameters.

    Parameters
    ----------
    block_on_build : bool
        Shorthand for the parameter ``build_delay`` = 0 (overriding a given one): wait
        for a new model at the sample that asks for it (for offline runs as fast as
        possible, such as ``cylinder-hydro demo``).
    **kwargs
        Passed to :class:`rclpy.node.Node` (``context``, ``parameter_overrides``, ...).
    """

    def __init__(self, block_on_build: bool = False, **kwargs):
        if block_on_build:  # a parameter, so that the recording holds it
            kwargs["parameter_overrides"] = [
                *(kwargs.get("parameter_overrides") or []), Parameter("build_delay", value=0.0)
            ]
        super().__init__(NODE_NAME, **kwargs)
        declare_parameters(self, WAVE_LOAD_NODE)
        config = self._config_from(self._parameter_values())
        self.estimator = WaveLoadEstimator(config)
        self.frame_id = self.get_parameter("frame_id").value
        self._current = 0.0
        self.samples = 0
        self.gaps = SequenceGaps()
        # Nodes in different namespaces publish distinct statuses on a shared /diagnostics.
        self._status_name = f"{self.get_fully_qualified_name()}: wave load estimator"
        self.latencies: deque[float] = deque(maxlen=100_000)
        self.overruns = 0  # steps longer than time_step
        self._overrun_noted = -math.inf  # the sample count at the last overrun WARN
        self.last_output: StepOutput | None = None
        self._diagnostics_every = max(1, round(1.0 / config.time_step))
        self._warned: tuple[str, ...] = ()  # the warnings of the step before

        self._pub_first = self.create_publisher(WrenchStamped, topics.FIRST_ORDER,
                                                OUTPUT_QOS)
        self._pub_drift = self.create_publisher(WrenchStamped, topics.DRIFT, OUTPUT_QOS)
        self._pub_diag = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, OUTPUT_QOS)
        self._pub_pose = self._pub_twist = None
        self._time_base = TimeBase(config.time_step, self._sim_time())
        # One message per output, refilled at every sample: publish() and the recorder
        # serialise at once, and building nested messages costs more than the step.
        self._msg_first, self._msg_drift = WrenchStamped(), WrenchStamped()
        self._msg_pose, self._msg_twist = PoseStamped(), TwistStamped()
        self._msg_pose.pose.orientation.w = 1.0  # no roll
        # The current first: an executor takes the ready subscriptions of a node in creation
        # order, so a current that arrived before a sample applies to it (wave_source sends
        # them in that order; replay relies on it).
        self._sub_current = self.create_subscription(Float64, topics.CURRENT,
                                                     self._on_current, CURRENT_QOS)
        self._sub_eta = self.create_subscription(Float64, topics.ELEVATION, self._on_sample,
                                                 ELEVATION_QOS)
        self._recorder = None
        self._motion_recorded = False
        record_path = self.get_parameter("record_path").value
        if record_path:
            self._open_recording(record_path)
        self._advertise_motion(config.body == "free")
        self.add_on_set_parameters_callback(self._check_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self.get_logger().info(
            f"stepping {config.time_step} s per elevation sample"
        )

    # -- parameters -------------------------------------------------------------------

    def _parameter_values(self) -> dict:
        return {name: self.get_parameter(name).value for name in DECLARED}

    def _config_from(self, values: dict) -> EstimatorConfig:
        config = EstimatorConfig.from_parameters(
            {n: values[n] for n in ESTIMATOR_PARAMETERS}
        )
        return config

    def _check_parameters(self, parameters) -> SetParametersResult:
        values = self._parameter_values()
        values.update({p.name: p.value for p in parameters})
        try:
            self._config_from(values)
        except ValueError as error:
            return SetParametersResult(successful=False, reason=str(error))
        if not str(values.get("frame_id", "x")):
            return SetParametersResult(successful=False, reason="frame_id must not be empty")
        return SetParametersResult(successful=True)

    def _apply_parameters(self, parameters) -> None:
        names = {p.name for p in parameters}
        self.frame_id = self.get_parameter("frame_id").value
        if names & set(ESTIMATOR_PARAMETERS):
            config = self._config_from(self._parameter_values())
            self.estimator.close()
            self.estimator = WaveLoadEstimator(config)
            self._diagnostics_every = max(1, round(1.0 / config.time_step))
            self._advertise_motion(config.body == "free")
            self.get_logger().info(f"estimator rebuilt for changed {sorted(names)}")
        if names & {*ESTIMATOR_PARAMETERS, "use_sim_time"}:
            # The rebuilt estimator starts at sample 0, and so do its sample times.
            self._time_base.restart(self.estimator.config.time_step, self._sim_time())
        if self._recorder is not None:
            self._recorder.write_parameters(self._parameter_values())

    def _sim_time(self) -> bool:
        return bool(self.get_parameter("use_sim_time").value)

    def _advertise_motion(self, free: bool) -> None:
        """Create the motion publishers for a free body, destroy them for a fixed one."""
        if free and self._pub_pose is None:
            self._pub_pose = self.create_publisher(PoseStamped, topics.POSE, OUTPUT_QOS)
            self._pub_twist = self.create_publisher(TwistStamped, topics.TWIST, OUTPUT_QOS)
            if self._recorder is not None and not self._motion_recorded:
                self._recorder.add_topic(self._pub_pose.topic_name, PoseStamped, OUTPUT_QOS)
                self._recorder.add_topic(self._pub_twist.topic_name, TwistStamped, OUTPUT_QOS)
                self._motion_recorded = True
        elif not free and self._pub_pose is not None:
            self.destroy_publisher(self._pub_pose)
            self.destroy_publisher(self._pub_twist)
            self._pub_pose = self._pub_twist = None

    # -- recording --------------------------------------------------------------------

    def _open_recording(self, path: str) -> None:
        from cylinder_hydro.recording import BagWriter

        try:
            self._recorder = BagWriter(path)
        except OSError as error:  # exists, no such directory, not writable, ...
            raise spin.UsageError(
                f"record_path {path}: cannot record there: {error.strerror or error}"
            ) from None
        # Recording only (nothing publishes it): samples lost before the next elevation.
        self._lost_topic = f"{self._sub_eta.topic_name}/{topics.LOST_SUFFIX}"
        self._recorder.add_topic(self._lost_topic, UInt64)
        for endpoint, kind, qos in (
            (self._sub_eta, Float64, ELEVATION_QOS),
            (self._sub_current, Float64, CURRENT_QOS),
            (self._pub_first, WrenchStamped, OUTPUT_QOS),
            (self._pub_drift, WrenchStamped, OUTPUT_QOS),
            (self._pub_diag, DiagnosticArray, OUTPUT_QOS),
        ):
            self._recorder.add_topic(endpoint.topic_name, kind, qos)
        self._recorder.add_topic(topics.CLOCK, Clock, CLOCK_QOS)
        self._recorder.write_parameters(self._parameter_values())
        self.get_logger().info(f"recording to {self._recorder.mcap_path}")

    def _record(self, endpoint, msg, log_ns: int, publish_ns: int) -> None:
        """Write ``msg`` to the recording, if any, on ``endpoint``'s topic (or a topic name)."""
        if self._recorder is not None:
            topic = endpoint if isinstance(endpoint, str) else endpoint.topic_name
            self._recorder.write(topic, msg, max(0, log_ns), max(0, publish_ns))

    # -- callbacks --------------------------------------------------------------------

    def _on_current(self, msg: Float64) -> None:
        self._current = msg.data
        now = self.get_clock().now().nanoseconds
        # Logged at the time of the sample it applies to, the next one.
        self._record(self._sub_current, msg, self._time_base.next_ns(now), now)

    def _on_sample(self, msg: Float64, info: dict) -> None:
        # A sample's input and outputs reach the recording together: a killed node leaves
        # whole samples in it.
        if self._recorder is None:
            self._on_elevation(msg, info)
        else:
            with self._recorder.atomic():
                self._on_elevation(msg, info)

    def _on_elevation(self, msg: Float64, info: dict) -> None:
        now = self.get_clock().now().nanoseconds
        t = self._time_base.receive(now)
        notes = self._sequence_notes(info.get("publication_sequence_number"), t, now)
        if self._recorder is not None:  # a message built only to be recorded
            self._record(topics.CLOCK, Clock(clock=_stamp(t)), t, now)
        self._record(self._sub_eta, msg, t, now)
        try:
            out = self.estimator.step(msg.data, self._current, received=now * 1e-9)
        except Exception as error:  # a bug: keep the node up, publish no number, say so
            self._time_base.unreceive()  # the estimator's sample count did not advance
            self.get_logger().error(f"estimator step failed: {error!r}", once=True)
            self._publish_failure("; ".join([*notes, f"estimator step failed: {error!r}"]), t,
                                  now)
            return
        if not (finite_pair(out.first_order) and (out.drift is None or finite_pair(out.drift))):
            self._publish_failure("; ".join(
                [*notes, "estimator returned a non-finite force: not published"]), t, now)
            return
        self.samples += 1
        self.last_output = out
        self.latencies.append(out.diagnostics.latency)
        notes.extend(self._overrun_notes(out.diagnostics.latency))
        # The outputs are the estimate for sample n - latency steps, stamped with its time;
        # before that sample exists (the first latency steps, never ready) the newest's.
        m = round(out.time / self.estimator.config.time_step)
        if m >= 0:
            t = self._time_base.time_ns(m)
        stamp = _stamp(t)
        ready = out.diagnostics.ready
        if ready:
            first = _wrench(self._msg_first, stamp, self.frame_id, out.first_order)
            self._pub_first.publish(first)
            self._record(self._pub_first, first, t, now)
        if out.drift is not None:
            drift = _wrench(self._msg_drift, stamp, self.frame_id, out.drift)
            self._pub_drift.publish(drift)
            self._record(self._pub_drift, drift, t, now)
        if ready and out.motion is not None and self._pub_pose is not None:
            pose, twist = self._msg_pose, self._msg_twist
            pose.header.stamp, pose.header.frame_id = stamp, self.frame_id
            pose.pose.position.x = float(out.motion.position[0])
            pose.pose.position.z = float(out.motion.position[1])
            twist.header = pose.header
            twist.twist.linear.x = float(out.motion.velocity[0])
            twist.twist.linear.z = float(out.motion.velocity[1])
            self._pub_pose.publish(pose)
            self._pub_twist.publish(twist)
            self._record(self._pub_pose, pose, t, now)
            self._record(self._pub_twist, twist, t, now)
        # A warning that stands (the time step's share, a model on its way) is a state:
        # published as it appears, changes or clears, then once a second, not each sample.
        d = out.diagnostics
        changed, self._warned = d.warnings != self._warned, d.warnings
        if (notes or not ready or d.errors or changed
                or self.samples % self._diagnostics_every == 1):
            diag = self._diagnostics(out, stamp, notes)
            self._pub_diag.publish(diag)
            self._record(self._pub_diag, diag, t, now)

    def _overrun_notes(self, seconds: float) -> list[str]:
        """Count a step longer than the sample period; the WARN for it, once a second of samples.

        Such a step (the OS scheduler on a loaded machine, a build waited for) drops no
        sample: those arriving meanwhile wait in the keep-all queue and are stepped in
        order, each answered, late by up to the overrun.
        """
        period = self.estimator.config.time_step
        if seconds <= period:
            return []
        self.overruns += 1
        if self.samples - self._overrun_noted < self._diagnostics_every:
            return []
        self._overrun_noted = self.samples
        return [f"{_OVERRUN}: {1e3 * seconds:.3g} ms, the sample period {1e3 * period:.3g} ms "
                f"({self.overruns} such steps in total): samples queue meanwhile and are "
                "each answered, late"]

    def _sequence_notes(self, sequence: int | None, t: int, now: int) -> list[str]:
        """Check a sample's publication sequence number; mark a loss in the recording.

        Returns the diagnostic messages for the sample: ``elevation samples lost`` (ERROR)
        or ``elevation sequence restarted`` (WARN), or none.
        """
        gap = self.gaps.arrived(sequence)
        if gap is None:
            return []
        if gap.restarted:
            return [f"elevation sequence restarted: publication sequence number {gap.last} "
                    f"after {gap.first} (a new or restarted publisher, or several)"]
        if self._recorder is not None:
            self._record(self._lost_topic, UInt64(data=gap.lost), t, now)
        self.get_logger().error(
            f"{gap.lost} elevation samples lost before this one "
            f"({self.gaps.lost} in total)", throttle_duration_sec=1.0)
        return [f"{_LOST}: {gap.lost} (publication sequence numbers "
                f"{gap.first} to {gap.last}) never arrived, {self.gaps.lost} in total"]

    def _publish_failure(self, message: str, t: int, now: int) -> None:
        status = DiagnosticStatus(level=DiagnosticStatus.ERROR, message=message,
                                  name=self._status_name,
                                  hardware_id=self.get_fully_qualified_name(),
                                  values=[KeyValue(key="first_order", value="withheld")])
        diag = DiagnosticArray(status=[status])
        diag.header.stamp = _stamp(t)
        self._pub_diag.publish(diag)
        self._record(self._pub_diag, diag, t, now)

    def _diagnostics(self, out: StepOutput, stamp, notes: list[str]) -> DiagnosticArray:
        d = out.diagnostics
        status = DiagnosticStatus()
        status.name = self._status_name
        status.hardware_id = self.get_fully_qualified_name()
        if notes or d.warnings:
            lost = any(n.startswith(_LOST) for n in notes)
            status.level = DiagnosticStatus.ERROR if d.errors or lost else DiagnosticStatus.WARN
            status.message = "; ".join([*notes, *d.warnings])
        elif not d.ready:
            status.level = DiagnosticStatus.OK
            status.message = "identifying the wave / starting the model: no wrench yet"
        else:
            status.level = DiagnosticStatus.OK
            status.message = "ok"
        recent = list(itertools.islice(reversed(self.latencies), 1000))  # not all 100 000
        values = {
            "time (s)": out.time,
            "latency (ms)": 1e3 * d.latency,
            "latency median (ms)": 1e3 * statistics.median(recent),
            "latency max (ms)": 1e3 * max(recent),
            "current (m/s)": d.current,
            "filtered current (m/s)": d.filtered_current,
            "target current (m/s)": d.target_current,
            "tau": d.tau,
            "tuning frequency (rad/s)": d.tuning_frequency,
            "model current (m/s)": d.model_current,
            "switching model": d.switching,
            "model builds": d.builds,
            "model cache hits": d.cache_hits,
            "ready": d.ready,
            "first_order": "published" if d.ready else "withheld",
            "samples": self.samples,
            "samples lost": self.gaps.lost,
            "steps over the sample period": self.overruns,
            "sample gaps": self.gaps.gaps,
        }
        for j, tone in enumerate(d.wave[:5]):
            values[f"wave {j} amplitude (m)"] = tone.amplitude
            values[f"wave {j} frequency (rad/s)"] = tone.frequency
            values[f"wave {j} phase (rad)"] = tone.phase
        for key, value in values.items():
            text = f"{value:.6g}" if isinstance(value, float) and math.isfinite(value) \
                else str(value)
            status.values.append(KeyValue(key=key, value=text))
        msg = DiagnosticArray()
        msg.header.stamp = stamp
        msg.status.append(status)
        return msg

    def destroy_node(self):
        """Stop the estimator's workers and close the recording, then destroy the node."""
        self.estimator.close()
        if self._recorder is not None:
            self._recorder.close()
            self._recorder = None
        return super().destroy_node()


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of the executable (ROS arguments are removed before it runs)."""
    return argparse.ArgumentParser(
        prog=NODE_NAME,
        description="Publish wave loads on a floating cylinder from an elevation stream.",
        epilog=parameter_help(WAVE_LOAD_NODE),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )


def main(argv: list[str] | None = None) -> int:
    """Run the node until shutdown (SIGINT or SIGTERM); ``--help`` exits without ROS.

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name, ROS arguments (``--ros-args ...``) included;
        ``sys.argv[1:]`` by default.

    Returns
    -------
    int
        Exit status: 0 after a clean shutdown, 1 if the node could not start.
    """
    # Every product of a step is small and latency-bound: BLAS threads would only wake
    # up, and wait for the core the decomposition worker holds (ms-long steps with six
    # tones, docs/benchmarks.md).
    with threadpool_limits(limits=1, user_api="blas"):
        return spin.run(NODE_NAME, WaveLoadNode, build_parser(), argv)


if __name__ == "__main__":
    sys.exit(main())
