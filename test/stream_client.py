"""A simulator stand-in for the delivery tests, run as its own process.

Publishes elevation samples (n = 0, 1, ...: 0.1 cos(3 n 0.05 + 0.3) m) to a running
wave_load_node and collects its first-order and drift wrenches and diagnostics with the
subscriber QoS the README recommends. Modes: ``burst`` (as fast as publish() returns),
``lockstep`` (each sample once the previous one's wrench is heard) and ``rate`` (at
``--rate`` Hz). It prints ``publishing`` when it starts. SIGINT or SIGTERM stops
publishing; the client then listens until nothing more arrives for ``--linger`` s and
writes what it published and heard to ``--out`` (JSON; ``first_times``: when each
first-order wrench arrived, ``time.monotonic()``, which all processes share on Linux).
"""

import argparse
import json
import math
import signal
import sys
import threading
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import Float64

from cylinder_hydro.ros.interface import ELEVATION_QOS, SUBSCRIBER_QOS


def elevation(n):
    """Sample n of the test stream (m): distinct for every n."""
    return 0.1 * math.cos(3.0 * n * 0.05 + 0.3)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument('--samples', type=int, required=True)
    parser.add_argument('--mode', choices=['burst', 'lockstep', 'rate'], required=True)
    parser.add_argument('--rate', type=float, default=20.0)
    parser.add_argument('--publisher-depth', type=int, default=0,
                        help='keep-last depth of the publisher; 0: ELEVATION_QOS (keep-all)')
    parser.add_argument('--linger', type=float, default=3.0)
    parser.add_argument('--out', required=True)
    args = parser.parse_args(rclpy.utilities.remove_ros_args(sys.argv)[1:])

    stop, done = threading.Event(), threading.Event()  # stop publishing; stop listening
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    rclpy.init(args=sys.argv, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('stream_client')
    qos = ELEVATION_QOS if args.publisher_depth == 0 else QoSProfile(
        depth=args.publisher_depth, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(Float64, 'wave_elevation', qos)
    # A sample is answered by its wrench or, before the estimate is ready, by a diagnostics
    # status that withholds it.
    heard = {'first': [], 'first_times': [], 'drift': [], 'diagnostics': [], 'withheld': 0}
    lock = threading.Lock()

    def collect(key, convert):
        def callback(msg):
            with lock:
                heard[key].append(convert(msg))
        return callback

    def force(m):
        return [m.wrench.force.x, m.wrench.force.z]

    def diagnostics(m):
        return [{'level': ord(s.level), 'message': s.message, 'name': s.name,
                 'hardware_id': s.hardware_id, 'values': {kv.key: kv.value for kv in s.values}}
                for s in m.status]

    def first(msg):
        with lock:
            heard['first'].append(force(msg))
            heard['first_times'].append(time.monotonic())

    node.create_subscription(WrenchStamped, 'wave_force/first_order', first, SUBSCRIBER_QOS)
    node.create_subscription(WrenchStamped, 'wave_force/drift', collect('drift', force),
                             SUBSCRIBER_QOS)
    def on_diagnostics(msg):
        statuses = diagnostics(msg)
        with lock:
            heard['diagnostics'].append(statuses)
            heard['withheld'] += sum(s['values'].get('first_order') == 'withheld'
                                     for s in statuses)

    node.create_subscription(DiagnosticArray, 'diagnostics', on_diagnostics, SUBSCRIBER_QOS)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spinner = threading.Thread(target=lambda: _spin(executor, done), daemon=True)
    spinner.start()
    while not stop.is_set() and not (pub.get_subscription_count() >= 1
                                     and node.count_publishers('wave_force/first_order') >= 1):
        time.sleep(0.05)
    time.sleep(1.0)  # matching on the node's side too
    sent, retries = 0, 0
    print('publishing', flush=True)
    start = time.monotonic()
    while sent < args.samples and not stop.is_set():
        if args.mode == 'lockstep':
            while not stop.is_set():
                with lock:
                    if len(heard['first']) + heard['withheld'] >= sent:
                        break
                time.sleep(0.0005)
        elif args.mode == 'rate':
            pause = start + sent / args.rate - time.monotonic()
            if pause > 0:
                time.sleep(pause)
        try:
            pub.publish(Float64(data=elevation(sent)))
        except _rclpy.RCLError:
            # A keep-all writer whose reader is full waits 100 ms (Fast DDS's
            # max_blocking_time), then refuses the sample: send it again.
            retries += 1
            continue
        sent += 1
    published_s = time.monotonic() - start
    end = time.monotonic() + args.linger
    while time.monotonic() < end:  # until nothing more comes for --linger s
        with lock:
            count = len(heard['first']) + len(heard['drift']) + heard['withheld']
        time.sleep(0.2)
        with lock:
            if len(heard['first']) + len(heard['drift']) + heard['withheld'] != count:
                end = time.monotonic() + args.linger
    done.set()
    spinner.join()
    with lock:
        result = {'sent': sent, 'retries': retries, 'published_s': published_s, **heard}
    with open(args.out, 'w') as f:
        json.dump(result, f)
    node.destroy_node()
    rclpy.try_shutdown()


def _spin(executor, stop):
    while not stop.is_set():
        executor.spin_once(timeout_sec=0.05)


if __name__ == '__main__':
    main()
