"""The time step's share of the model's exciting force, from the stepper's recursion.

The steady periodic solution of the recursion must be what a ramped run of the same
model settles to (an independent path: stepping and a harmonic fit), and its distance
from the harmonic problem on the same panels must fall as dt^2 (BDF2). The estimator
warns while the model in use loses more than 1 % of its force to the time step.
"""

import math

import numpy as np
import pytest

from cylinder_hydro.coefficients import Case, RunSettings, diffraction_run, harmonic_fit
from cylinder_hydro.loads import EstimatorConfig, WaveLoadEstimator
from cylinder_hydro.model import ModelSpec, TimeDomainModel
from cylinder_hydro.time_error import discrete_exciting_force, time_step_error

G = 9.81


def _case(nondim_omega: float, steps: int, fn: float = 0.0) -> Case:
    return Case.nondimensional(nondim_omega, fn, run=RunSettings(
        steps_per_period=steps, periods=24, ramp_periods=3.0, fit_periods=4))


@pytest.mark.parametrize("nondim_omega, steps, fn", [(1.2, 33, 0.0), (0.8, 25, 0.07)])
def test_the_recursion_s_periodic_solution_is_what_a_run_settles_to(nondim_omega, steps, fn):
    case = _case(nondim_omega, steps, fn)
    model = TimeDomainModel(case.model_spec())
    t, F = diffraction_run(model, case, case.incident_wave())
    fit = slice(len(t) - case.run.fit_periods * steps, None)
    _, stepped = harmonic_fit(t[fit], F[fit], case.omega_e)  # amplitudes of exp(+i w t)
    predicted = np.conj(discrete_exciting_force(model))
    # Measured: 1.1e-6 and 2.5e-7 of |F| (the run's residual transient), where the time
    # step alone moves the force by 1.4-2.3 % at these steps per period.
    assert np.max(np.abs(stepped - predicted)) < 1e-5 * np.max(np.abs(predicted))


def test_the_time_step_s_share_falls_as_dt_squared():
    w = 1.2 * math.sqrt(G)
    errors = []
    for steps in (33, 66, 132):
        spec = ModelSpec(omega_e=w, dt=2 * math.pi / w / steps, damping_zone=2.5)
        error = time_step_error(TimeDomainModel(spec))
        assert error.steps_per_period == pytest.approx(steps)
        errors.append(error.relative[1])  # heave, the larger
    assert errors[0] > 0.01  # 2.3 % at 33 steps: what the node has at 20 Hz here
    for coarse, fine in zip(errors, errors[1:], strict=False):
        assert 3.8 < coarse / fine < 4.2  # measured 4.02, 4.00


def test_a_model_without_zones_is_refused():
    spec = ModelSpec(omega_e=3.13, dt=0.05, damping_zone=0.0)
    with pytest.raises(ValueError, match="damping_zone"):
        time_step_error(TimeDomainModel(spec))


def _settled_force(config: EstimatorConfig, amplitude: float = 0.05):
    """Step a regular wave of ``config.wave_frequency``; return (model, F / a exp(+i w t)).

    The force fitted over periods 7-10 of the model's wave age (fixed body).
    """
    w = config.wave_frequency
    period = 2 * math.pi / w
    times, forces = [], []
    with WaveLoadEstimator(config, block_on_build=True) as est:
        for n in range(round(12 * period / config.time_step)):
            out = est.step(amplitude * math.cos(w * n * config.time_step), 0.0)
            if 7 * period < out.diagnostics.wave_age <= 10 * period + 1e-9:
                times.append(out.time)
                forces.append(out.first_order)
        model = est._pool.active.model
    _, stepped = harmonic_fit(np.array(times), np.array(forces), w)
    return model, stepped / amplitude


def test_a_sub_stepped_model_settles_to_its_recursion_s_periodic_solution():
    # w sqrt(R/g) = 1.2 at 20 Hz: 33 steps per sample period, so a model of 2 BEM steps per
    # sample (66 steps per period) at the default min_steps_per_period, 1 at 8. Each
    # estimator's settled force is its own model's periodic solution, to the kernels'
    # design error; the two solutions differ by the time step's share (2.3 % / 0.56 %).
    w = 1.2 * math.sqrt(G)
    predicted = {}
    for minimum, k in ((8.0, 1), (40.0, 2)):
        config = EstimatorConfig(wave_frequency=w, min_steps_per_period=minimum)
        model, stepped = _settled_force(config)
        assert model.spec.dt == pytest.approx(config.time_step / k)
        predicted[k] = np.conj(discrete_exciting_force(model))
        error = np.abs(stepped - predicted[k]) / np.abs(predicted[k])
        # Measured: sway 0.19 / 0.19 %, heave 0.04 / 0.05 % (k = 1 / 2).
        assert np.all(error < 0.002), (k, error)
    shift = np.abs(predicted[2] - predicted[1]) / np.abs(predicted[2])
    assert shift[1] > 0.01, shift  # heave 1.71 %: the sub-steps' gain, 30 times the agreement


def _warnings_in_use(wave_frequency: float, **settings) -> list[str]:
    """Return the estimator's time-step warnings once its model is in use (regular wave)."""
    config = EstimatorConfig(wave_frequency=wave_frequency, **settings)
    with WaveLoadEstimator(config) as est:
        for n in range(400):
            est.wait_for_workers()
            out = est.step(0.05 * math.cos(wave_frequency * n * config.time_step), 0.0)
            if out.diagnostics.ready:
                return [w for w in out.diagnostics.warnings if "time_step" in w]
    raise AssertionError("no model in use after 400 samples")


def test_the_estimator_warns_while_its_model_loses_over_1_percent_to_the_time_step():
    # 20 Hz with one BEM step per sample: 33 steps per period at w sqrt(R/g) = 1.2 (heave
    # 2.3 % off), 40 at 1.0 (0.9 %).
    (note,) = _warnings_in_use(1.2 * math.sqrt(G), min_steps_per_period=8.0)
    assert "one BEM step per sample is 33 steps per period" in note
    assert "2.3 % (heave)" in note
    assert _warnings_in_use(1.0 * math.sqrt(G), min_steps_per_period=8.0) == []
    # At the default, 2 BEM steps per sample there: 67 steps per period, 0.56 %.
    assert _warnings_in_use(1.2 * math.sqrt(G)) == []
    # 1.4 with 2 steps per sample (57 per period) is at the tolerance's edge, 0.99 %;
    # 1.6 lowered to 1 step per sample (25 per period): 4.2 %.
    (note,) = _warnings_in_use(1.6 * math.sqrt(G), min_steps_per_period=20.0)
    assert "25 steps per period" in note and "4.2 % (heave)" in note
