"""The node's estimator in irregular and slowly changing seas, U = 0, against the reference.

The estimator's incident field is a linear filter of the elevation stream
(cylinder_hydro.incident_filter). Its first-order force is scored against the linear
answer built from the independent multipole solution (test/reference): for a sum of
random-phase tones the superposition of the reference's complex exciting forces (or
RAOs), for a chirp or an amplitude step the elevation's Fourier transform times the
same transfer function. Scores are taken after the warm-up: the identification window,
the model's build, its ramp and 15 s more.

Quick cases run by default; the sweep over spectra, peaks, seeds and the free body is
`-m slow`.
"""

import functools
import math

import numpy as np
import pytest
from reference.frequency_domain import solve

from cylinder_hydro import wave_signals as ws
from cylinder_hydro.body_motion import START_PERIODS
from cylinder_hydro.coefficients import harmonic_fit
from cylinder_hydro.figures import offline_exciting_forces
from cylinder_hydro.loads import EstimatorConfig, WaveLoadEstimator

G = 9.81
DT = 0.05
HS = 0.1  # m: far below breaking at every component
WARM_AGE = 15.0  # s the output model has been forced before its force is scored


def _transfer(w, attrs=("exciting_force_sway", "exciting_force_heave")):
    """Return the reference's transfer functions at frequencies w (rad/s), (len(attrs), len(w)).

    Solved on 48 frequencies across the band and interpolated linearly in re and im.
    """
    grid = np.linspace(0.97 * np.min(w), 1.03 * np.max(w), 48)
    solved = [solve(x / math.sqrt(G)) for x in grid]
    out = []
    for attr in attrs:
        f = np.array([getattr(r, attr) for r in solved])
        out.append(np.interp(w, grid, f.real) + 1j * np.interp(w, grid, f.imag))
    return np.array(out)


def _run(eta, body="fixed", latency=0.0, max_components=4, current=0.0):
    """Step an estimator through the elevation samples at ``current`` (m/s); its outputs."""
    config = EstimatorConfig(time_step=DT, max_components=max_components, latency=latency,
                             body=body)
    outputs = []
    with WaveLoadEstimator(config) as est:
        for value in eta:
            est.wait_for_workers()  # as real time gives the workers time: outputs unchanged
            outputs.append(est.step(float(value), current))
    return outputs


def _scored(outputs):
    return [o for o in outputs if o.diagnostics.ready and o.diagnostics.wave_age > WARM_AGE]


def _errors(estimate, reference):
    """Normalised rms error and largest deviation over the rms error, per column."""
    e = estimate - reference
    rms = np.sqrt(np.mean(e**2, axis=0))
    return rms / np.std(reference, axis=0), np.max(np.abs(e), axis=0) / rms


def _sea(tp, gamma, seed, duration):
    """Elevation samples and components of a JONSWAP sea, 200 tones in 0.45-1.75 of the peak."""
    wp = 2 * math.pi / tp
    comps = ws.jonswap(HS, tp, gamma, 200, 0.45 * wp, 1.75 * wp, seed=seed)
    t = DT * np.arange(round(duration / DT))
    return comps, ws.elevation(comps, t)


def _superposition(comps, t, transfer):
    """sum_k Re(H_k a_k exp(i (w_k t + p_k))) of each row of transfer (len(t), n_rows)."""
    a = np.array([c.amplitude * np.exp(1j * c.phase) for c in comps])
    w = np.array([c.w0 for c in comps])
    return np.einsum("jk,k,tk->tj", transfer, a, np.exp(1j * np.outer(t, w))).real


def irregular_force_errors(tp, gamma, seed, latency, duration=90.0):
    """(nrms, max / rms) of [Fx, Fz], fixed body, against the superposed reference."""
    comps, eta = _sea(tp, gamma, seed, duration)
    scored = _scored(_run(eta, latency=latency))
    assert len(scored) >= round(30.0 / DT)
    t = np.array([o.time for o in scored])
    force = np.array([o.first_order for o in scored])
    reference = _superposition(comps, t, _transfer(np.array([c.w0 for c in comps])))
    return _errors(force, reference)


