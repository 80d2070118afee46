"""The free body's direct coupling (cylinder_hydro.body_motion) against stepping the model.

The coupling rests on the step being linear in the body condition: the level stepped
with the incident forcing alone, corrected by the precomputed response to the motion,
is the level stepped with both. And each free step's motion satisfies M X'' + R X = F
with the force it returns, less the sway centrings' low-passed dampers (and the start
spring, or the tie to a leader's motion) of cylinder_hydro.body_motion.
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


def _hull_forcing(model, rng, i: int) -> np.ndarray:
    """Return step i's forcing of a random test run: random pressures on the hull rows only."""
    forcing = np.zeros(model.grid.size)
    forcing[model.hull_rows] = 1e-3 * np.sin(0.3 * i) * rng.standard_normal(
        len(model.pressure.points))
    return forcing


@pytest.mark.parametrize("start", [0.0, 0.6])
def test_free_step_satisfies_the_equation_of_motion(start):
    model = TimeDomainModel(Case.nondimensional(1.0, 0.0).model_spec())
    coupling = DirectCoupling(model)
    mine = _copy(model)
    body = BodyMotion(coupling)
    rng = np.random.default_rng(5)
    dt = model.spec.dt
    last = None
    for i in range(20):
        forcing = _hull_forcing(model, rng, i)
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


def test_tied_step_satisfies_the_equation_of_motion_and_carries_the_leader_state():
    model = TimeDomainModel(Case.nondimensional(1.0, 0.0).model_spec())
    coupling = DirectCoupling(model)
    lead_model, same_model, mine = _copy(model), _copy(model), _copy(model)
    leader, same, body = BodyMotion(coupling), BodyMotion(coupling), BodyMotion(coupling)
    rng = np.random.default_rng(7)
    dt = model.spec.dt
    last = None
    for i in range(30):
        forcing = _hull_forcing(model, rng, i)
        leader.step(lead_model, model.pressure.integrate(lead_model.step(forcing)))
        # Followed (prescribed) first, then free and tied, then tied at half weight (fading).
        tie = 0.0 if i < 5 else 1.0 if i < 20 else 0.5
        # The same forcing as the leader's: the tie holds nothing, the motion is the same.
        same.step(same_model, model.pressure.integrate(same_model.step(forcing)), leader,
                  tie=tie)
        np.testing.assert_allclose(same._state, leader._state, rtol=1e-9, atol=1e-18)
        # Forcing of its own: the tie's spring and low-passed damper act on the difference.
        force0 = model.pressure.integrate(mine.step(1.3 * forcing))
        force = body.step(mine, force0, leader, tie=tie)
        if not tie:
            continue
        X, V, acc = body._state
        z_t, lead = body.tie_velocity, leader._state
        centring = coupling.slow_damping * body.slow_velocity + tie * (
            coupling.tie_spring * (X[0] - lead[0, 0]) + coupling.tie_damping * z_t)
        residual = coupling.mass @ acc + coupling.restoring @ X + [centring, 0.0] - force
        assert np.all(np.abs(residual) <= 1e-9 * np.abs(force).max())
        relative = V[0] - lead[1, 0]
        if last is not None:  # z_t' = w_t (X' - X_l' - z_t), by the trapezoidal rule
            rate = 0.5 * coupling.tie_cutoff * (relative - z_t + last[0] - last[1])
            assert z_t == pytest.approx(last[1] + dt * rate, rel=1e-12, abs=1e-18)
        last = (relative, z_t)
    assert abs(body.position[0] - leader.position[0]) > 0 and body.tie_velocity != 0.0


def test_motion_between_two_samples_is_exact_for_a_cubic():
    # A follower of several BEM steps per sample takes the leader's motion between its
    # samples: X and X' from the cubic through X and X' at both ends, exact for a cubic
    # motion; X'' and the slow velocities linear in time.
    h = 0.05

    def motion(t):
        a, b, c, d = (np.array(v) for v in ([0.1, -0.2], [0.3, 0.05], [-1.0, 2.0], [4.0, -3.0]))
        return np.array([a + b * t + c * t**2 + d * t**3, b + 2 * c * t + 3 * d * t**2,
                         2 * c + 6 * d * t])

    body = BodyMotion(None)  # the interpolation does not use the coupling
    body._state[:] = motion(0.0)
    body.slow_velocity, body.start_velocity = 0.01, -0.02
    body.mark()
    body._state[:] = motion(h)
    body.slow_velocity, body.start_velocity = 0.03, 0.0
    for f in (0.25, 0.5, 0.75):
        between = body.at(f, h)
        np.testing.assert_allclose(between._state[:2], motion(f * h)[:2], rtol=0, atol=1e-14)
        np.testing.assert_allclose(between._state[2], (1 - f) * motion(0.0)[2]
                                   + f * motion(h)[2], rtol=0, atol=1e-12)
        assert between.slow_velocity == pytest.approx(0.01 + 0.02 * f)
        assert between.start_velocity == pytest.approx(-0.02 * (1 - f))
    np.testing.assert_array_equal(body.at(1.0, h)._state, body._state)
    np.testing.assert_array_equal(body._state, motion(h))  # the leader itself untouched
