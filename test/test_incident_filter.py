"""Incident filter: kernel design against the exact transfer, the window and its predictor."""

from dataclasses import replace

import numpy as np
import pytest

from cylinder_hydro import wave_signals as ws
from cylinder_hydro.geometry import Hull
from cylinder_hydro.incident_filter import (
    KERNEL_RANK_RTOL,
    PREDICTOR_SPREAD,
    PREDICTOR_WINDOW,
    ROBUST_FLOOR,
    SHARP_FLOOR,
    ElevationWindow,
    Predictor,
    band,
    design_kernels,
    factor_kernels,
    fit_predictor,
    fit_predictors,
    kernel_span,
    predictor_taps,
    response,
    transfer,
    window_operator,
)
from cylinder_hydro.model import ModelSpec, TimeDomainModel

G, DT, W_TUNE = 9.81, 0.05, 2.8


@pytest.fixture(scope="module")
def model():
    return TimeDomainModel(ModelSpec(hull=Hull(1.0, 1.0), omega_e=W_TUNE, dt=DT,
                                     damping_zone=2.5))


def test_kernels_reproduce_the_froude_krylov_force_in_the_band(model):
    span = kernel_span(W_TUNE, 0.0, 1.0, G, DT)
    K = design_kernels(model.incident_vectors, W_TUNE, 0.0, G, "second-order", DT, span, span)
    w = np.linspace(0.3, 1.8, 200) * W_TUNE  # where the seas of the tests have their energy
    exact = transfer(model.incident_vectors, w, 0.0, G, "second-order")
    n = model.grid.size
    fk, fk_kernel = (model.pressure.integrate(h[n:].T).T
                     for h in (exact, response(K, w, DT, span)))
    error = np.max(np.abs(fk_kernel - fk), axis=1) / np.max(np.abs(fk), axis=1)
    assert np.all(error < 0.005), error
    # At U = 0 the incident wave satisfies the free-surface condition: no forcing there.
    fs = np.zeros(K.shape[0], bool)
    fs[model.fs_rows] = True
    assert np.max(np.abs(exact[fs])) < 1e-9 * np.max(np.abs(exact))
    assert np.max(np.abs(K[fs])) < 1e-9 * np.max(np.abs(K))


def test_kernel_factors_are_the_kernels_to_their_rank_tolerance(model):
    span = kernel_span(W_TUNE, 0.0, 1.0, G, DT)
    K = design_kernels(model.incident_vectors, W_TUNE, 0.0, G, "second-order", DT, span, span)
    factors = factor_kernels(K)
    rank = factors.taps.shape[0]
    assert factors.basis.shape == (K.shape[0], rank) and factors.taps.shape[1] == K.shape[1]
    # Band-limited in lag and in point: a few tens of taps' worth, not all of them.
    assert rank < K.shape[1] / 2, rank
    largest = np.linalg.norm(K, 2)
    assert np.linalg.norm(factors.basis @ factors.taps - K, 2) <= 2 * KERNEL_RANK_RTOL * largest
    # Applied to a window: the same fields as the dense kernels.
    window = np.random.default_rng(3).standard_normal(K.shape[1])
    np.testing.assert_allclose(factors.basis @ (factors.taps @ window), K @ window,
                               atol=2 * KERNEL_RANK_RTOL * largest * np.linalg.norm(window))
    # A coarser tolerance keeps fewer singular values, and errs by about that tolerance.
    coarse = factor_kernels(K, rtol=1e-4)
    assert coarse.taps.shape[0] < rank
    error = np.linalg.norm(coarse.basis @ coarse.taps - K, 2) / largest
    assert 1e-6 < error <= 1e-4, error


