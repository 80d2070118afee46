"""Bad input, faults and bad arguments (docs/robustness.md), on a live in-process node.

The node runs on simulated time driven by the test's /clock, so that arrival times (and
with them gaps and bursts) are exactly those the test sets. Every case checks that the
node keeps publishing one wrench per sample, that every published number is finite, and
that a diagnostic at the documented level names the case. The command line's and the
executable's bad-argument paths are run as subprocesses.
"""

import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from cylinder_hydro.loads import EstimatorConfig, WaveLoadEstimator

rclpy = pytest.importorskip('rclpy')

from builtin_interfaces.msg import Time  # noqa: E402
from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from node_rig import Probe  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

from cylinder_hydro.ros.wave_load_node import WaveLoadNode  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
G, W, DT, A = 9.81, 3.0, 0.05, 0.1  # m/s^2, rad/s (U = 0: intrinsic = encounter), s, m
LIMIT = math.pi * G / (7 * W**2)  # lambda / 14 = 2 pi g / w^2 / 14 (m), 0.49 m at 3 rad/s
WARMUP = 300  # samples before a fault: past the first forecast fit and the model's ramp


def _eta(n):
    return A * math.cos(W * n * DT + 0.3)


class _Rig(Probe):
    """The node (``load``) on simulated time and the probe that drives its clock and inputs."""

    def __init__(self, context, **parameters):
        values = {'wave_frequency': W, 'time_step': DT, 'identification_window': 6.0,
                  'drift_window': 2.0, 'use_sim_time': True, **parameters}
        executor = SingleThreadedExecutor(context=context)
        self.load = WaveLoadNode(
            block_on_build=True, context=context,
            parameter_overrides=[Parameter(k, value=v) for k, v in values.items()],
        )
        executor.add_node(self.load)
        super().__init__(context, executor)
        self.sent = 0
        self.t = 0.0  # simulated time (s) of the clock
        self.connect(clock=True)

    def set_clock(self, t):
        """Set the simulated time to t (s) and wait until the node has it."""
        self.t = t
        ns = round(t * 1e9)
        msg = Clock(clock=Time(sec=ns // 10**9, nanosec=ns % 10**9))
        end = time.monotonic() + 10.0
        while self.load.get_clock().now().nanoseconds != ns:
            assert time.monotonic() < end, 'the node did not take the /clock time'
            self.clock.publish(msg)
            self.executor.spin_once(timeout_sec=0.02)

    def set_current(self, value):
        self.current.publish(Float64(data=value))
        self.spin_until(lambda: self.load._current == value
                        or (math.isnan(value) and math.isnan(self.load._current)))

    def send(self, values, dt=DT):
        """Publish samples at dt of simulated time each, one wrench awaited per sample."""
        for value in values:
            self.set_clock(self.t + dt)
            self.publish([value])

    def publish(self, values):
        """Publish samples at once, without moving the clock; wait for their answers."""
        for value in values:
            self.eta.publish(Float64(data=value))
        self.sent += len(values)
        self.spin_until(lambda: self.answers >= self.sent)

    def warm_up(self, n=WARMUP):
        self.send([_eta(k) for k in range(n)])

    def n_answered(self):
        """Return the samples answered: by a wrench, or by a status saying why none was."""
        return self.answers

    def flush(self, quiet=0.1):
        """Spin until nothing has arrived for ``quiet`` s (the diagnostics after a wrench)."""
        count, end = -1, 0.0
        while count != len(self.diagnostics) + len(self.first) + len(self.drift) \
                or time.monotonic() < end:
            if count != len(self.diagnostics) + len(self.first) + len(self.drift):
                count = len(self.diagnostics) + len(self.first) + len(self.drift)
                end = time.monotonic() + quiet
            self.executor.spin_once(timeout_sec=0.02)

    def statuses(self):
        self.flush()
        return [s for d in self.diagnostics for s in d.status]

    def close(self):
        end = time.monotonic() + 0.2
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)
        self.load.destroy_node()
        self.node.destroy_node()


@pytest.fixture
def rig(context):
    """Yield a factory of `_Rig`, closed afterwards."""
    made = []

    def make(**parameters):
        made.append(_Rig(context, **parameters))
        return made[-1]

    yield make
    for r in made:
        r.close()


def _all_finite(rig):
    rig.flush()
    values = [
        v for m in rig.first + rig.drift
        for v in (m.wrench.force.x, m.wrench.force.y, m.wrench.force.z,
                  m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z)
    ]
    return len(values) > 0 and all(math.isfinite(v) for v in values)


def _reported(rig, phrase, level):
    """Statuses at ``level`` whose message names ``phrase``."""
    return [s for s in rig.statuses() if phrase in s.message and s.level == level]


def _value(status, key):
    return {kv.key: kv.value for kv in status.values}[key]


ERROR, WARN = DiagnosticStatus.ERROR, DiagnosticStatus.WARN


@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf])
def test_non_finite_elevation_is_held_with_an_error(rig, bad):
    r = rig()
    r.warm_up()
    r.send([bad, bad, _eta(WARMUP + 2)])
    r.send([_eta(k) for k in range(WARMUP + 3, WARMUP + 20)])
    assert r.n_answered() == r.sent == WARMUP + 20  # an answer per sample, the bad ones too
    assert _all_finite(r)
    (first, second) = _reported(r, 'elevation not finite', ERROR)
    assert f'holding {_eta(WARMUP - 1):.6g} m' in first.message  # the last valid sample
    assert not _reported(r, 'elevation not finite', WARN)


