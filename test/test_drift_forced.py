"""Forced motion without incident waves: the mean force of the radiated field alone.

The body is driven in sway, heave or both at the encounter frequency, in the stream, and
radiates waves on both sides.  Momentum conservation holds for any periodic motion (not
only the free body's), so the near field (every term of eq. (13) and beyond,
``SecondOrderForce``) must equal the momentum flux of the radiated waves
(``wave_momentum_flux``), and the work the body does must leave as wave action.  This
isolates the motion terms of the near field, which the diffraction runs only reach
through the free body's RAOs.  docs/drift.md, section 9.
"""

from dataclasses import replace
from functools import cache

import numpy as np
import pytest

from cylinder_hydro.coefficients import harmonic_fit, ramp
from cylinder_hydro.drift import (
    DRIFT_GRID,
    drift_case,
    fit_wave_field,
    fit_windows,
    wave_momentum_flux,
    window_action,
)
from cylinder_hydro.frequency_domain import FrequencyDomainModel
from cylinder_hydro.model import TimeDomainModel
from cylinder_hydro.second_order import _INCIDENT_KEYS, SecondOrderForce
from cylinder_hydro.waves import outgoing_group_velocities, outgoing_wavenumbers

HALF_RHO_G = 0.5 * 1025.0 * 9.81
MODES = {"sway": (1.0, 0.0), "heave": (0.0, 1.0), "sway + i heave": (1.0, 1.0j)}


#: Periods a forced run takes beyond drift_periods.  The far field of forced sway is the
#: small difference of the two sides' momentum fluxes, each 6 times the far field at
#: Fn 0.105 and 12 times at Fn 0.035, which multiplies the waves' errors as much:
#: at Fn 0.105 the ramp's dispersive tail follows the group-velocity front into the
#: upstream window (0.37 of a period of margin with drift_periods' 13, the least of the
#: paper's Fn), and at Fn 0.035 a transient near the body decays over 3-4 periods.
#: Measured far field with 0 / 3 / 6 more periods, against the harmonic path's: 0.11985 /
#: 0.11760 / 0.11714 against 0.11680 (Fn 0.105), 0.02608 / 0.02621 / 0.02678 against
#: 0.02678 (Fn 0.035); docs/drift.md, section 2a.
SETTLING = 6


def _case(fn: float, omega: float, grid: tuple, periods: int = 0):
    """Return the drift case with ``grid``'s (name, value) pairs and ``periods`` more periods."""
    case = drift_case(omega, fn, grid=replace(DRIFT_GRID, **dict(grid)))
    return replace(case, run=replace(case.run, periods=case.run.periods + periods))


def _flux_and_energy(case, model, force, zeta_hat):
    """Far field Fx (N/m per m^2 of motion) and the radiated energy flux (W/m per m^2).

    ``zeta_hat``: the elevation's complex amplitude (m per m) on ``model.fs_rows``.
    """
    x = model.grid.midpoints[model.fs_rows, 0]
    U, g, rho, c, w = case.current, case.g, case.rho, case.hull.half_beam, case.omega_e
    k_up, k_down = outgoing_wavenumbers(w, U, g)
    windows = fit_windows(model)
    fit = fit_wave_field(x, zeta_hat, windows, 1.0, c, k_down, k_up)
    # The waves as they are in the uniform stream (wave action from the windows' current).
    b2 = [(abs(b) / ratio) ** 2 for b, ratio in zip(
        (fit.reflection, fit.transmission - 1.0),
        window_action(model, force.fs_current, windows), strict=True)]
    far = (wave_momentum_flux(b2[0], -k_up, w, U, rho, g)
           - wave_momentum_flux(b2[1], k_down, w, U, rho, g))
    # Frame energy flux of a wave: w_e times its action flux E (c_g + s U) / sigma.
    c_g = outgoing_group_velocities(w, U, g)
    sigma = (w + k_up * U, w - k_down * U)
    energy = sum(0.5 * rho * g * b * w * abs(cg) / s
                 for b, cg, s in zip(b2, c_g, sigma, strict=True))
    return far, energy