def test_kernels_at_a_sub_step_give_the_field_before_the_sample_on_one_basis(model):
    # A model of two BEM steps per sample is forced half a sample before it and at it:
    # the field s before the sample is H(w) exp(-i w s) in the convention of the design.
    span, delays = kernel_span(W_TUNE, 0.0, 1.0, G, DT), (DT / 2, 0.0)
    K = design_kernels(model.incident_vectors, W_TUNE, 0.0, G, "second-order", DT, span,
                       span, delays)
    taps = 2 * span + 1
    assert K.shape[1] == 2 * taps
    w = np.linspace(0.3, 1.8, 200) * W_TUNE
    exact = transfer(model.incident_vectors, w, 0.0, G, "second-order")
    n = model.grid.size
    for j, s in enumerate(delays):
        block = K[:, j * taps:(j + 1) * taps]
        fk, fk_kernel = (model.pressure.integrate(h[n:].T).T
                         for h in (exact * np.exp(-1j * w * s), response(block, w, DT, span)))
        error = np.max(np.abs(fk_kernel - fk), axis=1) / np.max(np.abs(fk), axis=1)
        assert np.all(error < 0.005), (s, error)
    # The half-sample delay is a real shift: the two blocks' forces differ by the phase
    # w dt / 2, |1 - exp(-i w dt / 2)| of the force (2.5-12.5 % here).
    first = model.pressure.integrate(response(K[:, :taps], w, DT, span)[n:].T).T
    last = model.pressure.integrate(response(K[:, taps:], w, DT, span)[n:].T).T
    large = np.abs(last) > 0.1 * np.max(np.abs(last), axis=1, keepdims=True)
    shift = np.broadcast_to(2 * np.sin(w * DT / 4), last.shape)
    np.testing.assert_allclose((np.abs(first - last) / np.abs(last))[large], shift[large],
                               rtol=0.05)
    # Factored jointly: one basis, the blocks' taps stacked, each block reproduced; the
    # delay block at 0 is the one-step design itself.
    factors = factor_kernels(K, blocks=2)
    rank = factors.basis.shape[1]
    assert factors.taps.shape == (2 * rank, taps)
    largest = np.linalg.norm(K, 2)
    for j in range(2):
        np.testing.assert_allclose(factors.basis @ factors.taps[j * rank:(j + 1) * rank],
                                   K[:, j * taps:(j + 1) * taps],
                                   atol=2 * KERNEL_RANK_RTOL * largest)
    single = design_kernels(model.incident_vectors, W_TUNE, 0.0, G, "second-order", DT,
                            span, span)
    np.testing.assert_array_equal(K[:, taps:], single)


def test_band_stays_below_the_tau_limit_in_current():
    hi, top = band(W_TUNE, 0.0, G)
    assert hi == pytest.approx(2.2 * W_TUNE) and top > hi
    U = 0.5
    hi, top = band(4.0, U, G)
    assert top <= 0.95 * G / (4 * U) and hi < top


def _estimates(P, record):
    """Return P's estimates, offsets -(back - 1) .. horizon, after the record's last sample."""
    return P.matrix @ record[::-1][:P.matrix.shape[1]]


def test_predictor_is_exact_for_a_regular_wave():
    horizon = 60
    t = DT * np.arange(round(PREDICTOR_WINDOW / DT) + horizon)
    eta = 0.1 * np.cos(2.5 * t + 0.3)
    w_top = band(W_TUNE, 0.0, G)[1]
    P = fit_predictor(eta[:-horizon], horizon, DT, 0.1, w_top)
    assert P.horizon == horizon and P.back == P.matrix.shape[1]
    # The last samples and 3 s ahead within 1 % of the amplitude (0.05 % measured: the
    # ridge's floor, a noise of 0.56 % of the record's rms, costs that much).
    np.testing.assert_allclose(_estimates(P, eta[:-horizon]), eta[-horizon - P.back:],
                               atol=0.01 * 0.1)
    with pytest.raises(ValueError, match="too few"):
        fit_predictor(eta[:50], horizon, DT, 0.1, w_top)


def test_predictor_memory_tells_its_copies_apart_at_fine_sampling():
    # A regular wave sampled at T / 150 (the drift runs' step): 120 taps would span 0.8 of
    # its period, too short to tell the +-7 % copies from the record, and its forecast
    # 4.1 s ahead would be 15 % off. The taps span 2 periods instead, and the last
    # samples and the whole horizon are within 0.5 % of the amplitude (0.1 % measured).
    w = 3.13
    dt = 2 * np.pi / w / 150
    horizon = kernel_span(w, 0.0, 1.0, G, dt)
    t = dt * np.arange(round(PREDICTOR_WINDOW / dt) + horizon)
    eta = 0.1 * np.cos(w * t + 0.3)
    spread = PREDICTOR_SPREAD * w
    P = fit_predictor(eta[:-horizon], horizon, dt, spread, band(w, 0.0, G)[1])
    assert P.back == predictor_taps(dt, spread) and P.back * dt * w >= 2 * 2 * np.pi - 1e-9
    np.testing.assert_allclose(_estimates(P, eta[:-horizon]), eta[-horizon - P.back:],
                               atol=0.005 * 0.1)
    # At 20 Hz and a 2.24 s peak 120 taps already span 2.7 periods: none are added.
    assert predictor_taps(DT, PREDICTOR_SPREAD * 2 * np.pi / 2.24) == 120