@pytest.mark.parametrize('bad', [10 * LIMIT, -1e3, 1e308])
def test_elevation_beyond_breaking_is_held_with_an_error(rig, bad):
    r = rig()
    r.warm_up()
    r.send([bad, _eta(WARMUP + 1)])
    r.send([_eta(k) for k in range(WARMUP + 2, WARMUP + 20)])
    assert r.n_answered() == r.sent
    assert _all_finite(r)
    (status,) = _reported(r, 'elevation beyond breaking', ERROR)
    assert f'lambda/14 = {LIMIT:.4g} m' in status.message
    # Held, the sample does not reach the identification: the wave stays 0.1 m.
    assert float(_value(r.statuses()[-1], 'wave 0 amplitude (m)')) == pytest.approx(A, rel=0.02)


def test_steady_wave_beyond_breaking_is_clamped_with_an_error(rig):
    r = rig()
    big = 1.3 * LIMIT  # every crest beyond lambda/14: held, and the fit clamped
    r.send([big * math.cos(W * k * DT) for k in range(WARMUP)])
    assert r.n_answered() == r.sent
    assert _all_finite(r)
    clamped = _reported(r, 'wave beyond breaking', ERROR)
    assert clamped and f'clamped to {LIMIT:.4g} m' in clamped[-1].message
    assert float(_value(clamped[-1], 'wave 0 amplitude (m)')) == pytest.approx(LIMIT, rel=1e-5)
    assert _reported(r, 'elevation beyond breaking', ERROR)


def test_burst_is_stepped_in_order_with_a_warning(rig):
    r = rig()
    r.warm_up()
    assert not any('burst' in s.message for s in r.statuses())  # paced at DT: no burst
    r.set_clock(r.t + DT)
    burst = [_eta(k) for k in range(WARMUP, WARMUP + 60)]
    r.publish(burst)  # 60 samples at one instant
    r.send([_eta(k) for k in range(WARMUP + 60, WARMUP + 80)])
    assert r.n_answered() == r.sent == WARMUP + 80
    assert _all_finite(r)
    reports = _reported(r, 'elevation burst', WARN)
    assert 1 <= len(reports) <= 3  # at its start, then once per 20-sample window
    assert r.load.last_output.time == pytest.approx((WARMUP + 79) * DT)  # sample clock


