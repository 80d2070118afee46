"""U = 0 against the independent frequency-domain reference (Ursell's multipoles).

Errors are relative, |mine - reference| / |reference|, complex for the forces
(so they include phase).  Figures: docs/validation.md.
"""

import numpy as np
import pytest
from reference.frequency_domain import relative_errors as reference_errors

from cylinder_hydro.coefficients import Case, RunSettings, solve_case
from cylinder_hydro.geometry import GridSpec

REFINED = dict(
    grid=GridSpec(n_hull=80, n_fs_upstream=160, domain_wavelengths=4, n_bottom=20, min_depth=15),
    run=RunSettings(steps_per_period=100, periods=12, ramp_periods=4.0),
)


def relative_errors(omega, **kw):
    """Errors of (sway, heave) added mass, damping and exciting force."""
    return reference_errors(solve_case(Case.nondimensional(omega, 0.0, **kw)), omega)


@pytest.mark.parametrize("omega", np.round(np.linspace(0.4, 1.5, 12), 3))
def test_default_resolution_within_3_percent(omega):
    errs = relative_errors(omega)
    assert max(errs.values()) < 0.03, errs


@pytest.mark.parametrize("omega", [0.4, 0.8, 1.2, 1.5])
def test_refined_resolution(omega):
    errs = relative_errors(omega, **REFINED)
    assert max(errs["A11"], errs["B11"], errs["F1"]) < 0.02, errs
    assert max(errs["A33"], errs["B33"], errs["F3"]) < 0.01, errs


def test_refinement_reduces_the_error():
    """Panels and steps refined together: the largest error falls."""
    coarse = max(relative_errors(1.0, grid=GridSpec().scaled(0.5),
                                 run=RunSettings(steps_per_period=25)).values())
    fine = max(relative_errors(1.0).values())
    assert fine < coarse / 2
