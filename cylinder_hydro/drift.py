"""Mean second-order (drift) forces of offline runs: near field and far field.

Near field: the time mean of the instantaneous second-order force on the hull
(:class:`~cylinder_hydro.second_order.SecondOrderForce`, the paper's eq. (13) with the
two O(U^2 a^2) terms beyond it, docs/drift.md) over the fit window of a run.

Far field: the scattered wave on the free surface is fitted by one outgoing wave on
each side, and its amplitude carried by wave action from the local double-body current
of the fit window to the uniform stream (:func:`action_amplitude`).  The mean
momentum flux through
a vertical plane, to second order and with the mean mass flux eliminated, is

    M = 1/2 rho g <zeta^2> + rho U <phi_x zeta>|_{z=0} + 1/2 rho int <phi_x^2 - phi_z^2> dz,

which for a wave of elevation amplitude b, wave number kappa (sign: direction
of its phase) and intrinsic frequency sigma = w - kappa U > 0 is
|b|^2 (rho g / 4 + sign(kappa) rho U sigma / 2).  The mean force on the body
is M(upstream) - M(downstream); at U = 0 it is 1/2 rho g a^2 |R|^2.

Runs (:func:`drift_case`): damping zones beyond the fit windows, and a length from the
group velocity of the slower outgoing wave (:func:`drift_periods`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import minimize_scalar

from .coefficients import (
    Case,
    RunSettings,
    UnsettledRunError,
    check_run_length,
    harmonic_fit,
    settled_fit,
    settling_periods,
    solve_case,
    validity_warnings,
)
from .geometry import GridSpec
from .model import TimeDomainModel
from .motions import EquationsOfMotion, coupled_run
from .second_order import SecondOrderForce
from .waves import IncidentWave, outgoing_wavenumbers

#: Run settings for drift but its length, which :func:`drift_periods` sets per case: a
#: 4-period ramp (small motion transients), the fit on the last 3 periods; 150 steps per
#: period: the travelling waves are not damped by the step between body and fit window
#: (the far field is read without a decay), and the free body's response near heave
#: resonance is in phase (docs/drift.md, sections 4 and 9).
DRIFT_RUN = RunSettings(steps_per_period=150, periods=16, ramp_periods=4.0, fit_periods=3)
#: Domain of 5 wavelengths each side, 60 free-surface panels per wavelength far out
#: (240 near the waterline, and at most one uniform hull panel there), 160 hull panels
#: graded to 1/5 of the uniform size at the waterlines: the waterline and quadratic terms
#: converge with the size of the panels next to the waterline (at w0 sqrt(R/g) = 1.5 the
#: uniform hull leaves the restrained drift 0.47 % above the reference and above its bound
#: rho g a^2 / 2), |R|^2 + |T|^2 with the free-surface panels (docs/drift.md, section 5).
DRIFT_GRID = GridSpec(n_hull=160, n_fs_upstream=300, domain_wavelengths=5.0, n_bottom=20,
                      waterline_ratio=1.0, hull_grading=0.8)
#: Damping zones over the outer 2.5 of the 5 wavelengths, from where the fit windows end:
#: what the absorbing conditions reflect with current (it moved the near field by up to
#: 10 % over 10 more periods at Fn = 0.14) is absorbed, the upstream corner, which grows
#: at tau = 0.196 without them, stays bounded, and what the zones themselves send back
#: is too small to move the settled drift (over 1.5 wavelengths it came back after
#: 15-28 periods and moved the near field by 0.67 % at U = 0; docs/drift.md, section 9).
DRIFT_ZONE = 2.5
#: Least k_s h of the far free-surface panels h, k_s the short wave of the current
#: (:func:`short_wavenumber`).  Finer panels carry it, and the discrete free surface then
#: has a growing mode, whatever the time step: at Fn = 0.14, w0 sqrt(R/g) = 1.3
#: (tau = 0.215) it grows 29.7 times a period at k_s h = 1.49 (300 panels, 150 or 300
#: steps a period alike), 2.2 times at 1.86, and decays at 2.24 (docs/drift.md, section 4).
SHORT_WAVE_PANEL = 2.1
#: Periods of encounter the free body's motion takes after the ramp to build up, and the
#: waves it radiates with it: near heave resonance, at w0 sqrt(R/g) = 0.8 (U = 0), the
#: heave amplitude is 0.81 of its steady value at the end of the ramp, 0.99 two periods
#: later and within 0.05 % three periods later; with 12 periods the fit windows still see
#: the wave front of the build-up (|R|^2 + |T|^2 = 1.037, far field 4.8 % above the
#: reference), with 15 they do not (docs/drift.md, section 4).
FREE_BUILD_UP = 3


def short_wavenumber(omega_e: float, current: float, g: float) -> float:
    """Wave number (rad/m) of the short wave carried with the current, inf at U = 0.

    The larger root of (w - k |U|)^2 = g k: its phase runs against the current relative
    to the water, slower than the current, so the stream sweeps it along.
    """
    if current == 0.0:
        return math.inf
    b = 2.0 * omega_e * abs(current) + g
    return (b + math.sqrt(b * b - 4.0 * (current * omega_e) ** 2)) / (2.0 * current**2)


def short_wave_grid(case: Case) -> GridSpec:
    """``case.grid`` with its far free-surface panels no finer than :data:`SHORT_WAVE_PANEL`.

    The far spacing is ``domain_wavelengths`` of the shorter outgoing wave over
    ``n_fs_upstream`` (:func:`~cylinder_hydro.geometry.build_grid`); the panel count is
    lowered to keep k_s h >= SHORT_WAVE_PANEL.  Only Fn = 0.14 at w0 sqrt(R/g) >= 1.2 of the
    paper's cases needs it (tau >= 0.196, where the upstream wave shortens towards
    tau = 1/4 and the grid, which follows it, with it).
    """
    grid = case.grid
    k_s = short_wavenumber(case.omega_e, case.current, case.g)
    if math.isinf(k_s):
        return grid
    k_up, k_down = outgoing_wavenumbers(case.omega_e, case.current, case.g)
    side = grid.domain_wavelengths * 2.0 * math.pi / max(k_up, k_down)
    most = max(4, math.floor(side * k_s / SHORT_WAVE_PANEL))
    return replace(grid, n_fs_upstream=min(grid.n_fs_upstream, most))


def drift_case(omega: float, fn: float, periods: int | None = None, free: bool = False,
               **kw) -> Case:
    """Case from w0 sqrt(R/g) and Fn with the drift settings.

    :data:`DRIFT_GRID`, :data:`DRIFT_ZONE` and :data:`DRIFT_RUN` unless given as
    ``grid``, ``damping_zone`` and ``run`` (further keywords go to
    :meth:`Case.nondimensional`), the far free-surface panels capped by
    :func:`short_wave_grid`; the run lasts ``periods``, by default
    :func:`drift_periods` of the case, for a free body if ``free``.
    """
    kw.setdefault("grid", DRIFT_GRID)
    kw.setdefault("damping_zone", DRIFT_ZONE)
    case = Case.nondimensional(omega, fn, run=kw.pop("run", DRIFT_RUN), **kw)
    case = replace(case, grid=short_wave_grid(case))
    return replace(case, run=replace(case.run, periods=periods or drift_periods(case, free)))


def drift_periods(case: Case, free: bool = False) -> int:
    """Run length (periods of encounter) that lets the whole undamped free surface settle.

    :func:`~cylinder_hydro.coefficients.settling_periods` in whole periods, then
    :data:`FREE_BUILD_UP` for a free body, then the fit window: 12 periods at U = 0
    restrained (15 free), 15 at tau = 0.196 (Fn = 0.14, w0 sqrt(R/g) = 1.2), unbounded
    as tau -> 1/4.  The wave fronts the ramp sends out carry the mean second-order
    potential's sinks; the fit waits until they are in the zones.
    """
    # Rounded first so that U = 0's exact 2 periods per wavelength are not one more.
    build_up = FREE_BUILD_UP if free else 0
    return math.ceil(round(settling_periods(case), 6)) + build_up + case.run.fit_periods


# -- far field ----------------------------------------------------------------------------


@dataclass(frozen=True)
class WaveFieldFit:
    """Reflection and transmission from the scattered wave field on the free surface.

    Attributes
    ----------
    reflection : complex
        Upstream wave (phase moving to -x) over the incident amplitude, referred to x = 0.
    transmission : complex
        1 + downstream scattered wave (phase moving to +x) over the incident amplitude,
        referred to x = 0: the total downstream wave.
    k_up, k_down : float
        Fitted (discrete) wave numbers (rad/m) of the scattered waves, kappa for
        exp(i (w t -+ kappa x)).
    residual : float
        RMS misfit of the two fits over the rms scattered amplitude, combined (-).
    """

    reflection: complex
    transmission: complex
    k_up: float
    k_down: float
    residual: float


def _outgoing_wave(x: np.ndarray, zeta_hat: np.ndarray, x_body: float):
    """Fit zeta_hat = b exp(-i kappa (x - x_body)) with complex b and real kappa.

    For a given kappa the least-squares b is mean(zeta_hat exp(i kappa xi)), xi = x -
    x_body (the basis has modulus 1), and the misfit mean |zeta_hat|^2 - |b|^2, so
    kappa maximises |b(kappa)|: searched (bounded Brent) within 5 % of the real part of a
    log-linear fit, which also gives the direction. b is the wave over the window,
    referred to the waterline by its phase alone; no decay is extrapolated, which
    asks for a step that does not damp the travelling wave (docs/drift.md, section 4).

    Returns (b, kappa (rad/m), rms misfit over the rms of zeta_hat).
    """
    xi, z = np.asarray(x, float) - x_body, np.asarray(zeta_hat, complex)
    order = np.argsort(np.abs(xi))
    A = np.column_stack([np.ones_like(xi), xi[order]])
    log_z = np.log(np.abs(z[order])) + 1j * np.unwrap(np.angle(z[order]))
    (_, slope), *_ = np.linalg.lstsq(A, log_z, rcond=None)
    kappa0 = -slope.imag  # zeta ~ exp(-i kappa xi): the phase falls by kappa per metre

    def power(k):
        return -abs(np.mean(z * np.exp(1j * k * xi))) ** 2

    lo, hi = sorted((0.95 * kappa0, 1.05 * kappa0))
    kappa = float(minimize_scalar(power, bounds=(lo, hi), method="bounded",
                                  options={"xatol": 1e-10 * abs(kappa0)}).x)
    b = np.mean(z * np.exp(1j * kappa * xi))
    mean_sq = np.mean(np.abs(z) ** 2)
    return b, kappa, float(np.sqrt(max(mean_sq - abs(b) ** 2, 0.0) / mean_sq))


def fit_wave_field(
    x: np.ndarray, scattered_hat: np.ndarray, windows, amplitude: float, half_beam: float,
    k_in: float, k_refl: float,
) -> WaveFieldFit:
    """Fit one outgoing wave to the scattered elevation on each side of the body.

    Each side is fitted as b exp(-i kappa (x -+ c)) with the discrete wave number
    kappa (real, fitted), referred to the waterline x = -+c by that phase and then
    to x = 0 with the exact phase of a wave leaving the waterline.  Reading the wave with its own
    discrete wave number matters: the transmitted wave is the sum of the exact
    incident wave and the scattered one, whose phase drifts by the discrete
    dispersion error over the wavelengths between body and window.

    Parameters
    ----------
    x : np.ndarray
        Abscissae (m) of the free-surface points.
    scattered_hat : np.ndarray, complex
        Complex amplitudes (m), exp(+i w t), of the scattered (non-incident) elevation.
    windows : ((float, float), (float, float))
        x ranges (m) of the upstream and the downstream fit.
    amplitude : float
        Incident amplitude a (m).
    half_beam : float
        c (m), half the waterline width.
    k_in, k_refl : float
        Exact wave numbers (rad/m) of the +x (incident) and -x (reflected) waves.
    """
    out = []
    for (lo, hi), x_body in zip(windows, (-half_beam, half_beam), strict=True):
        sel = (x >= lo) & (x <= hi)
        if np.count_nonzero(sel) < 4:
            raise ValueError(f"too few free-surface points in the fit window [{lo}, {hi}]")
        out.append(_outgoing_wave(x[sel], scattered_hat[sel], x_body))
    (b_up, k_up, m_up), (b_down, k_down, m_down) = out
    # At x = -c the reflected wave R e^{i k_r x} is b_up; at x = c the total downstream
    # wave T e^{-i k x} is e^{-i k c} + b_down.
    reflection = b_up / amplitude * np.exp(1j * k_refl * half_beam)
    transmission = 1.0 + b_down / amplitude * np.exp(1j * k_in * half_beam)
    return WaveFieldFit(
        complex(reflection), complex(transmission), -k_up, k_down, float(np.hypot(m_up, m_down)),
    )


def action_amplitude(W: np.ndarray, omega_e: float, current: float, g: float,
                     side: int) -> np.ndarray:
    """Amplitude of an outgoing wave in the local current W over its amplitude in U.

    Wave action is conserved along a slowly varying current (WKB): |b|^2 (c_g + s W) /
    sigma is the same at every x, sigma = w - s k W the intrinsic frequency, k the
    longer root of the local dispersion relation, s = ``side`` (-1 the upstream wave,
    moving to -x; +1 the downstream one).  Near the body the double-body speed W(x)
    on z = 0 is below U, and the fit windows lie where it is still 1-12 % below it
    at the higher tau (docs/drift.md, section 3).

    Parameters
    ----------
    W : np.ndarray
        Local current (m/s) at the points.
    omega_e, current, g : float
        Encounter frequency (rad/s), U (m/s), gravity (m/s^2).
    side : int
        -1 or +1.
    """
    pick = 0 if side < 0 else 1

    def flux(w):
        k = np.array([outgoing_wavenumbers(omega_e, float(v), g)[pick] for v in np.atleast_1d(w)])
        sigma = omega_e - side * k * w
        return (g / (2.0 * sigma) + side * w) / sigma

    return np.sqrt(flux(current) / flux(np.asarray(W, float)))


def window_action(model: TimeDomainModel, fs_current: np.ndarray, windows) -> list[float]:
    """Window means of :func:`action_amplitude`, upstream and downstream.

    What the waves fitted in ``windows`` (:func:`fit_windows`) are divided by to give
    them as they are in the uniform stream (the fit is a window mean, so is the ratio).
    ``fs_current``: the double-body speed W (m/s) on the free-surface panels
    (:attr:`SecondOrderForce.fs_current`).
    """
    spec, x = model.spec, model.grid.midpoints[model.fs_rows, 0]
    return [float(np.mean(action_amplitude(fs_current[(x >= lo) & (x <= hi)], spec.omega_e,
                                           spec.current, spec.g, side)))
            for (lo, hi), side in zip(windows, (-1, 1), strict=True)]


def fit_windows(model: TimeDomainModel, near: float = 0.75, far: float = 2.5):
    """Fit windows (m) from ``near`` to ``far`` wavelengths off the waterline on each side.

    Raises ValueError if they reach into the damping zones.
    """
    spec = model.spec
    if far > spec.grid.domain_wavelengths - spec.damping_zone:
        raise ValueError(f"fit windows reach {far} wavelengths, into the damping zones "
                         f"({spec.damping_zone} of {spec.grid.domain_wavelengths})")
    k_up, k_down = outgoing_wavenumbers(spec.omega_e, spec.current, spec.g)
    c = spec.hull.half_beam
    lu, ld = 2 * np.pi / k_up, 2 * np.pi / k_down
    return ((-c - far * lu, -c - near * lu), (c + near * ld, c + far * ld))


def wave_momentum_flux(b2: float, kappa: float, omega_e: float, current: float,
                       rho: float, g: float) -> float:
    """Mean momentum flux (N/m) of one wave of squared amplitude ``b2`` (m^2) in the stream.

    |b|^2 (rho g / 4 + sign(kappa) rho U sigma / 2), kappa (rad/m) the wave number of
    exp(i (w t - kappa x)), sigma = |w - kappa U| the intrinsic frequency, the mean
    mass flux eliminated (module docstring; docs/drift.md, section 3).
    """
    sigma = abs(omega_e - kappa * current)
    return b2 * (0.25 * rho * g + 0.5 * np.sign(kappa) * rho * current * sigma)


def far_field_drift(
    fit: WaveFieldFit, k_in: float, k_refl: float, omega_e: float, current: float,
    rho: float, g: float,
) -> float:
    """Mean horizontal force per a^2 (N/m per m^2) from the momentum flux of the fitted waves.

    F = M(upstream) - M(downstream) (:func:`wave_momentum_flux`), upstream the incident
    (|b| = 1) and the reflected wave, downstream the transmitted one.
    """

    def flux(b2, kappa):
        return wave_momentum_flux(b2, kappa, omega_e, current, rho, g)

    up = flux(1.0, k_in) + flux(abs(fit.reflection) ** 2, -k_refl)
    down = flux(abs(fit.transmission) ** 2, k_in)
    return float(up - down)


def far_field(model: TimeDomainModel, zeta_hat: np.ndarray, k_in: float, windows,
              action) -> tuple[WaveFieldFit, float]:
    """Fit the outgoing waves and return (the fit, the far-field Fx / a^2 (N/m per m^2)).

    ``zeta_hat``: complex amplitudes (m per m of incident amplitude), exp(+i w t), of the
    model potential's elevation on ``model.fs_rows``; ``k_in`` (rad/m) the incident wave
    number; ``windows`` of :func:`fit_windows`, ``action`` of :func:`window_action`, by
    which the fitted waves are carried to the uniform stream.
    """
    spec = model.spec
    x = model.grid.midpoints[model.fs_rows, 0]
    k_up, _ = outgoing_wavenumbers(spec.omega_e, spec.current, spec.g)
    fit = fit_wave_field(x, zeta_hat, windows, 1.0, spec.hull.half_beam, k_in, k_up)
    fit = replace(fit, reflection=fit.reflection / action[0],
                  transmission=fit.transmission / action[1])
    return fit, far_field_drift(fit, k_in, k_up, spec.omega_e, spec.current, spec.rho, spec.g)


@dataclass(frozen=True)
class DriftResult:
    """Mean second-order results of one run, per a^2 where forces are concerned.

    Attributes
    ----------
    mean_force : np.ndarray of shape (2,)
        Near-field mean force [Fx, Fz] / a^2 (N/m per m^2).
    components : dict[str, np.ndarray]
        Its terms, same units.
    far_field : float
        Far-field (momentum-flux) Fx / a^2 (N/m per m^2).
    fit : WaveFieldFit
        Reflection and transmission.
    rao : np.ndarray of shape (2,), complex
        Frequency-domain motion per unit amplitude, eq. (12) (m/m); zero when restrained.
    motion : np.ndarray of shape (2,), complex
        Harmonic fit of the time-domain (Crank-Nicolson) motion on the fit window (m/m).
    """

    mean_force: np.ndarray
    components: dict
    far_field: float
    fit: WaveFieldFit
    rao: np.ndarray
    motion: np.ndarray


def drift_run(case, free: bool = False, model: TimeDomainModel | None = None,
              coefficients=None, mass: float | None = None) -> DriftResult:
    """Run one case (restrained or free body) and return its mean second-order results.

    Parameters
    ----------
    case : cylinder_hydro.coefficients.Case
        The case; the results are those of its last ``run.fit_periods``.
    free : bool
        Free body (motions from eq. (12)) or restrained.
    model : TimeDomainModel, optional
        Reused when given.
    coefficients : Coefficients, optional
        Fitted A, B and F_exc of the case; computed when needed and not given.
    mass : float, optional
        Body mass (kg/m), default the displaced water.
    """
    run = case.run
    n_steps = run.periods * run.steps_per_period
    record = _RunRecord.of(case, free, model, coefficients, mass,
                           n_steps - run.fit_periods * run.steps_per_period)
    return record.result(n_steps)


def drift_history(case, free: bool = False, model: TimeDomainModel | None = None,
                  coefficients=None, mass: float | None = None):
    """Results of every fit window of one run: how they settle, and whether they stay.

    Same parameters as :func:`drift_run`.  Returns (period, result) for the windows of
    ``run.fit_periods`` ending at each whole period from the end of the ramp plus one
    window to ``run.periods``; the result is None where the window is not periodic
    (not settled yet, or diverging).  The last is :func:`drift_run`'s result.
    """
    run = case.run
    spp = run.steps_per_period
    record = _RunRecord.of(case, free, model, coefficients, mass,
                           int(round(run.ramp_periods * spp)))
    out = []
    for period in range(math.ceil(run.ramp_periods) + run.fit_periods, run.periods + 1):
        try:
            out.append((period, record.result(period * spp)))
        except UnsettledRunError:
            out.append((period, None))
    return out


@dataclass(frozen=True)
class _RunRecord:
    """The second-order force terms and the elevation of one run, every step from one on."""

    case: Case
    model: TimeDomainModel
    force: SecondOrderForce
    wave: IncidentWave
    rao: np.ndarray
    motion_run: object  # motions.MotionRun
    names: list
    steps: np.ndarray  # stepper index of each recorded step
    times: np.ndarray
    comps: np.ndarray  # (n, n_terms, 2), terms in the order of names
    zetas: np.ndarray  # (n, n_fs), the model potential's elevation
    windows: tuple  # fit_windows of the model
    action: list  # window mean of action_amplitude, upstream and downstream

    @classmethod
    def of(cls, case, free, model, coefficients, mass, first_step: int) -> _RunRecord:
        """Run the case (unit amplitude), recording the steps after ``first_step``."""
        model = model or TimeDomainModel(case.model_spec())
        eom = None
        rao = np.zeros(2, complex)
        if free:
            coefficients = coefficients or solve_case(case, model)
            eom = EquationsOfMotion.from_coefficients(coefficients, model, mass)
            rao = eom.rao()
        wave = case.incident_wave(1.0)
        force = SecondOrderForce(model)
        names = sorted(force.components(wave, 0.0, np.zeros(2), np.zeros(2)))
        steps, comps, zetas, times = [], [], [], []

        def record(t, X, X_dot):
            if model.stepper.index > first_step:
                c = force.components(wave, t, X, X_dot)
                comps.append(np.array([c[k] for k in names]))
                zetas.append(force.free_surface_elevation())
                steps.append(model.stepper.index)
                times.append(t)

        with np.errstate(all="ignore"):  # a diverging run is reported by settled_fit
            motion_run = coupled_run(model, case, wave, eom, free=free, callback=record)
        windows = fit_windows(model)
        action = window_action(model, force.fs_current, windows)
        return cls(case, model, force, wave, rao, motion_run, names, np.array(steps),
                   np.array(times), np.array(comps), np.array(zetas), windows, action)

    def result(self, end: int) -> DriftResult:
        """Results of the fit window ending at step ``end`` (``run.fit_periods`` long)."""
        case, model, wave = self.case, self.model, self.wave
        n_fit = case.run.fit_periods * case.run.steps_per_period
        sel = (self.steps > end - n_fit) & (self.steps <= end)
        comps, zetas, times = self.comps[sel], self.zetas[sel], self.times[sel]
        win = slice(end - n_fit, end)
        _, motion = harmonic_fit(self.motion_run.t[win], self.motion_run.X[win], case.omega_e)
        mean_comps = np.mean(comps, axis=0)
        components = {k: mean_comps[i] for i, k in enumerate(self.names)}
        # Periodic next to the body once settled; far out the front of the waves may still
        # be passing at low frequency, so only the two waterline panels are checked.
        n_up = len(model.grid.index("fs_up"))
        settled_fit(times, zetas[:, n_up - 1 : n_up + 1], case.omega_e,
                    "drift run (elevation at the waterline)")
        # The force is quadratic in fields periodic at w_e: a mean and a 2 w_e harmonic (and
        # a w_e one from a constant sway offset of the free body), once settled everywhere
        # it looks (the mean potential's term sees the whole free surface).
        settled_fit(times, np.sum(comps, axis=1), case.omega_e,
                    "drift run (second-order force)", harmonics=2)
        _, zeta_hat = harmonic_fit(times, zetas, case.omega_e)
        fit, far = far_field(model, zeta_hat, float(wave.k[0]), self.windows, self.action)
        return DriftResult(mean_comps.sum(axis=0), components, far, fit, self.rao, motion)


def drift_record(case: Case, free: bool) -> dict:
    """One JSON record of the ``drift`` command: forces per a^2 (N/m per m^2), RAO in m/m.

    Raises ValueError for a run length that cannot settle
    (:func:`~cylinder_hydro.coefficients.check_run_length`).
    """
    check_run_length(case)
    return result_record(case, free, drift_run(case, free=free))


def result_record(case: Case, free: bool, res: DriftResult) -> dict:
    """Return the JSON record of the result ``res`` of ``case`` (either path)."""
    r, g = case.hull.radius, case.g
    return {
        "fn": case.current / np.sqrt(g * r),
        "omega0": case.omega0 * np.sqrt(r / g),
        "omega_e": case.omega_e,
        "body": "free" if free else "fixed",
        "mean_force": [float(v) for v in res.mean_force],
        "mean_force_far_field": float(res.far_field),
        "reflection": float(abs(res.fit.reflection)),
        "transmission": float(abs(res.fit.transmission)),
        "rao": {
            name: [float(v.real), float(v.imag)]
            for name, v in zip(("sway", "heave"), res.rao, strict=True)
        },
        "warnings": validity_warnings(case),
    }


def drift_item(item: tuple[Case, bool]) -> dict:
    """:func:`drift_record` of a (case, free) pair, for process pools."""
    return drift_record(*item)