@pytest.mark.parametrize("latency", [0.0, 2.24])
def test_irregular_sea_force_matches_the_superposed_reference(latency):
    # JONSWAP gamma 3.3 at Tp = 2.24 s (peak w sqrt(R/g) = 0.89), 200 random-phase tones.
    nrms, peak = irregular_force_errors(2.24, 3.3, seed=1, latency=latency)
    assert np.all(nrms <= (0.10 if latency == 0.0 else 0.02)), nrms
    assert np.all(peak <= 4.0), peak  # no spikes


def _offline_transfer(w0):
    """Offline regular-wave exciting forces near w0 (rad/s): a function of w, (2, len(w)).

    Diffraction runs (cylinder_hydro.figures.offline_exciting_forces) at 0.85-1.15 w0,
    interpolated linearly: the regular-wave answer of the package's own method, which
    differs from the multipole reference by its discretisation (docs/validation.md).
    """
    grid = np.linspace(0.85, 1.15, 7) * w0
    F = offline_exciting_forces(grid)

    def transfer(w):
        return np.array([np.interp(w, grid, f.real) + 1j * np.interp(w, grid, f.imag)
                         for f in F])

    return transfer


def _linear_response(eta, transfer_of):
    """Exact linear response of each transfer function to a record of samples (DFT, padded)."""
    n = len(eta)
    padded = np.concatenate([eta, np.zeros(n)])
    w = 2 * math.pi * np.fft.rfftfreq(2 * n, DT)
    spectrum = np.fft.rfft(padded)
    H = np.zeros((2, len(w)), complex)
    band = (w > 0.3 * 2.8) & (w < 3 * 2.8)  # the records' content lies well inside
    H[:, band] = transfer_of(w[band])
    return np.fft.irfft(H * spectrum, 2 * n)[:, :n].T


@pytest.mark.parametrize("kind", ["chirp", "step"])
def test_slowly_changing_regular_wave_is_followed_without_spikes(kind):
    # A chirp over +-10 % in 60 s, and an amplitude step 0.05 -> 0.08 m, at w = 2.8 rad/s,
    # against the linear response of the offline regular-wave answer.
    w0, a = 2.8, 0.05
    t = DT * np.arange(round(115.0 / DT))
    if kind == "chirp":
        t0, sweep = 30.0, 60.0  # the frequency moves from 0.9 w0 to 1.1 w0 over [t0, t0 + 60]
        rate = 0.2 * w0 / sweep
        tau = np.clip(t - t0, 0.0, sweep)
        phase = 0.9 * w0 * t + 0.5 * rate * tau**2 + rate * sweep * np.maximum(t - t0 - sweep, 0)
        eta = a * np.cos(phase)
    else:
        t0 = 55.0
        eta = np.where(t < t0, a, 0.08) * np.cos(w0 * t)
    # A step cannot be foreseen: at latency 0 the force is forecast with the old amplitude
    # until the step is in the data (docs/irregular.md has the figures); stepped at a
    # latency beyond the kernels' future span (4.3 s here) nothing is forecast.
    outputs = _run(eta, max_components=1, latency=0.0 if kind == "chirp" else 5.0)
    reference = _linear_response(eta, _offline_transfer(w0))
    end = t[-1] - 5.0  # the reference's last seconds miss the record's continuation
    warm = [o for o in _scored(outputs) if o.time < end]
    index = np.round(np.array([o.time for o in warm]) / DT).astype(int)
    force, ref = np.array([o.first_order for o in warm]), reference[index]
    scale = np.max(np.abs(ref), axis=0)
    after = index * DT >= t0 + 20.0  # one identification window (20 s) after the change
    assert np.sum(after) >= round(15.0 / DT)
    if kind == "chirp":
        # Within 2 % of the force amplitude, before the sweep (the kernels reach 4 s ahead)
        # and after it, of the offline regular-wave answer at each frequency.
        away = after | (index * DT < t0 - 5.0)
        deviation = np.max(np.abs(force[away] - ref[away]), axis=0) / scale
    else:
        # The regular-wave answer of the same estimator, fitted before the step (where it
        # is stationary), scaled to the new amplitude: within 2 % of it after the step.
        before = (index * DT < t0 - 5.0)
        assert np.sum(before) >= round(10.0 / DT)
        _, f_hat = harmonic_fit(index[before] * DT, force[before], w0)
        answer = (0.08 / a) * (f_hat[None, :] * np.exp(1j * w0 * DT * index[after, None])).real
        deviation = np.max(np.abs(force[after] - answer), axis=0) / np.max(np.abs(answer), axis=0)
    assert np.all(deviation <= 0.02), deviation
    # No spikes: followed throughout, the change included. The step's transient is
    # broadband, beyond the offline answer's 0.85-1.15 w0: against the reference's.
    if kind == "step":
        ref = _linear_response(eta, _transfer)[index]
    worst = np.max(np.abs(force - ref), axis=0) / scale
    assert np.all(worst <= 0.05), worst


