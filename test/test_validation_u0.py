"""U = 0 against the independent frequency-domain reference (Ursell's multipoles).

Errors are relative, |mine - reference| / |reference|, complex for the forces
(so they include phase).  Figures: docs/validation.md.
"""

from dataclasses import replace

import numpy as np
import pytest
from reference.frequency_domain import relative_errors as reference_errors

from cylinder_hydro.coefficients import (
    OFFLINE_GRID,
    OFFLINE_RUN,
    VALIDATED_OMEGA,
    Case,
    RunSettings,
    solve_case,
)
from cylinder_hydro.geometry import GridSpec

#: w0 sqrt(R/g) over the validated range, nu R = 0.04-2.56.
RANGE = (0.2, 0.25, 0.3, 0.35, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6)
#: The few of them in the default suite; the rest run under -m slow.
QUICK = (0.2, 0.4, 1.0, 1.6)

#: Twice the hull panels, 40 far free-surface panels per wavelength over 5 wavelengths a
#: side (2.5 of them undamped), 20 R deep; 200 steps per period, 16 periods: long waves
#: settle in heave after 12 (A33 0.46 % after 12 periods at 0.3, 0.30 % after 16).
REFINED = dict(
    grid=replace(OFFLINE_GRID, n_hull=160, n_fs_upstream=200, domain_wavelengths=5,
                 n_bottom=20, min_depth=20),
    run=RunSettings(steps_per_period=200, periods=16, ramp_periods=4.0),
)


def relative_errors(omega, **kw):
    """Errors of (sway, heave) added mass, damping and exciting force."""
    return reference_errors(solve_case(Case.nondimensional(omega, 0.0, **kw)), omega)


def over_the_range(quick=QUICK):
    """RANGE as parameters, those not in ``quick`` marked slow."""
    return [w if w in quick else pytest.param(w, marks=pytest.mark.slow) for w in RANGE]


def test_the_range_is_the_validated_one():
    assert (RANGE[0], RANGE[-1]) == VALIDATED_OMEGA


@pytest.mark.parametrize("omega", over_the_range())
def test_offline_default_within_2_percent(omega):
    """The panels and steps of `coefficients --path time`: worst 1.37 % (B11 at 0.2)."""
    errs = relative_errors(omega, grid=OFFLINE_GRID, run=OFFLINE_RUN)
    assert max(errs.values()) < 0.02, errs


@pytest.mark.parametrize("omega", over_the_range(quick=(0.2, 1.6)))
def test_refined_resolution(omega):
    """Worst 0.30 % in sway (A11 at 1.0), 0.30 % in heave (A33 at 0.3, B33 at 1.6)."""
    errs = relative_errors(omega, **REFINED)
    assert max(errs["A11"], errs["B11"], errs["F1"]) < 0.01, errs
    assert max(errs["A33"], errs["B33"], errs["F3"]) < 0.005, errs


@pytest.mark.parametrize("omega", np.round(np.linspace(0.4, 1.5, 12), 3))
def test_plain_grid_within_3_percent(omega):
    """The plain GridSpec and RunSettings (the node's panels) over 0.4-1.5."""
    errs = relative_errors(omega)
    assert max(errs.values()) < 0.03, errs


def test_refinement_reduces_the_error():
    """Panels and steps refined together: the largest error falls."""
    coarse = max(relative_errors(1.0, grid=GridSpec().scaled(0.5),
                                 run=RunSettings(steps_per_period=25)).values())
    fine = max(relative_errors(1.0).values())
    assert fine < coarse / 2