def test_forecast_of_a_shifted_sea_is_bounded():
    # Fitted on an 8-tone sea, applied to the same sea with every frequency shifted by
    # 7 % (a current step of 0.25 m/s shifts them by 4-7 %): the forecast at every offset
    # up to the horizon has at most 1.5 times the record's rms (1.03 and 1.03 measured),
    # and up to 1 s ahead it is within 15 % of the record's rms (1.8 % and 4.4 %).
    wp = 2 * np.pi / 2.5
    comps = ws.jonswap(0.2, 2.5, 3.3, 8, 0.8 * wp, 1.5 * wp, seed=0)
    t = DT * np.arange(1600)
    horizon = kernel_span(wp, 0.0, 1.0, G, DT)
    P = fit_predictor(ws.elevation(comps, t)[:800], horizon, DT, PREDICTOR_SPREAD * wp,
                      band(wp, 0.0, G)[1])
    for shift in (0.93, 1.07):
        eta = ws.elevation([replace(c, w0=shift * c.w0) for c in comps], t)
        ends = range(800, len(t) - horizon)
        estimates = np.array([_estimates(P, eta[:n]) for n in ends])
        truth = np.array([eta[n - P.back:n + horizon] for n in ends])
        rms = np.sqrt(np.mean(estimates**2, axis=0)) / np.std(eta)
        assert np.max(rms) <= 1.5, (shift, np.max(rms))
        error = np.sqrt(np.mean((estimates - truth) ** 2, axis=0)) / np.std(eta)
        assert np.max(error[:P.back + 20]) <= 0.15, (shift, np.max(error[:P.back + 20]))


def test_band_limited_estimates_pass_little_above_the_band():
    # A noisy irregular record: the predictor's estimates are filters of the stream.
    # Above twice the kernels' band, where the record holds only its measurement noise,
    # the estimates of the last samples, where data and forecast join, pass at most half
    # of it (0.38 measured), where the data itself would pass it all; the forecasts,
    # which the kernels weigh less the further ahead, up to 2.44 times (at most 2.5).
    wp = 2 * np.pi / 2.24
    comps = ws.jonswap(0.1, 2.24, 3.3, 200, 0.45 * wp, 1.75 * wp, seed=1)
    eta = ws.elevation(comps, DT * np.arange(800))
    eta += 0.001 * np.random.default_rng(0).standard_normal(len(eta))  # 1 % of Hs
    top = band(W_TUNE, 0.0, G)[1]
    P = fit_predictor(eta, 85, DT, PREDICTOR_SPREAD * wp, top)
    w = np.linspace(2.0 * top, np.pi / DT, 400)
    lags = DT * np.arange(P.matrix.shape[1])
    gain = np.max(np.abs(P.matrix @ np.exp(-1j * np.outer(lags, w))), axis=1)
    assert np.max(gain[:P.back]) <= 0.5, np.max(gain[:P.back])
    assert np.max(gain[P.back:]) <= 2.5, np.max(gain[P.back:])


def test_window_is_the_data_at_a_latency_beyond_the_future_span():
    window = ElevationWindow(latency=12, capacity=400, fade=20)
    eta = np.sin(0.3 * np.arange(1000))
    for value in eta[:50]:
        window.push(value)
    assert window.window(past=10, future=10) is not None
    for n, value in enumerate(eta[50:], start=50):
        window.push(value)
        m = n - 12
        np.testing.assert_array_equal(window.window(past=10, future=10), eta[m - 10:m + 11])


def test_new_predictor_is_cross_faded_in():
    # A constant record keeps the predictor's taps fixed: what changes is the predictor.
    window = ElevationWindow(latency=0, capacity=400, fade=20)
    for _ in range(300):
        window.push(1.0)
    assert window.window(past=5, future=5) is None  # future needed, no predictor yet
    taps, back = 60, 3  # rows for the last 3 samples and 5 ahead
    window.set_predictor(Predictor(np.zeros((back + 5, taps)), back, np.zeros(back + 5)))
    for _ in range(20):
        window.push(1.0)
    first = window.window(past=5, future=5)
    np.testing.assert_array_equal(first[:3], 1.0)  # older than the predictor's rows: data
    np.testing.assert_array_equal(first[3:], 0.0)  # the last 3 samples and ahead: estimates
    window.set_predictor(Predictor(np.ones((back + 5, taps)), back, np.zeros(back + 5)))
    estimates = []
    for _ in range(25):
        window.push(1.0)
        estimates.append(window.window(past=5, future=5)[3:])
    estimates = np.array(estimates)  # 60 from 60 taps of 1, faded in over 20 samples
    np.testing.assert_allclose(np.diff(estimates, axis=0)[:19], 60.0 / 20, rtol=1e-12)
    np.testing.assert_allclose(estimates[-1], 60.0, rtol=1e-12)


