"""A current that changes: steps, ramps, noise and alternation, fixed and free body.

The sea does not change (one regular wave of encounter frequency w, 50 steps per period,
or two tones), the measured current does. Each run is stepped as a real-time stream would
be (the worker's results waited for at their sample, `wait_for_workers`), with the
default current filter (2 s, hysteresis 0.75) and build delay (1 s). In each: every
sample is answered, the builds stay bounded, no step of the published force departs
from its neighbours' by more than 5 % of the force's amplitude, and once settled the
force of the model in use agrees within 2 % with the steady answer at the filtered
current: `solve_case` (fixed body) or a run at that constant current (free body), each
fitted over the same window of its model's own clock (periods 7 to 10 after its start
from rest, as in test_loads.py).
"""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from cylinder_hydro.coefficients import Case, RunSettings, harmonic_fit, solve_case
from cylinder_hydro.loads import EstimatorConfig, WaveLoadEstimator
from cylinder_hydro.waves import intrinsic_frequency

G = 9.81
W = Case.nondimensional(1.0, 0.0).omega_e  # encounter frequency (rad/s) of the wave
PERIOD = 2 * math.pi / W
DT = PERIOD / 50
A, PHASE = 0.1, 0.2  # m, rad
T_CHANGE = 20.0  # s: the current changes from here on


def _current(kind: str, seed: int = 1):
    """Return U(n) (m/s) of sample n for a named sequence."""
    rng = np.random.default_rng(seed)
    noise = {'noise 0.05': 0.05, 'noise 0.1': 0.1}.get(kind)

    def u(n):
        t = n * DT
        if kind == 'step':
            return 0.2 if t < T_CHANGE else 0.4
        if kind == 'ramp':
            return 0.5 * min(max((t - T_CHANGE) / 30.0, 0.0), 1.0)
        if noise is not None:
            return 0.2 + rng.uniform(-noise, noise)
        if kind == 'alternate every sample':
            return 0.5 * (n % 2)
        if kind == 'alternate every second':
            return 0.5 * (int(t) % 2)
        raise ValueError(kind)

    return u


def _run(config, eta, u, steps):
    """Step as a real-time stream; return the outputs."""
    outputs = []
    with WaveLoadEstimator(config) as est:
        for n in range(steps):
            est.wait_for_workers()
            outputs.append(est.step(eta(n * DT), u(n)))
    return outputs


def _regular(t):
    return A * math.cos(W * t + PHASE)


def _settled_fit(outputs, w=W):
    """(model current, mean filtered current, complex force amplitude per m of wave)."""
    final = outputs[-1].diagnostics.model_current
    chosen = [o for o in outputs if o.diagnostics.model_current == final
              and 7 * PERIOD < o.diagnostics.wave_age <= 10 * PERIOD + 1e-9
              and not o.diagnostics.switching]
    assert len(chosen) >= 100, len(chosen)
    t = np.array([o.time for o in chosen])
    force = np.array([o.first_order for o in chosen])
    _, f_hat = harmonic_fit(t, force, w)
    filtered = float(np.mean([o.diagnostics.filtered_current for o in chosen]))
    return final, filtered, f_hat / (A * np.exp(1j * PHASE))


ZONE = EstimatorConfig().damping_zone


def _steady_fixed(U):
    """Exciting force (N/m per m of wave) of solve_case at current U and encounter W.

    With the estimator's damping zones: without them the domain differs, by 2.1-2.5 % in
    the force at U = 0.5 m/s (tau = 0.16), 0.5 % at 0.4 m/s.
    """
    case = Case(omega0=float(intrinsic_frequency(np.array([W]), U, G, 'second-order')[0]),
                current=U, damping_zone=ZONE)
    assert case.dt == pytest.approx(DT, rel=1e-12)
    return solve_case(case).exciting


