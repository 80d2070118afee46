"""Added mass, damping and exciting forces from time-domain runs.

Radiation: the body is forced in sway or heave, X_j = X0 r(t) sin(w t) with a
smooth ramp r, and the hydrodynamic force (the first two terms of the
pressure) is fitted on the last periods as F_i = -A_ij X_j'' - B_ij X_j'.
Diffraction: the restrained body in the incident wave; the exciting force is
the complex amplitude (exp(+i w t)) of the force per metre of wave amplitude,
its phase relative to the incident elevation at x = 0.
Runs have damping zones by default (:data:`DAMPING_ZONE`), and a run length that
cannot settle is refused (:func:`check_run_length`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .geometry import GridSpec, Hull
from .model import ModelSpec, TimeDomainModel
from .physics import WATER, Physics
from .waves import (
    IncidentWave,
    encounter_frequency,
    outgoing_group_velocities,
    outgoing_wavenumbers,
)

MODES = ("sway", "heave")  # modes 1 (x) and 3 (z)

#: Damping zones (wavelengths a side, of the 3 of the default domain) of the offline runs,
#: as the node's and the harmonic solve's: what the absorbing conditions reflect is
#: absorbed, so the results no longer depend on the run length once it has settled
#: (docs/validation.md).  0 is the paper's method, fitted before the reflections return.
DAMPING_ZONE = 2.5

#: w0 sqrt(R/g) where the results are validated against the multipole reference at
#: U = 0 (nu R = w0^2 R / g = 0.04-2.56, docs/validation.md); outside it a record
#: carries a warning.
VALIDATED_OMEGA = (0.2, 1.6)

#: The panels of the offline runs, both paths of ``coefficients``: the default counts,
#: with waterline panels at most 3 hull panels long (sized by the hull as well as by the
#: wave: the wave alone makes them 50 hull panels long at nu R = 0.04), a free-surface
#: grading of 5 % per panel and a domain at least 15 R deep.  Worst of A11, A33, B11,
#: B33, F1, F3 against the multipole reference at U = 0 over w0 sqrt(R/g) = 0.2-1.6:
#: 1.26 % on the harmonic path (B33 at 1.6) on 272-364 panels, where the plain GridSpec,
#: the node's, has 11.4 % (A11 at 0.2) on 246-308 (docs/validation.md).
OFFLINE_GRID = GridSpec(waterline_ratio=3.0, growth=1.05, min_depth=15.0)


@dataclass(frozen=True)
class RunSettings:
    """Length of a harmonic run, in periods of encounter.

    Attributes
    ----------
    steps_per_period : int
        Time steps per encounter period.
    periods : int
        Periods simulated.
    ramp_periods : float
        Periods over which the forcing is ramped up smoothly from rest.
    fit_periods : int
        Last periods on which the harmonic fit is made.
    """

    steps_per_period: int = 50
    periods: int = 10
    ramp_periods: float = 2.0
    fit_periods: int = 3

    def __post_init__(self):
        if self.steps_per_period < 8:
            raise ValueError(f"steps_per_period must be at least 8, not {self.steps_per_period}")
        if not (0 < self.fit_periods <= self.periods - self.ramp_periods):
            raise ValueError("fit_periods must be positive and fit after the ramp")


#: Run settings of the offline time-domain runs (``coefficients --path time``): 100 steps
#: per period.  At 50 the scheme's phase error shows in the sway damping of long waves,
#: where the sway force is nearly all inertia: B11 8.3 % off at w0 sqrt(R/g) = 0.2,
#: 3.0 % at 0.4, against 1.4 % and 0.6 % at 100 (docs/validation.md).
OFFLINE_RUN = RunSettings(steps_per_period=100)


def ramp(t: np.ndarray | float, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """Smooth start r(t) = (1 - cos(pi t / duration)) / 2 up to ``duration`` (s), and dr/dt."""
    t = np.asarray(t, float)
    inside = t < duration
    r = np.where(inside, 0.5 * (1.0 - np.cos(np.pi * t / duration)), 1.0)
    dr = np.where(inside, 0.5 * np.pi / duration * np.sin(np.pi * t / duration), 0.0)
    return r, dr


#: Largest rms residual of a harmonic fit, over the largest amplitude, that counts as
#: periodic.  Settled runs stay below 0.04 (tau = 0.24 is the worst seen); a run that
#: diverges is far above 1.
SETTLED_RESIDUAL = 0.2


class UnsettledRunError(RuntimeError):
    """A run whose record is not periodic in its fit window: it diverged or never settled."""


def settled_fit(t: np.ndarray, y: np.ndarray, omega: float, what: str, harmonics: int = 1):
    """:func:`harmonic_fit`, raising UnsettledRunError unless the record is periodic.

    The record is fitted by its mean and the first ``harmonics`` harmonics of omega;
    the residual is taken over the largest of their amplitudes.  Returns the mean and
    the first harmonic, as :func:`harmonic_fit`.
    """
    basis = _harmonic_basis(t, omega, harmonics)
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    scale = np.abs(coef[1:]).max()
    with np.errstate(all="ignore"):
        residual = np.sqrt(np.mean((y - basis @ coef) ** 2)) / scale
    if not (np.isfinite(residual) and residual <= SETTLED_RESIDUAL):
        raise UnsettledRunError(
            f"{what}: the record is not periodic in the fit window (rms residual "
            f"{residual:.3g} of the amplitude, limit {SETTLED_RESIDUAL}): the run diverged "
            "or has not settled"
        )
    return coef[0], coef[1] - 1j * coef[2]


def _harmonic_basis(t: np.ndarray, omega: float, harmonics: int) -> np.ndarray:
    """Columns 1, cos(k omega t), sin(k omega t) for k = 1 .. harmonics."""
    cols = [np.ones_like(t)]
    for k in range(1, harmonics + 1):
        cols += [np.cos(k * omega * t), np.sin(k * omega * t)]
    return np.column_stack(cols)


def harmonic_fit(t: np.ndarray, y: np.ndarray, omega: float) -> tuple[np.ndarray, np.ndarray]:
    """Fit y ~ mean + Re[Y exp(i omega t)] by least squares; return (mean, Y).

    y has shape (n,) or (n, m); the result has shape () or (m,).
    """
    coef, *_ = np.linalg.lstsq(_harmonic_basis(t, omega, 1), y, rcond=None)
    return coef[0], coef[1] - 1j * coef[2]


@dataclass(frozen=True)
class Case:
    """One hydrodynamic case in SI units.

    Attributes
    ----------
    omega0 : float
        Intrinsic wave frequency (rad/s), as seen moving with the current.
    current : float
        U (m/s) along the waves.
    hull : Hull
        Radius and draft.
    fs_condition : str
        "nk", "linear" or "second-order".
    rho, g : float
        Density (kg/m^3), gravity (m/s^2); with ``hull``, `physics`.
    grid : GridSpec
        Resolution.
    run : RunSettings
        Run length and fit window.
    scheme : str
        Time differences, "backward1" or "backward2".
    upstream_absorbing : str
        "energy" or "paper", see :func:`cylinder_hydro.waves.absorbing_speeds`.
    damping_zone : float
        Damping zones at both ends, in wavelengths (:data:`DAMPING_ZONE`; 0 = none, the
        paper's method); see :class:`cylinder_hydro.model.ModelSpec`.
    zone_frequency : float
        Frequency the zones are sized for over the case's (1: its own), see
        :class:`cylinder_hydro.model.ModelSpec`.
    """

    omega0: float
    current: float = 0.0
    hull: Hull = WATER.hull
    fs_condition: str = "second-order"
    rho: float = WATER.rho
    g: float = WATER.g
    grid: GridSpec = field(default_factory=GridSpec)
    run: RunSettings = field(default_factory=RunSettings)
    scheme: str = "backward2"
    upstream_absorbing: str = "energy"
    damping_zone: float = DAMPING_ZONE
    zone_frequency: float = 1.0

    @classmethod
    def nondimensional(cls, omega: float, fn: float, radius=WATER.hull.radius, g=WATER.g,
                       **kw) -> Case:
        """Case from w0 sqrt(R/g) and Fn = U / sqrt(g R)."""
        return cls(
            omega0=omega * np.sqrt(g / radius),
            current=fn * np.sqrt(g * radius),
            hull=kw.pop("hull", Hull(radius, radius)),
            g=g,
            **kw,
        )

    @property
    def physics(self) -> Physics:
        """Density, gravity and hull."""
        return Physics(self.rho, self.g, self.hull)

    @property
    def omega_e(self) -> float:
        """Encounter frequency (rad/s)."""
        return encounter_frequency(self.omega0, self.current, self.g, self.fs_condition)

    @property
    def dt(self) -> float:
        """Time step (s)."""
        return 2 * np.pi / self.omega_e / self.run.steps_per_period

    def model_spec(self) -> ModelSpec:
        """Return the spec of the discrete model for this case."""
        return ModelSpec(
            **self.physics.fields(),
            current=self.current,
            omega_e=self.omega_e,
            dt=self.dt,
            fs_condition=self.fs_condition,
            scheme=self.scheme,
            upstream_absorbing=self.upstream_absorbing,
            grid=self.grid,
            damping_zone=self.damping_zone,
            zone_frequency=self.zone_frequency,
        )

    def incident_wave(self, amplitude: float = 1.0) -> IncidentWave:
        """Return the regular incident wave of this case, amplitude in m."""
        return IncidentWave.regular(
            amplitude, self.omega0, self.current, self.g, self.fs_condition
        )


def _wave_speeds(case: Case):
    """((wavelength (m), |group velocity| (m/s)) left, right) of the outgoing waves."""
    w, U, g = case.omega_e, case.current, case.g
    return [(2 * np.pi / k, abs(cg)) for k, cg in zip(
        outgoing_wavenumbers(w, U, g), outgoing_group_velocities(w, U, g), strict=True)]


def settling_periods(case: Case) -> float:
    """Periods of encounter until the undamped free surface has settled.

    The ramp, then the time the slower outgoing wave takes at its group velocity to
    cross the undamped part of its side (``grid.domain_wavelengths - damping_zone``
    wavelengths) into the damping zone: 3 periods with the default zones at U = 0, 4.5
    at tau = 0.234 (Fn = 0.14, w0 sqrt(R/g) = 1.4), unbounded as tau -> 1/4, where the
    upstream wave's group velocity vanishes.
    """
    undamped = case.grid.domain_wavelengths - case.damping_zone
    crossing = max(undamped * length / cg for length, cg in _wave_speeds(case))
    return case.run.ramp_periods + crossing * case.omega_e / (2 * np.pi)


def return_periods(case: Case) -> float:
    """Periods of encounter until the waves the ramp sends out first return to the hull.

    For a run without damping zones: out to the truncation of one side at the group
    velocity of that side's outgoing wave and back at the other side's, 12 periods at
    U = 0 with the default domain of 3 wavelengths a side.
    """
    (l_left, c_left), (l_right, c_right) = _wave_speeds(case)
    d = case.grid.domain_wavelengths
    back = min(d * l_left * (1 / c_left + 1 / c_right), d * l_right * (1 / c_right + 1 / c_left))
    return back * case.omega_e / (2 * np.pi)


def check_run_length(case: Case) -> None:
    """Raise ValueError unless the fit window of ``case`` sees a settled, unreflected run.

    With damping zones the window must start once the undamped free surface has settled
    (:func:`settling_periods`); without, it must end before the waves reflected at the
    truncations return (:func:`return_periods`), the paper's method.
    """
    run = case.run
    if case.damping_zone > 0:
        need = settling_periods(case) + run.fit_periods
        if run.periods < need - 1e-6:
            raise ValueError(
                f"{run.periods} periods cannot settle: the ramp and the crossing of the "
                f"undamped free surface by the slower outgoing wave take "
                f"{need - run.fit_periods:.1f} periods before the {run.fit_periods}-period "
                f"fit window; run at least {int(np.ceil(need - 1e-6))} periods")
    else:
        back = return_periods(case)
        if run.periods > back + 1e-6:
            raise ValueError(
                f"{run.periods} periods without damping zones: the waves reflected at the "
                f"truncations return to the hull after {back:.1f} periods, inside the fit "
                f"window; run at most {int(np.floor(back + 1e-6))} periods or use damping "
                "zones")


def validity_warnings(case: Case) -> list[str]:
    """Return a warning for each setting of ``case`` outside the validated range, or []."""
    r, g = case.hull.radius, case.g
    w = case.omega0 * np.sqrt(r / g)
    low, high = VALIDATED_OMEGA
    if low <= round(w, 9) <= high:
        return []
    return [f"w0 sqrt(R/g) = {w:.3g} lies outside the validated range {low}-{high} "
            "(docs/validation.md): the results are not checked against the reference there"]


@dataclass(frozen=True)
class Coefficients:
    """Result of one case, SI per metre of cylinder.

    Attributes
    ----------
    case : Case
        The inputs.
    added_mass, damping : np.ndarray of shape (2, 2)
        A_ij (kg/m), B_ij (kg/(m s)); index 0 is sway (x), 1 is heave (z).
    exciting : np.ndarray of shape (2,), complex
        Exciting force per unit wave amplitude (N/m per m), exp(+i w t).
    """

    case: Case
    added_mass: np.ndarray
    damping: np.ndarray
    exciting: np.ndarray

    def record(self) -> dict:
        """Plain dict in the layout of the command line's JSON records."""
        c = self.case
        return {
            "fn": c.current / np.sqrt(c.g * c.hull.radius),
            "omega0": c.omega0 * np.sqrt(c.hull.radius / c.g),
            "omega_e": c.omega_e,
            "A": self.added_mass.tolist(),
            "B": self.damping.tolist(),
            "exciting_force": {
                m: [float(v.real), float(v.imag)]
                for m, v in zip(MODES, self.exciting, strict=True)
            },
            "warnings": validity_warnings(c),
        }


def _fit_window(case: Case, n_steps: int) -> np.ndarray:
    n_fit = case.run.fit_periods * case.run.steps_per_period
    return np.arange(n_steps - n_fit, n_steps)


def radiation_run(model: TimeDomainModel, case: Case, mode: int, amplitude: float = 1.0):
    """Force the body in ``mode`` (0 sway, 1 heave); return (t, X, F) over the run.

    t: (n,) s; X: (n,) m; F: (n, 2) N/m, the hydrodynamic force on the body.
    """
    st, run = model.stepper, case.run
    st.reset()
    w, n_steps = case.omega_e, run.periods * run.steps_per_period
    t = case.dt * np.arange(1, n_steps + 1)
    r, dr = ramp(t, run.ramp_periods * 2 * np.pi / w)
    X = amplitude * r * np.sin(w * t)
    X_dot = amplitude * (dr * np.sin(w * t) + r * w * np.cos(w * t))
    F = np.empty((n_steps, 2))
    forcing = np.zeros(model.grid.size)
    unit = np.eye(2)[mode]
    for i in range(n_steps):
        forcing[:] = 0.0
        model.body_forcing(unit * X[i], unit * X_dot[i], forcing)
        F[i] = model.pressure.integrate(model.step(forcing))
    return t, X, F


def diffraction_run(model: TimeDomainModel, case: Case, wave: IncidentWave):
    """Restrained body in ``wave``; return (t, F) with F (n, 2) the exciting force (N/m)."""
    st, run = model.stepper, case.run
    st.reset()
    n_steps = run.periods * run.steps_per_period
    t = case.dt * np.arange(1, n_steps + 1)
    r, _ = ramp(t, run.ramp_periods * 2 * np.pi / case.omega_e)
    F = np.empty((n_steps, 2))
    forcing = np.zeros(model.grid.size)
    for i in range(n_steps):
        forcing[:] = 0.0
        model.incident_forcing(wave, t[i], r[i], forcing)
        p = model.step(forcing) + model.incident_pressure(wave, t[i])
        F[i] = model.pressure.integrate(p)
    return t, F


def solve_case(case: Case, model: TimeDomainModel | None = None) -> Coefficients:
    """Run both radiation problems and the diffraction problem; fit A, B and F_exc.

    Raises ValueError for a run length that cannot settle (:func:`check_run_length`).
    """
    check_run_length(case)
    model = model or TimeDomainModel(case.model_spec())
    w = case.omega_e
    A, B = np.zeros((2, 2)), np.zeros((2, 2))
    for j in range(2):
        with np.errstate(all="ignore"):  # a diverging run is reported by settled_fit
            t, _, F = radiation_run(model, case, j)
        win = _fit_window(case, len(t))
        _, Fh = settled_fit(t[win], F[win], w, f"forced {MODES[j]}")
        # X = Im[exp(i w t)] = Re[-i exp(i w t)]: F_hat = (w^2 A - i w B) (-i).
        response = Fh / (-1j)
        A[:, j] = response.real / w**2
        B[:, j] = -response.imag / w
    return Coefficients(case, A, B, exciting_force(case, model))


def exciting_force(case: Case, model: TimeDomainModel | None = None) -> np.ndarray:
    """Return the exciting force [sway, heave] (N/m per m of wave amplitude), complex.

    The diffraction run alone, fitted as in `solve_case`: F(t) = Re[F exp(i w t)] for the
    incident elevation cos(w t) at x = 0, w the encounter frequency.
    """
    check_run_length(case)
    model = model or TimeDomainModel(case.model_spec())
    wave = case.incident_wave(1.0)
    with np.errstate(all="ignore"):
        t, F = diffraction_run(model, case, wave)
    win = _fit_window(case, len(t))
    _, Fexc = settled_fit(t[win], F[win], case.omega_e, "diffraction")
    return Fexc
