"""WaveLoadEstimator: loads from an elevation stream against solve_case, current steps, bad input.

The references are `solve_case` runs of the same case. Its exciting force depends on how long
the model has run (the fit covers periods 7 to 10 after the start from rest; later windows
differ by a few per cent while the domain's transients die out), so the estimator's force is
fitted over the same window of its model's own clock, `Diagnostics.wave_age`.
"""

import math

import numpy as np
import pytest

from cylinder_hydro.coefficients import Case, RunSettings, harmonic_fit, solve_case
from cylinder_hydro.loads import EstimatorConfig, WaveLoadEstimator
from cylinder_hydro.waves import intrinsic_frequency

G = 9.81


def _run_until(est, signal, current, dt, age_stop, max_steps=20000):
    """Step until the output model's wave_age passes age_stop (s); return all outputs."""
    outputs = []
    for n in range(max_steps):
        t = n * dt
        out = est.step(signal(t), current(t))
        outputs.append(out)
        if out.diagnostics.wave_age > age_stop + 1e-9:
            return outputs
    raise AssertionError(f"no model forced for {age_stop} s within {max_steps} steps")


def _fit_window(outputs, period, first=7, last=10, model_current=None):
    """Return times (s) and forces (N) of the outputs aged (first, last] periods."""
    chosen = [
        o for o in outputs
        if first * period < o.diagnostics.wave_age <= last * period + 1e-9
        and (model_current is None or o.diagnostics.model_current == model_current)
    ]
    return np.array([o.time for o in chosen]), np.array([o.first_order for o in chosen])


@pytest.mark.parametrize('fn', [0.0, 0.07])
@pytest.mark.parametrize('identify', [True, False])
def test_regular_wave_force_matches_solve_case(fn, identify):
    case = Case.nondimensional(1.0, fn)
    reference = solve_case(case).exciting
    w, period = case.omega_e, 2 * math.pi / case.omega_e
    amplitude, phase, length = 0.1, 0.4, 2.5
    config = EstimatorConfig(
        time_step=case.dt,
        length=length,
        current_resolution=1e-6,  # the model's U is the case's, not a rounded one
        identification_window=4 * period,
        wave_frequency=0.0 if identify else w,
    )
    with WaveLoadEstimator(config) as est:
        outputs = _run_until(
            est, lambda t: amplitude * math.cos(w * t + phase), lambda t: case.current,
            case.dt, 10 * period,
        )
    t, force = _fit_window(outputs, period)
    assert len(t) >= 3 * case.run.steps_per_period
    _, f_hat = harmonic_fit(t, force, w)
    ratio = f_hat / (length * amplitude * np.exp(1j * phase)) / reference
    np.testing.assert_array_less(np.abs(np.abs(ratio) - 1.0), 0.02)
    np.testing.assert_array_less(np.abs(np.angle(ratio)), 0.02)  # rad
    assert all(np.all(np.isfinite(o.first_order)) for o in outputs)
    if identify:
        (tone,) = outputs[-1].diagnostics.wave
        assert tone.amplitude == pytest.approx(amplitude, rel=1e-6)
        assert tone.frequency == pytest.approx(w, rel=1e-6)


def test_bichromatic_force_is_the_superposition():
    # w2 = 1.25 w1: 50 steps per period of the first wave are 40 of the second, one dt.
    c1 = Case.nondimensional(0.8, 0.0)
    c2 = Case.nondimensional(1.0, 0.0, run=RunSettings(steps_per_period=40))
    assert c1.dt == pytest.approx(c2.dt, rel=1e-12)
    r1, r2 = solve_case(c1).exciting, solve_case(c2).exciting
    (a1, w1, p1), (a2, w2, p2) = (0.1, c1.omega_e, 0.3), (0.06, c2.omega_e, -1.0)
    period = 2 * math.pi / w1
    config = EstimatorConfig(
        time_step=c1.dt, identification_window=10 * period, max_components=4,
    )
    with WaveLoadEstimator(config) as est:
        outputs = _run_until(
            est, lambda t: a1 * math.cos(w1 * t + p1) + a2 * math.cos(w2 * t + p2),
            lambda t: 0.0, c1.dt, 15 * period,
        )
    tones = outputs[-1].diagnostics.wave
    assert [round(c.frequency, 6) for c in tones] == [round(w1, 6), round(w2, 6)]
    # Tuned to the larger wave's frequency.
    assert outputs[-1].diagnostics.tuning_frequency == pytest.approx(w1, rel=1e-6)
    t, force = _fit_window(outputs, period, 7, 15)
    basis = np.column_stack(
        [np.ones_like(t), np.cos(w1 * t), np.sin(w1 * t), np.cos(w2 * t), np.sin(w2 * t)]
    )
    coef, *_ = np.linalg.lstsq(basis, force, rcond=None)
    for f_hat, a, p, ref in (
        (coef[1] - 1j * coef[2], a1, p1, r1), (coef[3] - 1j * coef[4], a2, p2, r2)
    ):
        ratio = f_hat / (a * np.exp(1j * p)) / ref
        np.testing.assert_array_less(np.abs(np.abs(ratio) - 1.0), 0.05)
        np.testing.assert_array_less(np.abs(np.angle(ratio)), 0.05)