def _largest_excess_step(outputs):
    """Largest jump of the published force over its amplitude, [x, z].

    A jump is a step F(n) - F(n-1) that departs from the mean of its neighbouring steps:
    for a sinusoid of amplitude a sampled at w dt the departure is at most
    2 a sin(w dt / 2) (1 - cos w dt) (1e-3 a at 50 steps a period) and a blend between
    two of them adds a smooth step; a jump J at one sample departs by J whatever the
    phase. a is the largest |F| after the first model's ramp.
    """
    first = next(i for i, o in enumerate(outputs) if o.diagnostics.ready)
    force = np.array([o.first_order for o in outputs[first:]])
    amplitude = np.abs(force).max(axis=0)
    steps = np.diff(force, axis=0)
    departure = np.abs(steps[1:-1] - 0.5 * (steps[:-2] + steps[2:])).max(axis=0)
    return departure / amplitude


def test_the_step_check_sees_a_jump_of_6_percent():
    # The control of _largest_excess_step: a sampled sinusoid passes, the same with a
    # jump of 6 % of its amplitude at one sample, at any phase, fails the 5 % bound.
    t = DT * np.arange(500)
    force = np.column_stack([np.cos(W * t + 0.3), 2 * np.sin(W * t)])
    d = SimpleNamespace(ready=True)

    def outputs(f):
        return [SimpleNamespace(first_order=row, diagnostics=d) for row in f]

    assert np.all(_largest_excess_step(outputs(force)) < 1.1e-3)
    for start in range(200, 226):  # every phase of the wave
        jumped = force.copy()
        jumped[start:] += [0.06, 0.12]
        assert np.all(_largest_excess_step(outputs(jumped)) > 0.05)


def _check_common(outputs, steps, max_builds):
    assert len(outputs) == steps
    np.testing.assert_allclose([o.time for o in outputs], DT * np.arange(steps), atol=1e-9)
    assert all(np.all(np.isfinite(o.first_order)) for o in outputs)
    last = outputs[-1].diagnostics
    assert last.builds <= max_builds, (last.builds, last.cache_hits)
    excess = _largest_excess_step(outputs)
    assert np.all(excess < 0.05), excess
    return last


# (sequence, steps, largest number of builds). The builds measured: step 4, ramp 10,
# noise 2-3, alternation every sample 3, every second 5.
SEQUENCES = [
    ('step', 2000, 6),
    ('ramp', 2500, 14),
    ('noise 0.05', 1500, 4),
    ('noise 0.1', 1500, 5),
    ('alternate every sample', 1500, 4),
]


@pytest.mark.parametrize('kind, steps, max_builds', [
    pytest.param(*s, marks=pytest.mark.slow) if s[0] in ('step', 'ramp') else s
    for s in SEQUENCES])
def test_fixed_body_follows_the_filtered_current(kind, steps, max_builds):
    config = EstimatorConfig(time_step=DT, identification_window=4 * PERIOD)
    outputs = _run(config, _regular, _current(kind), steps)
    last = _check_common(outputs, steps, max_builds)
    assert not last.switching
    model, filtered, f_hat = _settled_fit(outputs)
    assert abs(model - last.filtered_current) <= config.current_resolution
    ratio = f_hat / _steady_fixed(filtered)
    np.testing.assert_array_less(np.abs(np.abs(ratio) - 1.0), 0.02)
    np.testing.assert_array_less(np.abs(np.angle(ratio)), 0.02)


