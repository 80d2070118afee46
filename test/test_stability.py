"""Stability: 50 periods of forced heave show no growth, for every Fn and step.

The explicit scheme that the paper rejects, run the same way, grows: the test
can fail.  Every run is without damping zones (the paper's method), which would damp
what grows.
"""

import numpy as np
import pytest
from explicit_scheme import ExplicitFreeSurfaceStepper

from cylinder_hydro.coefficients import Case, RunSettings, ramp
from cylinder_hydro.model import TimeDomainModel
from cylinder_hydro.waves import tau

PERIODS = 50


def _growth(case, stepper_factory=None):
    """Largest |phi| over the last 5 periods over that of periods 20-25."""
    model = TimeDomainModel(case.model_spec())
    stepper = stepper_factory(model) if stepper_factory else model.stepper
    spp, w = case.run.steps_per_period, case.omega_e
    n = PERIODS * spp
    t = case.dt * np.arange(1, n + 1)
    r, dr = ramp(t, 2 * 2 * np.pi / w)
    peaks = np.zeros(PERIODS)
    forcing = np.zeros(model.grid.size)
    with np.errstate(all="ignore"):
        for i in range(n):
            forcing[:] = 0.0
            X = np.array([0.0, r[i] * np.sin(w * t[i])])
            X_dot = np.array([0.0, dr[i] * np.sin(w * t[i]) + r[i] * w * np.cos(w * t[i])])
            model.body_forcing(X, X_dot, forcing)
            phi = stepper.step(forcing)
            peak = np.abs(phi).max()
            if not np.isfinite(peak) or peak > 1e12:
                return np.inf
            peaks[i // spp] = max(peaks[i // spp], peak)
    return peaks[-5:].max() / peaks[20:25].max()


CASES = [
    (-0.035, 1.5, 20), (-0.035, 1.5, 400), (0.07, 0.8, 400), (0.14, 1.45, 20), (0.14, 1.45, 400),
]
MORE_CASES = [(0.0, 0.8, 20), (0.0, 0.8, 400), (0.07, 0.8, 20), (0.14, 0.5, 20), (0.14, 0.5, 400),
              (0.105, 1.0, 50), (0.035, 1.2, 100)]


@pytest.mark.parametrize(
    ("fn", "omega", "steps_per_period"),
    CASES + [pytest.param(*c, marks=pytest.mark.slow) for c in MORE_CASES],
)
def test_implicit_scheme_does_not_grow(fn, omega, steps_per_period):
    case = Case.nondimensional(omega, fn, run=RunSettings(steps_per_period=steps_per_period),
                               damping_zone=0.0)
    assert tau(case.omega_e, case.current, case.g) < 0.25
    assert _growth(case) < 1.01


def test_tau_just_below_a_quarter_is_covered():
    case = Case.nondimensional(1.45, 0.14)
    assert 0.235 < tau(case.omega_e, case.current, case.g) < 0.25


@pytest.mark.parametrize("scheme", ["backward1", "backward2"])
def test_paper_first_order_scheme_is_stable_too(scheme):
    case = Case.nondimensional(0.8, 0.14, scheme=scheme, run=RunSettings(steps_per_period=100),
                               damping_zone=0.0)
    assert _growth(case) < 1.01


def test_explicit_scheme_grows_with_current():
    case = Case.nondimensional(0.8, 0.07, run=RunSettings(steps_per_period=50),
                               damping_zone=0.0)
    assert _growth(case, ExplicitFreeSurfaceStepper) > 10


def test_paper_upstream_condition_grows_near_a_quarter():
    """Eq. (11) upstream lets the short wave, whose energy goes downstream, pass."""
    case = Case.nondimensional(1.45, 0.14, upstream_absorbing="paper", damping_zone=0.0)
    assert _growth(case) > 10


def test_a_diverging_run_is_reported_not_fitted():
    """Eq. (11) upstream near tau = 1/4 grows; solve_case must say so, not fit it.

    23 periods: the longest run without zones that ends before the truncations'
    reflections return (coefficients.check_run_length).
    """
    from cylinder_hydro.coefficients import UnsettledRunError, solve_case

    case = Case.nondimensional(1.45, 0.14, upstream_absorbing="paper", damping_zone=0.0,
                               run=RunSettings(periods=23, fit_periods=3))
    with pytest.raises(UnsettledRunError, match="not periodic"):
        solve_case(case)
