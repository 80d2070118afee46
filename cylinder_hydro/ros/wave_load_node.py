"""``wave_load_node``: wave loads on the cylinder from a stream of incident-wave elevation.

Topics (names relative to the node's namespace):

- subscribes ``wave_elevation`` (std_msgs/Float64, m): one sample per ``time_step``, each
  sample one BEM step (reliable, depth 100, so that no sample is dropped);
- subscribes ``current_speed`` (std_msgs/Float64, m/s): the latest value is used; 0 until
  one arrives;
- publishes ``wave_force/first_order`` (geometry_msgs/WrenchStamped, N, frame
  ``frame_id``): the first-order wave force on the whole length, force.x along the
  current and the waves, force.z up; torques zero (the force passes through the axis);
  one message per elevation sample;
- publishes ``wave_force/drift`` (geometry_msgs/WrenchStamped, N): the mean second-order
  force over ``drift_window`` seconds, once that window is full and only if the
  second-order force is available (:mod:`cylinder_hydro.drift`);
- publishes ``diagnostics`` (diagnostic_msgs/DiagnosticArray): one status with the step
  latency, current, tau, identified wave and warnings, once a second of samples and at
  every step with a warning; level ERROR when an input was replaced, clamped or refused,
  WARN for the other warnings (docs/robustness.md lists the cases);
- with ``body: free``, ``motion/pose`` (geometry_msgs/PoseStamped, m): the body's sway
  (pose.position.x) and heave (pose.position.z) from its rest position, orientation
  identity (no roll), and ``motion/twist`` (geometry_msgs/TwistStamped, m/s): their
  rates in twist.linear.x and twist.linear.z; one each per sample. The first-order
  wrench of a free body includes the radiation force of its motion.

Messages are stamped with the node's clock, so ``use_sim_time`` is honoured. With
``record_path`` set, every input and output message and the parameters are written to an
MCAP file (rosbag2 layout, :class:`cylinder_hydro.recording.BagWriter`), closed at
shutdown. Estimator parameters changed at run time are validated together (e.g. draft
below 2 radius) and rebuild the estimator, which then starts again from rest; invalid
ones are refused with the reason, at start-up too (the node then exits with status 1).
Bad samples never stop the node and never reach a wrench (docs/robustness.md).
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
from collections import deque

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Float64
from threadpoolctl import threadpool_limits

from cylinder_hydro.loads import EstimatorConfig, StepOutput, WaveLoadEstimator, finite_pair
from cylinder_hydro.ros import spin
from cylinder_hydro.ros.interface import (
    CURRENT_QOS,
    ELEVATION_QOS,
    OUTPUT_QOS,
    declare_parameters,
    parameter_help,
)

NODE_NAME = "wave_load_node"

# name: (default, low, high, description). Floats are SI; the ranges are enforced by rclpy.
FLOAT_PARAMETERS = {
    "radius": (1.0, 1e-3, 100.0, "cylinder radius R (m)"),
    "draft": (1.0, 1e-3, 200.0, "draft D (m), below 2 R"),
    "density": (1025.0, 1.0, 1e5, "water density (kg/m^3)"),
    "gravity": (9.81, 0.1, 100.0, "gravitational acceleration (m/s^2)"),
    "length": (1.0, 1e-3, 1e4, "cylinder length (m): forces per metre times this"),
    "time_step": (0.05, 1e-4, 10.0, "time between elevation samples = BEM step (s)"),
    "wave_frequency": (
        0.0, 0.0, 100.0, "encounter wave frequency (rad/s); 0 = identify from the stream"
    ),
    "drift_window": (60.0, 0.1, 1e5, "averaging window of the drift force (s)"),
    "current_resolution": (
        0.01, 1e-6, 1.0, "currents are rounded to this (m/s) before a model is chosen"
    ),
    "identification_window": (20.0, 0.1, 1e4, "sliding window of the wave identification (s)"),
    "identification_interval": (
        1.0, 1e-4, 1e4, "time between two refits of the regular-wave identification (s),"
        " at most the window"
    ),
    "damping_zone": (
        2.5, 0.0, 3.0, "damping zones at both ends of the free surface, in wavelengths"
        " of the tuning frequency (0 = none)"
    ),
    "frequency_tolerance": (
        0.05, 1e-4, 0.5, "relative change of the peak frequency that retunes the model"
    ),
    "max_current_jump": (
        0.5, 1e-3, 100.0, "a current change beyond this (m/s) is taken once it lasts 1 s"
    ),
    "latency": (
        0.0, 0.0, 30.0, "lag of the outputs (s): the wrench after sample n is the estimate"
        " for sample n - round(latency / time_step), stamped with its time; 0 = forecast"
    ),
    "build_delay": (
        1.0, 0.0, 60.0, "sample time (s) a new model gets in the background before it is"
        " used (waited for then): outputs independent of thread timing; 0 = wait at once"
    ),
}
INTEGER_PARAMETERS = {
    "max_components": (1, 1, 50, "1: regular wave; more: tones of an irregular sea"),
}
STRING_PARAMETERS = {
    "body": ("fixed", "'fixed' (restrained) or 'free' (sway and heave, motion/* topics)"),
    "fs_condition": ("second-order", "free-surface condition: nk, linear or second-order"),
    "frame_id": ("base_link", "frame_id of the published wrenches"),
    "record_path": ("", "MCAP file (*.mcap) or bag directory to record to; '' = none"),
}
READ_ONLY = {"record_path"}
DECLARED = (*FLOAT_PARAMETERS, *INTEGER_PARAMETERS, *STRING_PARAMETERS)
ESTIMATOR_PARAMETERS = tuple(
    n for n in (*FLOAT_PARAMETERS, *INTEGER_PARAMETERS, *STRING_PARAMETERS)
    if n in EstimatorConfig.parameter_names()
)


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
        declare_parameters(self, FLOAT_PARAMETERS, INTEGER_PARAMETERS, STRING_PARAMETERS,
                           READ_ONLY)
        config = self._config_from(self._parameter_values())
        self.estimator = WaveLoadEstimator(config)
        self.frame_id = self.get_parameter("frame_id").value
        self._current = 0.0
        self.samples = 0
        self.latencies: deque[float] = deque(maxlen=100_000)
        self.last_output: StepOutput | None = None
        self._diagnostics_every = max(1, round(1.0 / config.time_step))

        self._pub_first = self.create_publisher(WrenchStamped, "wave_force/first_order",
                                                OUTPUT_QOS)
        self._pub_drift = self.create_publisher(WrenchStamped, "wave_force/drift", OUTPUT_QOS)
        self._pub_diag = self.create_publisher(DiagnosticArray, "diagnostics", OUTPUT_QOS)
        self._pub_pose = self.create_publisher(PoseStamped, "motion/pose", OUTPUT_QOS)
        self._pub_twist = self.create_publisher(TwistStamped, "motion/twist", OUTPUT_QOS)
        # One message per output, refilled at every sample: publish() and the recorder
        # serialise at once, and building nested messages costs more than the step.
        self._msg_first, self._msg_drift = WrenchStamped(), WrenchStamped()
        self._msg_pose, self._msg_twist = PoseStamped(), TwistStamped()
        self._msg_pose.pose.orientation.w = 1.0  # no roll
        # The current first: an executor takes the ready subscriptions of a node in creation
        # order, so a current that arrived before a sample applies to it (wave_source sends
        # them in that order; replay relies on it).
        self._sub_current = self.create_subscription(Float64, "current_speed",
                                                     self._on_current, CURRENT_QOS)
        self._sub_eta = self.create_subscription(Float64, "wave_elevation", self._on_elevation,
                                                 ELEVATION_QOS)
        self._recorder = None
        record_path = self.get_parameter("record_path").value
        if record_path:
            self._open_recording(record_path)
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
            self.get_logger().info(f"estimator rebuilt for changed {sorted(names)}")
        if self._recorder is not None:
            self._recorder.write_parameters(self._parameter_values())

    # -- recording --------------------------------------------------------------------

    def _open_recording(self, path: str) -> None:
        from cylinder_hydro.recording import BagWriter

        self._recorder = BagWriter(path)
        for endpoint, kind, qos in (
            (self._sub_eta, Float64, ELEVATION_QOS),
            (self._sub_current, Float64, CURRENT_QOS),
            (self._pub_first, WrenchStamped, OUTPUT_QOS),
            (self._pub_drift, WrenchStamped, OUTPUT_QOS),
            (self._pub_diag, DiagnosticArray, OUTPUT_QOS),
            (self._pub_pose, PoseStamped, OUTPUT_QOS),
            (self._pub_twist, TwistStamped, OUTPUT_QOS),
        ):
            self._recorder.add_topic(endpoint.topic_name, kind, qos)
        self._recorder.write_parameters(self._parameter_values())
        self.get_logger().info(f"recording to {self._recorder.mcap_path}")

    def _record(self, endpoint, msg, time_ns: int) -> None:
        if self._recorder is not None:
            self._recorder.write(endpoint.topic_name, msg, max(0, time_ns))

    # -- callbacks --------------------------------------------------------------------

    def _on_current(self, msg: Float64) -> None:
        self._current = msg.data
        self._record(self._sub_current, msg, self.get_clock().now().nanoseconds)

    def _on_elevation(self, msg: Float64) -> None:
        now = self.get_clock().now()
        self._record(self._sub_eta, msg, now.nanoseconds)
        try:
            out = self.estimator.step(msg.data, self._current, received=now.nanoseconds * 1e-9)
        except Exception as error:  # a bug: keep the node up, publish no number, say so
            self.get_logger().error(f"estimator step failed: {error!r}", once=True)
            self._publish_failure(f"estimator step failed: {error!r}", now)
            return
        if not (finite_pair(out.first_order) and (out.drift is None or finite_pair(out.drift))):
            self._publish_failure("estimator returned a non-finite force: not published", now)
            return
        self.samples += 1
        self.last_output = out
        self.latencies.append(out.diagnostics.latency)
        # The outputs are for sample m = n - latency steps: stamped with that sample's time.
        lag_ns = round(self.estimator.config.latency / self.estimator.config.time_step) \
            * round(self.estimator.config.time_step * 1e9)
        stamp = (now - Duration(nanoseconds=lag_ns)).to_msg() if lag_ns else now.to_msg()
        first = _wrench(self._msg_first, stamp, self.frame_id, out.first_order)
        self._pub_first.publish(first)
        self._record(self._pub_first, first, now.nanoseconds)
        if out.drift is not None:
            drift = _wrench(self._msg_drift, stamp, self.frame_id, out.drift)
            self._pub_drift.publish(drift)
            self._record(self._pub_drift, drift, now.nanoseconds)
        if out.motion is not None:
            pose, twist = self._msg_pose, self._msg_twist
            pose.header.stamp, pose.header.frame_id = stamp, self.frame_id
            pose.pose.position.x = float(out.motion.position[0])
            pose.pose.position.z = float(out.motion.position[1])
            twist.header = pose.header
            twist.twist.linear.x = float(out.motion.velocity[0])
            twist.twist.linear.z = float(out.motion.velocity[1])
            self._pub_pose.publish(pose)
            self._pub_twist.publish(twist)
            self._record(self._pub_pose, pose, now.nanoseconds)
            self._record(self._pub_twist, twist, now.nanoseconds)
        if out.diagnostics.warnings or self.samples % self._diagnostics_every == 1:
            diag = self._diagnostics(out, stamp)
            self._pub_diag.publish(diag)
            self._record(self._pub_diag, diag, now.nanoseconds)

    def _publish_failure(self, message: str, now) -> None:
        status = DiagnosticStatus(level=DiagnosticStatus.ERROR, message=message,
                                  name=f"{self.get_name()}: wave load estimator",
                                  hardware_id=self.frame_id)
        diag = DiagnosticArray(status=[status])
        diag.header.stamp = now.to_msg()
        self._pub_diag.publish(diag)
        self._record(self._pub_diag, diag, now.nanoseconds)

    def _diagnostics(self, out: StepOutput, stamp) -> DiagnosticArray:
        d = out.diagnostics
        status = DiagnosticStatus()
        status.name = f"{self.get_name()}: wave load estimator"
        status.hardware_id = self.frame_id
        if d.warnings:
            status.level = DiagnosticStatus.ERROR if d.errors else DiagnosticStatus.WARN
            status.message = "; ".join(d.warnings)
        elif not d.ready:
            status.level = DiagnosticStatus.OK
            status.message = "identifying the wave / starting the model"
        else:
            status.level = DiagnosticStatus.OK
            status.message = "ok"
        recent = list(self.latencies)[-1000:]
        values = {
            "time (s)": out.time,
            "latency (ms)": 1e3 * d.latency,
            "latency median (ms)": 1e3 * statistics.median(recent),
            "latency max (ms)": 1e3 * max(recent),
            "current (m/s)": d.current,
            "tau": d.tau,
            "tuning frequency (rad/s)": d.tuning_frequency,
            "model current (m/s)": d.model_current,
            "switching model": d.switching,
            "ready": d.ready,
            "samples": self.samples,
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
        epilog=parameter_help(FLOAT_PARAMETERS, INTEGER_PARAMETERS, STRING_PARAMETERS),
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
