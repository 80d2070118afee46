"""The free body's direct coupling (cylinder_hydro.body_motion) against stepping the model.

The coupling rests on the step being linear in the body condition: the level stepped
with the incident forcing alone, corrected by the precomputed response to the motion,
is the level stepped with both. And each free step's motion satisfies M X'' + R X = F
with the force it returns, less the sway centrings' low-passed dampers (and the start
spring) of cylinder_hydro.body_motion.
"""

import copy

import numpy as np
import pytest

from cylinder_hydro.body_motion import BodyMotion, DirectCoupling
from cylinder_hydro.coefficients import Case
from cylinder_hydro.model import TimeDomainModel


def _copy(model):
    mine = copy.copy(model)
    mine.stepper = copy.copy(model.stepper)
    mine.stepper.reset()
    return mine


def test_correction_is_the_step_with_the_body_condition():
    model = TimeDomainModel(Case.nondimensional(1.0, 0.07).model_spec())  # m-terms in play
    coupling = DirectCoupling(model)
    a, b = _copy(model), _copy(model)
    rng = np.random.default_rng(3)
    n = model.grid.size
    for _ in range(6):
        f = rng.standard_normal(n)
        X, V = rng.standard_normal(2), rng.standard_normal(2)
        with_body = f.copy()
        model.body_forcing(X, V, with_body)
        force_b = model.pressure.integrate(b.step(with_body))
        force_a = model.pressure.integrate(a.step(f))
        y = np.concatenate([X, V])
        a.stepper.phi[0] += coupling.response_phi @ y
        a.stepper.phin[0] += coupling.response_phin @ y
        scale = np.abs(b.stepper.state()).max()
        np.testing.assert_allclose(a.stepper.state(), b.stepper.state(), rtol=0,
                                   atol=1e-10 * scale)
        np.testing.assert_allclose(force_a + coupling.force @ y, force_b, rtol=1e-9)


@pytest.mark.parametrize("start", [0.0, 0.6])
def test_free_step_satisfies_the_equation_of_motion(start):
    model = TimeDomainModel(Case.nondimensional(1.0, 0.0).model_spec())
    coupling = DirectCoupling(model)
    mine = _copy(model)
    body = BodyMotion(coupling)
    forcing = np.zeros(model.grid.size)
    rng = np.random.default_rng(5)
    dt = model.spec.dt
    last = None
    for i in range(20):
        forcing[:] = 0.0
        forcing[model.hull_rows] = 1e-3 * np.sin(0.3 * i) * rng.standard_normal(
            len(model.pressure.points))
        force0 = model.pressure.integrate(mine.step(forcing))
        force = body.step(mine, force0, start=start)
        X, V, acc = body._state
        z, z_s = body.slow_velocity, body.start_velocity
        centring = coupling.slow_damping * z + start * (
            coupling.start_spring * X[0] + coupling.start_damping * z_s)
        residual = coupling.mass @ acc + coupling.restoring @ X + [centring, 0.0] - force
        assert np.all(np.abs(residual) <= 1e-9 * (np.abs(force).max() + 1e-30))
        if last is not None:  # the trapezoidal relations between X, X', X'' and z, z_s
            np.testing.assert_allclose(X, last[0] + 0.5 * dt * (last[1] + V), rtol=1e-12,
                                       atol=1e-15)
            np.testing.assert_allclose(V, last[1] + 0.5 * dt * (last[2] + acc), rtol=1e-12,
                                       atol=1e-15)
            for now, before, cutoff in ((z, last[3], coupling.slow_cutoff),
                                        (z_s, last[4], coupling.start_cutoff)):
                rate = 0.5 * cutoff * (V[0] - now + last[1][0] - before)
                assert now == pytest.approx(before + dt * rate, rel=1e-12, abs=1e-18)
        last = (X.copy(), V.copy(), acc.copy(), z, z_s)
    assert np.abs(body.position).max() > 0  # it moved
    assert abs(body.slow_velocity) > 0