@pytest.mark.slow
@pytest.mark.parametrize("gamma", [1.0, 3.3])  # gamma 1 is the Pierson-Moskowitz spectrum
@pytest.mark.parametrize("peak", [0.6, 0.9, 1.2])  # w_p sqrt(R/g)
@pytest.mark.parametrize("seed", [2, 3])
@pytest.mark.parametrize("latency_periods", [0.0, 1.0])
def test_irregular_sea_sweep(gamma, peak, seed, latency_periods, request):
    if peak == 1.2 and latency_periods == 1.0 and gamma == 1.0 and seed == 3:
        # nrms 0.70 / 1.52 %, but max / rms 4.22 / 4.94: the last model, tuned to 3.08
        # rad/s, 18 % below the peak (3.76 rad/s), has 41 steps per period of its tuning
        # frequency and so one BEM step per sample, 33 per period of the peak: its heave
        # error is 8 N/m at 87 s. With min_steps_per_period 60 (2 steps per sample for it)
        # the case gives 0.58 / 0.83 % and 3.03 / 3.69. The other three cases: nrms
        # 0.58-0.85 % / 0.89-0.98 %, max / rms 2.69-3.79.
        request.applymarker(pytest.mark.xfail(
            reason="a model tuned 18 % below the peak, one BEM step per sample: heave "
                   "max / rms 4.9", strict=True, raises=AssertionError))
    # At latency 0 the error is the forecast's first second (0.46-0.80 of a peak period at
    # the peak 1.2), which the sharp predictor serves while its forecast holds: measured
    # 5.4-8.3 % (Fx) and 4.8-6.5 % (Fz) at 1.2, 2.0-2.5 / 2.5-3.3 % at 0.9 and
    # 1.0-1.8 / 1.2-2.6 % at 0.6; 11.8-15.2 % / 9.3-11.9 % at 1.2 with the robust
    # predictor alone (docs/irregular.md, "What limits the forecast at the highest peak").
    tp = 2 * math.pi / (peak * math.sqrt(G))
    nrms, ratio = irregular_force_errors(tp, gamma, seed, latency_periods * tp)
    assert np.all(nrms <= (0.10 if latency_periods == 0.0 else 0.02)), nrms
    assert np.all(ratio <= 4.0), ratio


def _without_low_frequencies(error, t, w_low):
    """Return ``error`` (len(t), m) less its least-squares fit by low frequencies.

    The fit is by 1, t and the harmonics of the record below w_low (rad/s): what is left
    is the error's content in the wave band.
    """
    span = t[-1] - t[0]
    w = 2 * math.pi / span * np.arange(1, int(w_low * span / (2 * math.pi)) + 1)
    basis = np.column_stack([np.ones_like(t), t - t.mean(), np.cos(np.outer(t, w)),
                             np.sin(np.outer(t, w))])
    return error - basis @ np.linalg.lstsq(basis, error, rcond=None)[0]


def _past_the_start(outputs):
    """Return the scored outputs of a free body once its start centring has faded out.

    The start centring (cylinder_hydro.body_motion) acts from the first model's ramp and
    fades out over START_PERIODS periods of its tuning frequency after it: the free
    body's warm-up (docs/irregular.md).
    """
    first = next(o for o in outputs if o.diagnostics.ready)
    end = first.time + START_PERIODS * 2 * math.pi / first.diagnostics.tuning_frequency
    return [o for o in _scored(outputs) if o.time >= end]


FREE_TP = 2.24  # s: the free body's sea


