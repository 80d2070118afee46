"""The second-order force's folded quadratic form against its terms evaluated one by one.

``SecondOrderForce.instantaneous`` applies one sparse quadratic form in (fields, X);
``components`` evaluates each term of eq. (13) and the two terms beyond it from its own
weights (checked against the textbook formulas in test_fast_paths).  Their sum must be
the total to rounding, for a regular and a bichromatic sea, a restrained and a moving
body, without and with current, every step of a run from rest, and for the node's path,
which hands the incident fields in as values.
"""

import numpy as np
import pytest

from cylinder_hydro.coefficients import Case
from cylinder_hydro.model import TimeDomainModel
from cylinder_hydro.second_order import SecondOrderForce
from cylinder_hydro.waves import IncidentWave, PointPhasors


@pytest.fixture(scope="module", params=[0.0, 0.07], ids=["U=0", "Fn=0.07"])
def setup(request):
    case = Case.nondimensional(1.0, request.param)
    model = TimeDomainModel(case.model_spec())
    return case, model, SecondOrderForce(model)


def _wave(case, sea):
    if sea == "regular":
        return case.incident_wave(0.1)
    w0 = case.omega0 * np.array([0.9, 1.15])
    return IncidentWave(np.array([0.07, 0.05]), w0, np.array([0.0, 1.3]), case.current,
                        case.g, case.fs_condition)


@pytest.mark.parametrize("body", ["fixed", "moving"])
@pytest.mark.parametrize("sea", ["regular", "bichromatic"])
def test_total_form_equals_the_sum_of_the_terms(setup, sea, body):
    case, model, force = setup
    wave = _wave(case, sea)
    model.stepper.reset()
    f = np.zeros(model.grid.size)
    X = V = np.zeros(2)
    worst, largest = 0.0, {}
    for i in range(1, 61):
        t = i * case.dt
        if body == "moving":  # sway and heave of a few cm, in and out of phase with the wave
            X = np.array([0.02 * np.sin(3.0 * t), 0.04 * np.cos(2.5 * t)])
            V = np.array([0.06 * np.cos(3.0 * t), -0.1 * np.sin(2.5 * t)])
        f[:] = 0.0
        model.incident_forcing(wave, t, 1.0, f)
        model.body_forcing(X, V, f)
        model.step(f)
        terms = force.components(wave, t, X, V)
        reference = sum(terms.values())
        total = force.instantaneous(wave, t, X, V)
        worst = max(worst, np.abs(total - reference).max() / np.abs(reference).max())
        for k, v in terms.items():
            largest[k] = max(largest.get(k, 0.0), np.abs(v).max())
    assert worst < 1e-12, worst
    # Every term the case has is exercised: the motion terms with motion, the steady ones
    # (steady, mean potential, set-up) in current.
    moving, current = body == "moving", case.current > 0
    for key, present in (("quadratic", True), ("waterline", True), ("motion", moving),
                         ("steady", moving and current), ("mean_potential", current),
                         ("setup", current)):
        assert (largest[key] > 0.0) == present, (key, largest[key])


def test_incident_values_give_the_same_total_as_the_wave(setup):
    """The node's path: the fields' incident part as values (its filter's output)."""
    case, model, force = setup
    wave = _wave(case, "bichromatic")
    model.stepper.reset()
    f = np.zeros(model.grid.size)
    X, V = np.array([0.01, -0.03]), np.zeros(2)
    for i in range(1, 21):
        t = i * case.dt
        f[:] = 0.0
        model.incident_forcing(wave, t, 1.0, f)
        model.step(f)
    _, constants = force._phasors.bind(wave)
    values = PointPhasors.values(force.incident_vectors(wave.k, wave.omega_e),
                                 PointPhasors.coefficients(constants, t))
    want = force.instantaneous(wave, t, X, V)
    got = force.instantaneous(values, t, X, V)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())
    np.testing.assert_allclose(got, sum(force.components(values, t, X, V).values()),
                               rtol=1e-12, atol=1e-12 * np.abs(want).max())


def test_bound_copies_step_apart(setup):
    """Two slots' forces on copies of one model share the form, not the scratch."""
    case, model, force = setup
    other = TimeDomainModel(case.model_spec())
    twin = force.bound_to(other)
    assert twin._form is force._form and twin._z is not force._z
    wave = case.incident_wave(0.1)
    for m in (model, other):
        m.stepper.reset()
    f = np.zeros(model.grid.size)
    for i in range(1, 11):
        f[:] = 0.0
        model.incident_forcing(wave, i * case.dt, 1.0, f)
        model.step(f)
        other.step(np.zeros(model.grid.size))  # at rest
    X = np.zeros(2)
    a = force.instantaneous(None, 0.0, X, X)
    assert np.all(twin.instantaneous(None, 0.0, X, X) == 0.0)
    assert np.all(force.instantaneous(None, 0.0, X, X) == a) and np.abs(a).max() > 0.0