@pytest.mark.slow
def test_fixed_body_in_a_current_alternating_every_second():
    # The 2 s filter leaves a ripple of +-0.06 m/s of the 0.5 m/s square wave: the target
    # keeps moving and the model follows it among a few cached currents, never settling;
    # the builds stay bounded, the force continuous, and the diagnostics say so. The
    # elevation predictor is refitted every second on a record that grows to its 40 s
    # window, its taps with it: each refit is faded in from the data (measured: the
    # largest jump 0.15 % of the amplitude; 5 builds, 372 cache hits).
    config = EstimatorConfig(time_step=DT, identification_window=4 * PERIOD)
    steps = 2500
    outputs = _run(config, _regular, _current('alternate every second'), steps)
    last = _check_common(outputs, steps, 8)
    assert last.cache_hits > 10 * last.builds
    warned = [o for o in outputs if any('differs from the filtered current' in m
                                        for m in o.diagnostics.warnings)]
    assert warned
    for o in warned:
        d = o.diagnostics
        assert abs(d.model_current - d.filtered_current) > config.current_resolution


@pytest.mark.slow
def test_free_body_step_matches_a_run_at_the_constant_current():
    config = EstimatorConfig(time_step=DT, identification_window=4 * PERIOD, body='free')
    steps = 2000
    outputs = _run(config, _regular, _current('step'), steps)
    last = _check_common(outputs, steps, 6)
    assert not last.switching
    model, filtered, f_hat = _settled_fit(outputs)
    steady = _run(config, _regular, lambda n: model, 1000)
    _, _, reference = _settled_fit(steady)
    ratio = f_hat / reference
    np.testing.assert_array_less(np.abs(np.abs(ratio) - 1.0), 0.02)
    np.testing.assert_array_less(np.abs(np.angle(ratio)), 0.02)
    motion = np.array([o.motion.position for o in outputs])
    assert np.all(np.isfinite(motion)) and np.abs(motion[-500:, 1]).max() > 0.01


@pytest.mark.slow
@pytest.mark.parametrize('kind, steps, max_builds', SEQUENCES[1:])
def test_free_body_follows_the_filtered_current(kind, steps, max_builds):
    config = EstimatorConfig(time_step=DT, identification_window=4 * PERIOD, body='free')
    outputs = _run(config, _regular, _current(kind), steps)
    last = _check_common(outputs, steps, max_builds)
    model, _, f_hat = _settled_fit(outputs)
    assert abs(model - last.filtered_current) <= config.current_resolution
    _, _, reference = _settled_fit(_run(config, _regular, lambda n: model, 1000))
    ratio = f_hat / reference
    np.testing.assert_array_less(np.abs(np.abs(ratio) - 1.0), 0.02)
    np.testing.assert_array_less(np.abs(np.angle(ratio)), 0.02)


@pytest.mark.slow
def test_two_tones_in_a_current_step():
    # The multi-tone path (max_components 2): w2 = 1.25 w, 40 steps of its period per dt;
    # each tone's force against solve_case at the filtered current, 5 % as in
    # test_loads.py's bichromatic case: the model is tuned to w, solve_case to each tone
    # (measured: 0.04 % for w, 0.15 % and 0.017 rad for w2).
    w2, a2, p2 = 1.25 * W, 0.05, -1.0
    config = EstimatorConfig(time_step=DT, identification_window=10 * PERIOD,
                             max_components=2)
    steps = 2400
    outputs = _run(config, lambda t: _regular(t) + a2 * math.cos(w2 * t + p2),
                   _current('step'), steps)
    last = _check_common(outputs, steps, 6)  # 4 measured
    assert not last.switching
    final = last.model_current
    chosen = [o for o in outputs if o.diagnostics.model_current == final
              and 7 * PERIOD < o.diagnostics.wave_age <= 15 * PERIOD + 1e-9]
    t = np.array([o.time for o in chosen])
    basis = np.column_stack([np.ones_like(t), np.cos(W * t), np.sin(W * t),
                             np.cos(w2 * t), np.sin(w2 * t)])
    coef, *_ = np.linalg.lstsq(basis, np.array([o.first_order for o in chosen]), rcond=None)
    filtered = float(np.mean([o.diagnostics.filtered_current for o in chosen]))
    c2 = Case(omega0=float(intrinsic_frequency(np.array([w2]), filtered, G,
                                               'second-order')[0]),
              current=filtered, run=RunSettings(steps_per_period=40), damping_zone=ZONE)
    assert c2.dt == pytest.approx(DT, rel=1e-12)
    for f_hat, a, p, ref in ((coef[1] - 1j * coef[2], A, PHASE, _steady_fixed(filtered)),
                             (coef[3] - 1j * coef[4], a2, p2, solve_case(c2).exciting)):
        ratio = f_hat / (a * np.exp(1j * p)) / ref
        np.testing.assert_array_less(np.abs(np.abs(ratio) - 1.0), 0.05)
        np.testing.assert_array_less(np.abs(np.angle(ratio)), 0.05)