def _bichromatic_errors(damping_zone):
    """Relative errors of the two tones' forces, a tone at 0.71 of the peak frequency."""
    # w2 = w1 50/70: 50 steps per period of the peak are 70 of the longer wave, one dt.
    c1 = Case.nondimensional(1.0, 0.0)
    c2 = Case.nondimensional(50 / 70, 0.0, run=RunSettings(steps_per_period=70))
    assert c1.dt == pytest.approx(c2.dt, rel=1e-12)
    r1, r2 = solve_case(c1).exciting, solve_case(c2).exciting
    (a1, w1, p1), (a2, w2, p2) = (0.1, c1.omega_e, 0.3), (0.07, c2.omega_e, -1.0)
    period = 2 * math.pi / w1
    config = EstimatorConfig(time_step=c1.dt, identification_window=10 * period,
                             max_components=4, damping_zone=damping_zone)
    with WaveLoadEstimator(config) as est:
        outputs = _run_until(
            est, lambda t: a1 * math.cos(w1 * t + p1) + a2 * math.cos(w2 * t + p2),
            lambda t: 0.0, c1.dt, 15 * period,
        )
    assert outputs[-1].diagnostics.tuning_frequency == pytest.approx(w1, rel=1e-6)
    t, force = _fit_window(outputs, period, 7, 15)
    basis = np.column_stack(
        [np.ones_like(t), np.cos(w1 * t), np.sin(w1 * t), np.cos(w2 * t), np.sin(w2 * t)]
    )
    coef, *_ = np.linalg.lstsq(basis, force, rcond=None)
    return [np.max(np.abs(f_hat / (a * np.exp(1j * p)) - ref) / np.abs(ref).max())
            for f_hat, a, p, ref in ((coef[1] - 1j * coef[2], a1, p1, r1),
                                     (coef[3] - 1j * coef[4], a2, p2, r2))]


def test_damping_zones_let_a_longer_wave_than_the_tuning_one_leave():
    # The model is tuned to the peak (w1); the absorbing conditions alone reflect much
    # of the longer wave, the damping zones absorb it (docs/free_surface.md).
    with_zones = _bichromatic_errors(EstimatorConfig().damping_zone)
    without = _bichromatic_errors(0.0)
    assert max(with_zones) < 0.05, with_zones
    assert without[1] > 0.1, without  # the same run without zones: the control


def test_step_in_current_switches_model_without_missing_a_sample():
    w = Case.nondimensional(1.0, 0.0).omega_e  # the encounter frequency the body sees
    period = 2 * math.pi / w
    dt = period / 50
    u_new = 0.2
    new_case = Case(omega0=float(intrinsic_frequency(np.array([w]), u_new, G,
                                                        'second-order')[0]), current=u_new)
    assert new_case.dt == pytest.approx(dt, rel=1e-12)
    reference = solve_case(new_case).exciting
    amplitude, phase = 0.1, 0.2
    # Stepped far faster than real time (~1 ms a step), the worker needs a build_delay of
    # many samples (1000 here) for the build to be done by its sample, as it is in real time.
    config = EstimatorConfig(time_step=dt, identification_window=4 * period,
                             build_delay=1000 * dt)
    outputs, t_change = [], None
    with WaveLoadEstimator(config) as est:
        for n in range(40000):
            t = n * dt
            out = est.step(amplitude * math.cos(w * t + phase), 0.0 if t_change is None else u_new)
            outputs.append(out)
            d = out.diagnostics
            if t_change is None and d.ready and d.wave_age > 5 * period:
                t_change = t + dt  # the next sample brings the new current
            if d.model_current == u_new and d.wave_age > 10 * period + 1e-9:
                break
    # One output per sample, on the sample clock, all finite.
    np.testing.assert_allclose([o.time for o in outputs], dt * np.arange(len(outputs)),
                               rtol=0, atol=1e-9)
    assert all(np.all(np.isfinite(o.first_order)) for o in outputs)
    after = [o.diagnostics for o in outputs if o.time >= t_change]
    assert after[0].current == u_new
    # The old model kept stepping (and being output) while the new one was built and warmed.
    kept = [d for d in after if d.switching and d.model_current == 0.0]
    assert len(kept) >= 1
    assert all(d.ready for d in kept)
    assert after[-1].model_current == u_new and not after[-1].switching
    # Whether a step ever waits for the factorisation is a matter of speed, measured by
    # `cylinder-hydro bench` (step latency during a switch), not asserted here.
    # Settled on the new current's force.
    t, force = _fit_window(outputs, period, model_current=u_new)
    _, f_hat = harmonic_fit(t, force, w)
    ratio = f_hat / (amplitude * np.exp(1j * phase)) / reference
    np.testing.assert_array_less(np.abs(np.abs(ratio) - 1.0), 0.02)
    np.testing.assert_array_less(np.abs(np.angle(ratio)), 0.02)