@functools.cache
def _free_body_motion(latency):
    """(t, motion, its superposed reference) of the free body in the 100 s sea, past the start."""
    comps, eta = _sea(FREE_TP, 3.3, 1, 100.0)
    scored = _past_the_start(_run(eta, body="free", latency=latency))
    assert len(scored) >= round(30.0 / DT)
    t = np.array([o.time for o in scored])
    motion = np.array([o.motion.position for o in scored])
    raos = _transfer(np.array([c.w0 for c in comps]), ("rao_sway", "rao_heave"))
    return t, motion, _superposition(comps, t, raos)


@pytest.mark.slow
@pytest.mark.parametrize("latency", [0.0, 2.24])
def test_irregular_sea_free_body_motion_matches_the_superposed_raos(latency):
    # The whole motion, the sway's slow content (a mode no RAO holds) included, from the
    # end of the start centring's fade on: 51 s of the 100 s record, four models in turn.
    # Measured, sway / heave: 5.6 % / 3.2 % at latency 0 (max/rms 2.7 / 2.9; 13.4 % /
    # 7.0 % with the robust predictor alone, whose forecast left a slow sway force),
    # 1.14 % / 1.85 % at 2.24 s (max/rms 3.4 / 3.3).
    t, motion, reference = _free_body_motion(latency)
    nrms, ratio = _errors(motion, reference)
    assert np.all(nrms <= (0.10 if latency == 0.0 else 0.02)), nrms
    assert np.all(ratio <= 4.0), ratio


@pytest.mark.slow
def test_irregular_sea_free_body_wave_band_motion_at_latency_0():
    # The same run as the whole motion's at latency 0, less the error's content below 0.3
    # of the peak (the forecast's slow sway): measured 2.6 % / 3.2 %, max/rms 2.9 / 2.9.
    t, motion, reference = _free_body_motion(0.0)
    error = motion - reference
    error[:, 0] = _without_low_frequencies(error[:, [0]], t, 0.3 * 2 * math.pi / FREE_TP)[:, 0]
    rms = np.sqrt(np.mean(error**2, axis=0))
    assert np.all(rms / np.std(reference, axis=0) <= 0.10), rms / np.std(reference, axis=0)
    assert np.all(np.max(np.abs(error), axis=0) <= 4.0 * rms)


@pytest.mark.slow
@pytest.mark.parametrize("body", ["fixed", "free"])
def test_irregular_sea_mean_drift_is_the_sum_over_components(body):
    # 100 tones spaced dw apart: over a drift window of the record's period 2 pi / dw every
    # cross-frequency product averages to zero exactly, so the mean drift is
    # sum_k a_k^2 D(w_k), D the reference's regular-wave drift per amplitude squared.
    tp, wp, n_tones = 2.24, 2 * math.pi / 2.24, 100
    comps = ws.jonswap(HS, tp, 3.3, n_tones, 0.45 * wp, 1.75 * wp, seed=1)
    period = 2 * math.pi / (1.3 * wp / n_tones)
    t = DT * np.arange(round((45.0 + period) / DT) + 5)
    eta = ws.elevation(comps, t)
    config = EstimatorConfig(time_step=DT, max_components=4, body=body,
                             drift_window=round(period / DT) * DT)
    with WaveLoadEstimator(config) as est:
        for value in eta:
            est.wait_for_workers()
            out = est.step(float(value), 0.0)
    assert out.diagnostics.ready and out.drift is not None
    w = np.array([c.w0 for c in comps])
    grid = np.linspace(0.97 * w.min(), 1.03 * w.max(), 48)
    drift = np.interp(w, grid, [getattr(solve(x / math.sqrt(G)), f"drift_force_{body}")
                                for x in grid])
    expected = np.sum(np.array([c.amplitude for c in comps]) ** 2 * drift)
    assert out.drift[0] == pytest.approx(expected, rel=0.05)