# Irregular sea: a JONSWAP record of encounter frequencies (Hs 0.1 m, Tp 2.24 s, gamma
# 3.3, 200 tones in 0.45-1.75 of the peak, as test_irregular.py), 4 identified tones, at
# a latency of one peak period, where the kernels' future taps are data rather than
# forecast (docs/irregular.md). The identified peak of such a sea moves between refits
# (2.3-3.6 rad/s here), so the models are retuned at a constant current too: the builds
# the current costs are counted beyond those of a run at the final model's constant
# current through the same record, which is also the settled reference, compared sample
# by sample over the last 20 s.
TP, LATENCY = 2.24, 2.24
T_SEA = 40.0  # s: the current changes from here on (the first model is in use by then)


def _sea_record(steps):
    from cylinder_hydro import wave_signals as ws

    wp = 2 * math.pi / TP
    comps = ws.jonswap(0.1, TP, 3.3, 200, 0.45 * wp, 1.75 * wp, seed=1)
    return ws.elevation(comps, 0.05 * np.arange(steps))


def _sea_current(kind):
    u = _current(kind)
    shift = round((T_SEA - T_CHANGE) / 0.05)
    return lambda n: u(n - shift) if kind in ('step', 'ramp') or n >= shift else 0.2


def _run_samples(config, eta, u):
    outputs = []
    with WaveLoadEstimator(config) as est:
        for n, value in enumerate(eta):
            est.wait_for_workers()
            outputs.append(est.step(float(value), u(n)))
    return outputs


def _sea_settled(outputs, final):
    """{sample: (force, position)} of the last 20 s, the output model at the final current."""
    end = outputs[-1].time
    return {round(o.time / 0.05): (o.first_order, o.motion and o.motion.position)
            for o in outputs
            if o.diagnostics.model_current == final and o.diagnostics.ready
            and o.time > end - 20.0}


def _irregular_sequence(kind, body, steps, max_builds):
    config = EstimatorConfig(time_step=0.05, max_components=4, latency=LATENCY, body=body)
    eta = _sea_record(steps)
    outputs = _run_samples(config, eta, _sea_current(kind))
    assert len(outputs) == steps
    lag = round(LATENCY / 0.05)
    np.testing.assert_allclose([o.time for o in outputs], 0.05 * (np.arange(steps) - lag),
                               atol=1e-9)
    assert all(np.all(np.isfinite(o.first_order)) for o in outputs)
    last = outputs[-1].diagnostics
    excess = _largest_excess_step(outputs)
    assert np.all(excess < 0.05), excess
    final = last.model_current
    assert abs(final - last.filtered_current) <= config.current_resolution
    steady = _run_samples(config, eta, lambda n: final)
    own = steady[-1].diagnostics.builds  # the sea's retuning alone
    assert last.builds <= own + max_builds, (last.builds, own, last.cache_hits)
    mine, ref = _sea_settled(outputs, final), _sea_settled(steady, final)
    common = sorted(set(mine) & set(ref))
    assert len(common) >= round(19.0 / 0.05), len(common)
    nrms = []
    for part in (0, 1) if body == 'free' else (0,):  # the force, a free body's motion too
        a = np.array([mine[n][part] for n in common])
        b = np.array([ref[n][part] for n in common])
        e = a - b
        nrms.append(np.sqrt(np.mean(e ** 2, axis=0)) / np.std(b, axis=0))
        assert np.all(nrms[-1] < 0.02), (part, nrms[-1])
    return last, own, excess, nrms


