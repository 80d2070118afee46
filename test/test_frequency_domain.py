"""The harmonic solve: against the multipole reference at U = 0 and the time-domain path.

Differences between the paths are relative to the reference value for the diagonal
terms and the exciting forces (complex, so phase counts), and to the larger of the two
diagonal terms for the couplings.  Both paths run with the same damping zones: the
harmonic solution is the settled state, which only zones keep free of the truncations'
reflections.  Figures: docs/validation.md.
"""

import numpy as np
import pytest
from reference.frequency_domain import relative_errors as reference_errors
from reference.frequency_domain import solve
from test_validation_u0 import RANGE, REFINED

from cylinder_hydro.coefficients import (
    OFFLINE_GRID,
    Case,
    RunSettings,
    _fit_window,
    radiation_run,
    settled_fit,
    solve_case,
)
from cylinder_hydro.frequency_domain import (
    DAMPING_ZONE,
    FrequencyDomainModel,
    incident_amplitudes,
    solve_frequency_domain,
)
from cylinder_hydro.geometry import GridSpec, Hull, build_grid
from cylinder_hydro.model import TimeDomainModel
from cylinder_hydro.waves import intrinsic_frequency, tau

#: The paper's Froude numbers.
PAPER_FN = (-0.035, 0.0, 0.035, 0.07, 0.105, 0.14)



def differences(mine, ref) -> dict[str, float]:
    """Relative differences of A_ij, B_ij and F_i (see the module docstring)."""
    out = {}
    for name, a, b in (("A", mine.added_mass, ref.added_mass), ("B", mine.damping, ref.damping)):
        for i in range(2):
            for j in range(2):
                scale = abs(b[i, j]) if i == j else max(abs(b[0, 0]), abs(b[1, 1]))
                out[f"{name}{2 * i + 1}{2 * j + 1}"] = abs(a[i, j] - b[i, j]) / scale
    for i in range(2):
        out[f"F{2 * i + 1}"] = abs(mine.exciting[i] - ref.exciting[i]) / abs(ref.exciting[i])
    return out


def multipole_errors(omega, **kw) -> dict[str, float]:
    """Errors of the harmonic solve against Ursell's multipoles at U = 0."""
    return reference_errors(solve_frequency_domain(Case.nondimensional(omega, 0.0, **kw)), omega)


def both_paths(omega, fn, steps_per_period, **kw):
    """(time-domain, harmonic) results of one case, both with the harmonic path's zones."""
    case = Case.nondimensional(omega, fn, damping_zone=DAMPING_ZONE,
                               run=RunSettings(steps_per_period=steps_per_period), **kw)
    return solve_case(case), solve_frequency_domain(case)


def test_incident_amplitudes_are_the_time_domain_wave():
    """Re[q exp(i w t)] of the amplitudes is the time-domain incident wave's field."""
    case = Case.nondimensional(0.9, 0.07)
    x, z = np.array([-3.0, 0.2, 5.0]), np.array([0.0, -0.5, -2.0])
    amp = incident_amplitudes(case, x, z)
    wave = case.incident_wave(1.0)
    for t in (0.0, 0.37, 1.9):
        d = wave.derivatives(x, z, t)
        for key, q in amp.items():
            assert (q * np.exp(1j * case.omega_e * t)).real == pytest.approx(
                d[key], rel=1e-12, abs=1e-12 * np.abs(q).max()), key


@pytest.mark.parametrize("omega", [0.4, 0.8, 1.2, 1.5])
def test_default_resolution_against_multipoles(omega):
    errs = multipole_errors(omega)
    assert max(errs.values()) < 0.03, errs


@pytest.mark.parametrize("omega", RANGE)
def test_offline_grid_against_multipoles(omega):
    """The panels of `coefficients` over the validated range: worst 1.26 % (B33 at 1.6)."""
    errs = multipole_errors(omega, grid=OFFLINE_GRID)
    assert max(errs.values()) < 0.02, errs


@pytest.mark.parametrize("draft", [0.6, 1.0, 1.4])
def test_waterline_panels_follow_the_hull(draft):
    """waterline_ratio caps the free-surface panels at the waterline, in long waves only."""
    hull = Hull(1.0, draft)
    hull_panel = 2 * np.arccos(hull.centre_z) / OFFLINE_GRID.n_hull
    for wavelength, capped in ((25.0, True), (3.0, False)):
        grid = build_grid(hull, OFFLINE_GRID, wavelength, wavelength)
        plain = build_grid(hull, GridSpec(**{**OFFLINE_GRID.__dict__, "waterline_ratio": 0.0}),
                           wavelength, wavelength)
        near = grid.lengths[grid.segments["fs_up"]][-1]  # the panel at the upstream waterline
        assert near == pytest.approx(grid.lengths[grid.segments["fs_down"]][0])
        if capped:
            assert near <= 3.0 * hull_panel * 1.01  # _graded stretches by the fill factor
            assert plain.lengths[plain.segments["fs_up"]][-1] > 2 * near
        else:
            np.testing.assert_array_equal(grid.start, plain.start)
    with pytest.raises(ValueError, match="waterline_ratio"):
        GridSpec(waterline_ratio=-1.0)


