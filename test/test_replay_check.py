"""Replay and offline check of recordings: cylinder_hydro.recording.replay and .check.

A live wave_load_node run (in-process, over DDS, the node as deployed: models built in
worker threads) is recorded; the recording is read back by an independent reader
(rosbags), recomputed offline by ``check``, and replayed into second nodes at two speeds,
whose own recordings must hold the same outputs. The rosbag2 reference bags in
../shared/ref_bags are replayed to a subscriber; damaged and cut files must give one
line on stderr and exit status 2.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from geometry_msgs.msg import WrenchStamped  # noqa: E402
from node_rig import Probe  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from rosbags.highlevel import AnyReader  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402
from std_msgs.msg import Float64, String  # noqa: E402

from cylinder_hydro.recording import BagWriter, open_bag  # noqa: E402
from cylinder_hydro.recording.check import check_recording  # noqa: E402
from cylinder_hydro.recording.replay import replay  # noqa: E402
from cylinder_hydro.ros.interface import ELEVATION_QOS, OUTPUT_QOS  # noqa: E402
from cylinder_hydro.ros.wave_load_node import WaveLoadNode  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
REF_BAGS = REPO.parent / 'shared' / 'ref_bags'
needs_ref_bags = pytest.mark.skipif(
    not REF_BAGS.is_dir(),
    reason=f'rosbag2 reference bags not found at {REF_BAGS} (../shared beside the repo root)',
)

W, DT = 4.0, 0.05  # wave frequency (rad/s), time step (s): 31 steps per period
N = 900  # elevation samples of the live run: the switch to the filtered current ends in it
SWITCH = 200  # the sample from which the second current applies
CURRENTS = (0.05, 0.15)  # m/s, before and from SWITCH: a new model mid-run
LIVE_PARAMETERS = {
    # wave_frequency left at 0: identified from the stream, the model asked for then.
    'time_step': DT, 'identification_window': 4.0, 'drift_window': 2.0, 'body': 'free',
    'frame_id': 'hull',
}
NODE_TOPICS = {
    '/wave_elevation': 'std_msgs/msg/Float64',
    '/current_speed': 'std_msgs/msg/Float64',
    '/wave_force/first_order': 'geometry_msgs/msg/WrenchStamped',
    '/wave_force/drift': 'geometry_msgs/msg/WrenchStamped',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
    '/motion/pose': 'geometry_msgs/msg/PoseStamped',
    '/motion/twist': 'geometry_msgs/msg/TwistStamped',
    '/clock': 'rosgraph_msgs/msg/Clock',
    '/wave_elevation/lost': 'std_msgs/msg/UInt64',  # recording only: marks of lost samples
}
OUTPUT_TOPICS = ('/wave_force/first_order', '/wave_force/drift', '/motion/pose',
                 '/motion/twist')


def _elevation(n):
    return 0.1 * math.cos(W * n * DT + 0.3) + 0.02 * math.sin(1.7 * W * n * DT)


def _module_domain():
    """Return a ROS domain for the module's live run, drawn as conftest draws them.

    ``ros_domain_id`` is per test; the live run is shared by the module's tests, so it
    takes a domain of its own, far along the same pid-dependent sequence (1..101,
    neither 0 nor the caller's ROS_DOMAIN_ID).
    """
    reserved = {0, int(os.environ.get('ROS_DOMAIN_ID', '0'))}
    step = 60
    while (domain := (os.getpid() + step) % 102) in reserved:
        step += 1
    return domain


def _live_run(context, path):
    """Feed N samples to a deployed-style node (no block_on_build), as fast as it answers."""
    executor = SingleThreadedExecutor(context=context)
    node = WaveLoadNode(context=context, parameter_overrides=[
        Parameter(k, value=v) for k, v in {**LIVE_PARAMETERS, 'record_path': str(path)}.items()
    ])
    executor.add_node(node)
    probe = Probe(context, executor)
    try:
        probe.connect()
        for n in range(N):
            if n in (0, SWITCH):
                value = CURRENTS[n > 0]
                probe.current.publish(Float64(data=value))
                probe.spin_until(lambda v=value: node._current == v, timeout=30.0)
            probe.eta.publish(Float64(data=_elevation(n)))
            probe.spin_until(lambda e=n + 1: probe.answers >= e, timeout=30.0)
        end = time.monotonic() + 0.5  # the last drift and diagnostics reach the probe
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        last = node.last_output
    finally:
        executor.shutdown()
        node.destroy_node()  # closes the recording
        probe.node.destroy_node()
    return {'first': probe.first, 'drift': probe.drift, 'diagnostics': probe.diagnostics,
            'last': last}


@pytest.fixture(scope='module')
def live(tmp_path_factory):
    """Record the live run once for the module; return (bag directory, what the probe heard)."""
    path = tmp_path_factory.mktemp('live') / 'live_bag'
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=_module_domain())
    try:
        heard = _live_run(context, path)
    finally:
        rclpy.try_shutdown(context=context)
    return path, heard


def _series(bag_path, topic):
    """Return the [x, z] values of a topic's messages (force, position or velocity)."""
    with open_bag(bag_path) as bag:
        messages = [m.message for m in bag.messages([topic])]
    if topic == '/motion/pose':
        rows = [(m.pose.position.x, m.pose.position.z) for m in messages]
    elif topic == '/motion/twist':
        rows = [(m.twist.linear.x, m.twist.linear.z) for m in messages]
    else:
        rows = [(m.wrench.force.x, m.wrench.force.z) for m in messages]
    return np.array(rows, float).reshape(-1, 2)


def test_live_recording_reads_back_with_rosbags(live):
    path, heard = live
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        counts = {c.topic: c.msgcount for c in reader.connections}
        eta = [reader.deserialize(raw, c.msgtype).data
               for c, _, raw in reader.messages() if c.topic == '/wave_elevation']
        fx = [reader.deserialize(raw, c.msgtype).wrench.force.x
              for c, _, raw in reader.messages() if c.topic == '/wave_force/first_order']
    assert types == NODE_TOPICS
    assert counts['/wave_elevation'] == N
    assert counts['/current_speed'] == len(CURRENTS)
    assert counts['/clock'] == N
    assert counts['/wave_elevation/lost'] == 0
    # No wrench or motion while the wave is identified and the model starts.
    assert 0 < counts['/wave_force/first_order'] == len(heard['first']) < N
    assert counts['/motion/pose'] == counts['/motion/twist'] == len(heard['first'])
    assert counts['/wave_force/drift'] == len(heard['drift']) > 0
    assert counts['/diagnostics'] == len(heard['diagnostics']) > 0
    assert eta == [_elevation(n) for n in range(N)]
    assert fx == [m.wrench.force.x for m in heard['first']]
    with open_bag(path) as bag:
        parameters = bag.parameters
    assert parameters['build_delay'] == 1.0  # the deployed default, recorded
    assert parameters['body'] == 'free' and parameters['wave_frequency'] == 0.0
    # The run did what it is meant to exercise: a wave identified, then a model switch.
    last = heard['last'].diagnostics
    assert last.ready and last.model_current == pytest.approx(CURRENTS[1])
    assert not last.switching


def test_check_recomputes_the_live_run(live):
    path, heard = live
    with open_bag(path) as bag:
        result = check_recording(bag)
    assert result.steps == N
    assert set(result.outputs) == {'first_order', 'drift', 'motion/pose', 'motion/twist'}
    for output in result.outputs.values():
        assert output.counts_match, (output.name, len(output.recorded), len(output.recomputed))
        # Same code, inputs and order: the outputs agree to round-off.
        assert output.max_abs <= 1e-12 * output.scale, (output.name, output.max_abs)
    first = result.outputs['first_order']
    assert first.scale > 100.0  # N: the wave is on (rho g a R ~ 1000 N)
    assert result.outputs['motion/pose'].scale > 0.01  # m: the body moves
    assert result.passes(1e-12)


def test_check_command_reports_and_plots(live, tmp_path, capsys):
    from cylinder_hydro.cli import main

    path, _ = live
    png = tmp_path / 'check.png'
    assert main(['check', str(path), '--plot', str(png)]) == 0
    out = capsys.readouterr().out
    rows = {line.split()[0]: line.split() for line in out.splitlines() if line.strip()}
    n_first = str(len(_series(path, '/wave_force/first_order')))
    assert rows['first_order'][1:3] == [n_first, n_first]
    assert 'ok:' in out and 'FAIL' not in out
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def _copy_with_change(source, target, topic, index, delta):
    """Copy a bag, adding `delta` (N) to force.x of message `index` of `topic`."""
    from rclpy.serialization import deserialize_message, serialize_message

    with open_bag(source) as bag, BagWriter(target) as writer:
        for channel in bag.channels:
            writer.add_topic(channel.topic, channel.type_name)
        writer.write_parameters(bag.parameters)
        k = 0
        for m in bag.messages():
            data = m.data
            if m.topic == topic:
                if k == index:
                    msg = deserialize_message(data, WrenchStamped)
                    msg.wrench.force.x += delta
                    data = serialize_message(msg)
                k += 1
            writer.write_serialized(m.topic, data, m.log_time_ns, m.publish_time_ns)


def test_check_fails_on_a_changed_output(live, tmp_path, capsys):
    from cylinder_hydro.cli import main

    path, _ = live
    with open_bag(path) as bag:
        scale = np.max(np.abs(_series(path, '/wave_force/first_order')))
        count = bag.channel('/wave_force/first_order').message_count
    changed = tmp_path / 'changed.mcap'
    index = count - 50
    _copy_with_change(path, changed, '/wave_force/first_order', index, 1e-6 * scale)
    with open_bag(changed) as bag:
        result = check_recording(bag)
    first = result.outputs['first_order']
    nonzero = np.flatnonzero(np.any(first.difference != 0.0, axis=1))
    assert list(nonzero) == [index]
    assert first.max_abs == pytest.approx(1e-6 * scale, rel=1e-6)
    assert not result.passes(1e-9) and result.passes(1e-5)
    assert main(['check', str(changed), '--tolerance', '1e-9']) == 1
    out = capsys.readouterr().out
    assert 'FAIL: first_order' in out


class _Spinner:
    """A node spun by an executor of its own in a thread, as a separate process would be."""

    def __init__(self, node, context):
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def stop(self):
        self.executor.shutdown()
        self.thread.join(timeout=10)


def _second_node(context, recorded, path):
    with open_bag(recorded) as bag:
        parameters = {**bag.parameters, 'record_path': str(path)}
    return WaveLoadNode(context=context, parameter_overrides=[
        Parameter(k, value=v) for k, v in parameters.items()
    ])


@pytest.mark.parametrize('speed', ['as-fast-as-consumed', 'rate'])
def test_replay_into_a_second_node_gives_the_recorded_outputs(live, ros_domain_id, tmp_path,
                                                              speed):
    recorded, _ = live
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    second = tmp_path / 'second.mcap'
    node = _second_node(context, recorded, second)
    spinner = _Spinner(node, context)
    try:
        if speed == 'as-fast-as-consumed':
            with open_bag(recorded) as bag:
                result = replay(bag, context, as_fast_as_consumed=True)
            assert result.published == {'/current_speed': len(CURRENTS),
                                        '/wave_elevation': N}
            assert result.consumed == N
            assert set(result.not_selected) == {*OUTPUT_TOPICS, '/diagnostics', '/clock'}
        else:
            # The command line, in another process, at 2 x the recorded speed.
            run = subprocess.run(
                [sys.executable, '-m', 'cylinder_hydro.cli', 'replay', str(recorded),
                 '--rate', '2', '--domain-id', str(ros_domain_id)],
                capture_output=True, text=True, timeout=120,
                env={**os.environ, 'PYTHONPATH': str(REPO)},
            )
            assert run.returncode == 0, run.stderr
            assert f'published {N} messages on /wave_elevation' in run.stdout
            assert f"heard the node's answers to {N} elevation samples" in run.stdout
        end = time.monotonic() + 10
        while node.samples < N:
            assert time.monotonic() < end, f'{node.samples} of {N} samples stepped'
            time.sleep(0.02)
    finally:
        spinner.stop()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    for topic in OUTPUT_TOPICS:
        original, again = _series(recorded, topic), _series(second, topic)
        assert len(again) == len(original) > 0, topic
        np.testing.assert_allclose(again, original, rtol=0,
                                   atol=1e-12 * np.max(np.abs(original)), err_msg=topic)
    with open_bag(recorded) as a, open_bag(second) as b:
        inputs = ['/wave_elevation', '/current_speed']
        assert [m.data for m in b.messages(inputs)] == [m.data for m in a.messages(inputs)]


def test_replay_with_clock_gives_a_sim_time_node_the_recorded_time_axis(live, ros_domain_id,
                                                                      tmp_path):
    """`replay --clock` publishes the log times on /clock, as `ros2 bag play --clock`."""
    recorded, _ = live
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    second = tmp_path / 'sim.mcap'
    with open_bag(recorded) as bag:
        parameters = {**bag.parameters, 'record_path': str(second), 'use_sim_time': True}
    node = WaveLoadNode(context=context, parameter_overrides=[
        Parameter(k, value=v) for k, v in parameters.items()])
    spinner = _Spinner(node, context)
    try:
        with open_bag(recorded) as bag:
            result = replay(bag, context, as_fast_as_consumed=True, clock=True)
        assert result.consumed == N and '/clock' in result.not_selected
    finally:
        spinner.stop()
        node.destroy_node()
        rclpy.try_shutdown(context=context)

    def times(path, topic):
        with open_bag(path) as bag:
            return [(m.log_time_ns, m.message.header.stamp.sec * 10**9
                     + m.message.header.stamp.nanosec) for m in bag.messages([topic])]

    def log_times(path, topic):
        with open_bag(path) as bag:
            return [m.log_time_ns for m in bag.messages([topic])]

    # The live node, without sim time, stamped t0 + n time_step; the second node, on the
    # replayed clock, stamps and logs every output and sample at the same times.
    original = times(recorded, '/wave_force/first_order')
    assert np.all(np.diff([stamp for _, stamp in original]) == round(DT * 1e9))
    assert times(second, '/wave_force/first_order') == original
    assert times(second, '/wave_force/drift') == times(recorded, '/wave_force/drift')
    for topic in ('/wave_elevation', '/clock'):
        assert log_times(second, topic) == log_times(recorded, topic), topic
    # A current before the first sample is logged at the clock of its receipt, which the
    # first sample's /clock may have reached by then; every later one at its sample's time.
    currents, again = log_times(recorded, '/current_speed'), log_times(second, '/current_speed')
    assert again[1:] == currents[1:]
    assert currents[0] <= again[0] <= log_times(recorded, '/wave_elevation')[0]


# -- rosbag2 reference bags ---------------------------------------------------------------


@needs_ref_bags
def test_replay_publishes_the_talkers_strings(ros_domain_id):
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    listener = rclpy.create_node('listener', context=context)
    heard = []
    listener.create_subscription(String, '/topic', lambda m: heard.append(m.data),
                                 QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    spinner = _Spinner(listener, context)
    lines = []
    try:
        with open_bag(REF_BAGS / 'talker') as bag:
            result = replay(bag, context, rate=20.0, log=lines.append)
        end = time.monotonic() + 5
        while len(heard) < 10 and time.monotonic() < end:
            time.sleep(0.02)
    finally:
        spinner.stop()
        listener.destroy_node()
        rclpy.try_shutdown(context=context)
    assert heard == [f'Hello, world! {i}' for i in range(10)]
    # /rosout (rcl_interfaces/msg/Log) is importable and replayed too; /parameter_events
    # has no messages.
    assert result.published == {'/rosout': 10, '/topic': 10}
    assert result.skipped == () and lines == []
    assert result.consumed is None
    assert result.wall_time == pytest.approx(4.531 / 20, abs=0.2)  # recorded span / rate


def _cli(*args, env_domain=None):
    env = {**os.environ, 'PYTHONPATH': str(REPO)}
    if env_domain is not None:
        env['ROS_DOMAIN_ID'] = str(env_domain)
    return subprocess.run([sys.executable, '-m', 'cylinder_hydro.cli', *args],
                          capture_output=True, text=True, timeout=60, env=env)


@needs_ref_bags
def test_replay_names_what_it_skips(ros_domain_id):
    run = _cli('replay', str(REF_BAGS / 'bag_with_topics_and_service_events'),
               '--as-fast-as-consumed', '--wait', '1', env_domain=ros_domain_id)
    assert 'Traceback' not in run.stderr
    lines = run.stderr.strip().splitlines()
    skipped = {line.split()[2].rstrip(':'): line for line in lines if 'skipping' in line}
    assert set(skipped) == {'/events/write_split', '/test_service1/_service_event',
                            '/test_service2/_service_event', '/test_topic1', '/test_topic2'}
    for topic in ('/test_service1/_service_event', '/test_service2/_service_event'):
        assert 'service-event channel (test_msgs/srv/BasicTypes_Event)' in skipped[topic]
    for topic in ('/test_topic1', '/test_topic2'):
        assert 'test_msgs/msg/Strings is not importable' in skipped[topic]
    # Nothing in this bag can be published here: one error line, status 2.
    assert run.returncode == 2
    assert lines[-1].startswith('cylinder-hydro replay: error: ')
    assert 'no channel with messages that can be replayed' in lines[-1]


# -- damaged and cut files ----------------------------------------------------------------


def _node_like_bag(path):
    """Write a small recording with the node's topics and parameters, 5 messages a chunk."""
    with BagWriter(path, flush_every=5, flush_interval_s=None) as writer:
        writer.add_topic('/wave_elevation', Float64)
        writer.add_topic('/wave_force/first_order', WrenchStamped)
        writer.write_parameters({k: v for k, v in LIVE_PARAMETERS.items()})
        for n in range(60):
            t = 1_000_000_000 + n * 50_000_000
            writer.write('/wave_elevation', Float64(data=_elevation(n)), t)
            writer.write('/wave_force/first_order', WrenchStamped(), t)


@pytest.mark.parametrize('command', ['check', 'replay'])
@pytest.mark.parametrize('damage', ['chunk bytes flipped', 'cut short', 'garbage'])
def test_damaged_or_cut_files_give_one_line_and_status_2(tmp_path, ros_domain_id, command,
                                                         damage):
    whole = tmp_path / 'whole.mcap'
    _node_like_bag(whole)
    data = bytearray(whole.read_bytes())
    if damage == 'chunk bytes flipped':
        data[len(data) // 3] ^= 0xFF
    elif damage == 'cut short':
        data = data[: len(data) // 2]
    else:
        data = bytearray(np.random.default_rng(6).bytes(3000))
    bad = tmp_path / 'bad.mcap'
    bad.write_bytes(bytes(data))
    run = _cli(command, str(bad), env_domain=ros_domain_id)
    assert run.returncode == 2, (run.stdout, run.stderr)
    assert 'Traceback' not in run.stderr
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f'cylinder-hydro {command}: error: '), lines
    expected = {'chunk bytes flipped': 'damaged', 'cut short': 'truncated after',
                'garbage': 'not a readable MCAP file'}[damage]
    assert expected in lines[0]


def test_replay_publishes_with_the_recorded_history():
    import yaml
    from rclpy.qos import HistoryPolicy

    from cylinder_hydro.recording import qos_profiles_yaml
    from cylinder_hydro.recording.replay import qos_from_metadata

    keep_all = qos_from_metadata(yaml.safe_dump(qos_profiles_yaml([ELEVATION_QOS])))
    assert keep_all.history == HistoryPolicy.KEEP_ALL
    keep_last = qos_from_metadata(yaml.safe_dump(qos_profiles_yaml([OUTPUT_QOS])))
    assert (keep_last.history, keep_last.depth) == (HistoryPolicy.KEEP_LAST, 1000)