def _cross_fading_window(rng, latency: int) -> ElevationWindow:
    """Return a window on a random record, fading between two predictors of other reach."""
    window = ElevationWindow(latency=latency, capacity=400, fade=20)
    for value in rng.standard_normal(300):
        window.push(value)
    window.set_predictor(Predictor(rng.standard_normal((8 + 6, 50)), 8, np.zeros(14)))
    for value in rng.standard_normal(25):
        window.push(value)
    window.set_predictor(Predictor(rng.standard_normal((12 + 9, 70)), 12, np.zeros(21)))
    return window


def test_cross_faded_window_is_the_mixed_predictors_estimate():
    # Two predictors of different reach (back, horizon, taps) on a varying record: during
    # the fade the window is what the mixed predictor matrix (`predictor`) estimates.
    rng = np.random.default_rng(5)
    window = _cross_fading_window(rng, latency=2)
    past, future = 15, 8
    for value in rng.standard_normal(22):
        window.push(value)
        P = window.predictor
        recent = window.history(P.matrix.shape[1])[::-1]
        estimates = P.matrix @ recent  # offsets -(back - 1) .. horizon from the newest
        newest = past + window.latency  # index of the newest sample in the window
        expected = np.concatenate([
            window.history(past + window.latency + 1)[:newest - (P.back - 1)],
            estimates[:future - window.latency + P.back]])
        np.testing.assert_allclose(window.window(past, future), expected, rtol=1e-12,
                                   atol=1e-12 * np.max(np.abs(expected)))


def test_predictor_with_more_taps_fades_in_from_the_data():
    # A refit on a longer record (or for another band) has more taps and replaces more of
    # the last samples received: those are faded from the data to the new estimates, as
    # the rest, with no step at the refit.
    window = ElevationWindow(latency=0, capacity=400, fade=20)
    for _ in range(300):
        window.push(1.0)
    window.set_predictor(Predictor(np.zeros((3 + 5, 3)), 3, np.zeros(3 + 5)))
    for _ in range(20):
        window.push(1.0)
    before = window.window(past=8, future=5)
    np.testing.assert_array_equal(before[:6], 1.0)  # data older than the last 3 samples
    np.testing.assert_array_equal(before[6:], 0.0)
    window.set_predictor(Predictor(np.ones((6 + 5, 60)), 6, np.zeros(6 + 5)))
    np.testing.assert_array_equal(window.window(past=8, future=5), before)
    estimates = [before]
    for _ in range(20):
        window.push(1.0)
        estimates.append(window.window(past=8, future=5))
    steps = np.diff(np.array(estimates), axis=0)  # each sample's estimate, linear in the fade
    np.testing.assert_array_equal(steps[:, :3], 0.0)  # older than both: data
    np.testing.assert_allclose(steps[:, 3:6], (60.0 - 1.0) / 20, rtol=1e-12)
    np.testing.assert_allclose(steps[:, 6:], 60.0 / 20, rtol=1e-12)
    np.testing.assert_allclose(estimates[-1][3:], 60.0, rtol=1e-12)


@pytest.mark.parametrize("latency", [0, 3, 12])
def test_fused_coefficients_are_the_window_product(latency):
    # A slot's kernel taps on its own rows of the window of the longest span, through the
    # products fused with each predictor of a cross-fade: the taps times the window.
    rng = np.random.default_rng(7)
    window = _cross_fading_window(rng, latency)
    span, own = 10, 6
    taps = rng.standard_normal((4, 2 * own + 1))
    for value in rng.standard_normal(22):
        window.push(value)
        expected = taps @ window.window(span, span)[span - own:span + own + 1]
        np.testing.assert_allclose(window.coefficients(taps, span, span, span - own), expected,
                                   rtol=1e-12, atol=1e-12 * np.max(np.abs(expected)))


