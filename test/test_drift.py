"""Mean second-order forces: near field against far field and the U = 0 multipole reference.

U = 0: the near-field drift (pressure integration, eq. (13)) must equal the far-field
0.5 rho g a^2 |R|^2, both with the reflection coefficient read from the computed wave
field and with the independent multipole reference; |R|^2 + |T|^2 = 1.  With current:
near field against the mean momentum flux through the truncation planes.
"""

from functools import cache

import numpy as np
import pytest
from reference.frequency_domain import solve

from cylinder_hydro.coefficients import Case
from cylinder_hydro.drift import (
    WaveFieldFit,
    drift_case,
    drift_history,
    drift_run,
    far_field_drift,
    fit_windows,
)
from cylinder_hydro.frequency_drift import harmonic_drift
from cylinder_hydro.model import TimeDomainModel
from cylinder_hydro.second_order import SecondOrderForce
from cylinder_hydro.waves import outgoing_group_velocities, outgoing_wavenumbers

RHO, G = 1025.0, 9.81
HALF_RHO_G = 0.5 * RHO * G  # drift per a^2 of a totally reflecting body (N/m per m^2)


@cache
def _drift(omega, fn, free):
    return drift_run(drift_case(omega, fn, free=free), free=free)


def _reference(omega, free):
    ref = solve(omega, 1.0, RHO, G)
    if free:
        return ref.drift_force_free, ref.reflection_free, ref.transmission_free
    return ref.drift_force_fixed, ref.reflection_fixed, ref.transmission_fixed


def _zero_current(omega, free):
    """(near, far from the computed R, reference drift, |R|, |T|, reference |R|), U = 0."""
    res = _drift(omega, 0.0, free)
    ref_drift, ref_R, _ = _reference(omega, free)
    R, T = abs(res.fit.reflection), abs(res.fit.transmission)
    return res.mean_force[0], HALF_RHO_G * R**2, ref_drift, R, T, abs(ref_R)


def _allowance(reference):
    """2 %, or 0.5 % of 0.5 rho g where the drift itself is below 5 % of 0.5 rho g.

    The floor only matters for the nearly transparent free body (w0 sqrt(R/g) <= 0.7,
    drift below 100 N/m per m^2): 2 % of a few N/m per m^2 is below what the
    resolution can give.
    """
    if abs(reference) < 0.05 * HALF_RHO_G:
        return 0.005 * HALF_RHO_G
    return 0.02 * abs(reference)


@pytest.mark.parametrize(("omega", "free"), [(0.6, False), (1.2, False), (1.0, True)])
def test_near_field_equals_far_field_at_zero_current(omega, free):
    near, far, ref, R, T, ref_R = _zero_current(omega, free)
    assert abs(near - far) <= 0.02 * far, (near, far)
    assert abs(near - ref) <= 0.02 * ref, (near, ref)
    assert R**2 + T**2 == pytest.approx(1.0, abs=0.01)
    assert R == pytest.approx(ref_R, abs=0.02)


SWEEP = [(float(w), free) for free in (False, True)
         for w in np.round(np.arange(0.4, 1.51, 0.1), 2)]


@pytest.mark.slow
@pytest.mark.parametrize(("omega", "free"), SWEEP)
def test_zero_current_sweep_near_vs_own_far_field(omega, free):
    near, far, *_ = _zero_current(omega, free)
    assert abs(near - far) <= _allowance(far)


@pytest.mark.slow
@pytest.mark.parametrize(("omega", "free"), SWEEP)
def test_zero_current_sweep_near_vs_reference(omega, free):
    near, _, ref, *_ = _zero_current(omega, free)
    assert abs(near - ref) <= _allowance(ref)


@pytest.mark.slow
@pytest.mark.parametrize(("omega", "free"), SWEEP)
def test_zero_current_sweep_energy(omega, free):
    *_, R, T, ref_R = _zero_current(omega, free)
    assert R**2 + T**2 == pytest.approx(1.0, abs=0.01)
    assert R == pytest.approx(ref_R, abs=0.02)


def test_free_body_motion_in_the_run_follows_the_rao():
    res = _drift(1.0, 0.0, True)
    ref = solve(1.0, 1.0, RHO, G)
    assert np.all(np.abs(res.motion - res.rao) < 0.01 * np.abs(res.rao))
    for got, want in zip(res.rao, (ref.rao_sway, ref.rao_heave), strict=True):
        assert abs(got - want) < 0.03 * abs(want)