@cache
def _forced(fn: float, omega: float, mode: str, grid: tuple = ()):
    """Near field, far field (over 1/2 rho g per m^2 of motion) and the power balance.

    ``grid``: (name, value) pairs that replace fields of the drift grid.
    """
    case = _case(fn, omega, grid, SETTLING)
    model = TimeDomainModel(case.model_spec())
    force = SecondOrderForce(model)
    amplitude = np.array(MODES[mode])  # complex motion amplitude (m), exp(i w_e t)
    run, w = case.run, case.omega_e
    n = run.periods * run.steps_per_period
    n_fit = run.fit_periods * run.steps_per_period
    t = case.dt * np.arange(1, n + 1)
    r, r_dot = ramp(t, run.ramp_periods * 2 * np.pi / w)
    forcing = np.zeros(model.grid.size)
    second, zetas, power = [], [], []
    for i in range(n):
        e = amplitude * np.exp(1j * w * t[i])
        X, X_dot = (r[i] * e).real, (r[i] * 1j * w * e + r_dot[i] * e).real
        forcing[:] = 0.0
        model.body_forcing(X, X_dot, forcing)
        F1 = model.pressure.integrate(model.step(forcing))
        if i >= n - n_fit:
            second.append(force.instantaneous(None, t[i], X, X_dot))
            zetas.append(force.free_surface_elevation())
            power.append(-F1 @ X_dot)  # work done on the fluid (W/m)
    _, zeta_hat = harmonic_fit(t[n - n_fit:], np.array(zetas), w)
    far, energy = _flux_and_energy(case, model, force, zeta_hat)
    near = np.mean(second, axis=0)[0]
    return near / HALF_RHO_G, far / HALF_RHO_G, np.mean(power) / energy


@cache
def _harmonic_forced(fn: float, omega: float, mode: str, grid: tuple = ()):
    """:func:`_forced` from the harmonic solve of the same panels, and the terms' means.

    No stepping, ramp or fit: the radiation solution of ``mode``, its fields' means
    1/2 Re(a conj(b)) (SecondOrderForce.mean_components), the same far-field reading.
    Returns (near, far, power balance, the terms' Fx, and E's part of the mean potential's
    Fx), forces over 1/2 rho g per m^2.
    """
    case = _case(fn, omega, grid)
    harmonic = FrequencyDomainModel(case)
    model = TimeDomainModel(case.model_spec())
    force = SecondOrderForce(model)
    X = np.array(MODES[mode])
    phi, phin = harmonic.solve(harmonic.radiation_data() @ X)
    iw = 1j * case.omega_e
    state = np.concatenate([phi, phin, iw * phi, iw * phin])
    none = {k: np.zeros(len(force.incident_points[0])) for k in _INCIDENT_KEYS}
    fields = force.amplitude_fields(state, none)
    terms = {k: v[0] / HALF_RHO_G for k, v in force.mean_components(fields, X).items()}
    # The last two fields are E at the two waterlines, which enter the force only in the
    # mean potential's transport there.
    only_e = np.concatenate([np.zeros(len(fields) - 2), fields[-2:]])
    e_part = force.mean_components(only_e, X)["mean_potential"][0] / HALF_RHO_G
    far, energy = _flux_and_energy(case, model, force,
                                   force.elevation(phi, iw * phi[model.fs_rows]))
    power = 0.5 * np.real(-harmonic.hull_force(phi, phin) @ np.conj(iw * X))
    return sum(terms.values()), far / HALF_RHO_G, power / energy, terms, e_part


def test_motion_terms_at_zero_current_match_the_one_sided_wave_maker():
    # Sway and heave a quarter period apart radiate mostly to one side (Ursell's wave
    # maker): a drift of 0.38 of 1/2 rho g per m^2 with no incident wave.  Measured:
    # near 0.3813, far 0.3807.
    near, far, power = _forced(0.0, 0.8, "sway + i heave")
    assert far > 0.3
    assert near == pytest.approx(far, rel=0.01)
    assert power == pytest.approx(1.0, abs=0.01)


@pytest.mark.parametrize("fn", [0.07, pytest.param(0.14, marks=pytest.mark.slow)])
def test_forced_heave_in_current_near_field_equals_momentum_flux(fn):
    # Measured near/far 1.005 (Fn = 0.07) and 0.999 (0.14), the current's share of the
    # flux (the rho U sigma terms) 0.09 and 0.21 of 1/2 rho g: it is exercised.
    near, far, power = _forced(fn, 0.8, "heave")
    assert near == pytest.approx(far, rel=0.02)
    assert power == pytest.approx(1.0, abs=0.01)


@pytest.mark.slow
@pytest.mark.parametrize("fn", [0.035, 0.07])
def test_forced_sway_in_current_radiates_the_work_done(fn):
    # The first-order sway radiation in current is consistent: the work the body does
    # leaves as wave action (measured 1.0013 / 0.9996 at Fn = 0.035 / 0.07; 0.992 at 0.14,
    # reported in docs/drift.md, section 9, not asserted at this 1 %).
    _, _, power = _forced(fn, 0.8, "sway")
    assert power == pytest.approx(1.0, abs=0.01)


