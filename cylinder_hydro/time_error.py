"""The time step's share of a time-domain model's error at a frequency, without stepping it.

The stepper's recursion (:mod:`cylinder_hydro.stepper`)

    phi(i+1) = G r,   phi_n(i+1) = P_0 phi(i+1) + r,
    r = s f(i+1) + sum_{m>=1} (P_m phi(i+1-m) + Q_m phi_n(i+1-m)),   G = D1^-1 E,

is linear with constant coefficients. A forcing f(i) = Re(f z^i), z = exp(-i w dt), so
has the periodic response phi(i) = Re(phi z^i), the one a ramped run settles to, with

    (I - P~(z) G - Q(z) (P_0 G + I)) r = s f,
    P~(z) = sum_{m>=1} P_m z^-m,   Q(z) = sum_{m>=1} Q_m z^-m,

and the pressure of the state levels (phi(i+1-m), phi_n(i+1-m)) = z^-m (phi, phi_n): one
complex N x N solve gives what the stepped model settles to, its time discretisation
included. The harmonic problem on the same panels
(:class:`~cylinder_hydro.frequency_domain.FrequencyDomainModel`) is the same with d/dt
exactly -i w, so the ratio of the two exciting forces is the time step's share alone
(the panels' share is the same in both). It falls as dt^2 (BDF2): docs/validation.md
tabulates it against the steps per period.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import scipy.linalg as la

from .coefficients import Case
from .frequency_domain import FrequencyDomainModel
from .model import TimeDomainModel
from .waves import intrinsic_frequency, wavenumber

#: The time step's share of a model's exciting force (relative, sway or heave) beyond
#: which the estimator warns while the model is in use.
TIME_STEP_TOLERANCE = 0.01


class TimeStepError(NamedTuple):
    """The time step's share of a model's exciting force at its tuning frequency.

    Attributes
    ----------
    steps_per_period : float
        2 pi / (w dt) at the tuning frequency w (-).
    ratio : np.ndarray of shape (2,)
        Complex exciting force [sway, heave] of the stepped model over that of the
        harmonic problem on the same panels (-); 1 with no time-step error.
    """

    steps_per_period: float
    ratio: np.ndarray

    @property
    def relative(self) -> np.ndarray:
        """|ratio - 1| (-), sway and heave: the relative error of the complex force."""
        return np.abs(self.ratio - 1.0)


def _intrinsic_frequency(spec) -> float:
    """Intrinsic frequency w0 (rad/s) of the wave a model (its ModelSpec) is tuned to."""
    return float(intrinsic_frequency(np.array([spec.omega_e]), spec.current, spec.g,
                                     spec.fs_condition)[0])


def discrete_exciting_force(model: TimeDomainModel) -> np.ndarray:
    """Complex exciting force [Fx, Fz] (N/m per m of wave) the stepped model settles to.

    For the regular wave of unit amplitude at the model's tuning frequency, as
    F(t) = Re(F exp(-i w t)) (the phasor convention of
    :class:`~cylinder_hydro.waves.PointPhasors`), from the steady periodic solution of the
    stepper's recursion (module docstring); restrained body.
    """
    spec, st = model.spec, model.stepper
    w, g, w0 = spec.omega_e, spec.g, _intrinsic_frequency(spec)
    k = wavenumber(w0, spec.current, g, spec.fs_condition)
    n = model.grid.size
    vectors = model.incident_vectors(np.array([k]), np.array([w]))[:, 0] * (g / w0)
    forcing, incident_pressure = vectors[:n], vectors[n:]
    ops = st.ops
    z = np.exp(-1j * w * spec.dt)
    G = st.folded if st.folded is not None else la.lu_solve(st.lu, st.E)
    history = sum(P * z**-m for m, P in enumerate(ops.P) if m > 0)
    normal_history = sum(Q * z**-m for m, Q in enumerate(ops.Q) if m > 0)
    system = np.eye(n) - history @ G - normal_history @ (ops.P[0] @ G + np.eye(n))
    r = la.solve(system, ops.scale * forcing)
    phi = G @ r
    phin = ops.P[0] @ phi + r
    state = np.concatenate([level * z**-m for m in range(ops.levels) for level in (phi, phin)])
    return model.pressure.integrate(model.pressure_operator @ state + incident_pressure)


def harmonic_exciting_force(model: TimeDomainModel) -> np.ndarray:
    """Complex exciting force [Fx, Fz] (N/m per m) of the harmonic problem on the same panels.

    As :func:`discrete_exciting_force` (convention exp(-i w t)), from
    :class:`~cylinder_hydro.frequency_domain.FrequencyDomainModel` of the model's spec.
    """
    spec = model.spec
    case = Case(omega0=_intrinsic_frequency(spec), current=spec.current, hull=spec.hull,
                fs_condition=spec.fs_condition, rho=spec.rho, g=spec.g, grid=spec.grid,
                scheme=spec.scheme, upstream_absorbing=spec.upstream_absorbing,
                damping_zone=spec.damping_zone, zone_frequency=spec.zone_frequency)
    harmonic = FrequencyDomainModel(case)
    phi, phin = harmonic.solve(harmonic.diffraction_data())
    # The harmonic path's exp(+i w t) amplitudes, conjugated to exp(-i w t).
    return np.conj(harmonic.hull_force(phi, phin) + harmonic.incident_force())


def time_step_error(model: TimeDomainModel) -> TimeStepError:
    """Return the time step's share of ``model``'s exciting force at its tuning frequency.

    The model needs damping zones (``spec.damping_zone`` > 0), which the harmonic problem
    always has: without them its settled response holds the truncations' reflections.
    """
    spec = model.spec
    if not spec.damping_zone > 0:
        raise ValueError("time_step_error compares with the harmonic problem, which has "
                         "damping zones: the model needs damping_zone > 0")
    ratio = discrete_exciting_force(model) / harmonic_exciting_force(model)
    return TimeStepError(2 * math.pi / (spec.omega_e * spec.dt), ratio)


def time_step_note(error: TimeStepError | None, dt: float,
                   substeps: int = 1) -> tuple[str, ...]:
    """Return the warning for a model whose time step costs over the tolerance.

    ``dt`` (s) is the sample interval, ``substeps`` the model's BEM steps per sample
    (its BEM step dt / substeps, the one ``error`` is for). An empty tuple for an error
    within :data:`TIME_STEP_TOLERANCE` or an unknown one.
    """
    if error is None or not np.max(error.relative) > TIME_STEP_TOLERANCE:
        return ()
    sway, heave = 100 * error.relative
    steps = f"{substeps} BEM steps per sample" if substeps > 1 else "one BEM step per sample"
    return (f"time_step = {dt} s with {steps} is {error.steps_per_period:.0f} steps per "
            f"period of the model's tuning frequency: the time step alone puts its "
            f"exciting force {sway:.1f} % (sway) and {heave:.1f} % (heave) off, a free "
            "body's motion more; raise min_steps_per_period or sample faster "
            "(docs/validation.md)",)
