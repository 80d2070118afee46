"""Every sample and every recorded message accounted for, with the node in its own process.

wave_load_node runs as ``python -m cylinder_hydro.ros.wave_load_node`` and records; the
simulator stand-in `stream_client.py` publishes in another process and hears the wrenches
with `SUBSCRIBER_QOS`. Sample n is ``stream_client.elevation(n)``, distinct for every n, so
the recording shows which samples the node stepped. Each run is checked against the
recording: the elevations recorded are the samples published, in order (or, where a
queue overflows on purpose, the gaps are counted and marked); the wrenches recorded are
bit for bit those heard; `cylinder-hydro check` passes (or fails with the lost count).
Both processes run in a namespace of the test process's own, apart from any other test
run's traffic on the same domain.
"""

import json
import os
import random
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

rclpy = pytest.importorskip('rclpy')

from mcap.reader import make_reader  # noqa: E402
from rosbags.highlevel import AnyReader  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

from cylinder_hydro.recording import open_bag  # noqa: E402
from cylinder_hydro.recording.check import check_recording, format_report  # noqa: E402
from cylinder_hydro.recording.reader import BagError  # noqa: E402
from cylinder_hydro.recording.recover import recover_bag  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))
from stream_client import elevation  # noqa: E402

CLIENT = Path(__file__).with_name('stream_client.py')
NODE_PARAMETERS = {
    'wave_frequency': 3.0, 'time_step': 0.05, 'identification_window': 6.0,
    'drift_window': 2.0,
}
FLUSH_INTERVAL_S = 1.0  # BagWriter's default, which the node uses
RATE_HZ = 100.0  # the stream the stop tests interrupt
TOLERANCE = 1e-9
NAMESPACE = f'/delivery_{os.getpid()}'
MCAP_MAGIC = b'\x89MCAP0\r\n'


class _Run:
    """A node process and a client process on one ROS domain, in one directory."""

    def __init__(self, directory: Path, domain: int, **parameters):
        directory.mkdir(parents=True, exist_ok=True)
        self.directory = directory
        self.record = directory / 'run.mcap'
        self.env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
        args = [sys.executable, '-m', 'cylinder_hydro.ros.wave_load_node', '--ros-args',
                '-r', f'__ns:={NAMESPACE}']
        for name, value in {**NODE_PARAMETERS, 'record_path': str(self.record),
                            **parameters}.items():
            args += ['-p', f'{name}:={value}']
        self.node_log = directory / 'node.log'
        with self.node_log.open('w') as log:
            self.node = subprocess.Popen(args, env=self.env, stdout=log,
                                         stderr=subprocess.STDOUT)
        self.client = None

    def start_client(self, *args: str) -> None:
        """Start the client; return once it publishes."""
        self.client = subprocess.Popen(
            [sys.executable, str(CLIENT), *args, '--out', str(self.directory / 'client.json'),
             '--ros-args', '-r', f'__ns:={NAMESPACE}'],
            env=self.env, stdout=subprocess.PIPE, text=True,
        )
        assert self.client.stdout.readline().strip() == 'publishing'

    def client_result(self, timeout: float) -> dict:
        assert self.client.wait(timeout=timeout) == 0
        return json.loads((self.directory / 'client.json').read_text())

    def stop_node(self, sig: int = signal.SIGINT) -> int:
        self.node.send_signal(sig)
        return self.node.wait(timeout=30)

    def close(self) -> None:
        for process in (self.client, self.node):
            if process is not None and process.poll() is None:
                process.kill()
                process.wait()


@pytest.fixture
def runs(tmp_path, ros_domain_id):
    """Make `_Run`s on the test's domain, one after the other; kill what is left at the end."""
    made = []

    def make(name: str, **parameters) -> _Run:
        run = _Run(tmp_path / name, ros_domain_id, **parameters)
        made.append(run)
        return run

    yield make
    for run in made:
        run.close()


def _recorded(path: Path) -> dict:
    """Return the recording's elevations, wrenches and loss marks, and its check."""
    with open_bag(path) as bag:
        assert not bag.truncated, bag.truncation

        def forces(topic):
            return [[m.message.wrench.force.x, m.message.wrench.force.z]
                    for m in bag.messages([topic])]

        return {
            'eta': [m.message.data for m in bag.messages([f'{NAMESPACE}/wave_elevation'])],
            'first': forces(f'{NAMESPACE}/wave_force/first_order'),
            'drift': forces(f'{NAMESPACE}/wave_force/drift'),
            'lost': [m.message.data
                     for m in bag.messages([f'{NAMESPACE}/wave_elevation/lost'])],
            'check': check_recording(bag),
        }


