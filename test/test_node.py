"""wave_load_node over DDS: in-process executors, each test in its own ROS_DOMAIN_ID.

The node's wrenches are checked against a `WaveLoadEstimator` fed the same samples offline,
so the adapter is checked to pass data through unchanged; the installed executable from a
colcon build is run as a separate process and heard from this one.
"""

import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from builtin_interfaces.msg import Time  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import WrenchStamped  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

from cylinder_hydro.loads import EstimatorConfig, WaveLoadEstimator  # noqa: E402
from cylinder_hydro.recording import open_bag  # noqa: E402
from cylinder_hydro.ros.interface import ELEVATION_QOS, OUTPUT_QOS  # noqa: E402
from cylinder_hydro.ros.wave_load_node import WaveLoadNode  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
W, DT = 3.0, 0.05  # encounter frequency (rad/s), time step (s): 42 steps per period
NODE_PARAMETERS = {
    'wave_frequency': W, 'time_step': DT, 'identification_window': 6.0, 'frame_id': 'hull',
}


def _elevation(n):
    return 0.1 * math.cos(W * n * DT + 0.3)


class _Probe:
    """A helper node: publishes elevation and current, collects what the node publishes."""

    def __init__(self, context, executor):
        self.node = rclpy.create_node('probe', context=context)
        self.eta = self.node.create_publisher(Float64, 'wave_elevation', ELEVATION_QOS)
        self.current = self.node.create_publisher(Float64, 'current_speed', 10)
        self.clock = self.node.create_publisher(Clock, '/clock', 10)
        self.first, self.drift, self.diagnostics = [], [], []
        self.node.create_subscription(WrenchStamped, 'wave_force/first_order',
                                      self.first.append, OUTPUT_QOS)
        self.node.create_subscription(WrenchStamped, 'wave_force/drift', self.drift.append,
                                      OUTPUT_QOS)
        self.node.create_subscription(DiagnosticArray, 'diagnostics', self.diagnostics.append,
                                      OUTPUT_QOS)
        self.executor = executor
        executor.add_node(self.node)

    def spin_until(self, condition, timeout=20.0):
        end = time.monotonic() + timeout
        while not condition():
            assert time.monotonic() < end, 'timed out'
            self.executor.spin_once(timeout_sec=0.05)

    def connect(self, subscriptions=1):
        self.spin_until(lambda: self.eta.get_subscription_count() >= subscriptions
                        and self.node.count_publishers('wave_force/first_order') >= 1)

    def send(self, samples, start=0):
        """Publish samples one at a time, waiting for each wrench (one BEM step each)."""
        for n in range(start, start + samples):
            expected = len(self.first) + 1
            self.eta.publish(Float64(data=_elevation(n)))
            self.spin_until(lambda e=expected: len(self.first) >= e)


def _node(context, executor, **overrides):
    values = {**NODE_PARAMETERS, **overrides}
    node = WaveLoadNode(
        block_on_build=True, context=context,
        parameter_overrides=[Parameter(k, value=v) for k, v in values.items()],
    )
    executor.add_node(node)
    return node


def test_node_publishes_the_estimators_wrench_for_every_sample(context):
    executor = SingleThreadedExecutor(context=context)
    node = _node(context, executor)
    probe = _Probe(context, executor)
    probe.connect()
    n = 300
    probe.send(n)
    node.destroy_node()

    assert len(probe.first) == n
    assert {m.header.frame_id for m in probe.first} == {'hull'}
    forces = np.array([[m.wrench.force.x, m.wrench.force.z] for m in probe.first])
    torques = np.array([[m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z]
                        for m in probe.first])
    assert np.all(np.isfinite(forces)) and np.all(torques == 0.0)
    config = EstimatorConfig.from_parameters(
        {k: v for k, v in NODE_PARAMETERS.items() if k != 'frame_id'}
    )
    with WaveLoadEstimator(config, block_on_build=True) as est:
        offline = np.array([est.step(_elevation(k), 0.0).first_order for k in range(n)])
    assert np.max(np.abs(offline[-50:])) > 1.0  # the wave is on: forces of order rho g a R
    np.testing.assert_allclose(forces, offline, rtol=1e-12, atol=1e-9)
    assert probe.diagnostics
    status = probe.diagnostics[-1].status[0]
    values = {kv.key: kv.value for kv in status.values}
    assert float(values['latency (ms)']) >= 0.0 and values['ready'] == 'True'


