"""The restrained drift at U = 0 within its physical bound, |F_x| <= rho g a^2 / 2.

At U = 0 the drift of the restrained body is 1/2 rho g a^2 |R|^2 and |R| <= 1. At short
waves the multipole reference comes within 0.2 % of the bound (0.9981 of it at
w0 sqrt(R/g) = 1.3, 0.9992 at 1.4, 0.9997 at 1.5, 0.99985 at 1.6), closer than the
near field's error on a hull panelled uniformly in angle; on the drift grid, whose hull
panels are graded to the waterlines, the near field is 0.01-0.05 % below the reference
there (docs/drift.md, section 5).
"""

from dataclasses import replace

import pytest
from reference.frequency_domain import solve
from test_validation_u0 import RANGE

from cylinder_hydro.drift import DRIFT_GRID, drift_case, drift_run

RHO, G = 1025.0, 9.81
HALF_RHO_G = 0.5 * RHO * G


@pytest.mark.slow
@pytest.mark.parametrize("omega", [0.2, 0.4, 0.7, 1.0, 1.2, 1.3, 1.4, 1.5, 1.6])
def test_restrained_drift_within_the_physical_bound(omega):
    """Measured 0.0060 (0.2) to 0.99974 (1.6) of rho g a^2 / 2, 0.01-0.32 % below the reference."""
    assert omega in RANGE
    res = drift_run(drift_case(omega, 0.0))
    assert abs(res.fit.reflection) <= 1.0
    assert abs(res.mean_force[0]) <= HALF_RHO_G, res.mean_force[0] / HALF_RHO_G


@pytest.mark.slow
def test_the_hull_panels_at_the_waterline_carry_the_excess():
    """w0 sqrt(R/g) = 1.5: graded, the 160 hull panels take the excess over the bound away.

    Uniform in angle they put the near field 0.47 % above the reference and above the
    bound; graded to 1/5 of the size at the waterlines, 0.02 % below. The waterline term
    (+1.98 of rho g a^2 / 2) and the quadratic one (-0.98) both converge with the size of
    the hull panels next to the waterline: 640 uniform panels give the same sum as the
    graded 160 on the harmonic path (docs/drift.md, section 5).
    """
    ref = solve(1.5, 1.0, RHO, G).drift_force_fixed
    uniform = drift_run(drift_case(1.5, 0.0, grid=replace(DRIFT_GRID, hull_grading=0.0)))
    graded = drift_run(drift_case(1.5, 0.0))
    excess = uniform.mean_force[0] / ref - 1
    assert excess > 0.003 and uniform.mean_force[0] > HALF_RHO_G, excess
    assert abs(graded.mean_force[0] / ref - 1) < excess / 5, graded.mean_force[0] / ref