def _assert_every_sample_answered(recorded: dict, heard: dict, samples: int) -> None:
    assert recorded['eta'] == [elevation(n) for n in range(samples)]  # each once, in order
    assert recorded['lost'] == []
    assert len(heard['first']) + heard['withheld'] == samples  # one answer per sample
    assert 0 < len(heard['first']) == len(recorded['check'].first_steps)
    assert recorded['first'] == heard['first']
    assert recorded['drift'] == heard['drift'] and len(heard['drift']) > 0
    check = recorded['check']
    assert check.steps == samples and check.lost_samples == 0
    assert check.passes(TOLERANCE), format_report(check, TOLERANCE)
    last = heard['diagnostics'][-1][0]
    assert last['values']['samples lost'] == '0'


@pytest.mark.parametrize('mode, samples', [
    ('burst', 1000),
    ('lockstep', 300),
    ('rate', 360),  # 20 Hz, 18 s: drift from sample ~280 on
    pytest.param('burst', 20000, marks=pytest.mark.slow),
])
def test_every_sample_is_answered_once_in_order(runs, mode, samples):
    run = runs('stream')
    run.start_client('--samples', str(samples), '--mode', mode, '--rate', '20',
                     '--linger', '3')
    heard = run.client_result(timeout=120 + samples * 0.1)  # a guard only: a loaded machine
    assert run.stop_node() == 0
    assert heard['sent'] == samples
    _assert_every_sample_answered(_recorded(run.record), heard, samples)


@pytest.mark.slow
def test_samples_lost_by_a_keep_last_publisher_are_counted(runs):
    # The publisher keeps its last 100 samples only; a burst of 20,000 overflows the node's
    # queue (5,000) and the publisher's, which overwrites samples never delivered.
    samples = 20000
    run = runs('overflow')
    run.start_client('--samples', str(samples), '--mode', 'burst', '--publisher-depth',
                     '100', '--linger', '3')
    heard = run.client_result(timeout=600)
    assert run.stop_node() == 0
    recorded = _recorded(run.record)
    index = {elevation(n): n for n in range(samples)}
    stepped = [index[eta] for eta in recorded['eta']]
    assert stepped == sorted(set(stepped)) and stepped[-1] == samples - 1  # in order, once
    lost = samples - len(stepped)
    assert lost > 0
    assert sum(recorded['lost']) == lost  # every loss marked in the recording ...
    assert len(recorded['lost']) == sum(
        1 for a, b in zip(stepped[:-1], stepped[1:], strict=True) if b > a + 1)
    errors = [s for (s,) in heard['diagnostics'] if s['message'].startswith(
        'elevation samples lost')]
    assert sum(int(s['message'].split(':')[1].split()[0]) for s in errors) == lost  # ... and
    assert max(int(s['values']['samples lost']) for s in errors) == lost  # in diagnostics
    assert {s['level'] for s in errors} == {2}  # ERROR
    assert recorded['first'] == heard['first'] and len(heard['first']) == len(stepped)
    check = recorded['check']
    assert check.lost_samples == lost and not check.passes(TOLERANCE)
    assert f'FAIL: {lost} elevation samples lost' in '\n'.join(format_report(check, TOLERANCE))
    print(f'burst of {samples} through a keep-last 100 publisher: {len(stepped)} stepped, '
          f'{lost} lost at {len(recorded["lost"])} gaps, all counted')


def _wait_for_a_recorded_wrench(record: Path, timeout: float = 60.0) -> None:
    """Wait until the recording, read as it grows, holds a first-order wrench."""
    topic = f'{NAMESPACE}/wave_force/first_order'
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if record.exists():
            try:
                with open_bag(record) as bag:
                    if any(True for _ in bag.messages([topic])):
                        return
            except BagError:  # not even the header flushed yet
                pass
        time.sleep(0.1)
    raise AssertionError(f'{record}: no wrench recorded within {timeout:g} s')


def _stream_and_stop(run: _Run, rng: random.Random, sig: int) -> tuple[dict, float]:
    """Stream at RATE_HZ, send the node ``sig`` at a random moment; return what was heard."""
    run.start_client('--samples', '1000000', '--mode', 'rate', '--rate', str(RATE_HZ),
                     '--linger', '1')
    # Stopped at a random moment once wrenches are published (after the 6 s identification
    # window and the 2-period ramp of sample time, about 2 s of this stream), counted from
    # the first recorded wrench: on a loaded machine the node's start alone can take
    # longer than the warm-up.
    _wait_for_a_recorded_wrench(run.record)
    time.sleep(rng.uniform(0.5, 2.5))
    stopped_at = time.monotonic()
    run.node.send_signal(sig)
    status = run.node.wait(timeout=30)
    assert status == (-signal.SIGKILL if sig == signal.SIGKILL else 0), run.node_log.read_text()
    run.client.send_signal(signal.SIGTERM)
    return run.client_result(timeout=30), stopped_at


