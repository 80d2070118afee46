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
from node_rig import Probe  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

from cylinder_hydro.loads import EstimatorConfig, WaveLoadEstimator  # noqa: E402
from cylinder_hydro.parameters import WAVE_LOAD_NODE, WAVE_SOURCE, defaults  # noqa: E402
from cylinder_hydro.recording import open_bag  # noqa: E402
from cylinder_hydro.recording.replay import withheld  # noqa: E402
from cylinder_hydro.ros.interface import ELEVATION_QOS, OUTPUT_QOS  # noqa: E402
from cylinder_hydro.ros.wave_load_node import WaveLoadNode  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
W, DT = 3.0, 0.05  # encounter frequency (rad/s), time step (s): 42 steps per period
NODE_PARAMETERS = {
    'wave_frequency': W, 'time_step': DT, 'identification_window': 6.0, 'frame_id': 'hull',
}


def _elevation(n):
    return 0.1 * math.cos(W * n * DT + 0.3)


class _Probe(Probe):
    """The shared probe, sending this module's regular wave."""

    def __init__(self, context, executor):
        super().__init__(context, executor, poll=0.05)

    def send(self, samples, start=0):
        """Publish samples one at a time, waiting for each answer (one BEM step each)."""
        for n in range(start, start + samples):
            expected = self.answers + 1
            self.eta.publish(Float64(data=_elevation(n)))
            self.spin_until(lambda e=expected: self.answers >= e)


def _node(context, executor, **overrides):
    values = {**NODE_PARAMETERS, **overrides}
    node = WaveLoadNode(
        block_on_build=True, context=context,
        parameter_overrides=[Parameter(k, value=v) for k, v in values.items()],
    )
    executor.add_node(node)
    return node


def _ns(stamp):
    return stamp.sec * 10**9 + stamp.nanosec


def test_node_publishes_the_estimators_wrench_for_every_ready_sample(context):
    executor = SingleThreadedExecutor(context=context)
    node = _node(context, executor)
    probe = _Probe(context, executor)
    probe.connect()
    n = 300
    probe.send(n)
    node.destroy_node()

    config = EstimatorConfig.from_parameters(
        {k: v for k, v in NODE_PARAMETERS.items() if k != 'frame_id'}
    )
    with WaveLoadEstimator(config, block_on_build=True) as est:
        outs = [est.step(_elevation(k), 0.0) for k in range(n)]
    ready = [k for k, out in enumerate(outs) if out.diagnostics.ready]
    # Nothing while the wave is identified and the model ramps up; then every sample.
    assert 0 < ready[0] and ready == list(range(ready[0], n))
    assert len(probe.first) == len(ready)
    assert sum(withheld(d) for d in probe.diagnostics) == ready[0]
    # Stamped with the sample times: exactly time_step apart, from the first sample's
    # receipt (the withheld samples keep their places on the time axis).
    stamps = np.array([_ns(m.header.stamp) for m in probe.first])
    assert np.all(np.diff(stamps) == round(DT * 1e9))
    t0 = stamps[0] - ready[0] * round(DT * 1e9)
    assert {_ns(d.header.stamp) for d in probe.diagnostics if withheld(d)} \
        == {t0 + k * round(DT * 1e9) for k in range(ready[0])}
    assert {m.header.frame_id for m in probe.first} == {'hull'}
    forces = np.array([[m.wrench.force.x, m.wrench.force.z] for m in probe.first])
    torques = np.array([[m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z]
                        for m in probe.first])
    assert np.all(np.isfinite(forces)) and np.all(torques == 0.0)
    offline = np.array([outs[k].first_order for k in ready])
    assert np.max(np.abs(offline[-50:])) > 1.0  # the wave is on: forces of order rho g a R
    np.testing.assert_allclose(forces, offline, rtol=1e-12, atol=1e-9)
    assert probe.diagnostics
    status = probe.diagnostics[-1].status[0]
    values = {kv.key: kv.value for kv in status.values}
    assert float(values['latency (ms)']) >= 0.0 and values['ready'] == 'True'


def _run_with_diagnostics(context, samples, rewrite):
    """Run the node through ``samples`` samples, its estimator's diagnostics rewritten.

    ``rewrite(k, diagnostics)`` returns what sample k (from 0) reports instead. Returns
    (node, probe, the estimator's own outputs).
    """
    executor = SingleThreadedExecutor(context=context)
    node = _node(context, executor)
    step, calls = node.estimator.step, []

    def rewritten(*args, **kwargs):
        out = step(*args, **kwargs)
        calls.append(out)
        return out._replace(diagnostics=rewrite(len(calls) - 1, out.diagnostics))

    node.estimator.step = rewritten
    probe = _Probe(context, executor)
    probe.connect()
    probe.send(samples)
    node.destroy_node()
    return node, probe, calls


