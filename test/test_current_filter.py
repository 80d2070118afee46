"""CurrentFilter: the low-pass of the measured current and the models' target with hysteresis."""

import math

import numpy as np
import pytest

from cylinder_hydro.current_filter import CurrentFilter
from cylinder_hydro.loads import EstimatorConfig


def test_step_response_is_the_exponential_of_the_time_constant():
    dt, tau = 0.05, 2.0
    f = CurrentFilter(dt, tau, 0.01, 0.75)
    f.update(0.2)
    values = [f.value for _ in range(200) if f.update(0.4) is not None]
    k = np.arange(1, 201)
    np.testing.assert_allclose(values, 0.4 - 0.2 * np.exp(-k * dt / tau), rtol=0, atol=1e-12)


@pytest.mark.parametrize('start', [0.0, 0.37])
def test_a_settled_current_gets_its_multiple_of_the_resolution(start):
    f = CurrentFilter(0.05, 1.0, 0.01, 0.75)
    f.update(start)
    for _ in range(2000):
        target = f.update(0.2)
    assert target == pytest.approx(0.2, abs=1e-12)


@pytest.mark.parametrize('hysteresis', [0.5, 0.75, 0.99])
def test_the_target_never_leaves_the_band_about_the_filtered_current(hysteresis):
    rng = np.random.default_rng(3)
    f = CurrentFilter(0.05, 0.5, 0.01, hysteresis)
    u = np.cumsum(rng.normal(0, 0.01, 5000)) + rng.uniform(-0.1, 0.1, 5000)
    for value in u:
        target = f.update(value)
        assert abs(target - f.value) <= hysteresis * 0.01 * (1 + 1e-6)
        assert abs(target / 0.01 - round(target / 0.01)) < 1e-9


def test_noise_moves_the_target_far_less_filtered_and_with_hysteresis():
    # 0.2 +- 0.1 m/s uniform at 20 Hz, 2000 samples. Unfiltered and plain rounded, the
    # target changes at 1920 samples among 21 values; filtered (2 s, hysteresis 0.75) 60
    # times among 6 values, which are all the models the noise costs.
    rng = np.random.default_rng(0)
    u = 0.2 + rng.uniform(-0.1, 0.1, 2000)

    def targets(f):
        return np.array([f.update(v) for v in u])

    raw = targets(CurrentFilter(0.05, 0.0, 0.01, 0.5))
    filtered = targets(CurrentFilter(0.05, 2.0, 0.01, 0.75))
    changes = [int(np.count_nonzero(np.diff(t))) for t in (raw, filtered)]
    assert changes[1] * 20 < changes[0], changes
    assert len(set(np.round(filtered, 9))) <= 7
    assert np.all(np.abs(filtered - 0.2) <= 0.03 + 1e-9)


def test_zero_time_constant_takes_each_sample():
    f = CurrentFilter(0.05, 0.0, 0.01, 0.5)
    for u in (0.1, 0.3, -0.2):
        assert f.update(u) == pytest.approx(u) and f.value == u


@pytest.mark.parametrize('bad', [
    {'current_time_constant': -1.0},
    {'current_time_constant': math.inf},
    {'current_hysteresis': 0.4},
    {'current_hysteresis': 1.0},
    {'current_hysteresis': math.nan},
])
def test_bad_filter_settings_are_refused(bad):
    with pytest.raises(ValueError, match=next(iter(bad))):
        EstimatorConfig(**bad)