def test_fused_products_given_with_a_predictor_are_used():
    # A predictor's products formed in the worker (`set_predictor`'s `fused`) are the ones
    # `coefficients` applies: equal to its own, and used as given.
    rng = np.random.default_rng(8)
    P = Predictor(rng.standard_normal((8 + 6, 50)), 8, np.zeros(14))
    taps = rng.standard_normal((4, 21))
    windows = [ElevationWindow(latency=2, capacity=400, fade=1) for _ in range(3)]
    operator = window_operator(taps, P, 2, 10, 10, 0)
    zero = (np.zeros_like(operator[0]), operator[1])
    for window, fused in zip(windows, ([], [(taps, 10, 10, 0, operator)],
                                       [(taps, 10, 10, 0, zero)]), strict=True):
        for value in np.sin(0.2 * np.arange(300)):
            window.push(value)
        window.set_predictor(P, fused)
        window.push(0.5)
    own, given, zeroed = (w.coefficients(taps, 10, 10) for w in windows)
    np.testing.assert_array_equal(given, own)
    assert np.any(own != 0.0)
    np.testing.assert_array_equal(zeroed, 0.0)


def _sea_with_a_current_step(step_at: float, n: int = 1600):
    """Elevation at x = 0 of a 200-tone sea (Tp 2.24 s) whose current steps 0 -> 0.25 m/s.

    The step shifts every encounter frequency by w0 U / g, 6-12 % across this sea.
    """
    wp = 2 * np.pi / 2.24
    comps = ws.jonswap(0.1, 2.24, 3.3, 200, 0.45 * wp, 1.75 * wp, seed=1)
    schedule = ws.CurrentSchedule(((0.0, 0.0), (step_at, 0.25)), linear=False)
    return wp, ws.schedule_elevation(comps, DT * np.arange(n), schedule)


def test_sharp_predictor_is_sharper_on_its_sea_and_unbounded_off_it():
    # Fitted on 40 s of a noise-free sea, forecasting the first peak period ahead: the
    # sharp predictor (ridge floor 1e-7) errs by half the robust one's (10^-4.5) on the
    # same sea (0.16 against 0.32 of the record's rms measured), and by three times more
    # once the current has stepped (7.0 against 2.2): why it needs the check.
    step = 60.0
    wp, eta = _sea_with_a_current_step(step)
    horizon, period = kernel_span(wp, 0.0, 1.0, G, DT), round(2.24 / DT)
    robust, sharp = fit_predictors(eta[:800], horizon, DT, PREDICTOR_SPREAD * wp,
                                   band(wp, 0.0, G)[1], (ROBUST_FLOOR, SHARP_FLOOR))
    assert np.all(sharp.ridge <= robust.ridge) and np.min(robust.ridge) >= ROBUST_FLOOR

    def error(P, ends):
        e = [_estimates(P, eta[:n])[P.back:P.back + period] - eta[n:n + period] for n in ends]
        return np.sqrt(np.mean(np.square(e))) / np.std(eta)

    same = range(800, round(step / DT) - period)
    shifted = range(round(step / DT) + 20, round(step / DT) + 200)
    assert error(sharp, same) <= 0.6 * error(robust, same)
    assert error(sharp, shifted) >= 2.0 * error(robust, shifted)


def test_predictors_of_floors_that_choose_alike_are_one():
    # A noisy record asks for ridges above both floors at every offset the predictor
    # forecasts; a floor above every ridge is refused.
    wp = 2 * np.pi / 2.24
    eta = np.random.default_rng(2).standard_normal(800)
    horizon, top = 30, band(wp, 0.0, G)[1]
    robust, sharp = fit_predictors(eta, horizon, DT, PREDICTOR_SPREAD * wp, top,
                                   (ROBUST_FLOOR, SHARP_FLOOR))
    assert np.min(robust.ridge[robust.back:]) > ROBUST_FLOOR
    np.testing.assert_array_equal(sharp.matrix[sharp.back:], robust.matrix[robust.back:])
    alike = fit_predictors(eta, horizon, DT, PREDICTOR_SPREAD * wp, top, (1e-2, 1e-2))
    assert alike[0] is alike[1]
    np.testing.assert_array_equal(fit_predictor(eta, horizon, DT, PREDICTOR_SPREAD * wp, top,
                                                SHARP_FLOOR).matrix, sharp.matrix)
    with pytest.raises(ValueError, match="above the largest ridge"):
        fit_predictor(eta, horizon, DT, PREDICTOR_SPREAD * wp, top, 1.0)