def test_gap_pauses_the_model_with_a_warning(rig):
    r = rig()
    r.warm_up()
    r.send([_eta(WARMUP)], dt=30.0)  # 30 s with no sample
    r.send([_eta(k) for k in range(WARMUP + 1, WARMUP + 20)])
    assert r.n_answered() == r.sent
    assert _all_finite(r)
    (status,) = _reported(r, 'elevation gap', WARN)
    assert '30 s since the previous sample' in status.message
    assert 'model time paused' in status.message
    # The time of the samples is their count: the gap did not advance it.
    assert r.load.last_output.time == pytest.approx((WARMUP + 19) * DT)


def test_clock_going_back_restarts_the_arrival_checks(rig):
    r = rig()
    r.warm_up(30)
    r.set_clock(0.5)  # back from 1.5 s
    r.publish([_eta(30)])
    r.send([_eta(k) for k in range(31, 60)])
    assert r.n_answered() == r.sent
    assert _reported(r, 'elevation clock went back', WARN)
    assert not _reported(r, 'elevation burst', WARN)


@pytest.mark.parametrize('bad', [math.nan, math.inf])
def test_non_finite_current_is_held_with_an_error(rig, bad):
    r = rig()
    r.set_current(0.1)
    r.warm_up()
    r.set_current(bad)
    r.send([_eta(k) for k in range(WARMUP, WARMUP + 5)])
    r.set_current(0.1)
    r.send([_eta(k) for k in range(WARMUP + 5, WARMUP + 10)])
    assert r.n_answered() == r.sent
    assert _all_finite(r)
    errors = _reported(r, 'current not finite', ERROR)
    assert len(errors) == 5
    assert all(_value(s, 'current (m/s)') == '0.1' for s in errors)
    assert r.load.last_output.diagnostics.warnings == ()


def test_current_with_tau_beyond_a_quarter_is_held_with_an_error(rig):
    r = rig()
    r.set_current(0.1)
    r.warm_up()
    r.set_current(0.3 * G / W)  # tau = 0.3
    r.send([_eta(k) for k in range(WARMUP, WARMUP + 5)])
    assert r.n_answered() == r.sent
    assert _all_finite(r)
    errors = _reported(r, 'tau', ERROR)
    assert len(errors) == 5 and all('rejected' in s.message for s in errors)
    assert all(float(_value(s, 'current (m/s)')) == pytest.approx(0.1) for s in errors)
    assert all(float(_value(s, 'tau')) < 0.25 for s in errors)


def test_current_jump_is_taken_once_it_persists(rig):
    r = rig(max_current_jump=0.3)
    r.warm_up()
    r.set_current(0.5)  # a glitch: back after 5 samples, never taken
    r.send([_eta(k) for k in range(WARMUP, WARMUP + 5)])
    r.set_current(0.0)
    r.send([_eta(k) for k in range(WARMUP + 5, WARMUP + 10)])
    held = _reported(r, 'current jump', WARN)
    assert len(held) == 5 and all(_value(s, 'current (m/s)') == '0' for s in held)
    r.set_current(0.5)  # a real step: taken after 1 s = 20 samples
    r.send([_eta(k) for k in range(WARMUP + 10, WARMUP + 40)])
    assert r.n_answered() == r.sent
    assert _all_finite(r)
    jumps = _reported(r, 'current jump', WARN)
    assert len(jumps) == 5 + 20
    assert 'taken' in jumps[-1].message and _value(jumps[-1], 'current (m/s)') == '0.5'
    assert r.load.last_output.diagnostics.current == 0.5


def test_node_survives_a_random_storm_of_bad_input(rig):
    rng = np.random.default_rng(8)
    r = rig()
    r.warm_up()
    choices = [math.nan, math.inf, -math.inf, 1e300, -1e6, 5.0, 0.0]
    for k in range(WARMUP, WARMUP + 140):
        if rng.random() < 0.2:
            r.set_current(float(rng.choice([math.nan, -50.0, 0.05, 0.3, 2.0, 1e308])))
        value = _eta(k) if rng.random() < 0.6 else float(rng.choice(choices))
        r.send([value], dt=float(rng.choice([DT, DT, 0.0, 5.0])))
    assert r.n_answered() == r.sent == WARMUP + 140
    assert _all_finite(r)
    assert _reported(r, 'elevation', ERROR) and _reported(r, 'current', ERROR)