@pytest.mark.parametrize("fn", [
    pytest.param(-0.07, marks=pytest.mark.slow), pytest.param(-0.035, marks=pytest.mark.slow),
    pytest.param(0.035, marks=pytest.mark.slow), 0.07, pytest.param(0.105, marks=pytest.mark.slow),
    pytest.param(0.14, marks=pytest.mark.slow)])
def test_forced_sway_in_current_near_field_equals_momentum_flux(fn):
    # The mean potential's data conserve mass at the corner with no balance imposed
    # (test_corner_balance.py): measured near/far 1.0029 / 1.0145 / 1.0128 / 1.0010 /
    # 0.9996 / 0.9884 at Fn = -0.07 / -0.035 / 0.035 / 0.07 / 0.105 / 0.14.  G read from
    # the free-surface panels' own phi_x next to the corner and no set-up term E leave a
    # net flux q there, a line source whose force is rho U q: near/far 1.07 at Fn = 0.07
    # (docs/drift.md section 2a).
    near, far, _ = _forced(fn, 0.8, "sway")
    assert abs(far) > 0.01
    assert near == pytest.approx(far, rel=0.02)


@pytest.mark.parametrize("fn", [
    pytest.param(-0.07, marks=pytest.mark.slow), pytest.param(-0.035, marks=pytest.mark.slow),
    pytest.param(0.035, marks=pytest.mark.slow), pytest.param(0.07, marks=pytest.mark.slow),
    0.105, pytest.param(0.14, marks=pytest.mark.slow)])
def test_harmonic_forced_sway_near_field_equals_momentum_flux(fn):
    # The same balance on the harmonic solve, with no run to settle: measured near/far
    # 1.0047 / 1.0054 / 1.0055 / 1.0034 / 0.9968 / 0.9870, work / wave action
    # 0.9996 / 1.0012 / 1.0012 / 0.9995 / 0.9965 / 0.9921.
    near, far, power, *_ = _harmonic_forced(fn, 0.8, "sway")
    assert abs(far) > 0.01
    assert near == pytest.approx(far, rel=0.02)
    assert power == pytest.approx(1.0, abs=0.01)


@pytest.mark.slow
def test_forced_sway_at_fn_0105_time_path_equals_the_harmonic_path():
    # Where the time path's near/far was 0.978 with the drift runs' length: its far field
    # was 2.6 % above the harmonic one (the upstream wave's |b|^2 0.61 % high), its near
    # field 0.64 %.  With SETTLING periods more measured near 0.11709 against 0.11643
    # (+0.57 %), far 0.11714 against 0.11680 (+0.29 %).
    near, far, _ = _forced(0.105, 0.8, "sway")
    h_near, h_far, *_ = _harmonic_forced(0.105, 0.8, "sway")
    assert near == pytest.approx(h_near, rel=0.01)
    assert far == pytest.approx(h_far, rel=0.01)


@pytest.mark.parametrize("fn", [0.105, pytest.param(0.14, marks=pytest.mark.slow)])
def test_drift_does_not_follow_the_corner_set_up_transport(fn):
    # E, the set-up terms' transport at the corner, grows with the log of the corner
    # panel (phi_xx is log-singular there), and so does its share of the mean potential's
    # force; the hull's inflow next to the corner takes the same flux, so the mean
    # potential's force does not follow it.  Harmonic forced sway, 160 and 320 hull
    # panels: E's part -0.00323 -> -0.00364 (Fn 0.105) and -0.00754 -> -0.00825 (0.14) of
    # 1/2 rho g, the mean potential's -0.02453 -> -0.02458 and -0.00445 -> -0.00459, the
    # near field 0.11643 -> 0.11674 and 0.19462 -> 0.19485 (docs/drift.md, section 2a).
    coarse, fine = (_harmonic_forced(fn, 0.8, "sway", (("n_hull", n),)) for n in (160, 320))
    near, terms, e_part = coarse[0], coarse[3], coarse[4]
    e_change = abs(fine[4] - e_part)
    psi_change = abs(fine[3]["mean_potential"] - terms["mean_potential"])
    assert e_change > 0.002 * near
    assert psi_change < 0.25 * e_change
    assert fine[0] == pytest.approx(near, rel=0.005)


@pytest.mark.slow
@pytest.mark.parametrize("grid", [(("n_hull", 320),), (("fs_refinement", 8.0),)])
def test_forced_sway_near_field_meets_the_flux_on_finer_corner_grids(grid):
    # Twice the hull panels (and with them the free surface's at the waterline) and a
    # finer free surface: measured near/far 1.0045 / 1.0027 (1.0010 on the drift grid).
    near, far, _ = _forced(0.07, 0.8, "sway", grid)
    assert near == pytest.approx(far, rel=0.02)