def test_a_step_longer_than_the_sample_period_is_reported_and_every_sample_answered(context):
    # The estimator's step reports its wall time; here steps 99-298 report 1.6 sample
    # periods (the scheduler of a loaded machine), the others 0.2 (whatever the machine's
    # load): each long one is counted, a WARN says so once a second of samples, and no
    # sample goes unanswered.
    node, probe, _ = _run_with_diagnostics(context, 400, lambda k, d: d._replace(
        latency=1.6 * DT if 99 <= k < 299 else 0.2 * DT))
    assert probe.answers == 400 and node.overruns == 200
    warned = [d.status[0] for d in probe.diagnostics
              if 'step longer than the sample period' in d.status[0].message]
    assert len(warned) == 200 // round(1.0 / DT)  # once a second of samples
    assert all(s.level == s.WARN or 'no wrench' in s.message for s in warned)
    assert '80 ms, the sample period 50 ms' in warned[0].message
    counts = [int({kv.key: kv.value for kv in d.status[0].values}
                  ['steps over the sample period']) for d in probe.diagnostics]
    assert counts == sorted(counts) and counts[-1] == 200


def test_a_standing_warning_is_published_as_it_changes_and_once_a_second(context):
    # Samples 300-499 carry a warning that stands ("stands"), sample 400 an event beside it:
    # the warning is published when it appears, at the event and when the event is gone,
    # then once a second with the rest, and its clearing at once; not at every sample.
    def warned(k, d):
        warnings = ('stands', 'event') if k == 400 else ('stands',) if 300 <= k < 500 else ()
        # A wall time well within the sample period, whatever the machine's load.
        return d._replace(warnings=warnings, latency=0.2 * DT)

    _, probe, calls = _run_with_diagnostics(context, 520, warned)
    assert all(out.diagnostics.ready for out in calls[280:])
    every = round(1.0 / DT)
    by_sample = {}  # sample index -> status, by the node's sample count at it
    for d in probe.diagnostics:
        status = d.status[0]
        by_sample[int({kv.key: kv.value for kv in status.values}['samples']) - 1] = status
    expected = set(range(300, 500, every)) | {401, 500}
    assert sorted(k for k in by_sample if 290 <= k <= 510) == sorted(expected)
    assert by_sample[400].message == 'stands; event'
    assert by_sample[400].level == by_sample[400].WARN
    assert by_sample[401].message == 'stands'
    assert by_sample[500].message == 'ok' and by_sample[500].level == by_sample[500].OK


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
    probe.send(300)
    before = np.array([[m.wrench.force.x, m.wrench.force.z] for m in probe.first[-20:]])
    stamps_before = [_ns(m.header.stamp) for m in probe.first]
    assert node.set_parameters([Parameter('length', value=3.0)])[0].successful
    # The rebuilt estimator starts again from rest, on a new sample clock: fed the same
    # stream from its start, it gives 3 times the force.
    probe.send(300)
    node.destroy_node()
    after = np.array([[m.wrench.force.x, m.wrench.force.z] for m in probe.first[-20:]])
    assert len(probe.first) == 2 * len(stamps_before) and len(before) == 20
    np.testing.assert_allclose(after, 3.0 * before, rtol=1e-9, atol=1e-6)
    # Its sample times start again at the receipt of its first sample, later.
    assert _ns(probe.first[len(stamps_before)].header.stamp) > stamps_before[-1]


def test_recording_holds_inputs_outputs_and_parameters(context, tmp_path):
    path = tmp_path / 'run.mcap'
    executor = SingleThreadedExecutor(context=context)
    node = _node(context, executor, record_path=str(path), drift_window=2.0)
    probe = _Probe(context, executor)
    probe.connect()
    probe.current.publish(Float64(data=0.0))
    probe.spin_until(lambda: node._current == 0.0)
    n = 350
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
    assert counts['/wave_elevation'] == counts['/clock'] == n
    assert counts['/wave_force/first_order'] == len(probe.first) > 0
    assert counts['/current_speed'] >= 1
    assert counts['/diagnostics'] >= 1
    assert eta == [_elevation(k) for k in range(n)]
    assert [m.wrench.force.x for m in first] == [m.wrench.force.x for m in probe.first]
    assert counts.get('/wave_force/drift', 0) == len(probe.drift) > 0
    assert params['record_path'] == str(path)
    assert params['frame_id'] == 'hull'
    assert params['wave_frequency'] == W


