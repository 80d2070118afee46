"""Mean second-order (drift) forces from the harmonic solve: the second path in current.

The first-order problem is solved as complex amplitudes of exp(+i w t) at the encounter
frequency (:class:`~cylinder_hydro.frequency_domain.FrequencyDomainModel`: the same
panels, free-surface conditions, absorbing conditions and damping zones as the
time-domain model, no time stepping): diffraction, and for the free body the radiation
of sway and heave, with the motion of eq. (12) from the same solve's A, B and F_exc.
The mean of a product of two first-order quantities is then 1/2 Re(a conj(b)) exactly.

Shared with the time-domain path (:mod:`cylinder_hydro.drift`):

- the near-field force formula, :class:`~cylinder_hydro.second_order.SecondOrderForce`
  (eq. (13), the mean second-order potential and the set-up strip, their field
  operators on the panels), evaluated on the complex amplitudes with phi_t = i w phi
  (:meth:`~cylinder_hydro.second_order.SecondOrderForce.amplitude_fields`);
- the far field's wave fit, wave-action transfer to the uniform stream and momentum
  flux (:func:`~cylinder_hydro.drift.far_field`), read from the elevation amplitude;
- the panels, influence matrices and steady flow.

Independent of it: the time stepper (the time-domain model is built for its panels and
operators, and never stepped), the backward differences in time, the start from rest
and ramp, the settling, the harmonic fits of the recorded fields, the Crank-Nicolson
motion and the coefficients it uses (here from the harmonic solve, not from
time-domain runs).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .coefficients import DAMPING_ZONE, Case
from .drift import DriftResult, far_field, fit_windows, result_record, window_action
from .frequency_domain import FrequencyDomainModel, incident_amplitudes
from .model import TimeDomainModel
from .motions import EquationsOfMotion
from .second_order import SecondOrderForce
from .waves import wavenumber


def harmonic_drift(case: Case, free: bool = False, mass: float | None = None) -> DriftResult:
    """Mean second-order results of ``case`` from the harmonic solve, per a^2.

    Parameters
    ----------
    case : Case
        The case (:func:`~cylinder_hydro.drift.drift_case` for the drift settings); its
        run settings play no part.  Without damping zones it is solved with
        :data:`~cylinder_hydro.coefficients.DAMPING_ZONE` (the harmonic solution is the
        settled state, :func:`~cylinder_hydro.frequency_domain.solve_frequency_domain`).
    free : bool
        Free body in sway and heave (eq. (12)) or restrained.
    mass : float, optional
        Body mass (kg/m), default the displaced water.

    Returns
    -------
    DriftResult
        As :func:`~cylinder_hydro.drift.drift_run`'s: forces per a^2 (N/m per m^2), the
        terms' means, the far field, the fit; ``rao`` and ``motion`` are both the motion
        of eq. (12) (m/m, exp(+i w t), zero when restrained).
    """
    if case.damping_zone == 0:
        case = replace(case, damping_zone=DAMPING_ZONE)
    harmonic = FrequencyDomainModel(case)
    model = TimeDomainModel(case.model_spec())
    if not np.array_equal(harmonic.grid.midpoints, model.grid.midpoints):
        raise RuntimeError("the harmonic and the time-domain model have different panels")
    force = SecondOrderForce(model)
    q = np.column_stack([harmonic.radiation_data(), harmonic.diffraction_data()])
    phi, phin = harmonic.solve(q)
    X = np.zeros(2, complex)
    if free:
        coefficients = harmonic.coefficients(phi, phin)
        X = EquationsOfMotion.from_coefficients(coefficients, model, mass).rao()
    # The model's potential: scattered, plus the radiation of the motion X.
    phi_m, phin_m = phi[:, 2] + phi[:, :2] @ X, phin[:, 2] + phin[:, :2] @ X
    iw = 1j * case.omega_e
    state = np.concatenate([phi_m, phin_m, iw * phi_m, iw * phin_m])
    incident = incident_amplitudes(case, *force.incident_points)
    fields = force.amplitude_fields(state, incident)
    components = force.mean_components(fields, X)
    zeta_hat = force.elevation(phi_m, iw * phi_m[model.fs_rows])
    windows = fit_windows(model)
    action = window_action(model, force.fs_current, windows)
    k_in = wavenumber(case.omega0, case.current, case.g, case.fs_condition)
    fit, far = far_field(model, zeta_hat, k_in, windows, action)
    mean_force = np.sum(list(components.values()), axis=0)
    return DriftResult(mean_force, components, far, fit, X, X)


def harmonic_drift_record(case: Case, free: bool) -> dict:
    """Return one JSON record of ``drift --path frequency``, keys as the time path's."""
    return result_record(case, free, harmonic_drift(case, free=free))


def harmonic_drift_item(item: tuple[Case, bool]) -> dict:
    """:func:`harmonic_drift_record` of a (case, free) pair, for process pools."""
    return harmonic_drift_record(*item)