@pytest.mark.slow
@pytest.mark.parametrize("latency", [0.0, 2.24])
def test_irregular_sea_in_current_matches_offline_exciting_forces(latency, request):
    # Fn = 0.1: the same sea seen at encounter frequencies, against the superposition of
    # offline diffraction runs (one model per frequency) at 16 encounter frequencies
    # (31 change the scores by 0.07 % at most). Measured: 7.8 % (Fx) and 8.4 % (Fz) at
    # latency 0, the forecast's ridge floor as at U = 0 (7.5-7.7 %, docs/irregular.md);
    # at one peak period 1.4 % and 2.1 %. The kernels reach 9.2 s ahead in this current,
    # so one peak period still forecasts 7 s: at a latency of 10 s, nothing forecast,
    # 1.4 % and 1.6 %, the model's (five tunings, 2.3-3.9 rad/s, step 0.05 s) against
    # offline models at 50 steps a period.
    if latency > 0.0:
        request.applymarker(pytest.mark.xfail(
            reason="measured 1.4 % / 2.1 % at one peak period (limit 2 %): the forecast of "
            "the kernels' 7 s beyond it", strict=True, raises=AssertionError))
    U = 0.1 * math.sqrt(G)
    comps, _ = _sea(2.24, 3.3, 1, 100.0)
    t_all = DT * np.arange(round(100.0 / DT))
    eta = ws.elevation(comps, t_all, U)
    w_e = np.atleast_1d(ws.encounter_frequency([c.w0 for c in comps], U))
    grid = np.linspace(w_e.min(), w_e.max(), 16)
    F = offline_exciting_forces(grid, U)
    H = np.array([np.interp(w_e, grid, f.real) + 1j * np.interp(w_e, grid, f.imag) for f in F])
    scored = _scored(_run(eta, latency=latency, current=U))
    t = np.array([o.time for o in scored])
    a = np.array([c.amplitude * np.exp(1j * c.phase) for c in comps])
    reference = np.einsum("jk,k,tk->tj", H, a, np.exp(1j * np.outer(t, w_e))).real
    nrms, ratio = _errors(np.array([o.first_order for o in scored]), reference)
    assert np.all(nrms <= (0.10 if latency == 0.0 else 0.02)), nrms
    assert np.all(ratio <= 4.0), ratio


@pytest.mark.slow
def test_irregular_sea_free_body_in_current_matches_offline_raos():
    # Fn = 0.1 at a latency of one peak period: the motion against the superposition of
    # eq. (12)'s RAOs from offline solve_case (A, B and exciting force of one model per
    # encounter frequency), on 31 frequencies across the sea and 11 more between them
    # across the heave resonance (on 16 alone the interpolation there is 6.5 % off).
    # Sway scored above 0.3 of the peak, as at U = 0. Measured: 1.5 % (sway), 1.7 %
    # (heave), max/rms 3.3 / 3.1; at latency 0, 8.8 % and 7.3 % (docs/irregular.md).
    from cylinder_hydro.coefficients import Case, solve_case
    from cylinder_hydro.model import TimeDomainModel
    from cylinder_hydro.motions import EquationsOfMotion
    from cylinder_hydro.waves import intrinsic_frequency

    U, tp = 0.1 * math.sqrt(G), 2.24
    comps, _ = _sea(tp, 3.3, 1, 100.0)
    eta = ws.elevation(comps, DT * np.arange(round(100.0 / DT)), U)
    w_e = np.atleast_1d(ws.encounter_frequency([c.w0 for c in comps], U))
    fine = np.linspace(w_e.min(), w_e.max(), 61)
    grid = fine[(np.arange(61) % 2 == 0) | ((fine > 2.2) & (fine < 3.8))]
    raos = []
    for w in grid:
        case = Case(omega0=float(intrinsic_frequency(np.array([w]), U, G)[0]), current=U)
        model = TimeDomainModel(case.model_spec())
        raos.append(EquationsOfMotion.from_coefficients(solve_case(case, model), model).rao())
    H = np.array([np.interp(w_e, grid, r.real) + 1j * np.interp(w_e, grid, r.imag)
                  for r in np.array(raos).T])
    scored = _scored(_run(eta, body="free", latency=tp, current=U))
    assert len(scored) >= round(30.0 / DT)
    t = np.array([o.time for o in scored])
    a = np.array([c.amplitude * np.exp(1j * c.phase) for c in comps])
    reference = np.einsum("jk,k,tk->tj", H, a, np.exp(1j * np.outer(t, w_e))).real
    error = np.array([o.motion.position for o in scored]) - reference
    error[:, 0] = _without_low_frequencies(error[:, [0]], t, 0.3 * 2 * math.pi / tp)[:, 0]
    nrms, ratio = _errors(reference + error, reference)
    assert np.all(nrms <= 0.02), nrms
    assert np.all(ratio <= 4.0), ratio


