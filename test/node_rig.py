"""The test side of an in-process wave_load_node: its inputs' publishers, its outputs' collectors.

Needs rclpy; import it after ``pytest.importorskip('rclpy')``.
"""

import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

from cylinder_hydro import topics
from cylinder_hydro.recording.replay import withheld
from cylinder_hydro.ros.interface import CURRENT_QOS, ELEVATION_QOS, OUTPUT_QOS


class Probe:
    """A node that publishes elevation, current and /clock and collects what the node says.

    Attributes
    ----------
    node : rclpy.node.Node
        The probe's own node, added to ``executor``.
    eta, current, clock : rclpy.publisher.Publisher
        Publishers of the elevation (m), the current (m/s) and /clock.
    first, drift, diagnostics : list
        The first-order and drift wrenches and the diagnostic arrays received, in order.
    answers : int
        Samples answered: by a first-order wrench, or by a status saying it was withheld.
    """

    def __init__(self, context, executor, poll=0.02):
        self.executor, self._poll = executor, poll
        node = self.node = rclpy.create_node('probe', context=context)
        self.eta = node.create_publisher(Float64, topics.ELEVATION, ELEVATION_QOS)
        self.current = node.create_publisher(Float64, topics.CURRENT, CURRENT_QOS)
        self.clock = node.create_publisher(Clock, topics.CLOCK, 10)
        self.first, self.drift, self.diagnostics = [], [], []
        self.answers = 0
        node.create_subscription(WrenchStamped, topics.FIRST_ORDER, self._on_first, OUTPUT_QOS)
        node.create_subscription(WrenchStamped, topics.DRIFT, self.drift.append, OUTPUT_QOS)
        node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._on_diagnostics,
                                 OUTPUT_QOS)
        executor.add_node(node)

    def _on_first(self, msg):
        self.first.append(msg)
        self.answers += 1

    def _on_diagnostics(self, msg):
        self.diagnostics.append(msg)
        self.answers += withheld(msg)

    def spin_until(self, condition, timeout=20.0):
        """Spin the executor until ``condition()`` holds; fail after ``timeout`` s."""
        end = time.monotonic() + timeout
        while not condition():
            assert time.monotonic() < end, 'timed out'
            self.executor.spin_once(timeout_sec=self._poll)

    def connect(self, subscriptions=1, clock=False):
        """Wait until ``subscriptions`` nodes take the inputs (and /clock) and one publishes."""
        self.spin_until(lambda: self.eta.get_subscription_count() >= subscriptions
                        and self.current.get_subscription_count() >= subscriptions
                        and (not clock or self.clock.get_subscription_count() >= subscriptions)
                        and self.node.count_publishers(topics.FIRST_ORDER) >= 1
                        and self.node.count_publishers(topics.DIAGNOSTICS) >= 1)
