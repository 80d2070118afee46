"""The restrained drift at U = 0 within its physical bound, |F_x| <= rho g a^2 / 2.

At U = 0 the drift of the restrained body is 1/2 rho g a^2 |R|^2 and |R| <= 1. At short
waves the multipole reference is within 0.2 % of the bound (0.9981 of it at
w0 sqrt(R/g) = 1.3, 0.9992 at 1.4, 0.9997 at 1.5), less than the near field's discretisation error,
which falls with the hull panels (docs/drift.md, section 5).
"""

from dataclasses import replace

import pytest
from reference.frequency_domain import solve

from cylinder_hydro.drift import DRIFT_GRID, drift_case, drift_run

RHO, G = 1025.0, 9.81
HALF_RHO_G = 0.5 * RHO * G


def _over_the_bound(measured):
    return pytest.mark.xfail(strict=True, raises=AssertionError, reason=(
        f"measured {measured} of rho g a^2 / 2: the near field's error with 160 hull "
        "panels (+0.3-0.5 % at 1.3-1.5) is larger than the reference's margin to the "
        "bound"))


@pytest.mark.slow
@pytest.mark.parametrize("omega", [
    0.4, 0.7, 1.0, 1.2,
    pytest.param(1.3, marks=_over_the_bound(1.0010)),
    pytest.param(1.4, marks=_over_the_bound(1.0030)),
    pytest.param(1.5, marks=_over_the_bound(1.0043)),
])
def test_restrained_drift_within_the_physical_bound(omega):
    res = drift_run(drift_case(omega, 0.0))
    assert abs(res.fit.reflection) <= 1.0
    assert abs(res.mean_force[0]) <= HALF_RHO_G, res.mean_force[0] / HALF_RHO_G


@pytest.mark.slow
def test_the_excess_over_the_bound_falls_with_the_hull_panels():
    """w0 sqrt(R/g) = 1.5: the excess over the reference falls 3x from 160 to 320 panels.

    The waterline term (+1.98 of rho g a^2 / 2) and the quadratic one (-0.98) both
    converge with the hull panels; the step (150 -> 300 a period) leaves the sum
    unchanged, finer free-surface panels alone raise it.
    """
    ref = solve(1.5, 1.0, RHO, G).drift_force_fixed
    excess = [drift_run(drift_case(1.5, 0.0, grid=replace(DRIFT_GRID, n_hull=n))).mean_force[0]
              / ref - 1 for n in (160, 320)]
    assert excess[0] > 0.003 and abs(excess[1]) < excess[0] / 3, excess