def noisy_force_errors(gamma, latency, noise=0.01, seed=1, duration=90.0):
    """(nrms, max / rms) of [Fx, Fz] at Tp = 2.24 s with white noise of ``noise`` Hs added."""
    comps, eta = _sea(2.24, gamma, seed, duration)
    rng = np.random.default_rng(100 + seed)
    scored = _scored(_run(eta + noise * HS * rng.standard_normal(len(eta)), latency=latency))
    assert len(scored) >= round(30.0 / DT)
    t = np.array([o.time for o in scored])
    force = np.array([o.first_order for o in scored])
    reference = _superposition(comps, t, _transfer(np.array([c.w0 for c in comps])))
    return _errors(force, reference)


# The best causal linear estimate with this noise (../shared/irregular_limits.md, a 20 s
# filter fitted on 10 minutes of record): [sway, heave] at latency 0 and at one Tp.
NOISY_FLOOR = {(1.0, 0.0): (0.13, 0.15), (3.3, 0.0): (0.10, 0.12),
               (1.0, 2.24): (0.011, 0.014), (3.3, 2.24): (0.008, 0.010)}
#: The node's error over that floor at latency 0, at most: 2.0 measured for gamma 3.3
#: (the floor's filter sees 20 s of history fitted on 10 minutes, the node's 6 s on 40 s).
NOISY_BOUND = 2.5
_AT_TP = pytest.mark.xfail(reason="at one peak period the model's own error dominates: "
                           "1.5 % (Fx) and 2.9 % (Fz) measured for gamma 3.3, floor 0.8 %"
                           " and 1.0 %", strict=False, raises=AssertionError)


@pytest.mark.parametrize("gamma, latency", [
    (3.3, 0.0),
    pytest.param(1.0, 0.0, marks=pytest.mark.slow),
    pytest.param(3.3, 2.24, marks=[pytest.mark.slow, _AT_TP]),
    pytest.param(1.0, 2.24, marks=[pytest.mark.slow, _AT_TP]),
])
def test_noisy_stream_force_is_near_the_causal_floor(gamma, latency):
    # White measurement noise of 1 % of Hs on the elevation: the forecast cannot predict
    # it, and what the kernels are given near the newest sample passes nothing above
    # their band, so the force error stays within NOISY_BOUND of the floor.
    nrms, peak = noisy_force_errors(gamma, latency)
    assert np.all(nrms <= NOISY_BOUND * np.array(NOISY_FLOOR[gamma, latency])), nrms
    assert np.all(peak <= 4.0), peak  # no spikes


def _current_step_run(latency, duration, step_at=16.0):
    """Return (times, force, linear answer) once ready, for the demo's sea and current step.

    8 JONSWAP tones (Hs 0.2 m, Tp 2.5 s), the current stepping 0 -> 0.25 m/s at
    ``step_at`` (s; the demo's 16 s by default), the demo's estimator settings; the
    linear answer is the demo's (offline forces).
    """
    from cylinder_hydro.demo import linear_answer
    from cylinder_hydro.ros.wave_source import make_signal

    comps, schedule = make_signal({
        "kind": "jonswap", "amplitude": 0.1, "frequency": 3.0, "phase": 0.0,
        "amplitude2": 0.06, "frequency2": 3.75, "phase2": 0.0, "hs": 0.2, "tp": 2.5,
        "gamma": 3.3, "n_components": 8, "seed": 0, "current": 0.0,
        "current_schedule": [0.0, 0.0, step_at, 0.25], "current_interpolation": "step"})
    t = DT * np.arange(round(duration / DT))
    eta = ws.schedule_elevation(comps, t, schedule)
    speed = np.asarray(schedule.speed(t), float)
    config = EstimatorConfig(time_step=DT, max_components=6, identification_window=8.0,
                             latency=latency)
    outputs = []
    with WaveLoadEstimator(config, block_on_build=True) as est:
        for value, u in zip(eta, speed, strict=True):
            outputs.append(est.step(float(value), float(u)))
    ready = [o for o in outputs if o.diagnostics.ready]
    index = np.round(np.array([o.time for o in ready]) / DT).astype(int)
    linear, _ = linear_answer(comps, schedule, t)
    return index * DT, np.array([o.first_order for o in ready]), linear[index]