def test_bad_input_is_held_with_a_warning():
    w = 3.0
    dt = 2 * math.pi / w / 40
    config = EstimatorConfig(time_step=dt, wave_frequency=w, identification_window=6.0)
    with WaveLoadEstimator(config, block_on_build=True) as est:
        for n in range(400):
            out = est.step(0.1 * math.cos(w * n * dt), 0.1)
        assert out.diagnostics.ready
        before = out.first_order

        out = est.step(math.nan, 0.1)
        assert np.all(np.isfinite(out.first_order))
        assert any('elevation' in m for m in out.diagnostics.warnings)
        # One held sample moves the force by little: the model stays on the wave.
        assert np.linalg.norm(out.first_order - before) < 0.5 * np.linalg.norm(before) + 1.0

        out = est.step(0.1 * math.cos(w * 401 * dt), math.nan)
        assert out.diagnostics.current == pytest.approx(0.1)
        assert any('current' in m for m in out.diagnostics.warnings)

        # tau = U w / g = 0.3: outside the theory, the last valid current is kept.
        u_bad = 0.3 * G / w
        out = est.step(0.1 * math.cos(w * 402 * dt), u_bad)
        assert out.diagnostics.current == pytest.approx(0.1)
        assert out.diagnostics.tau < 0.25
        assert any('tau' in m for m in out.diagnostics.warnings)
        assert np.all(np.isfinite(out.first_order))

        out = est.step(0.1 * math.cos(w * 403 * dt), math.inf)
        assert np.all(np.isfinite(out.first_order))
        assert out.diagnostics.current == pytest.approx(0.1)

        out = est.step(0.1 * math.cos(w * 404 * dt), 0.1)
        assert out.diagnostics.warnings == ()


def test_first_sample_without_valid_current_uses_still_water():
    config = EstimatorConfig(wave_frequency=2.0, identification_window=10.0)
    with WaveLoadEstimator(config) as est:
        out = est.step(0.05, math.nan)
    assert out.diagnostics.current == 0.0
    assert out.diagnostics.warnings
    assert np.all(out.first_order == 0.0) and out.drift is None


def test_config_parameters_round_trip():
    config = EstimatorConfig(radius=2.0, draft=1.5, time_step=0.02, wave_frequency=1.5,
                             max_components=3, fs_condition='linear')
    params = config.to_parameters()
    assert 'grid' not in params
    assert set(params) == set(EstimatorConfig.parameter_names())
    assert EstimatorConfig.from_parameters(params) == config
    assert EstimatorConfig.from_parameters({'radius': 3, 'draft': 2}).radius == 3.0


@pytest.mark.parametrize('bad', [
    {'radius': -1.0},
    {'radius': 1.0, 'draft': 2.0},
    {'time_step': 0.0},
    {'time_step': math.nan},
    {'wave_frequency': -1.0},
    {'wave_frequency': 20.0, 'time_step': 0.05},  # 6.3 steps per period
    {'body': 'floating'},
    {'fs_condition': 'exact'},
    {'current_resolution': 0.0},
    {'max_components': 0},
    {'identification_window': 0.2, 'time_step': 0.05, 'identification_interval': 0.1},  # 4
    {'identification_window': 10.0, 'identification_interval': 11.0},
    {'identification_interval': 0.0},
    {'damping_zone': -0.5},
    {'damping_zone': 3.5},  # beyond the 3 wavelengths of the default domain
    {'radius': 'one'},
    {'colour': 'red'},
])
def test_config_rejects_bad_parameters(bad):
    with pytest.raises(ValueError):
        EstimatorConfig.from_parameters(bad)