# -- parameters -----------------------------------------------------------------------


def test_run_time_parameter_changes_are_validated(context):
    node = WaveLoadNode(context=context)
    try:
        for name, value, reason in [
            ('draft', 2.5, 'draft'),  # cross-parameter: D < 2 R
            ('max_current_jump', 0.0, 'out of range'),
            ('radius', math.nan, 'out of range'),
            ('identification_window', 0.3, 'samples'),  # 6 samples of 0.05 s
        ]:
            (result,) = node.set_parameters([Parameter(name, value=value)])
            assert not result.successful and reason in result.reason, (name, result.reason)
        assert node.estimator.config.draft == 1.0
        (result,) = node.set_parameters([Parameter('max_current_jump', value=0.2)])
        assert result.successful and node.estimator.config.max_current_jump == 0.2
    finally:
        node.destroy_node()


def _one_line_error(result, status):
    lines = result.stderr.strip().splitlines()
    assert result.returncode == status, result.stderr
    assert len(lines) == 1, result.stderr
    assert 'Traceback' not in result.stderr
    return lines[0]


def _env():
    return dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(REPO)] + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p]))


@pytest.mark.parametrize('arguments, named', [
    (['-p', 'draft:=2.5'], 'draft'),  # cross-parameter check
    (['-p', 'radius:=-1.0'], 'radius'),  # outside the declared range
    (['-p', 'time_step:=0.5', '-p', 'wave_frequency:=3.0'], 'steps per period'),
    (['-p', 'body:=floating'], 'body'),
])
def test_node_refuses_invalid_parameters_at_start(ros_domain_id, arguments, named):
    result = subprocess.run(
        [sys.executable, '-m', 'cylinder_hydro.ros.wave_load_node', '--ros-args', *arguments],
        env=_env(), capture_output=True, text=True, timeout=60,
    )
    line = _one_line_error(result, 1)
    assert line.startswith('wave_load_node: error:') and named in line


# -- the command line -----------------------------------------------------------------


@pytest.mark.parametrize('arguments', [
    [],
    ['coefficients', '--fn', '0', '--omega', '1', '--draft-ratio', '3'],
    ['coefficients', '--fn', '5', '--omega', '1'],  # tau >= 1/4
    ['coefficients', '--fn', '0', '--omega', '1', '--workers', '-3'],
    ['drift', '--fn', '0', '--omega', '1', '--body', 'floating'],
    ['drift', '--fn', '0.14', '--omega', '1.5', '--body', 'fixed'],  # tau >= 1/4
    ['drift', '--fn', '0', '--omega', '1', '--body', 'fixed', '--periods', '5'],  # < ramp + fit
    ['figures', '--out', '/proc/no/such/dir'],
    ['demo', '--out', 'x', '--domain-id', '500'],
    ['demo', '--out', 'x', '--current', '50'],  # beyond wave_source's declared range
    ['demo', '--out', 'x', '--current', '5'],  # tau >= 1/4
    ['bench', '--sweep-points', '-1'],
    ['soak', '--steps', '0'],
    ['soak', '--steps', '10', '--reports', '20'],
])
def test_cli_bad_arguments_give_one_line_and_status_2(arguments, ros_domain_id, tmp_path):
    result = subprocess.run(
        [sys.executable, '-m', 'cylinder_hydro.cli', *arguments], cwd=tmp_path,
        env=_env(), capture_output=True, text=True, timeout=60,
    )
    line = _one_line_error(result, 2)
    assert line.startswith('cylinder-hydro') and 'error:' in line


def test_estimator_reports_errors_apart_from_warnings():
    config = EstimatorConfig(time_step=DT, wave_frequency=W, identification_window=6.0)
    with WaveLoadEstimator(config, block_on_build=True) as est:
        out = est.step(math.nan, 0.0, received=0.0)
        assert out.diagnostics.errors and out.diagnostics.errors == out.diagnostics.warnings
        out = est.step(0.0, 0.0, received=10.0)  # a gap: a warning, no error
        assert out.diagnostics.errors == ()
        assert any('gap' in m for m in out.diagnostics.warnings)