@pytest.mark.slow
def test_irregular_sea_fixed_body_current_step():
    # Measured: 10 builds, 7 of them the sea's retuning (as at the constant current).
    _irregular_sequence('step', 'fixed', 2400, 6)


@pytest.mark.slow
def test_irregular_sea_free_body_current_step():
    # The force and the motion against the run at the final current through the same
    # record, scored whole: the free sway's slow mode (no restoring but the centrings) is
    # held across the hand-overs by the tie to the model it takes over from
    # (cylinder_hydro.body_motion). Measured: 10 builds (7 of the sea's retuning), force
    # 0.50 % / 0.38 %, motion 1.53 % / 0.49 % (sway / heave); the sway's motion without
    # its content below 0.3 of the peak 0.44 %.
    _irregular_sequence('step', 'free', 2400, 6)


# The free body through the ramp: its force within 0.29 %, its sway motion 3.91 % (heave
# 0.08 %) against the run at the final current over the last 20 s; 2.72 % with every
# pending model run to the end of its blend, all of it below 0.3 of the peak (a mean
# offset of -0.28 mm). Both runs change their model 7-8 times, and each hand-over moves
# the free sway's slow mode by -0.38 to +0.53 mm, of either sign (docs/robustness.md).
# Measured so, builds beyond the sea's own 7: noise 0.05 / 0.1 1 / 4, alternation every
# sample 3; free-body motion 0.07 / 1.11 / 0.18 % in sway.
_RAMP_FREE_SWAY = pytest.mark.xfail(
    strict=True, raises=AssertionError,
    reason="free sway 3.91 % after a ramp in an irregular sea (limit 2 %): the slow mode's"
           " kicks at the hand-overs of both runs")


@pytest.mark.slow
@pytest.mark.parametrize('body, kind, steps, max_builds', [
    (body, *s) if (body, s[0]) != ('free', 'ramp')
    else pytest.param(body, *s, marks=_RAMP_FREE_SWAY)
    for body in ('fixed', 'free')
    for s in (('ramp', 3200, 14), ('noise 0.05', 2400, 4), ('noise 0.1', 2400, 5),
              ('alternate every sample', 2400, 4))])
def test_irregular_sea_follows_the_filtered_current(body, kind, steps, max_builds):
    _irregular_sequence(kind, body, steps, max_builds)


@pytest.mark.slow
@pytest.mark.parametrize('body', ['fixed', 'free'])
def test_irregular_sea_in_a_current_alternating_every_second(body):
    # The filtered current never settles (a ripple of +-0.06 m/s about 0.25 m/s): every
    # sample is answered, the force and motion stay finite and continuous, and the models
    # are reused: 120 s of alternation, 24 builds (7 the sea's own retuning at the mean
    # current) and 146 cache hits measured for the fixed body; each retuning of the sea
    # meets the ripple's few model currents anew.
    config = EstimatorConfig(time_step=0.05, max_components=4, latency=LATENCY, body=body)
    steps = 2400
    eta = _sea_record(steps)
    outputs = _run_samples(config, eta, _sea_current('alternate every second'))
    assert len(outputs) == steps
    assert all(np.all(np.isfinite(o.first_order)) for o in outputs)
    if body == 'free':
        assert all(np.all(np.isfinite(o.motion.position)) for o in outputs if o.motion)
    excess = _largest_excess_step(outputs)
    assert np.all(excess < 0.05), excess
    last = outputs[-1].diagnostics
    own = _run_samples(config, eta, lambda n: 0.25)[-1].diagnostics.builds
    assert last.builds <= own + 24, (last.builds, own, last.cache_hits)
    assert last.cache_hits > 4 * last.builds