def test_fixed_body_drift_tends_to_total_reflection_at_high_frequency():
    res = _drift(1.5, 0.0, False)
    assert res.mean_force[0] == pytest.approx(HALF_RHO_G, rel=0.02)
    assert abs(res.fit.reflection) == pytest.approx(1.0, abs=0.02)


def test_far_field_momentum_flux_reduces_to_half_rho_g_r_squared_at_zero_current():
    R, T = 0.6 * np.exp(0.3j), 0.8 * np.exp(-1.1j)  # |R|^2 + |T|^2 = 1
    fit = WaveFieldFit(R, T, 1.0, 1.0, 0.0)
    k = 1.0
    F = far_field_drift(fit, k, k, np.sqrt(G * k), 0.0, RHO, G)
    assert F == pytest.approx(HALF_RHO_G * 0.36, rel=1e-12)


def test_second_order_force_is_zero_at_rest_and_quadratic_in_amplitude():
    case = Case.nondimensional(1.0, 0.07)
    model = TimeDomainModel(case.model_spec())
    force = SecondOrderForce(model)
    assert np.all(force.instantaneous(None, 0.0, np.zeros(2), np.zeros(2)) == 0.0)
    # One step of a forced heave motion and an incident wave; doubling every
    # first-order quantity must multiply the force by four.
    wave1, wave2 = case.incident_wave(1.0), case.incident_wave(2.0)
    out = []
    for wave, s in ((wave1, 1.0), (wave2, 2.0)):
        model.stepper.reset()
        f = np.zeros(model.grid.size)
        for i in range(1, 6):
            t = i * case.dt
            f[:] = 0.0
            X, V = s * np.array([0.0, 0.1 * t]), s * np.array([0.0, 0.1])
            model.incident_forcing(wave, t, 1.0, f)
            model.body_forcing(X, V, f)
            model.step(f)
        out.append(force.instantaneous(wave, t, X, V))
    assert np.all(np.abs(out[1] - 4.0 * out[0]) < 1e-9 * np.abs(out[1]).max())


@pytest.mark.parametrize("fn", [0.07])
@pytest.mark.parametrize("free", [False, True])
def test_near_field_equals_momentum_flux_with_current(fn, free):
    res = _drift(1.0, fn, free)
    assert res.mean_force[0] == pytest.approx(res.far_field, rel=0.05)


def _paths_differ(omega, fn, free):
    """(near Fx, far Fx, near Fz) of the time path over the harmonic path's, less 1 (-).

    Fz as a difference over the harmonic |Fx|, |Fz| whichever is larger.
    """
    time, harmonic = _drift(omega, fn, free), harmonic_drift(drift_case(omega, fn), free=free)
    scale = np.abs(harmonic.mean_force).max()
    return (time.mean_force[0] / harmonic.mean_force[0] - 1,
            time.far_field / harmonic.far_field - 1,
            (time.mean_force[1] - harmonic.mean_force[1]) / scale)


@pytest.mark.parametrize(("omega", "fn", "free"), [(1.0, 0.07, False), (1.0, 0.07, True),
                                                   (1.0, 0.14, False)])
def test_harmonic_drift_equals_the_time_domain_drift_in_current(omega, fn, free):
    # The second path: the same force formula and far-field fit on the harmonic solve's
    # amplitudes, no stepping (cylinder_hydro.frequency_drift; docs/drift.md, section 5).
    assert np.all(np.abs(_paths_differ(omega, fn, free)) < 0.01)


def _below_quarter(fn, omega):
    case = Case.nondimensional(omega, fn)
    return case.current * case.omega_e / case.g < 0.25


#: Section 5a's comparison (docs/drift.md): restrained, the paper's Fn at seven
#: frequencies (Fn = 0.14, w0 = 1.4, tau = 0.234, is not compared); free, seven points.
PATHS_SWEEP = [(fn, w, False) for fn in (-0.035, 0.0, 0.035, 0.07, 0.105, 0.14)
               for w in (0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.5)
               if _below_quarter(fn, w) and (fn, w) != (0.14, 1.4)] + [
    (-0.035, 0.8, True), (-0.035, 1.0, True), (-0.035, 1.2, True), (0.07, 0.8, True),
    (0.07, 1.0, True), (0.105, 1.2, True), (0.14, 1.0, True)]


