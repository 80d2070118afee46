"""Damping zones (beyond the paper): waves of other frequencies than the tuning one leave.

A model tuned to w0 sqrt(R/g) = 1 is run at other frequencies (its step fixed by the
case, as in the node, where the sample rate fixes it); its added mass, damping and
exciting force are compared with the independent multipole reference at U = 0, and with
a model tuned to the case's own frequency at Fn = 0.07.  The same runs without zones
are the control: the absorbing conditions alone reflect much of a longer wave.
"""

from dataclasses import replace

import numpy as np
import pytest
from reference.frequency_domain import solve

from cylinder_hydro.coefficients import Case, solve_case
from cylinder_hydro.conditions import beach_damping
from cylinder_hydro.model import TimeDomainModel

R, RHO, G = 1.0, 1025.0, 9.81
ZONE = 2.5  # wavelengths, EstimatorConfig's default


def _detuned(omega, fn, zone):
    case = Case.nondimensional(omega, fn)
    spec = replace(case.model_spec(), omega_e=Case.nondimensional(1.0, fn).omega_e,
                   damping_zone=zone)
    return solve_case(case, TimeDomainModel(spec))


def _error(got, want):
    """Largest error of A_ii, B_ii and F_exc, each relative to its largest entry."""
    errs = []
    for g, w in ((np.diag(got.added_mass), np.diag(want.added_mass)),
                 (np.diag(got.damping), np.diag(want.damping)),
                 (got.exciting, want.exciting)):
        errs.append(np.max(np.abs(g - w)) / np.max(np.abs(w)))
    return max(errs)


class _Reference:
    """The multipole solution in the layout of Coefficients."""

    def __init__(self, omega):
        ref = solve(omega, R, RHO, G)
        self.added_mass = np.diag([ref.added_mass_sway, ref.added_mass_heave])
        self.damping = np.diag([ref.damping_sway, ref.damping_heave])
        self.exciting = np.array([ref.exciting_force_sway, ref.exciting_force_heave])


def test_beach_damping_rises_quadratically_to_the_ends():
    model = TimeDomainModel(Case.nondimensional(1.0, 0.0).model_spec())
    grid = model.grid
    x = grid.midpoints[grid.free_surface, 0]
    left, right = grid.start[:, 0].min(), grid.start[:, 0].max()
    nu = beach_damping(grid, (4.0, 6.0), 2.0)
    inner = (x > left + 4.0) & (x < right - 6.0)
    assert np.all(nu[inner] == 0.0) and np.all(nu[~inner] > 0.0)
    ends = [np.argmin(x), np.argmax(x)]
    expect = [2.0 * ((left + 4.0 - x[ends[0]]) / 4.0) ** 2,
              2.0 * ((x[ends[1]] - right + 6.0) / 6.0) ** 2]
    np.testing.assert_allclose(nu[ends], expect, rtol=1e-12)
    assert nu.max() <= 2.0


def test_a_longer_wave_than_the_tuning_one_leaves_through_the_zones():
    ref = _Reference(0.7)
    with_zones = _error(_detuned(0.7, 0.0, ZONE), ref)
    without = _error(_detuned(0.7, 0.0, 0.0), ref)
    assert with_zones < 0.02, with_zones
    assert without > 0.1, without


@pytest.mark.slow
@pytest.mark.parametrize("omega", [0.6, 0.8, 1.0, 1.25, 1.5])
def test_zones_keep_detuned_runs_within_3_percent_at_zero_current(omega):
    assert _error(_detuned(omega, 0.0, ZONE), _Reference(omega)) < 0.03


@pytest.mark.slow
@pytest.mark.parametrize("omega", [
    pytest.param(0.6, marks=pytest.mark.xfail(strict=True, raises=AssertionError, reason=(
        "measured 4.1 % (30 % without zones): w_e 0.57 of the tuning frequency, the "
        "zone of 2.5 tuning wavelengths is 1.1 of this wave's (docs/free_surface.md)"))),
    0.7, 0.8, 1.0, 1.25,
])
def test_zones_keep_detuned_runs_within_3_percent_with_current(omega):
    tuned = solve_case(Case.nondimensional(omega, 0.07))
    assert _error(_detuned(omega, 0.07, ZONE), tuned) < 0.03