STEP_AFTER = 46.0  # s: the fit window (40 s) holds only the new sea over the last 6 s
#: nrms of the force against the linear answer over the last 6 s, at most (9.9 % in sway
#: and 9.3 % in heave measured for the step at 16 s; 24 % and 15 % 22-28 s after it).
STEP_RECOVERED = 0.10
_LATE_STEP = pytest.mark.xfail(
    reason="the step at 50 s, the fit window full of the old sea: up to 1.53 times the "
           "sway amplitude (limit 1.5), 10.4 % / 9.9 % after recovery (docs/irregular.md)",
    strict=True, raises=AssertionError)


@pytest.mark.parametrize("step_at", [16.0, pytest.param(50.0, marks=[pytest.mark.slow,
                                                                     _LATE_STEP])])
def test_forecast_after_a_change_of_sea_is_bounded_and_recovers(step_at):
    # At latency 0 the forecast fitted on the sea before the current step is used after
    # it, while every encounter frequency shifts by 4-7 %: bounded all the same, and
    # back to the linear answer once the fit window holds the new sea. The demo steps at
    # 16 s, when the fit window holds 16 s of the old sea; at 50 s it is full of it.
    duration = step_at + STEP_AFTER
    t, force, linear = _current_step_run(0.0, duration, step_at)
    amplitude = np.max(np.abs(linear), axis=0)
    assert np.all(np.max(np.abs(force), axis=0) <= 1.5 * amplitude)
    late = t >= duration - 6.0
    assert np.sum(late) >= round(5.0 / DT)
    e = force[late] - linear[late]
    nrms = np.sqrt(np.mean(e**2, axis=0)) / np.std(linear[late], axis=0)
    assert np.all(nrms <= STEP_RECOVERED), nrms


@pytest.mark.slow
def test_sharp_forecast_is_handed_over_when_the_sea_changes():
    # The sweep's sea at the peak 0.9 (gamma 3.3, seed 2), forecast by the sharp predictor,
    # the current stepping 0 -> 0.25 m/s at 45 s (encounter frequencies shifted by
    # 6-12 %). The sharp predictor is handed back to the robust one within a second (0.4 s
    # after the step measured, the weight 0 at 0.65 s), and the force stays within 1.5
    # times the linear answer's amplitude (712 / 530 N measured, 711 / 530 N with the
    # robust predictor alone; handed back on the forecasts up to a period ahead alone,
    # 1.35 s after the step, the force reached 3.9 / 5.9 times its largest before it,
    # docs/irregular.md "Two predictors").
    from cylinder_hydro.demo import linear_answer

    step_at, duration = 45.0, 60.0
    comps, _ = _sea(2 * math.pi / (0.9 * math.sqrt(G)), 3.3, 2, duration)
    t = DT * np.arange(round(duration / DT))
    schedule = ws.CurrentSchedule(((0.0, 0.0), (step_at, 0.25)), linear=False)
    eta = ws.schedule_elevation(comps, t, schedule)
    force, weights = [], []
    with WaveLoadEstimator(EstimatorConfig(time_step=DT, max_components=4)) as est:
        for value, u in zip(eta, np.asarray(schedule.speed(t), float), strict=True):
            est.wait_for_workers()
            force.append(est.step(float(value), float(u)).first_order)
            weights.append(est._forecast.window.sharp_weight)
    force, weights = np.array(force), np.array(weights)
    assert np.all(weights[(t >= step_at - 5.0) & (t < step_at)] == 1.0)
    assert np.all(weights[(t >= step_at + 1.0) & (t < step_at + 10.0)] == 0.0)
    linear, _ = linear_answer(comps, schedule, t)
    after = t >= step_at
    assert np.all(np.max(np.abs(force[after]), axis=0)
                  <= 1.5 * np.max(np.abs(linear[after]), axis=0))