def test_intrinsic_frequency_inverts_each_dispersion_relation():
    from cylinder_hydro.waves import encounter_frequency

    for fs in ('nk', 'linear', 'second-order'):
        for u in (-0.3, 0.0, 0.4):
            w0 = intrinsic_frequency(np.array([2.0, 3.0]), u, G, fs)
            back = [encounter_frequency(x, u, G, fs) for x in w0]
            np.testing.assert_allclose(back, [2.0, 3.0], rtol=1e-10)


def test_drift_is_none_until_its_window_is_full():

    w = 3.0
    dt = 2 * math.pi / w / 40
    config = EstimatorConfig(time_step=dt, wave_frequency=w, identification_window=6.0,
                             drift_window=4 * 2 * math.pi / w)
    with WaveLoadEstimator(config, block_on_build=True) as est:
        outputs = [est.step(0.1 * math.cos(w * n * dt), 0.0) for n in range(600)]
    ready = [n for n, o in enumerate(outputs) if o.diagnostics.ready]
    window = round(config.drift_window / dt)
    first = next(n for n, o in enumerate(outputs) if o.drift is not None)
    assert first == ready[0] + window - 1
    assert np.all(np.isfinite(outputs[-1].drift))


def _slow_sway(t, x, w):
    """Largest |X_sway - its harmonic at w| (m) over (t, x), the harmonic fitted."""
    basis = np.column_stack([np.ones_like(t), np.cos(w * t), np.sin(w * t)])
    coef = np.linalg.lstsq(basis, x[:, 0], rcond=None)[0]
    return np.abs(x[:, 0] - basis[:, 1:] @ coef[1:]).max()


@pytest.mark.parametrize('fn', [
    pytest.param(0.0, marks=pytest.mark.xfail(
        strict=True, raises=AssertionError,
        reason='measured: heave 0.83 % off the RAO (limit 0.5 %) at T / 50, one BEM step'
               ' per sample at the default min_steps_per_period; with two (T / 100) the'
               ' heave is 0.07 % off and the sway 0.52 %, the centring\'s stiffness'
               ' (docs/irregular.md)')),
    0.07,
])
def test_free_body_motion_matches_the_rao(fn):
    from cylinder_hydro.model import TimeDomainModel
    from cylinder_hydro.motions import EquationsOfMotion

    case = Case.nondimensional(1.0, fn)
    model = TimeDomainModel(case.model_spec())
    rao = EquationsOfMotion.from_coefficients(solve_case(case, model), model).rao()
    w, period = case.omega_e, 2 * math.pi / case.omega_e
    amplitude, phase = 0.1, 0.4
    config = EstimatorConfig(time_step=case.dt, current_resolution=1e-6,
                             identification_window=4 * period, body='free')
    with WaveLoadEstimator(config, block_on_build=True) as est:
        outputs = _run_until(
            est, lambda t: amplitude * math.cos(w * t + phase), lambda t: case.current,
            case.dt, 15 * period,
        )
    age = np.array([o.diagnostics.wave_age for o in outputs])
    t = np.array([o.time for o in outputs])
    x = np.array([o.motion.position for o in outputs])
    v = np.array([o.motion.velocity for o in outputs])
    # Periods 12-15: past the ramp (2 periods) and the start centring faded out over 8
    # more (body_motion), only the steady centring acts.
    chosen = (12 * period < age) & (age <= 15 * period + 1e-9)
    basis = np.column_stack([np.ones(chosen.sum()), np.cos(w * t[chosen]),
                             np.sin(w * t[chosen])])
    coef = np.linalg.lstsq(basis, x[chosen], rcond=None)[0]
    x_hat = coef[1] - 1j * coef[2]
    _, v_hat = harmonic_fit(t[chosen], v[chosen], w)
    ratio = x_hat / (amplitude * np.exp(1j * phase)) / rao
    # U = 0 within 0.5 % (the steady centring's stiffness is 1.4 % of M w^2: the sway
    # 0.43 % off measured, 0.49 % at Fn = 0.07); in current the
    # heave's 1.7 % is eq. (12)'s fitted coefficients' (docs/irregular.md).
    np.testing.assert_array_less(np.abs(np.abs(ratio) - 1.0), 0.005 if fn == 0.0 else 0.02)
    np.testing.assert_array_less(np.abs(np.angle(ratio)), 0.01 if fn == 0.0 else 0.02)
    # The velocity is the motion's rate: i w X.
    np.testing.assert_allclose(v_hat, 1j * w * x_hat, rtol=0.02)
    # The sway's slow content (the free mode the ramp starts) is below 5 % of the wave's
    # sway from 6 periods after the wave reaches the model on, in every 3 periods.
    for first in range(6, 15, 3):
        window = (first * period < age) & (age <= (first + 3) * period + 1e-9)
        slow = _slow_sway(t[window], x[window], w)
        assert slow < 0.05 * abs(x_hat[0]), (first, slow / abs(x_hat[0]))
    assert all(o.motion is not None and np.all(np.isfinite(o.first_order)) for o in outputs)


