"""Equations of motion: Crank-Nicolson, RAOs against the U = 0 multipole reference, coupling."""

from functools import cache

import numpy as np
import pytest
from reference.frequency_domain import solve
from scipy.integrate import solve_ivp

from cylinder_hydro.coefficients import Case, RunSettings, solve_case
from cylinder_hydro.geometry import GridSpec, Hull
from cylinder_hydro.model import TimeDomainModel
from cylinder_hydro.motions import (
    CrankNicolson,
    EquationsOfMotion,
    coupled_run,
    hydrostatic_restoring,
    mass_matrix,
)

RHO, G = 1025.0, 9.81


#: For the coupled runs: a 4-period ramp (with 2 the heave transient of eq. (12) is
#: still 2 % of the motion in the fit window at w0 sqrt(R/g) = 1) and a domain of
#: 5 wavelengths, so that the reflections of the truncation boundaries (about 1 %)
#: are not back before the end of the 16 periods.
COUPLED = {"run": RunSettings(periods=16, ramp_periods=4.0),
           "grid": GridSpec(domain_wavelengths=5.0, n_fs_upstream=100)}


@cache
def _solved(omega, fn=0.0, coupled=False):
    case = Case.nondimensional(omega, fn, **(COUPLED if coupled else {}))
    model = TimeDomainModel(case.model_spec())
    coeffs = solve_case(case, model)
    return case, model, EquationsOfMotion.from_coefficients(coeffs, model)


def test_body_matrices_of_the_half_immersed_circle():
    ref = solve(1.0, 1.0, RHO, G)
    hull = Hull(1.0, 1.0)
    assert mass_matrix(hull, RHO)[0, 0] == pytest.approx(ref.mass, rel=1e-12)
    assert hydrostatic_restoring(hull, RHO, G)[1, 1] == pytest.approx(ref.heave_stiffness,
                                                                       rel=1e-12)
    assert hydrostatic_restoring(hull, RHO, G)[0, 0] == 0.0
    with pytest.raises(ValueError):
        mass_matrix(hull, RHO, mass=-1.0)


def _oscillator(dt):
    """Integrate a coupled two-mode oscillator driven by sin(w t) from rest by CN."""
    eom = EquationsOfMotion(
        mass=np.diag([2.0, 3.0]),
        added_mass=np.array([[0.5, 0.2], [0.1, 1.0]]),
        damping=np.array([[0.3, 0.05], [-0.05, 0.6]]),
        restoring=np.array([[4.0, 0.0], [0.3, 9.0]]),
        exciting=np.array([1.0, 0.5j]),
        omega_e=1.3,
    )
    force = np.array([1.0, 0.5])
    cn = CrankNicolson(eom, dt)
    n = round(20.0 / dt)
    t = dt * np.arange(1, n + 1)
    X = np.array([cn.step(force * np.sin(1.3 * ti))[0] for ti in t])
    return eom, force, t, X


def test_crank_nicolson_is_second_order_against_an_accurate_ode_solution():
    errors = []
    for dt in (0.04, 0.02):
        eom, force, t, X = _oscillator(dt)
        K = eom.mass + eom.added_mass

        def rhs(_t, y, eom=eom, K=K, force=force):
            x, v = y[:2], y[2:]
            a = np.linalg.solve(K, force * np.sin(1.3 * _t) - eom.damping @ v
                                - eom.restoring @ x)
            return np.concatenate([v, a])

        sol = solve_ivp(rhs, (0.0, t[-1]), np.zeros(4), t_eval=t, rtol=1e-11, atol=1e-13)
        errors.append(np.max(np.abs(sol.y[:2].T - X)) / np.max(np.abs(sol.y[:2])))
    assert errors[1] < 2e-3
    assert 3.5 < errors[0] / errors[1] < 4.5  # second order


@pytest.mark.parametrize("omega", [0.6, 1.0])
def test_rao_matches_the_multipole_reference(omega):
    _, _, eom = _solved(omega)
    ref = solve(omega, 1.0, RHO, G)
    rao = eom.rao()
    for got, want in zip(rao, (ref.rao_sway, ref.rao_heave), strict=True):
        assert abs(got - want) / abs(want) < 0.03


def test_heave_rao_tends_to_one_at_low_frequency():
    _, _, eom = _solved(0.25)
    assert abs(eom.rao()[1]) == pytest.approx(1.0, abs=0.02)
    assert abs(solve(0.25, 1.0, RHO, G).rao_heave) == pytest.approx(1.0, abs=0.02)


def _harmonic(t, y, w):
    """Amplitude at w of y, fitted together with a quadratic trend (mean, t, t^2).

    With current, C gives sway a small stiffness: the ramp leaves a sway oscillation of
    period ~ 2 pi sqrt((M + A11) / C11) (about 24 s at Fn = 0.07), which over the
    3-period window looks like a trend and would bias a plain harmonic fit.
    """
    tc = t - t.mean()
    basis = np.column_stack([np.ones_like(tc), tc, tc**2, np.cos(w * t), np.sin(w * t)])
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    return coef[3] - 1j * coef[4]


@pytest.mark.parametrize("fn", [0.0, 0.07, 0.14])
def test_coupled_run_follows_the_rao_and_the_bem_force_balances_the_motion(fn):
    case, model, eom = _solved(1.0, fn, coupled=True)
    wave = case.incident_wave(1.0)
    run = coupled_run(model, case, wave, eom, free=True)
    n_fit = case.run.fit_periods * case.run.steps_per_period
    win = slice(len(run.t) - n_fit, len(run.t))
    w = case.omega_e
    X = _harmonic(run.t[win], run.X[win], w)
    rao = eom.rao()
    assert np.all(np.abs(X - rao) < 0.01 * np.abs(rao))
    # Newton: M X'' = F_hyd - R X, with F_hyd the linear force of the total potential
    # (incident + diffracted + radiated by the actual motion).  A and B came from
    # separate forced-motion runs, so this checks that they reproduce the radiation
    # force of the coupled run.
    F = _harmonic(run.t[win], run.hydrodynamic[win], w)
    residual = (eom.restoring - w * w * eom.mass) @ X - F
    assert np.all(np.abs(residual) < 0.03 * np.abs(eom.exciting).max())


def test_restrained_run_keeps_the_body_still():
    case, model, _ = _solved(1.0)
    run = coupled_run(model, case, case.incident_wave(1.0), free=False)
    assert np.all(run.X == 0.0)
    with pytest.raises(ValueError):
        coupled_run(model, case, case.incident_wave(1.0), eom=None, free=True)