def test_out_of_range_parameters_are_refused(context):
    executor = SingleThreadedExecutor(context=context)
    node = _node(context, executor)
    try:
        for name, value in [
            ('radius', -1.0),  # outside the declared FloatingPointRange
            ('max_components', 0),  # outside the IntegerRange
            ('draft', 2.5),  # in range, but not below 2 radius: the set-parameters callback
            ('time_step', 0.5),  # 4 steps per period of wave_frequency
            ('body', 'floating'),
            ('frame_id', ''),
            ('record_path', '/tmp/x.mcap'),  # read-only
        ]:
            (result,) = node.set_parameters([Parameter(name, value=value)])
            assert not result.successful, (name, value)
            assert result.reason
        assert node.get_parameter('radius').value == 1.0
        assert node.get_parameter('draft').value == 1.0
        # Together, a larger radius makes the larger draft valid.
        result = node.set_parameters_atomically(
            [Parameter('radius', value=2.0), Parameter('draft', value=2.5)]
        )
        assert result.successful, result.reason
        assert node.estimator.config.draft == 2.5
    finally:
        node.destroy_node()
    with pytest.raises(Exception, match='radius'):
        WaveLoadNode(context=context, parameter_overrides=[Parameter('radius', value=1e6)])


def test_length_change_at_run_time_scales_the_force(context):
    executor = SingleThreadedExecutor(context=context)
    node = _node(context, executor)
    probe = _Probe(context, executor)
    probe.connect()
    probe.send(200)
    before = np.array([[m.wrench.force.x, m.wrench.force.z] for m in probe.first[-20:]])
    assert node.set_parameters([Parameter('length', value=3.0)])[0].successful
    # The rebuilt estimator starts again from rest, on a new sample clock: fed the same
    # stream from its start, it gives 3 times the force.
    probe.send(200)
    node.destroy_node()
    after = np.array([[m.wrench.force.x, m.wrench.force.z] for m in probe.first[-20:]])
    np.testing.assert_allclose(after, 3.0 * before, rtol=1e-9, atol=1e-6)


def test_recording_holds_inputs_outputs_and_parameters(context, tmp_path):
    path = tmp_path / 'run.mcap'
    executor = SingleThreadedExecutor(context=context)
    node = _node(context, executor, record_path=str(path), drift_window=2.0)
    probe = _Probe(context, executor)
    probe.connect()
    probe.current.publish(Float64(data=0.0))
    probe.spin_until(lambda: node._current == 0.0)
    n = 250
    probe.send(n)
    end = time.monotonic() + 0.5  # let the last drift message arrive too
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
    node.destroy_node()  # closes the bag

    with open_bag(path) as bag:
        counts = {}
        for message in bag.messages():
            counts[message.topic] = counts.get(message.topic, 0) + 1
        params = bag.parameters
        first = [m.message for m in bag.messages(['/wave_force/first_order'])]
        eta = [m.message.data for m in bag.messages(['/wave_elevation'])]
    assert not bag.truncated
    assert counts['/wave_elevation'] == n
    assert counts['/wave_force/first_order'] == n
    assert counts['/current_speed'] >= 1
    assert counts['/diagnostics'] >= 1
    assert eta == [_elevation(k) for k in range(n)]
    assert [m.wrench.force.x for m in first] == [m.wrench.force.x for m in probe.first]
    assert counts.get('/wave_force/drift', 0) == len(probe.drift) > 0
    assert params['record_path'] == str(path)
    assert params['frame_id'] == 'hull'
    assert params['wave_frequency'] == W


def test_use_sim_time_stamps_with_the_ros_clock(context):
    executor = SingleThreadedExecutor(context=context)
    node = _node(context, executor, use_sim_time=True)
    probe = _Probe(context, executor)
    probe.connect()
    probe.spin_until(lambda: probe.clock.get_subscription_count() >= 1)
    sim = Clock(clock=Time(sec=1234, nanosec=500))
    deadline = time.monotonic() + 10.0
    while node.get_clock().now().nanoseconds != 1234 * 10**9 + 500:
        assert time.monotonic() < deadline, 'the node did not take the /clock time'
        probe.clock.publish(sim)
        executor.spin_once(timeout_sec=0.05)
    probe.send(3)
    node.destroy_node()
    assert {(m.header.stamp.sec, m.header.stamp.nanosec) for m in probe.first} == {(1234, 500)}


# -- the installed executable, in another process ---------------------------------------


