"""Damping zones (beyond the paper): waves of other frequencies than the tuning one leave.

A model tuned to w0 sqrt(R/g) = 1, with the node's zones (sized for waves down to
ZONE_FREQUENCY of the tuning one), is run at other frequencies (its step fixed by the
case, as in the node, where the sample rate fixes it); its added mass, damping and
exciting force are compared with the independent multipole reference at U = 0, and with
a model tuned to the case's own frequency at Fn = 0.07.  The same runs without zones
are the control: the absorbing conditions alone reflect much of a longer wave.
"""

from dataclasses import replace

import numpy as np
import pytest
from reference.frequency_domain import solve

from cylinder_hydro.coefficients import Case, harmonic_fit, ramp, solve_case
from cylinder_hydro.conditions import beach_damping
from cylinder_hydro.figures import offline_exciting_forces
from cylinder_hydro.geometry import ZONE_GROWTH, build_grid
from cylinder_hydro.model import ModelSpec, TimeDomainModel
from cylinder_hydro.model_slot import ZONE_FREQUENCY
from cylinder_hydro.waves import IncidentWave, intrinsic_frequency, outgoing_wavenumbers

R, RHO, G = 1.0, 1025.0, 9.81
ZONE = 2.5  # wavelengths, EstimatorConfig's default


def _detuned(omega, fn, zone):
    """Solve ``omega`` with the node's model tuned to 1 (zones for ZONE_FREQUENCY of it)."""
    case = Case.nondimensional(omega, fn)
    spec = replace(case.model_spec(), omega_e=Case.nondimensional(1.0, fn).omega_e,
                   damping_zone=zone, zone_frequency=ZONE_FREQUENCY)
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


def test_zones_for_a_longer_wave_lie_beyond_the_undamped_surface_in_coarser_panels():
    U, w, r = 0.3, 3.0, ZONE_FREQUENCY
    spec = ModelSpec(current=U, omega_e=w, damping_zone=2.5, zone_frequency=r)
    grid = TimeDomainModel(spec).grid
    lam = [2 * np.pi / k for k in outgoing_wavenumbers(w, U, G)]
    lam_zone = [2 * np.pi / k for k in outgoing_wavenumbers(r * w, U, G)]
    c = spec.hull.half_beam
    undamped = spec.grid.domain_wavelengths - spec.damping_zone
    ends = [-c - (undamped * lam[0] + 2.5 * lam_zone[0]),
            c + undamped * lam[1] + 2.5 * lam_zone[1]]
    x = grid.start[:, 0]
    np.testing.assert_allclose([x.min(), x.max()], ends, rtol=1e-12)
    # The plain grid's far spacing holds out to the undamped surface's end; beyond, the
    # panels grow by ZONE_GROWTH at most, up to the zone wave's spacing.
    plain = build_grid(spec.hull, spec.grid, *lam)
    h = np.max(plain.lengths[plain.free_surface])
    for name, end in (("fs_up", -c - undamped * lam[0]), ("fs_down", c + undamped * lam[1])):
        idx = grid.index(name)
        sizes = grid.lengths[idx][::-1] if name == "fs_up" else grid.lengths[idx]
        mid = grid.midpoints[idx, 0][::-1] if name == "fs_up" else grid.midpoints[idx, 0]
        inner = np.abs(mid) < abs(end)
        assert np.max(sizes[inner]) <= h * (1 + 1e-9)
        zone = sizes[~inner]
        assert np.all(zone[1:] / zone[:-1] <= ZONE_GROWTH * (1 + 1e-3))
        assert np.max(zone) == pytest.approx(h * lam_zone[0] / lam[0], rel=0.02)
    # Without a longer zone wave the grid is the plain one.
    same = TimeDomainModel(ModelSpec(current=U, omega_e=w, damping_zone=2.5)).grid
    np.testing.assert_array_equal(same.start, plain.start)


@pytest.mark.parametrize("bad", [0.0, -0.5, 1.5, float("nan"), "0.6"])
def test_a_zone_frequency_outside_zero_to_one_is_refused(bad):
    with pytest.raises(ValueError, match="zone_frequency"):
        ModelSpec(damping_zone=2.5, zone_frequency=bad)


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
@pytest.mark.parametrize("omega", [0.6, 0.7, 0.8, 1.0, 1.25])
def test_zones_keep_detuned_runs_within_3_percent_with_current(omega):
    # Measured 1.32 % at 0.6 (w_e 0.58 of the tuning frequency; 4.12 % with zones of 2.5
    # tuning wavelengths, 29.9 % without zones). At 1.0 the 0.59 % is the reference's: the
    # case's own model has zones of 2.5 of its wavelengths, which in current reflect about
    # 0.5 % more than longer ones (docs/free_surface.md).
    tuned = solve_case(Case.nondimensional(omega, 0.07))
    assert _error(_detuned(omega, 0.07, ZONE), tuned) < 0.03


def _exciting_force(model, omega_e):
    """Exciting force [sway, heave] (N/m per m) of ``model`` in a regular wave of omega_e.

    Stepped at the model's own step (the node's sample period) for 25 periods or 40 s,
    ramped over two periods, fitted on the last three.
    """
    spec = model.spec
    w0 = float(intrinsic_frequency(np.array([omega_e]), spec.current, G)[0])
    wave = IncidentWave.regular(1.0, w0, spec.current, G, spec.fs_condition)
    period = 2 * np.pi / omega_e
    t = spec.dt * np.arange(1, round(max(40.0, 25 * period) / spec.dt) + 1)
    r, _ = ramp(t, 2 * period)
    F = np.empty((len(t), 2))
    forcing = np.zeros(model.grid.size)
    for i in range(len(t)):
        forcing[:] = 0.0
        model.incident_forcing(wave, t[i], r[i], forcing)
        F[i] = model.pressure.integrate(model.step(forcing) + model.incident_pressure(wave, t[i]))
    last = round(3 * period / spec.dt)
    return harmonic_fit(t[-last:], F[-last:], omega_e)[1]


@pytest.mark.slow
def test_a_model_tuned_above_a_seas_peak_absorbs_the_seas_longer_waves():
    # test_irregular's sea in current (Fn 0.1): its encounter peak is 3.06 rad/s, its force
    # comes from 2.2-4.9 rad/s, and the identified peak the node tunes to reaches 3.91.
    # Tuned there, at the node's step, against offline runs at each frequency. Measured
    # (sway / heave): 1.05 / 1.34 %, 0.91 / 0.72 %, 0.91 / 0.57 % at 1.9, 2.2, 2.5 rad/s
    # with the node's zones; 18.7 / 19.9 %, 8.7 / 9.9 %, 1.6 / 2.7 % with zones of 2.5
    # tuning wavelengths (docs/irregular.md has the whole band).
    U, tuning, omegas = 0.1 * np.sqrt(G), 3.912, [1.9, 2.2, 2.5]
    offline = offline_exciting_forces(omegas, U)
    spec = ModelSpec(current=U, omega_e=tuning, dt=0.05, damping_zone=ZONE,
                     zone_frequency=ZONE_FREQUENCY)
    plain = replace(spec, zone_frequency=1.0)
    for j, w in enumerate(omegas):
        ref = offline[:, j]
        node = np.abs(_exciting_force(TimeDomainModel(spec), w) - ref) / np.abs(ref)
        assert np.all(node < 0.015), (w, node)
        if w < 2.4:  # the control: zones of 2.5 tuning wavelengths reflect these waves
            short = np.abs(_exciting_force(TimeDomainModel(plain), w) - ref) / np.abs(ref)
            assert np.all(short > 0.05), (w, short)