def _checked_window(eta, fit: int, wp: float) -> tuple[ElevationWindow, np.ndarray]:
    """Return a window given both predictors fitted on eta[:fit], and its sharp weights.

    The weights are those after each sample from eta[fit:] is pushed; no refit.
    """
    horizon = kernel_span(wp, 0.0, 1.0, G, DT)
    robust, sharp = fit_predictors(eta[:fit], horizon, DT, PREDICTOR_SPREAD * wp,
                                   band(wp, 0.0, G)[1], (ROBUST_FLOOR, SHARP_FLOOR))
    window = ElevationWindow(latency=0, capacity=1200, fade=20)
    for value in eta[:fit]:
        window.push(value)
    window.set_predictor(robust, sharp=sharp, period=round(2 * np.pi / wp / DT))
    weights = []
    for value in eta[fit:]:
        window.push(value)
        weights.append(window.sharp_weight)
    return window, np.array(weights)


def test_sharp_predictor_is_used_while_its_forecast_holds():
    # On its own sea the sharp predictor is taken into use once its forecast errors have
    # been measured for a peak period, faded in over one, and kept: no chatter. When the
    # current steps, it is handed back to the robust one within a third of a period
    # (0.4-0.6 s measured), faded out over a tenth of one.
    step = 60.0
    wp, eta = _sea_with_a_current_step(step)
    _, weights = _checked_window(eta, 800, wp)
    t = DT * np.arange(800, len(eta))
    period = 2 * np.pi / wp
    before = t < step
    assert np.all(weights[t < 40.0 + period] < 1.0)
    assert np.all(weights[before & (t >= 40.0 + 3 * period)] == 1.0)
    assert np.count_nonzero(np.diff(weights[before] > 0.5)) == 1  # taken once, kept
    after = t[~before][np.argmax(weights[~before] == 0.0)]
    assert after - step <= period / 3, after
    steps = np.abs(np.diff(weights))
    assert np.max(steps) <= 1.0 / (0.1 * period / DT) + 1e-12  # no jump
    assert np.max(steps[before[1:]]) <= 1.0 / (period / DT) + 1e-12


def test_sharp_predictor_is_not_used_on_noise_it_cannot_forecast():
    # White noise of 1 % of Hs on the sea: the sharp predictor's forecasts are the robust
    # one's (cross-validation asks for more than both floors) and its weight stays 0.
    wp, eta = _sea_with_a_current_step(1e3)
    eta = eta + 0.001 * np.random.default_rng(4).standard_normal(len(eta))
    window, weights = _checked_window(eta, 800, wp)
    assert window._checking  # a sharp predictor is given, its last samples' rows differ
    np.testing.assert_array_equal(weights, 0.0)


def test_window_with_a_sharp_predictor_is_the_mixed_predictors_estimate():
    # Robust and sharp, old and new, cross-faded while the sharp weight moves: the window
    # is what the mixed predictor (`predictor`) estimates, and the fused products give
    # the same.
    wp, eta = _sea_with_a_current_step(1e3)
    horizon, top, period = kernel_span(wp, 0.0, 1.0, G, DT), band(wp, 0.0, G)[1], 45
    window = ElevationWindow(latency=2, capacity=1200, fade=20)
    taps = np.random.default_rng(9).standard_normal((4, 2 * horizon + 1))
    past = future = horizon
    weights = []
    for n, value in enumerate(eta[:960]):
        window.push(value)
        if n + 1 >= 800 and (n + 1) % 20 == 0:  # a refit every 20 samples
            robust, sharp = fit_predictors(eta[:n + 1], horizon, DT, PREDICTOR_SPREAD * wp,
                                           top, (ROBUST_FLOOR, SHARP_FLOOR))
            window.set_predictor(robust, sharp=sharp, period=period)
        if n + 1 <= 800 or n % 3:
            continue
        weights.append(window.sharp_weight)
        P = window.predictor
        estimates = P.matrix @ window.history(P.matrix.shape[1])[::-1]
        newest = past + window.latency  # the newest sample's index in the window
        start = max(0, newest - (P.back - 1))  # the first the predictor estimates
        expected = np.concatenate([
            window.history(newest + 1)[:start],
            estimates[P.back - 1 - newest + np.arange(start, past + future + 1)]])
        np.testing.assert_allclose(window.window(past, future), expected, rtol=1e-10,
                                   atol=1e-10 * np.max(np.abs(expected)))
        np.testing.assert_allclose(window.coefficients(taps, past, future), taps @ expected,
                                   rtol=1e-10, atol=1e-10 * np.max(np.abs(taps @ expected)))
    weights = np.array(weights)
    assert np.any((weights > 0.0) & (weights < 1.0)) and weights[-1] == 1.0, weights