@pytest.mark.slow
@pytest.mark.parametrize(("fn", "omega", "free"), PATHS_SWEEP)
def test_harmonic_drift_equals_the_time_domain_drift_sweep(fn, omega, free):
    assert np.all(np.abs(_paths_differ(omega, fn, free)) < 0.01)


def test_free_body_near_heave_resonance_in_current():
    # The free body's hardest point: its gap comes with the sway, and closes only with
    # mean-potential data that conserve mass at the waterline (test_drift_forced;
    # docs/drift.md, section 9).  Measured 1.001.
    res = _drift(0.8, 0.14, True)
    assert abs(res.rao[0]) > 0.3  # the body sways
    assert res.mean_force[0] == pytest.approx(res.far_field, rel=0.05)


def test_near_field_consistent_to_u_squared_closes_the_gap_at_fn_0_14():
    # Eq. (13) alone is 17 % below the momentum flux here (measured 0.826); with the mean
    # second-order potential and the set-up strip 0.995 (docs/drift.md, sections 2, 9).
    res = _drift(1.0, 0.14, False)
    c = res.components
    without = res.mean_force[0] - c["mean_potential"][0] - c["setup"][0]
    assert without < 0.9 * res.far_field
    assert res.mean_force[0] == pytest.approx(res.far_field, rel=0.02)


def _action_balance(res, case):
    """Wave action carried off by the fitted waves over what the body takes (-)."""
    g, U = case.g, case.current
    k_r, _ = outgoing_wavenumbers(case.omega_e, U, g)
    s_i, s_r = case.omega0, case.omega_e + k_r * U
    R, T = abs(res.fit.reflection), abs(res.fit.transmission)
    return R**2 * (g / (2 * s_r) - U) / s_r / ((1 - T**2) * (g / (2 * s_i) + U) / s_i)


@pytest.mark.parametrize(("fn", "omega"), [(0.14, 1.0), (0.105, 1.5)])
def test_far_field_waves_conserve_wave_action(fn, omega):
    # In the body frame the flow is steady and the wave action flux is conserved. Read in
    # the windows, where the double-body current is still 3-11 % below U, the waves
    # carry 0.95 and 0.76 of it; carried to the uniform stream, 1.003 and 0.984 (measured).
    case = drift_case(omega, fn)
    assert _action_balance(drift_run(case), case) == pytest.approx(1.0, abs=0.05)


@pytest.mark.slow
@pytest.mark.parametrize(("fn", "omega", "free"), [
    (fn, w, free)
    for fn in (-0.035, 0.035, 0.07, 0.105, 0.14) for w in (0.5, 0.8, 1.0, 1.2, 1.5)
    for free in (False, True)
    if (fn, w) != (0.14, 1.5)  # tau = 0.254: no upstream wave
])
def test_near_field_vs_momentum_flux_current_sweep(fn, omega, free):
    res = _drift(omega, fn, free)
    assert abs(res.mean_force[0] - res.far_field) <= 0.05 * abs(res.far_field) + (
        0.005 * HALF_RHO_G if abs(res.far_field) < 0.05 * HALF_RHO_G else 0.0)


@pytest.mark.parametrize(("fn", "omega"), [(0.0, 1.0), (-0.035, 1.0), (0.14, 0.8), (0.14, 1.2)])
def test_drift_run_waits_until_the_slowest_wave_is_in_the_damping_zone(fn, omega):
    # The fit starts when both outgoing waves, at full amplitude from the end of the ramp,
    # have crossed the undamped free surface at their group velocities; not a period later.
    case = drift_case(omega, fn)
    run, w = case.run, case.omega_e
    undamped = case.grid.domain_wavelengths - case.damping_zone
    start = (run.periods - run.fit_periods - run.ramp_periods) * 2 * np.pi / w
    reach = [abs(cg) * start / (undamped * 2 * np.pi / k) for k, cg in zip(
        outgoing_wavenumbers(w, case.current, G),
        outgoing_group_velocities(w, case.current, G), strict=True)]
    assert min(reach) >= 1.0 - 1e-9
    assert min(reach) * (start - 2 * np.pi / w) / start < 1.0
    if fn == 0.0:
        assert run.periods == 12  # 4 ramp + 2.5 wavelengths at 2 periods each + 3 fit