def test_use_sim_time_stamps_and_logs_with_the_clock_of_each_sample(context, tmp_path):
    path = tmp_path / 'sim.mcap'
    executor = SingleThreadedExecutor(context=context)
    node = _node(context, executor, use_sim_time=True, record_path=str(path))
    probe = _Probe(context, executor)
    probe.connect()
    probe.spin_until(lambda: probe.clock.get_subscription_count() >= 1)
    # A clock that is not the sample count: 1234.5 s, then steps of DT with a jitter.
    n = 220
    clock = [1234 * 10**9 + 5 * 10**8 + k * round(DT * 1e9) + 7_000 * (k % 3) for k in range(n)]
    for k, ns in enumerate(clock):
        sim = Clock(clock=Time(sec=ns // 10**9, nanosec=ns % 10**9))
        deadline = time.monotonic() + 10.0
        while node.get_clock().now().nanoseconds != ns:
            assert time.monotonic() < deadline, 'the node did not take the /clock time'
            probe.clock.publish(sim)
            executor.spin_once(timeout_sec=0.05)
        probe.send(1, start=k)
    node.destroy_node()

    stamps = [_ns(m.header.stamp) for m in probe.first]
    assert 0 < len(stamps) < n
    assert stamps == clock[n - len(stamps):]  # each wrench: its sample's clock
    with open_bag(path) as bag:
        logged = {topic: [m.log_time_ns for m in bag.messages([topic])]
                  for topic in ('/wave_elevation', '/clock', '/wave_force/first_order')}
        recorded_clock = [_ns(m.message.clock) for m in bag.messages(['/clock'])]
    assert logged['/wave_elevation'] == logged['/clock'] == recorded_clock == clock
    assert logged['/wave_force/first_order'] == stamps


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
def test_config_file_and_declarations_match_the_table(context, module, config):
    import importlib

    import yaml
    from rcl_interfaces.msg import ParameterType

    mod = importlib.import_module(f'cylinder_hydro.ros.{module}')
    values = yaml.safe_load((REPO / 'config' / config).read_text())[mod.NODE_NAME][
        'ros__parameters']
    table = WAVE_LOAD_NODE if module == 'wave_load_node' else WAVE_SOURCE
    assert set(values) == set(defaults(table))  # all but current_schedule, unset
    node_class = mod.WaveLoadNode if module == 'wave_load_node' else mod.WaveSource
    extra = {'start_timer': False} if module == 'wave_source' else {}
    node = node_class(context=context, **extra,
                      parameter_overrides=[Parameter(k, value=v) for k, v in values.items()])
    try:
        for name, value in values.items():
            assert node.get_parameter(name).value == value
        rclpy_own = {'use_sim_time', 'start_type_description_service'}
        assert set(node.get_parameters_by_prefix('')) - rclpy_own == set(table)
        types = {float: ParameterType.PARAMETER_DOUBLE, int: ParameterType.PARAMETER_INTEGER,
                 str: ParameterType.PARAMETER_STRING,
                 tuple: ParameterType.PARAMETER_DOUBLE_ARRAY}
        for name, spec in table.items():
            descriptor = node.describe_parameter(name)
            assert descriptor.type == types[spec.kind], name
            assert descriptor.description == spec.text, name
            assert descriptor.read_only == spec.read_only, name
            bounds = [*descriptor.floating_point_range, *descriptor.integer_range]
            assert [(r.from_value, r.to_value) for r in bounds] == (
                [(spec.low, spec.high)] if spec.kind in (float, int) else []), name
    finally:
        node.destroy_node()


@pytest.mark.parametrize('kind', ['single', 'events'])
def test_bench_times_the_executor_hand_over_of_every_sample(context, kind):
    # bench's floor of a live node: the measurement is made only when every queued sample
    # reaches the callback (NaN otherwise); how long it takes is bench's to report.
    from cylinder_hydro.bench import _executor_dispatch

    seconds = _executor_dispatch(context, 100, kind, block=50)
    if seconds is None:
        pytest.skip('this rclpy has no EventsExecutor')
    assert math.isfinite(seconds) and 0.0 < seconds < 1.0


def test_the_events_executor_cannot_call_the_nodes_elevation_callback(context):
    # The node spins on SingleThreadedExecutor: rclpy's EventsExecutor hands a sample over
    # in a tenth of its time (bench), but cannot call a callback that takes the message
    # info, which the node's elevation callback needs for the publication sequence
    # numbers. Once an rclpy can, this fails, and the node can move to it (ros/spin.py).
    from cylinder_hydro.bench import _events_message_info

    assert _events_message_info(context) is not True


def test_motion_is_advertised_for_a_free_body_only(context):
    executor = SingleThreadedExecutor(context=context)
    node = _node(context, executor)
    probe = _Probe(context, executor)
    probe.connect()
    probe.send(5)
    assert probe.node.count_publishers('motion/pose') == 0
    assert probe.node.count_publishers('motion/twist') == 0
    assert node.set_parameters([Parameter('body', value='free')])[0].successful
    probe.spin_until(lambda: probe.node.count_publishers('motion/pose') == 1
                     and probe.node.count_publishers('motion/twist') == 1)
    assert node.set_parameters([Parameter('body', value='fixed')])[0].successful
    probe.spin_until(lambda: probe.node.count_publishers('motion/pose') == 0
                     and probe.node.count_publishers('motion/twist') == 0)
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
    probe.spin_until(lambda: len(poses) == len(twists) == len(probe.first) > 0)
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
    # Phase-continuous at the step: each wave keeps k = w0^2 / g, its phase w0 t + k X(t)
    # with X = 0.3 (t - 1) m after it.
    x = 0.3 * np.maximum(t - 1.0, 0.0)
    expected = sum(c.amplitude * np.cos(c.w0 * t + c.w0**2 / wave_signals.G * x + c.phase)
                   for c in comps)
    np.testing.assert_allclose(eta, expected, rtol=0, atol=1e-14)
    # A schedule reaching a current with tau >= 1/4 for these waves is refused.
    (result,) = source.set_parameters(
        [Parameter('current_schedule', value=[0.0, 0.0, 1.0, 1.5])]
    )
    assert not result.successful and 'tau' in result.reason
    assert list(source.get_parameter('current_schedule').value) == [0.0, 0.0, 1.0, 0.3]
    source.destroy_node()


def test_readme_quick_start_runs_the_demo_with_no_arguments(ros_domain_id, tmp_path,
                                                            monkeypatch, capsys):
    """`./dev demo` and `./dev test` as the README says; the demo by its own code path."""
    from cylinder_hydro.cli import main

    readme = (REPO / 'README.md').read_text()
    quick = readme.split('## Quick start', 1)[1].split('```', 2)[1]
    assert [line.split('#')[0].split() for line in quick.splitlines()[1:] if line.strip()] \
        == [['./dev', 'demo'], ['./dev', 'test']]
    dev = (REPO / 'dev').read_text()
    assert 'exec "$VENV/bin/cylinder-hydro" "$cmd" "$@"' in dev  # ./dev demo = this main
    assert '"$VENV/bin/python" -m pytest -p no:cacheprovider "$@"' in dev  # ./dev test
    ignored = subprocess.run(['git', 'check-ignore', '-q', 'out/demo/demo.mcap'], cwd=REPO)
    assert ignored.returncode == 0, 'the default output folder is not ignored by git'

    monkeypatch.chdir(tmp_path)  # a fresh folder, as a fresh clone's root
    start = time.monotonic()
    assert main(['demo']) == 0
    wall = time.monotonic() - start
    printed = capsys.readouterr().out
    out = tmp_path / 'out' / 'demo'
    assert f'writing to {out}' in printed
    rows = dict(re.split(r'\s{2,}', line.strip(), maxsplit=1)
                for line in printed.splitlines()[1:] if line.strip())
    assert rows['samples'] == '1200'  # 60 s at 20 samples per second
    assert (out / 'demo.mcap').is_file() and (out / 'demo_forces.png').is_file()
    assert rows['its elevation vs the recorded, max (m)'] == '0'  # the answer's own waves
    with open_bag(out / 'demo.mcap') as bag:
        eta = [m.log_time_ns for m in bag.messages(['/wave_elevation'])]
        clock = [(m.log_time_ns, _ns(m.message.clock)) for m in bag.messages(['/clock'])]
        first = [(m.log_time_ns, _ns(m.message.header.stamp))
                 for m in bag.messages(['/wave_force/first_order'])]
        currents = {m.message.data for m in bag.messages(['/current_speed'])}
    step = round(1e9 / 20)
    # The sample times t_n = n / rate: on /clock, as log times, and as the wrenches' stamps.
    assert eta == [n * step for n in range(1200)]
    assert clock == [(t, t) for t in eta]
    assert first and all(log == stamp for log, stamp in first)
    assert np.all(np.diff([stamp for _, stamp in first]) == step)
    assert currents == {0.0, 0.25}  # the current changes during the run
    print(f'demo wall time {wall:.1f} s')