@pytest.mark.parametrize("omega", [0.2, 0.4, 1.0, 1.6])
def test_refined_resolution_against_multipoles(omega):
    """test_validation_u0's refined panels: worst 0.25 % in sway, 0.45 % in heave (B33 at 1.6)."""
    errs = multipole_errors(omega, grid=REFINED["grid"])
    assert max(errs["A11"], errs["B11"], errs["F1"]) < 0.01, errs
    assert max(errs["A33"], errs["B33"], errs["F3"]) < 0.005, errs


def test_time_domain_converges_to_it_at_second_order():
    """The paths differ by the time discretisation: BDF2, O(dt^2)."""
    coarse = max(differences(*both_paths(1.2, 0.07, 50)).values())
    fine = max(differences(*both_paths(1.2, 0.07, 100)).values())
    assert fine < 0.01
    assert np.log2(coarse / fine) > 1.6, (coarse, fine)


@pytest.mark.parametrize(("fn", "omega"), [(-0.035, 0.4), (0.0, 1.5), (0.035, 0.6),
                                           (0.07, 1.2), (0.105, 1.0), (0.14, 0.8)])
def test_agrees_with_the_time_domain_path_in_current(fn, omega):
    diff = differences(*both_paths(omega, fn, 100))
    assert max(diff.values()) < 0.01, diff


@pytest.mark.parametrize("kw", [dict(fs_condition="nk"), dict(fs_condition="linear"),
                                dict(upstream_absorbing="paper")])
def test_agrees_with_the_time_domain_path_for_every_variant(kw):
    diff = differences(*both_paths(1.0, 0.07, 100, **kw))
    assert max(diff.values()) < 0.01, diff


@pytest.mark.slow
@pytest.mark.parametrize("fn", PAPER_FN)
def test_agrees_with_the_time_domain_path_on_the_paper_grid(fn):
    for omega in np.round(np.linspace(0.4, 1.5, 12), 3):
        case = Case.nondimensional(float(omega), fn)
        if tau(case.omega_e, case.current, case.g) >= 0.25:
            continue  # Fn = 0.14, w0 sqrt(R/g) = 1.5: no such case
        diff = differences(*both_paths(float(omega), fn, 100))
        assert max(diff.values()) < 0.01, (omega, diff)


def test_mirror_symmetry_in_current():
    """Mirror x -> -x with U -> -U at equal encounter frequency: A, B even, couplings odd."""
    res = {}
    for sign in (1.0, -1.0):
        res[sign] = solve_frequency_domain(Case(omega0=intrinsic_frequency(2.2, sign * 0.44, 9.81),
                                                current=sign * 0.44))
    a, b = res[1.0], res[-1.0]
    even = np.array([[1, -1], [-1, 1]])
    for x, y in ((a.added_mass, b.added_mass), (a.damping, b.damping)):
        scale = np.abs(x).max()
        assert np.abs(x - even * y).max() < 1e-6 * scale
        assert abs(x[0, 1]) > 1e-2 * scale  # the couplings are there


def test_without_zones_it_is_what_a_long_run_settles_to():
    """Without zones the truncations' reflections stand in the harmonic solution.

    A time-domain run without zones is fitted before they return (10 periods); a long
    one settles to the zone-less harmonic solution, and solve_case refuses it. Hence
    DAMPING_ZONE by default.
    """
    omega = 0.6
    plain = Case.nondimensional(omega, 0.0, damping_zone=0.0,
                                run=RunSettings(steps_per_period=100, periods=40))
    fd = FrequencyDomainModel(plain)
    q = np.column_stack([fd.radiation_data(), fd.diffraction_data()])
    phi, phin = fd.solve(q)
    a33 = fd.hull_force(phi[:, 1], phin[:, 1])[1].real / plain.omega_e**2
    ref = solve(omega).added_mass_heave
    assert abs(a33 / ref - 1) > 0.05  # the standing waves
    with pytest.raises(ValueError, match="reflected"):
        solve_case(plain)
    t, _, F = radiation_run(TimeDomainModel(plain.model_spec()), plain, 1)
    win = _fit_window(plain, len(t))
    _, Fh = settled_fit(t[win], F[win, 1], plain.omega_e, "forced heave")
    long_run = (Fh / (-1j)).real / plain.omega_e**2  # as solve_case fits A33
    assert long_run == pytest.approx(a33, rel=0.01)
    default = solve_frequency_domain(Case.nondimensional(omega, 0.0))
    assert default.case.damping_zone == DAMPING_ZONE
    assert default.added_mass[1, 1] == pytest.approx(ref, rel=0.01)


@pytest.mark.parametrize(("kw", "match"), [
    (dict(omega=1.5, fn=0.14), "tau"),
    (dict(omega=1.0, fn=0.0, fs_condition="kelvin"), "fs_condition"),
    (dict(omega=1.0, fn=0.0, damping_zone=4.0), "damping_zone"),
    (dict(omega=1.0, fn=np.nan), "current"),
])
def test_bad_cases_are_refused(kw, match):
    with pytest.raises(ValueError, match=match):
        solve_frequency_domain(Case.nondimensional(kw.pop("omega"), kw.pop("fn"), **kw))
