"""Drift runs near tau = 1/4: the short wave of the current and the far free-surface panels.

Fn = 0.14 at w0 sqrt(R/g) >= 1.3 diverged with the drift grid.  The growth is a mode of
the discrete free surface, not of the time stepping (its growth per period does not
change with the step), and it goes when the far panels are too coarse to carry the
short wave k_s of the current; ``drift_case`` caps them (``short_wave_grid``).
docs/drift.md, section 4.
"""

from dataclasses import replace

import numpy as np
import pytest

from cylinder_hydro.drift import (
    DRIFT_GRID,
    SHORT_WAVE_PANEL,
    drift_case,
    drift_run,
    short_wave_grid,
    short_wavenumber,
)
from cylinder_hydro.model import TimeDomainModel
from cylinder_hydro.waves import outgoing_wavenumbers


def test_short_wavenumber_is_the_swept_root_of_the_dispersion_relation():
    w, g = 4.81, 9.81
    for U in (0.44, -0.44):
        k = short_wavenumber(w, U, g)
        assert (w - k * abs(U)) ** 2 == pytest.approx(g * k, rel=1e-12)
        assert k * abs(U) > w  # its phase runs against the current, relative to the water
        assert k > 10 * outgoing_wavenumbers(w, U, g)[0]
    assert short_wavenumber(w, 0.0, g) == np.inf


def test_far_panels_are_capped_only_near_tau_one_quarter():
    # Of the paper's cases only Fn = 0.14 from w0 sqrt(R/g) = 1.2 on (tau >= 0.196).
    capped = {(fn, w): drift_case(w, fn).grid.n_fs_upstream
              for fn in (-0.035, 0.035, 0.07, 0.105, 0.14) for w in (0.5, 0.8, 1.0, 1.2, 1.3, 1.4)
              if fn * w * (1 + fn * w) < 0.25}
    changed = {key: n for key, n in capped.items() if n != DRIFT_GRID.n_fs_upstream}
    assert set(changed) == {(0.14, 1.2), (0.14, 1.3), (0.14, 1.4)}
    case = drift_case(1.3, 0.14)
    k_up, k_down = outgoing_wavenumbers(case.omega_e, case.current, case.g)
    h = case.grid.domain_wavelengths * 2 * np.pi / max(k_up, k_down) / case.grid.n_fs_upstream
    k_s = short_wavenumber(case.omega_e, case.current, case.g)
    assert SHORT_WAVE_PANEL <= k_s * h < SHORT_WAVE_PANEL * (1 + 1 / case.grid.n_fs_upstream)
    assert short_wave_grid(drift_case(1.0, 0.0)) == DRIFT_GRID


def _growth_per_period(n_fs: int, steps_per_period: int = 150, periods: int = 6) -> float:
    """Growth of the unforced stepper a period, over its last 3 periods, from a random state.

    Fn = 0.14, w0 sqrt(R/g) = 1.3 (tau = 0.215) with ``n_fs`` far panels a side: the
    largest growth of the discrete model, whatever mode carries it.
    """
    case = drift_case(1.3, 0.14)
    case = replace(case, grid=replace(case.grid, n_fs_upstream=n_fs),
                   run=replace(case.run, steps_per_period=steps_per_period))
    stepper = TimeDomainModel(case.model_spec()).stepper
    stepper.state()[:] = np.random.default_rng(1).standard_normal(stepper.state().shape)
    zero = np.zeros(stepper.size)
    norms = [np.linalg.norm(stepper.state())]
    for _ in range(periods):
        for _ in range(steps_per_period):
            stepper.advance(zero)
        norms.append(np.linalg.norm(stepper.state()))
    return (norms[-1] / norms[-4]) ** (1 / 3)


@pytest.mark.slow
def test_fine_far_panels_grow_whatever_the_time_step():
    # The drift grid's 300 panels (k_s h = 1.49): measured 29.7 and 29.9 times a period
    # with 150 and 300 steps a period, so not the time stepping; 240 panels (k_s h = 1.86)
    # 2.04 times; the capped grid (213 panels, k_s h = 2.1) 1.024 (1.023 over periods
    # 9-12), within what a run that settles shows from the same start (Fn = 0.14,
    # w0 = 1.0: 0.96-1.05 a period over periods 3-12).
    fine = _growth_per_period(DRIFT_GRID.n_fs_upstream)
    assert fine > 10.0
    assert _growth_per_period(DRIFT_GRID.n_fs_upstream, 300) == pytest.approx(fine, rel=0.1)
    assert _growth_per_period(drift_case(1.3, 0.14).grid.n_fs_upstream) < 1.1


@pytest.mark.slow
def test_drift_run_settles_at_tau_0_215():
    # Refused as unsettled with the drift grid's 300 far panels; capped (213) it settles.
    # Measured near/far 0.965 (0.967 at tau = 0.196, Fn = 0.14, w0 = 1.2, the grid uncapped).
    res = drift_run(drift_case(1.3, 0.14))
    assert res.mean_force[0] == pytest.approx(res.far_field, rel=0.05)