def _assert_stopped_cleanly(recorded: dict, heard: dict) -> None:
    stepped = len(recorded['eta'])
    assert stepped > 0 and stepped <= heard['sent']
    assert recorded['eta'] == [elevation(n) for n in range(stepped)]
    assert recorded['lost'] == []
    assert recorded['first'] == heard['first']  # every output published was recorded
    assert recorded['drift'] == heard['drift']
    check = recorded['check']
    assert check.passes(TOLERANCE), format_report(check, TOLERANCE)


@pytest.mark.parametrize('sig, stops', [
    (signal.SIGINT, 2), (signal.SIGTERM, 2),
    pytest.param(signal.SIGINT, 20, marks=pytest.mark.slow, id='SIGINT-20'),
    pytest.param(signal.SIGTERM, 20, marks=pytest.mark.slow, id='SIGTERM-20'),
])
def test_a_stop_by_signal_leaves_the_recording_equal_to_what_was_published(runs, sig, stops):
    rng = random.Random(sig * 1000 + stops)
    for k in range(stops):
        run = runs(f'stop{k}')
        heard, _ = _stream_and_stop(run, rng, sig)
        _assert_stopped_cleanly(_recorded(run.record), heard)


def _assert_standard_readers_open(path: Path, count: int) -> None:
    with path.open('rb') as stream:
        reader = make_reader(stream, validate_crcs=True)
        summary = reader.get_summary()
        assert summary.statistics.message_count == count
        assert sum(1 for _ in reader.iter_messages()) == count
        assert summary.chunk_indexes
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        assert sum(c.msgcount for c in reader.connections) == count
        assert sum(1 for _ in reader.messages()) == count


@pytest.mark.parametrize('stops', [2, pytest.param(20, marks=pytest.mark.slow, id='20')])
def test_a_killed_node_loses_at_most_the_flush_interval_and_recover_repairs(runs, stops):
    rng = random.Random(9 + stops)
    for k in range(stops):
        run = runs(f'kill{k}')
        heard, killed_at = _stream_and_stop(run, rng, signal.SIGKILL)
        with open_bag(run.record) as cut:
            assert cut.truncated
        assert not run.record.read_bytes().endswith(MCAP_MAGIC)  # no summary, no footer
        fixed = run.directory / 'recovered.mcap'
        result = recover_bag(run.record, fixed)
        _assert_standard_readers_open(fixed, result.messages)
        recorded = _recorded(fixed)
        assert recorded['eta'] == [elevation(n) for n in range(len(recorded['eta']))]
        stepped = len(recorded['first'])  # whole samples: each with its wrench, once ready
        assert 0 < stepped == len(recorded['check'].first_steps)
        assert recorded['first'] == heard['first'][:stepped]
        assert recorded['drift'] == heard['drift'][:len(recorded['drift'])]
        check = recorded['check']
        assert check.passes(TOLERANCE), format_report(check, TOLERANCE)
        # What is missing was published within the flush interval before the kill (a
        # margin of 0.3 s for the flusher thread's scheduling on a loaded machine).
        missing = heard['first_times'][stepped:]
        assert all(t > killed_at - FLUSH_INTERVAL_S - 0.3 for t in missing), (
            killed_at - min(missing))
        print(f'SIGKILL {k}: {len(heard["first"])} wrenches heard, {stepped} recovered, '
              f'{len(missing)} lost ({len(missing) / RATE_HZ:.2f} s at {RATE_HZ:g} Hz)')


@pytest.mark.parametrize('case', ['existing file', 'missing directory'])
def test_a_bad_record_path_is_one_line_and_status_2(tmp_path, ros_domain_id, case):
    path = tmp_path / 'taken.mcap'
    if case == 'existing file':
        path.write_bytes(b'')
    else:
        path = tmp_path / 'no' / 'such' / 'run.mcap'
    result = subprocess.run(
        [sys.executable, '-m', 'cylinder_hydro.ros.wave_load_node', '--ros-args',
         '-p', f'record_path:={path}'],
        env=dict(os.environ, ROS_DOMAIN_ID=str(ros_domain_id)),
        capture_output=True, text=True, timeout=60,
    )
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert lines[-1].startswith(f'wave_load_node: error: record_path {path}: cannot record')
    assert 'Traceback' not in result.stderr
    reason = {'existing file': 'File exists', 'missing directory': 'No such file'}[case]
    assert reason in lines[-1]


