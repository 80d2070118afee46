"""The harmonic mean drift: its evaluation of the force formula, and the U = 0 reference.

The comparison with the time-domain drift runs in current is in test_drift.py, next to
the cached runs it compares with; figures in docs/drift.md.
"""

from functools import cache

import numpy as np
import pytest
from reference.frequency_domain import solve

from cylinder_hydro.drift import drift_case
from cylinder_hydro.frequency_domain import incident_amplitudes
from cylinder_hydro.frequency_drift import harmonic_drift
from cylinder_hydro.model import TimeDomainModel
from cylinder_hydro.second_order import SecondOrderForce

RHO, G = 1025.0, 9.81
HALF_RHO_G = 0.5 * RHO * G


@cache
def _harmonic(omega, fn, free):
    return harmonic_drift(drift_case(omega, fn), free=free)


@pytest.mark.parametrize(("omega", "free"), [(0.6, False), (1.0, False), (1.5, False),
                                             (1.0, True)])
def test_harmonic_drift_at_zero_current_equals_the_multipole_reference(omega, free):
    # Measured near / reference 0.99671 / 0.99886 / 0.99988 restrained, 1.00002 free, far
    # field 0.99914 / 0.99832 / 0.99794 / 0.99945 of it; the restrained drift below its
    # bound 1/2 rho g a^2 (|R| <= 1).
    ref = solve(omega, 1.0, RHO, G)
    reference = ref.drift_force_free if free else ref.drift_force_fixed
    res = _harmonic(omega, 0.0, free)
    assert res.mean_force[0] == pytest.approx(reference, rel=0.005)
    assert res.far_field == pytest.approx(reference, rel=0.005)
    assert res.mean_force[0] <= HALF_RHO_G


@cache
def _force(omega, fn):
    model = TimeDomainModel(drift_case(omega, fn).model_spec())
    return model, SecondOrderForce(model)


def test_harmonic_incident_fields_are_those_of_the_time_domain_wave():
    # The time path adds the incident wave through its phasors, the harmonic path through
    # incident_amplitudes: on a model at rest both must give the same fields at any t.
    case = drift_case(1.0, 0.07)
    model, force = _force(1.0, 0.07)
    fields = force.amplitude_fields(np.zeros(4 * model.grid.size, complex),
                                    incident_amplitudes(case, *force.incident_points))
    wave = case.incident_wave(1.0)
    for t in (0.0, 0.37, 1.1):
        direct = force._fields(wave, t, 1.0, np.empty(len(fields)))
        assert direct == pytest.approx((fields * np.exp(1j * case.omega_e * t)).real,
                                       abs=1e-9 * np.abs(direct).max())


def test_mean_components_sum_to_the_mean_of_the_folded_form():
    # The terms' means by three phases against 1/2 Re(conj(z) A z) of the one quadratic
    # form the time path steps with: random complex fields and motion.
    _, force = _force(1.0, 0.07)
    rng = np.random.default_rng(3)
    n = force._state_rows.shape[0]
    y = rng.normal(size=n) + 1j * rng.normal(size=n)
    X = rng.normal(size=2) + 1j * rng.normal(size=2)
    terms = force.mean_components(y, X)
    z = np.concatenate([y, X])
    form = (force._form @ z).reshape(2, -1)
    folded = 0.5 * np.real(form @ np.conj(z))
    total = np.sum(list(terms.values()), axis=0)
    assert total == pytest.approx(folded, rel=1e-10)
    assert abs(terms["mean_potential"][0]) > 0 and abs(terms["setup"][0]) > 0
