"""The node's mean drift of an irregular sea in current against offline `drift`.

The sea is a sum of tones a_k cos(w_k t + p_k) of the elevation at the body, x = 0,
w_k the encounter frequency (the frequency the body, fixed in the stream, sees) of a
wave of intrinsic frequency w0_k = intrinsic_frequency(w_k, U) travelling along +x with
the current U. The elevation amplitude a_k is the same in the frame of the body and in
that of the water; only the frequency differs. Its regular-wave mean drift per amplitude
squared D(w0_k, U) is that of the offline run of that wave in that current
(:func:`cylinder_hydro.drift.drift_run` of ``drift_case(w0_k sqrt(R/g), Fn)``, whose
encounter frequency is w_k).

The mean of the second-order force of a sum of tones over a window T is
sum_k a_k^2 D_k plus cross terms a_j a_k cos((w_j -+ w_k) t + ...), which vanish over
T only if every w_j -+ w_k is a multiple of 2 pi / T. A JONSWAP sea of tones equally
spaced in intrinsic frequency is not equally spaced in encounter frequency
(w = w0 + w0^2 U / g), so the tones here are every harmonic n 2 pi / T of the drift
window within the sea's encounter band, the amplitude of each from the spectrum in
intrinsic frequency, a_k^2 = 2 S(w0_k) dw0_k with dw0_k = (2 pi / T) / (dw / dw0): over
the window, a whole number of samples, the node's running mean then holds no cross
term at all.

The offline drift is computed on a grid of intrinsic frequencies across the sea and
interpolated (monotone cubic) to the tones. These runs take minutes each (more for the
free body, whose coefficients are solved first), so the tests are ``-m slow``.
"""

import functools
import math

import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator

from cylinder_hydro import wave_signals as ws
from cylinder_hydro.drift import drift_case, drift_run
from cylinder_hydro.loads import EstimatorConfig, WaveLoadEstimator
from cylinder_hydro.waves import intrinsic_frequency

G = 9.81
R = 1.0  # m: the default hull
DT = 0.05
HS, TP, GAMMA = 0.1, 2.24, 3.3
WP = 2 * math.pi / TP
WINDOW = 80.0  # s: the drift window, the record's period
WARM = 45.0  # s: identification window, first model's build and ramp, and settling
#: Offline grid, intrinsic frequency over the peak's: across the sea's band 0.45-1.75,
#: the fixed body's drift is smooth; the free body's crosses the heave resonance near
#: the peak, where the points are closer.
GRID = {"fixed": np.linspace(0.45, 1.75, 12),
        "free": np.array([0.45, 0.5, 0.6, 0.7, 0.85, 0.92, 1.0, 1.07, 1.15, 1.3, 1.5, 1.75])}


def sea_in_current(U: float, window: float = WINDOW, seed: int = 1) -> list[ws.WaveComponent]:
    """JONSWAP tones at every harmonic of 2 pi / window within the sea's encounter band.

    The band is that of the intrinsic frequencies 0.45-1.75 of the peak in current U
    (m/s); each tone's amplitude (m) is sqrt(2 S(w0) dw0), dw0 the intrinsic-frequency
    width of its encounter interval, and its phase uniform from ``seed``.
    """
    lo, hi = ws.encounter_frequency([0.45 * WP, 1.75 * WP], U)
    dw = 2 * math.pi / window
    w = dw * np.arange(math.ceil(lo / dw), math.floor(hi / dw) + 1)
    w0 = np.atleast_1d(intrinsic_frequency(w, U, G))
    dw0 = dw / (1.0 + 2.0 * w0 * U / G)  # d w / d w0 = 1 + 2 w0 U / g
    a = np.sqrt(2.0 * ws.jonswap_spectrum(w0, HS, TP, GAMMA) * dw0)
    phase = np.random.default_rng(seed).uniform(0.0, 2 * math.pi, len(w0))
    return [ws.WaveComponent(float(x), float(y), float(p)) for x, y, p in zip(a, w0, phase,
                                                                                 strict=True)]


def test_tones_average_every_cross_product_out_over_the_window():
    # The sea's premise: over the window's samples, from any start, the mean of eta^2 is
    # sum a_k^2 / 2 exactly, no cross product left.
    U = 0.1 * math.sqrt(G * R)
    comps = sea_in_current(U)
    t = DT * np.arange(round(WINDOW / DT))
    power = 0.5 * sum(c.amplitude**2 for c in comps)
    eta = ws.elevation(comps, t + 17.3, U)
    assert np.mean(eta**2) == pytest.approx(power, rel=1e-9)


@functools.cache
def offline_drift(fn: float, body: str) -> tuple[np.ndarray, np.ndarray]:
    """Intrinsic frequencies (rad/s) and the offline mean drift [Fx, Fz] per a^2 there."""
    w0 = GRID[body] * WP
    free = body == "free"  # a free run also lasts drift.FREE_BUILD_UP periods more
    mean = [drift_run(drift_case(float(w * math.sqrt(R / G)), fn, free=free), free=free)
            .mean_force for w in w0]
    return w0, np.array(mean)


def node_drift(U: float, body: str, comps, latency: float) -> np.ndarray:
    """Return the node's drift [Fx, Fz] (N, length 1 m) after WARM s and one window of the sea.

    ``current_resolution`` is small so that the model's current is U itself, that of
    the offline runs (the default rounds it to 0.01 m/s).
    """
    n = round(WINDOW / DT)
    eta = ws.elevation(comps, DT * np.arange(round((WARM + latency) / DT) + n), U)
    config = EstimatorConfig(time_step=DT, max_components=4, body=body, drift_window=n * DT,
                             current_resolution=1e-6, latency=latency)
    with WaveLoadEstimator(config) as est:
        for value in eta:
            est.wait_for_workers()
            out = est.step(float(value), U)
    assert out.diagnostics.ready and out.drift is not None
    return out.drift


#: A latency beyond the kernels' future span in this current (9.2 s): nothing forecast.
NO_FORECAST = 10.0


@pytest.mark.slow
@pytest.mark.parametrize(("fn", "body", "latency"), [
    (0.1, "fixed", 0.0), (0.1, "fixed", NO_FORECAST), (0.05, "fixed", 0.0),
    (0.05, "fixed", NO_FORECAST), (-0.1, "fixed", 0.0), (-0.1, "fixed", NO_FORECAST),
    (0.1, "free", 0.0), (0.1, "free", NO_FORECAST)])
def test_irregular_sea_mean_drift_in_current_is_the_sum_over_components(fn, body, latency):
    # The node's horizontal drift within 5 % of sum_k a_k^2 D(w0_k, U); the vertical mean
    # force is not asserted (the default grid's waterline, docs/irregular.md). The free
    # body at latency 0: 0.983 of the sum with the two predictors (0.958 with the robust
    # one alone; docs/irregular.md).
    U = fn * math.sqrt(G * R)
    comps = sea_in_current(U)
    w0, mean = offline_drift(fn, body)
    w = np.array([c.w0 for c in comps])
    expected = np.array([c.amplitude for c in comps]) ** 2 @ PchipInterpolator(w0, mean)(w)
    drift = node_drift(U, body, comps, latency)
    assert drift[0] == pytest.approx(expected[0], rel=0.05), (drift, expected)