def test_recover_refuses_what_is_not_mcap_in_one_line(tmp_path, capsys):
    from cylinder_hydro.cli import main

    (tmp_path / 'junk.mcap').write_bytes(b'not an mcap file')
    assert main(['recover', str(tmp_path / 'junk.mcap'), str(tmp_path / 'out.mcap')]) == 2
    err = capsys.readouterr().err
    assert err.startswith('cylinder-hydro recover: error: ') and err.count('\n') == 1
    assert not (tmp_path / 'out.mcap').exists()


# -- in this process: the gap bookkeeping ------------------------------------------------


def test_sequence_gaps_count_what_never_arrived():
    from cylinder_hydro.ros.sequence import Gap, SequenceGaps

    gaps = SequenceGaps()
    got = [gaps.arrived(s) for s in [1, 2, 3, 7, 8, 20, None, 21, 2, 3]]
    assert got == [None, None, None, Gap(3, 4, 6, False), None, Gap(11, 9, 19, False), None,
                   None, Gap(0, 21, 2, True), None]
    assert (gaps.lost, gaps.gaps) == (14, 2)


def _diagnostics_of(bag, topic):
    return [m.message.status[0] for m in bag.messages([topic])]


def test_lost_samples_are_diagnosed_marked_and_fail_the_check(context, tmp_path):
    from rclpy.parameter import Parameter
    from std_msgs.msg import Float64

    from cylinder_hydro.ros.wave_load_node import WaveLoadNode

    sequences = [*range(1, 51), *range(56, 121), 130, *range(131, 141), *range(1, 11)]
    names = {}
    for namespace in ('/ship_a', '/ship_b'):
        path = tmp_path / f'{namespace[1:]}.mcap'
        node = WaveLoadNode(block_on_build=True, context=context, namespace=namespace,
                            parameter_overrides=[
                                Parameter(k, value=v) for k, v in
                                {**NODE_PARAMETERS, 'record_path': str(path)}.items()])
        for n, sequence in enumerate(sequences):
            node._on_sample(Float64(data=elevation(n)),
                            {'publication_sequence_number': sequence})
        assert (node.gaps.lost, node.gaps.gaps) == (5 + 9, 2)
        node.destroy_node()
        with open_bag(path) as bag:
            statuses = _diagnostics_of(bag, f'{namespace}/diagnostics')
            lost = [m.message.data for m in bag.messages([f'{namespace}/wave_elevation/lost'])]
            check = check_recording(bag)
        names[namespace] = {(s.name, s.hardware_id) for s in statuses}
        errors = [s for s in statuses if s.message.startswith('elevation samples lost')]
        assert [s.message.split(';')[0] for s in errors] == [
            'elevation samples lost: 5 (publication sequence numbers 51 to 55) never arrived,'
            ' 5 in total',
            'elevation samples lost: 9 (publication sequence numbers 121 to 129) never'
            ' arrived, 14 in total',
        ]
        assert {ord(s.level) for s in errors} == {2}  # ERROR
        [restart] = [s for s in statuses if 'sequence restarted' in s.message]
        assert ord(restart.level) >= 1
        assert lost == [5, 9]
        assert check.lost_samples == 14 and check.gaps == 2
        assert all(o.passes(TOLERANCE) for o in check.outputs.values())  # the numbers agree,
        assert not check.passes(TOLERANCE)  # but the stream was not the one published
        report = format_report(check, TOLERANCE)
        assert 'FAIL: 14 elevation samples lost before the node (at 2 places in the ' \
               'publication sequence)' in report
    assert names == {
        '/ship_a': {('/ship_a/wave_load_node: wave load estimator', '/ship_a/wave_load_node')},
        '/ship_b': {('/ship_b/wave_load_node: wave load estimator', '/ship_b/wave_load_node')},
    }


def test_soak_through_the_recording_node_counts_every_message(ros_domain_id, tmp_path, capsys):
    from cylinder_hydro.cli import main

    assert main(['soak', '--steps', '600', '--reports', '2',
                 '--record', str(tmp_path / 'soak.mcap')]) == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    counted = re.search(r'/wave_elevation (\d+)/(\d+), /wave_force/first_order (\d+)/(\d+), '
                        r'/wave_force/drift (\d+)/(\d+), /wave_elevation/lost (\d+)/(\d+); '
                        r'nothing lost$', last)
    assert counted, last
    elevations, first, drift, lost = (tuple(map(int, counted.groups()[k:k + 2]))
                                      for k in range(0, 8, 2))
    assert elevations == (600, 600) and lost == (0, 0)
    assert first[0] == first[1] > 0  # a wrench for every sample whose estimate was ready
    assert drift[0] == drift[1] > 0