def _ignore(directory, names):
    skipped = {n for n in names if n == '__pycache__' or n.endswith('.egg-info')}
    if Path(directory) == REPO:
        skipped |= {'.git', '.venv', '.venv.lock', 'build', 'install', 'log', 'out',
                    '.pytest_cache', '.ruff_cache', '.hypothesis'} & set(names)
    return skipped


@pytest.fixture(scope='module')
def installed(tmp_path_factory):
    """Build with colcon as test_package_layout does; return (prefix, environment)."""
    if shutil.which('colcon') is None and not _has_colcon():
        pytest.skip('colcon is not installed (it comes with the test extra)')
    ws = tmp_path_factory.mktemp('colcon_ws')
    shutil.copytree(REPO, ws / 'src' / 'cylinder_hydro', ignore=_ignore)
    env = dict(os.environ, COLCON_HOME=str(ws / 'colcon_home'))
    result = subprocess.run(
        [sys.executable, '-m', 'colcon', '--log-base', str(ws / 'log'), 'build',
         '--base-paths', str(ws / 'src'), '--packages-select', 'cylinder_hydro',
         '--build-base', str(ws / 'build'), '--install-base', str(ws / 'install')],
        cwd=ws, env=env, capture_output=True, text=True, timeout=300,
    )
    assert result.returncode == 0, f'colcon build failed:\n{result.stdout}\n{result.stderr}'
    prefix = ws / 'install' / 'cylinder_hydro'
    (site,) = prefix.glob('lib/python*/site-packages')
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(
        [str(site)] + [p for p in env.get('PYTHONPATH', '').split(os.pathsep) if p]
    )
    env['AMENT_PREFIX_PATH'] = os.pathsep.join(
        [str(prefix), sys.prefix]
        + [p for p in env.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    )
    return prefix, env


def _has_colcon():
    import importlib.util

    return importlib.util.find_spec('colcon_core') is not None


def test_installed_node_talks_over_dds_and_stops_on_sigterm(installed, context, ros_domain_id,
                                                            tmp_path):
    prefix, env = installed
    env = dict(env, ROS_DOMAIN_ID=str(ros_domain_id))
    bag = tmp_path / 'external.mcap'
    process = subprocess.Popen(
        [str(prefix / 'lib' / 'cylinder_hydro' / 'wave_load_node'), '--ros-args',
         '-p', 'frame_id:=external', '-p', f'wave_frequency:={W}', '-p', f'time_step:={DT}',
         '-p', 'identification_window:=6.0', '-p', f'record_path:={bag}'],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        executor = SingleThreadedExecutor(context=context)
        probe = _Probe(context, executor)
        probe.spin_until(lambda: probe.eta.get_subscription_count() >= 1, timeout=30.0)
        probe.spin_until(lambda: probe.node.count_publishers('wave_force/first_order') >= 1)
        time.sleep(0.5)  # the subscription's matching on the node's side
        sent = 0
        end = time.monotonic() + 30.0
        while len(probe.first) < 100:
            assert time.monotonic() < end, f'{len(probe.first)} wrenches for {sent} samples'
            probe.eta.publish(Float64(data=_elevation(sent)))
            sent += 1
            executor.spin_once(timeout_sec=DT)
        forces = np.array([[m.wrench.force.x, m.wrench.force.z] for m in probe.first])
        assert np.all(np.isfinite(forces))
        assert {m.header.frame_id for m in probe.first} == {'external'}
        process.send_signal(signal.SIGTERM)
        out, err = process.communicate(timeout=20)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert process.returncode == 0, err
    with open_bag(bag) as recorded:  # closed on SIGTERM: complete, with its summary
        assert not recorded.truncated
        assert recorded.channel('/wave_force/first_order').message_count >= len(probe.first)


@pytest.mark.parametrize('module, config', [
    ('wave_load_node', 'wave_load.yaml'), ('wave_source', 'wave_source.yaml'),
])
def test_config_file_matches_the_declared_parameters(context, module, config):
    import importlib

    import yaml

    mod = importlib.import_module(f'cylinder_hydro.ros.{module}')
    values = yaml.safe_load((REPO / 'config' / config).read_text())[mod.NODE_NAME][
        'ros__parameters']
    declared = {*mod.FLOAT_PARAMETERS, *mod.INTEGER_PARAMETERS, *mod.STRING_PARAMETERS}
    assert set(values) == declared
    node_class = mod.WaveLoadNode if module == 'wave_load_node' else mod.WaveSource
    extra = {'start_timer': False} if module == 'wave_source' else {}
    node = node_class(context=context, **extra,
                      parameter_overrides=[Parameter(k, value=v) for k, v in values.items()])
    try:
        for name, value in values.items():
            assert node.get_parameter(name).value == value
    finally:
        node.destroy_node()


def test_free_body_publishes_its_motion(context):
    from geometry_msgs.msg import PoseStamped, TwistStamped

    executor = SingleThreadedExecutor(context=context)
    node = _node(context, executor, body='free')
    probe = _Probe(context, executor)
    poses, twists = [], []
    probe.node.create_subscription(PoseStamped, 'motion/pose', poses.append, OUTPUT_QOS)
    probe.node.create_subscription(TwistStamped, 'motion/twist', twists.append, OUTPUT_QOS)
    probe.connect()
    probe.spin_until(lambda: probe.node.count_publishers('motion/pose') >= 1)
    n = 300
    probe.send(n)
    probe.spin_until(lambda: len(poses) == n and len(twists) == n)
    last = node.last_output
    node.destroy_node()
    assert {m.header.frame_id for m in poses} == {'hull'}
    assert poses[-1].pose.position.x == last.motion.position[0]
    assert poses[-1].pose.position.z == last.motion.position[1]
    assert twists[-1].twist.linear.z == last.motion.velocity[1]
    heave = np.array([m.pose.position.z for m in poses[-100:]])
    assert np.all(np.isfinite(heave)) and np.ptp(heave) > 0.01  # moves in 0.1 m waves


def test_wave_source_publishes_the_signal_and_the_current_schedule(context):
    from cylinder_hydro import wave_signals
    from cylinder_hydro.ros.wave_source import WaveSource

    executor = SingleThreadedExecutor(context=context)
    source = WaveSource(start_timer=False, context=context, parameter_overrides=[
        Parameter('kind', value='bichromatic'), Parameter('rate', value=10.0),
        Parameter('current_schedule', value=[0.0, 0.0, 1.0, 0.3]),
    ])
    executor.add_node(source)
    probe = _Probe(context, executor)
    eta, current = [], []
    probe.node.create_subscription(Float64, 'wave_elevation', lambda m: eta.append(m.data),
                                   ELEVATION_QOS)
    probe.node.create_subscription(Float64, 'current_speed', lambda m: current.append(m.data),
                                   ELEVATION_QOS)
    probe.spin_until(lambda: source.count_subscribers('wave_elevation') >= 1
                     and source.count_subscribers('current_speed') >= 1)
    n = 20
    for _ in range(n):
        source.publish_next()
    probe.spin_until(lambda: len(eta) == n and len(current) == n)
    comps = wave_signals.bichromatic(0.1, 2.0, 0.05, 2.5)
    t = 0.1 * np.arange(n)
    u = np.where(t < 1.0, 0.0, 0.3)
    assert current == list(u)
    np.testing.assert_allclose(
        eta, [wave_signals.elevation(comps, tk, uk) for tk, uk in zip(t, u, strict=True)],
        rtol=0, atol=1e-15,
    )
    # A schedule reaching a current with tau >= 1/4 for these waves is refused.
    (result,) = source.set_parameters(
        [Parameter('current_schedule', value=[0.0, 0.0, 1.0, 1.5])]
    )
    assert not result.successful and 'tau' in result.reason
    assert list(source.get_parameter('current_schedule').value) == [0.0, 0.0, 1.0, 0.3]
    source.destroy_node()


def test_demo_writes_a_recording_a_figure_and_a_summary(ros_domain_id, tmp_path, capsys):
    from cylinder_hydro.cli import main

    assert main(['demo', '--out', str(tmp_path), '--duration', '6', '--drift-window', '2',
                 '--domain-id', str(ros_domain_id)]) == 0
    printed = capsys.readouterr().out
    rows = dict(re.split(r'\s{2,}', line.strip(), maxsplit=1)
                for line in printed.splitlines() if line.strip())
    assert rows['samples'] == '120'
    assert float(rows['real-time factor']) > 0
    assert float(rows['Fz amplitude, last 5 s (N)']) > 0
    assert (tmp_path / 'demo.mcap').is_file() and (tmp_path / 'demo_forces.png').is_file()
    with open_bag(tmp_path / 'demo.mcap') as bag:
        assert bag.channel('/wave_force/first_order').message_count == 120
        assert bag.channel('/wave_elevation').message_count == 120