def test_drift_history_ends_with_the_drift_run():
    history = _history_of(1.2, 0.0)
    assert [p for p, _ in history] == list(range(7, 13))  # ramp 4 + fit 3 .. 12
    last = history[-1][1]
    assert np.array_equal(last.mean_force, _drift(1.2, 0.0, False).mean_force)
    assert last.far_field == _drift(1.2, 0.0, False).far_field


@cache
def _history_of(omega, fn, periods=None, zone=None):
    kw = {} if zone is None else {"damping_zone": zone}
    return drift_history(drift_case(omega, fn, periods, **kw))


@pytest.mark.slow
def test_damping_zones_keep_tau_0_196_bounded_and_the_comparison_steady():
    # Without zones the upstream corner grows at tau = 0.196 (Fn = 0.14, w0 = 1.2) and the
    # windows after period 13 are refused as unsettled (the mean potential's data take G
    # at the outermost panels by one-sided differences, which carry the growth into the
    # force record); with them every window from the drift_periods length (15) to 30
    # periods is within 5 % (docs/drift.md, 9).
    without = dict(_history_of(1.2, 0.14, 26, 0.0))
    assert without[26] is None and without[13] is not None
    with_zones = dict(_history_of(1.2, 0.14, 30))
    start = drift_case(1.2, 0.14).run.periods
    ratios = [with_zones[p].mean_force[0] / with_zones[p].far_field for p in range(start, 31)]
    assert max(abs(r - 1) for r in ratios) < 0.05, ratios


def test_fit_windows_refuse_the_damping_zones():
    case = drift_case(1.0, 0.0, damping_zone=3.0)  # zones from 2 wavelengths on
    with pytest.raises(ValueError, match="damping zones"):
        fit_windows(TimeDomainModel(case.model_spec()))


def test_reflected_wave_number_with_current_is_the_upstream_root():
    res = _drift(1.0, 0.07, False)
    case = drift_case(1.0, 0.07)
    k_up, _ = outgoing_wavenumbers(case.omega_e, case.current, case.g)
    assert res.fit.k_up.real == pytest.approx(k_up, rel=0.02)
    assert res.fit.k_down.real == pytest.approx(case.omega0**2 / case.g, rel=0.02)


def _aranha(omega, fn):
    """(1 + 4 tau) D0(w_e), tau = U w_e / g, D0 the restrained U = 0 drift (reference)."""
    case = drift_case(omega, fn)
    tau = case.current * case.omega_e / G
    return (1 + 4 * tau) * solve(case.omega_e * np.sqrt(1.0 / G), 1.0, RHO, G).drift_force_fixed


def test_restrained_near_field_follows_aranha():
    assert _drift(1.0, 0.035, False).mean_force[0] == pytest.approx(_aranha(1.0, 0.035),
                                                                    rel=0.02)


#: Measured misses of the 2 % (docs/drift.md, section 6): O(tau^2) departures of the near
#: field, consistent to O(U^2), from a formula first order in tau.
ARANHA_FAILURES = {(0.07, 1.0): "measured 3.5 % above (tau = 0.075)",
                   (0.07, 1.2): "measured 5.3 % above (tau = 0.091)"}


@pytest.mark.slow
@pytest.mark.parametrize(("fn", "omega"), [
    pytest.param(fn, w, marks=pytest.mark.xfail(
        strict=True, raises=AssertionError, reason=ARANHA_FAILURES[(fn, w)]))
    if (fn, w) in ARANHA_FAILURES else pytest.param(fn, w)
    for fn in (-0.035, 0.035, 0.07) for w in (0.5, 0.8, 1.0, 1.2)
])
def test_restrained_near_field_follows_aranha_to_fn_0_07(fn, omega):
    # Aranha's weak-current formula, first order in tau, deep water, body heading into the
    # waves relative to the water (docs/drift.md, sections 6 and 9): measured within
    # 1.3 % at |Fn| = 0.035 (tau <= 0.044) and 0.3-1.8 % at Fn = 0.07 up to w0 = 0.8.
    assert _drift(omega, fn, False).mean_force[0] == pytest.approx(_aranha(omega, fn), rel=0.02)