@pytest.mark.slow
def test_free_body_hand_over_adds_no_slow_sway():
    # The wave steps from w to 1.07 w (phase continuous) 14 periods in, past the start
    # centring: with the default tolerance (0.05) the node retunes and hands the body
    # over to the new model; with tolerance 0.5 the first model carries on (the direct
    # coupling is right at every frequency). The step itself sets the free sway's mode
    # going in both (a body with no restoring takes any impulse), each decaying by its
    # model's steady centring (W scales with the tuning frequency); the runs'
    # difference, the hand-over's kick and that, has slow content below 5 % of the
    # wave's sway throughout.
    case = Case.nondimensional(1.0, 0.0)
    w1, dt = case.omega_e, case.dt
    w2, t_step = 1.07 * w1, 14 * 2 * math.pi / w1
    period = 2 * math.pi / w2
    steps = round((t_step + 30 * period) / dt)

    def phase(t):
        return w1 * t if t < t_step else w1 * t_step + w2 * (t - t_step)

    runs = []
    for tolerance in (0.05, 0.5):
        config = EstimatorConfig(time_step=dt, current_resolution=1e-6, body='free',
                                 identification_window=4 * 2 * math.pi / w1,
                                 frequency_tolerance=tolerance)
        with WaveLoadEstimator(config, block_on_build=True) as est:
            runs.append([est.step(0.1 * math.cos(phase(n * dt)), 0.0) for n in range(steps)])
    retuned, kept = runs
    assert retuned[-1].diagnostics.tuning_frequency == pytest.approx(w2, rel=0.05)
    assert retuned[-1].diagnostics.tuning_frequency != kept[-1].diagnostics.tuning_frequency
    t = np.array([o.time for o in retuned])
    x = np.array([o.motion.position for o in retuned])
    difference = x - np.array([o.motion.position for o in kept])
    for first in range(0, 30, 3):
        window = (t > t_step + first * period) & (t <= t_step + (first + 3) * period)
        basis = np.column_stack([np.cos(w2 * t[window]), np.sin(w2 * t[window])])
        wave_sway = abs(complex(*np.linalg.lstsq(basis, x[window, 0], rcond=None)[0]))
        slow = _slow_sway(t[window], difference[window], w2)
        assert slow < 0.05 * wave_sway, (first, slow / wave_sway)


def test_model_is_retuned_only_beyond_the_frequency_tolerance():
    dt = 0.04
    config = EstimatorConfig(time_step=dt, identification_window=8.0, frequency_tolerance=0.05)
    with WaveLoadEstimator(config, block_on_build=True) as est:

        def run(w, steps, start):
            out = None
            for n in range(start, start + steps):
                out = est.step(0.1 * math.cos(w * n * dt), 0.0)
            return out.diagnostics

        first = run(3.0, 600, 0)
        assert first.tuning_frequency == pytest.approx(3.0, rel=1e-6)
        # 2 % higher: identified, but the model tuned to 3.0 rad/s is kept.
        small = run(3.06, 600, 600)
        assert small.wave[0].frequency == pytest.approx(3.06, rel=1e-6)
        assert small.tuning_frequency == first.tuning_frequency
        # 10 % higher: the model is retuned. While the window holds both waves the fit
        # passes through intermediate frequencies, so the tuning ends within the tolerance
        # of 3.3 rad/s rather than at it.
        large = run(3.3, 1200, 1200)
        assert large.wave[0].frequency == pytest.approx(3.3, rel=1e-6)
        assert abs(large.tuning_frequency - 3.3) <= 0.05 * large.tuning_frequency
        assert large.tuning_frequency > 1.05 * first.tuning_frequency
        assert not large.switching
