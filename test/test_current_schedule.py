"""Current schedules with steps and ramps, and the phase-continuous elevation in them."""

import math

import numpy as np
import pytest

from cylinder_hydro import wave_signals as ws
from cylinder_hydro.parameters import WAVE_SOURCE, defaults
from cylinder_hydro.ros.wave_source import SCHEDULE, make_signal

G = ws.G


def test_a_constant_current_gives_the_regular_elevation():
    comps = ws.bichromatic(0.1, 2.0, 0.05, 2.5, 0.3, -1.0)
    t = np.linspace(0.0, 50.0, 1001)
    schedule = ws.CurrentSchedule(((0.0, 0.3),))
    np.testing.assert_allclose(ws.schedule_elevation(comps, t, schedule),
                               ws.elevation(comps, t, 0.3), rtol=0, atol=1e-12)


@pytest.mark.parametrize('linear', [False, True])
def test_a_step_keeps_the_elevation_continuous_and_changes_the_encounter_frequency(linear):
    a, w0 = 0.1, 3.0
    comps = ws.regular(a, w0)
    points = ((0.0, 0.2), (20.0, 0.2), (20.0, 0.4)) if linear else ((0.0, 0.2), (20.0, 0.4))
    schedule = ws.CurrentSchedule(points, linear=linear)
    eps = 1e-7
    before, after = ws.schedule_elevation(comps, np.array([20.0 - eps, 20.0 + eps]), schedule)
    # Continuous: the change over 2 eps is that of the wave, a w_e 2 eps at most.
    assert abs(after - before) <= a * ws.encounter_frequency(w0, 0.4) * 2 * eps * 1.01
    # Piecewise-constant elevation formula with the times restarted at the step jumps.
    jumped = ws.elevation(comps, 20.0 + eps, 0.4)
    assert abs(jumped - after) > 0.01
    # Phase rate on either side: w0 + k U.
    k = w0**2 / G
    for t0, u in ((10.0, 0.2), (30.0, 0.4)):
        phase = w0 * np.array([t0, t0 + 1e-3]) + k * schedule.displacement([t0, t0 + 1e-3])
        assert (phase[1] - phase[0]) / 1e-3 == pytest.approx(w0 + k * u, rel=1e-9)


def test_a_ramp_is_linear_and_its_displacement_the_integral():
    schedule = ws.CurrentSchedule(((0.0, 0.0), (20.0, 0.0), (50.0, 0.5)), linear=True)
    t = np.array([0.0, 10.0, 20.0, 35.0, 50.0, 80.0])
    np.testing.assert_allclose(schedule.speed(t), [0, 0, 0, 0.25, 0.5, 0.5], atol=1e-12)
    # X = int U: 0 to 20 s nothing, then 0.5 (t - 20)^2 / 60, then 7.5 m + 0.5 (t - 50).
    expected = [0, 0, 0, 0.5 * 15**2 / 60, 7.5, 7.5 + 0.5 * 30]
    np.testing.assert_allclose(schedule.displacement(t), expected, atol=1e-12)
    fine = np.linspace(0.0, 80.0, 160001)
    trapezoid = np.concatenate([[0.0], np.cumsum(0.5 * (schedule.speed(fine)[1:]
                                                        + schedule.speed(fine)[:-1])
                                                 * np.diff(fine))])
    np.testing.assert_allclose(schedule.displacement(fine), trapezoid, atol=1e-9)


def test_steps_keep_their_meaning():
    schedule = ws.CurrentSchedule(((0.0, 0.0), (1.0, 0.3)))
    assert schedule.speed(0.999) == 0.0 and schedule.speed(1.0) == 0.3
    assert schedule.displacement(3.0) == pytest.approx(0.6)


@pytest.mark.parametrize('points, linear, match', [
    (((0.0, 0.0), (0.0, 0.1)), False, 'strictly increasing'),
    (((0.0, 0.0), (1.0, 0.1), (0.5, 0.2)), True, 'must not decrease'),
    (((0.0, 0.0), (1.0, 0.1), (1.0, 0.2), (1.0, 0.3)), True, 'at most twice'),
    (((0.0, math.nan),), True, 'finite'),
])
def test_bad_schedules_are_refused(points, linear, match):
    with pytest.raises(ValueError, match=match):
        ws.CurrentSchedule(points, linear=linear)


def _values(**overrides):
    values = defaults(WAVE_SOURCE)
    values[SCHEDULE] = []
    values.update(overrides)
    return values


def test_wave_source_ramps_and_checks_the_interpolation():
    comps, schedule = make_signal(_values(**{SCHEDULE: [0.0, 0.0, 20.0, 0.0, 50.0, 0.5],
                                             'current_interpolation': 'linear'}))
    assert schedule.linear and schedule.speed(35.0) == pytest.approx(0.25)
    with pytest.raises(ValueError, match='current_interpolation'):
        make_signal(_values(current_interpolation='cubic'))
    # A ramp towards a current with tau >= 1/4 for the wave is refused (w0 = 2 rad/s).
    with pytest.raises(ValueError):
        make_signal(_values(**{SCHEDULE: [0.0, 0.0, 10.0, 1.5],
                               'current_interpolation': 'linear'}))
