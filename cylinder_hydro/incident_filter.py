"""The incident field as a linear filter of the elevation stream at x = 0.

For a unidirectional, linear, deep-water sea every incident quantity the model and
the second-order force need at a fixed point p (a fixed combination of derivatives
of the incident potential, :class:`~cylinder_hydro.waves.PointPhasors`) is a linear
time-invariant filter of the elevation eta(t) at x = 0.  A tone eta = Re(E e^{i w t})
of encounter frequency w gives value_p = Re(H_p(w) E e^{i w t}) with

    H_p(w) = conj(V_p(k(w), w)) g / w0(w),

V the phasor vector of :class:`~cylinder_hydro.waves.PointPhasors`, k and w0 the wave
number and intrinsic frequency of the wave seen at w in the model's current.  So the
field is value_p[m] = sum_j h_p[j] eta[m - j]: one kernel per point, designed once per
model (:func:`design_kernels`, least squares in frequency over the band the model
resolves, a taper to zero outside it), and a step is one matrix-vector product on a
window of the elevation history (through the matrix's low-rank factors,
:func:`factor_kernels`).  Nothing in it is refitted: a new identification of
the wave or a retuned model never puts a jump into the forcing, and any sea in the
band, regular, chirped or irregular, is represented alike.

The kernels are not causal.  A point upstream of x = 0 sees the wave before x = 0
does, and the hull's diffraction forcing spreads the wave's arrival over its group
delay |x| / c_g: the value at sample m needs eta up to m + F (F ``future`` samples).
With a latency of L samples (:class:`ElevationWindow`), the estimate for sample m is
made when sample m + L has arrived; the taps beyond it, F - L of them, and the last
samples received are filled by a linear predictor of the band-limited elevation fitted
on the stream (:func:`fit_predictor`, :class:`Predictor`), refitted off the stepping
path and cross-faded between fits.  Each refit fits two (:func:`fit_predictors`): a
robust one, whose ridge floor bounds the forecast of a sea it was not fitted on, and a
sharp one, which forecasts a stationary sea about twice as well; the window uses the
sharp one while its forecast errors, measured as the samples arrive, stay below the
robust one's (:class:`ForecastCheck`).  At L >= F no prediction
is needed and the field is the exact linear one up to the kernel design error.

Where it stops working: waves from several directions (the elevation at one point does
not determine the field), steep waves (linear theory), finite depth (k(w) is the
deep-water one), and frequencies outside the design band (filtered out: they do not
force the model).  The prediction at small latency is limited by how predictable the
sea is from its past: exact for a finite sum of tones, 10-15 % force error for a real
record with 1 % measurement noise (docs/irregular.md).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .waves import intrinsic_frequency, wavenumber

#: Upper end of the kernels' pass band over the model's tuning frequency: shorter waves
#: are filtered out (they are left to the damping zones in any case, docs/free_surface.md).
BAND_TOP = 2.2
#: Relative width of the raised-cosine taper above the band.
_TAPER = 0.5
#: Weight of the stop band (target zero) against the pass band in the design.
_STOP_WEIGHT = 0.1
#: Ridge on the kernel taps, relative to the mean diagonal of the normal equations.
_RIDGE = 1e-8
#: Singular values of the kernels kept (:func:`factor_kernels`), relative to the largest:
#: those below it are the design's rounding (they fall to 1e-14 past the first 40-60).
KERNEL_RANK_RTOL = 1e-12


def band(w_tune: float, current: float, g: float) -> tuple[float, float]:
    """Return the pass band's top and the taper's end (rad/s) for a model tuned to w_tune.

    The top is :data:`BAND_TOP` times w_tune (rad/s), the taper ends :data:`_TAPER` of
    it higher; in a current U (m/s) both stay below tau = U w / g = 1/4 (and the
    blocking frequency against the current), where no incident wave exists: the top
    at 0.8 of that limit at most, the taper's end at 0.95.  The band reaches down to
    zero: H is smooth there (the long-wave limit, a hydrostatic pressure), and a taper
    at the low end would need kernels as long as its inverse width.
    """
    hi, top = BAND_TOP * w_tune, BAND_TOP * (1.0 + _TAPER) * w_tune
    if current != 0.0:
        limit = g / (4.0 * abs(current))
        hi, top = min(hi, 0.8 * limit), min(top, 0.95 * limit)
    return hi, top


def taper(w: np.ndarray, hi: float, top: float) -> np.ndarray:
    """Return 1 on [0, hi], a raised cosine down to 0 at top, 0 beyond (w, hi, top rad/s)."""
    w = np.asarray(w, float)
    out = np.zeros_like(w)
    out[w <= hi] = 1.0
    high = (w > hi) & (w < top)
    out[high] = 0.5 + 0.5 * np.cos(np.pi * (w[high] - hi) / (top - hi))
    return out


def transfer(vectors: Callable[[np.ndarray, np.ndarray], np.ndarray], w: np.ndarray,
             current: float, g: float, fs_condition: str) -> np.ndarray:
    """H(w) = conj(V(k(w), w)) g / w0(w) of each point, shape (n_points, len(w)).

    ``vectors(k, w)`` returns the (n_points, n) phasor vectors (PointPhasors.vectors) for
    wave numbers k (rad/m) and encounter frequencies w (rad/s), w > 0.
    """
    w0 = np.atleast_1d(intrinsic_frequency(w, current, g, fs_condition))
    k = np.array([wavenumber(x, current, g, fs_condition) for x in w0])
    return np.conj(vectors(k, np.asarray(w, float))) * (g / w0)


def design_kernels(vectors: Callable[[np.ndarray, np.ndarray], np.ndarray], w_tune: float,
                   current: float, g: float, fs_condition: str, dt: float,
                   future: int, past: int, delays: tuple[float, ...] = (0.0,)) -> np.ndarray:
    """FIR kernels of the incident field on a window of elevation samples.

    Weighted least squares in frequency: sum_i K[p, i] exp(-i w (past - i) dt) matches
    H_p(w) exp(-i w s) times the :func:`taper` of the :func:`band` on a grid of
    encounter frequencies up to the Nyquist frequency, the stop band (target zero)
    weighted :data:`_STOP_WEIGHT`: the field s seconds before the sample, one kernel set
    per delay s of ``delays`` (a model's sub-steps between two samples).

    Parameters
    ----------
    vectors : callable
        (k, w) -> phasor vectors (n_points, n), see :func:`transfer`.
    w_tune : float
        Tuning frequency of the model (rad/s).
    current, g : float
        U (m/s) and gravity (m/s^2).
    fs_condition : str
        Free-surface condition (the dispersion relation).
    dt : float
        Sample interval (s).
    future, past : int
        Samples of the window after and before the sample the field is for.
    delays : tuple of float
        Times s (s) before the sample the fields are for, each in (-dt, dt) (negative:
        after it).

    Returns
    -------
    np.ndarray of shape (n_points, len(delays) * (future + past + 1))
        [K_0 | K_1 | ...], one block per delay; column i of a block multiplies
        eta[m - past + i] (oldest first).
    """
    hi, top = band(w_tune, current, g)
    n_taps = future + past + 1
    w_nyq = math.pi / dt
    w = np.linspace(0.0, w_nyq, 8 * n_taps + 1)[1:]
    gain = taper(w, hi, top)
    passing = gain > 0.0
    Hp = transfer(vectors, w[passing], current, g, fs_condition) * gain[passing]
    H = np.zeros((Hp.shape[0], len(w)), complex)
    H[:, passing] = Hp
    weight = np.where(passing, 1.0, _STOP_WEIGHT)
    lag = past - np.arange(n_taps)
    A = np.exp(-1j * np.outer(w, lag * dt)) * weight[:, None]  # (n_w, n_taps)
    A_real = np.vstack([A.real, A.imag])
    normal = A_real.T @ A_real
    normal += _RIDGE * np.trace(normal) / n_taps * np.eye(n_taps)
    blocks = []
    for s in delays:
        Hs = H * (np.exp(-1j * w * s) * weight)
        rhs = np.hstack([Hs.real, Hs.imag]) @ A_real  # (n_points, n_taps)
        blocks.append(np.linalg.solve(normal, rhs.T).T)
    return np.hstack(blocks)


@dataclass(frozen=True)
class KernelFactors:
    """Kernels K (n_points, n_taps) of :func:`design_kernels` as the product basis @ taps.

    K is band-limited in both its indices (smooth in the point for a fixed lag, a
    band-pass filter of about 2 B T degrees of freedom in the lag), so its numerical rank
    is a few tens against its 150-200 taps and 1,000-1,200 points: basis @ (taps @ window)
    is K @ window in about a third of the operations and of the memory read per step, and
    taps @ window is fused with the elevation predictor
    (:meth:`ElevationWindow.coefficients`).

    Kernels for several sub-steps (:func:`design_kernels` with several delays) share one
    basis: K_j = basis @ taps_j, the blocks taps_j stacked in ``taps``, so that one
    product with the window gives every sub-step's coefficients.

    Attributes
    ----------
    basis : np.ndarray of shape (n_points, rank)
        Left singular vectors times the singular values (units of the field per m).
    taps : np.ndarray of shape (blocks * rank, n_taps)
        Right singular vectors (dimensionless), column i on eta[m - past + i]; rows
        j rank .. (j + 1) rank - 1 are the kernel block j's.
    """

    basis: np.ndarray
    taps: np.ndarray


def factor_kernels(kernels: np.ndarray, rtol: float = KERNEL_RANK_RTOL,
                   blocks: int = 1) -> KernelFactors:
    """Return :class:`KernelFactors` of ``kernels`` to their singular values above ``rtol``.

    ``kernels`` is [K_0 | ... | K_(blocks-1)] (:func:`design_kernels`), factored jointly:
    one basis for all blocks. The singular values left out are below ``rtol`` times the
    largest, so the fields of any window change by less than that fraction of the
    largest response: far below the design's own error against the exact transfer
    (0.5 %, :func:`kernel_span`).
    """
    U, s, Vt = np.linalg.svd(kernels, full_matrices=False)
    rank = max(1, int(np.count_nonzero(s > rtol * s[0])))
    taps = Vt[:rank].reshape(rank, blocks, -1).transpose(1, 0, 2).reshape(blocks * rank, -1)
    return KernelFactors(np.ascontiguousarray(U[:, :rank] * s[:rank]),
                         np.ascontiguousarray(taps))


def response(kernels: np.ndarray, w: np.ndarray, dt: float, past: int) -> np.ndarray:
    """Frequency response (n_points, len(w)) of kernels from :func:`design_kernels`."""
    lag = past - np.arange(kernels.shape[1])
    return kernels @ np.exp(-1j * np.outer(lag * dt, np.asarray(w, float)))


def kernel_span(w_tune: float, current: float, radius: float, g: float, dt: float) -> int:
    """Return the samples of the kernels on each side of their sample (future = past).

    Two parts: the ringing of the band's upper taper, 9.2 / (its width) seconds (3 s at
    w_tune = 2.8 rad/s in still water), and the group delay R / c_g across half the hull
    of the wave at the top of the band, c_g = g / (2 w) (0.6 s there).  Together they
    bring the kernel error on the hull's Froude-Krylov force below 0.5 % of its largest
    value in the band (docs/irregular.md).
    """
    hi, top = band(w_tune, current, g)
    seconds = 9.2 / (top - hi) + radius * 2.0 * hi / g
    return max(1, math.ceil(seconds / dt))


#: Elevation history the predictor is fitted on, at most (s).
PREDICTOR_WINDOW = 40.0
#: Past taps of the predictor, one sample apart (6 s of history at 0.05 s), at least:
#: every estimate it makes is a filter of them, whose response above the kernels' band
#: is penalised, so the taps must resolve the whole frequency range up to Nyquist.
_PREDICTOR_TAPS = 120
_PREDICTOR_MIN_TAPS = 10
#: The predictor's memory (its taps' span, s) times the copies' shift (rad/s), at least
#: (rad): a memory shorter than this cannot tell the copies from the record, and the
#: forecast of the record's own tones is biased (a regular wave 4.1 s ahead: 15 % off
#: for a memory of 0.8 of its period with +-7 % copies, 0.1 % for 2, docs/irregular.md):
#: 2 peak periods at +-7 %.
_PREDICTOR_RESOLUTION = 2.0 * 2.0 * math.pi * 0.07
#: Weight of the response above twice the band in the fit, relative to the mean diagonal
#: of its normal equations: as if the record held white noise of that power fraction
#: there, so that an estimate of the band-limited elevation passes little of it.
_PREDICTOR_STOP_WEIGHT = 1e-2
#: The ridges generalised cross-validation chooses from, relative to the mean diagonal of
#: the normal equations: half decades from :data:`SHARP_FLOOR` to 0.1.
_PREDICTOR_RIDGES = tuple(10.0 ** (k / 2) for k in range(-14, -1))
#: The robust predictor's ridge floor: a measurement noise of 0.56 % of the record's rms,
#: which a noise-free record would not ask for but which bounds the forecast of waves the
#: record does not hold (docs/irregular.md).
ROBUST_FLOOR = 10.0 ** -4.5
#: The sharp predictor's ridge floor: it forecasts a stationary noise-free sea about
#: twice as well, and a sea it was not fitted on up to ten times worse, so it is used
#: only while its measured forecast beats the robust one's (:class:`ForecastCheck`).
SHARP_FLOOR = 1e-7
#: Frequency shift of the predictor's fit copies over the peak frequency (fit_predictor):
#: a frequency shift of up to about this is forecast as the record's own.
PREDICTOR_SPREAD = 0.07


@dataclass(frozen=True)
class Predictor:
    """Linear estimates of the band-limited elevation around the newest sample.

    Row i of ``matrix`` estimates the elevation, band-limited as in
    :func:`fit_predictor`, at offset i - back + 1 samples from the newest (the last
    ``back`` samples and ``horizon`` samples ahead); column j multiplies the sample j
    before the newest.  ``ridge`` holds the relative ridge the fit chose for each row.
    """

    matrix: np.ndarray
    back: int
    ridge: np.ndarray

    @property
    def horizon(self) -> int:
        """Samples ahead of the newest that the predictor estimates."""
        return self.matrix.shape[0] - self.back


def _band_edges(dt: float, w_top: float) -> tuple[float, float, int]:
    """Return the top and stop (rad/s) of :func:`_band_limit` and its half-length h."""
    w_nyq = math.pi / dt
    top = min(w_top, 0.45 * w_nyq)
    stop = min(2.0 * top, 0.9 * w_nyq)
    return top, stop, max(2, math.ceil(1.5 * 2.0 * math.pi / ((stop - top) * dt)))


@lru_cache(maxsize=16)
def _band_limit(dt: float, w_top: float) -> tuple[np.ndarray, float]:
    """Zero-phase FIR (2 h + 1 taps) passing [0, w_top] and stopping above 2 w_top; stop (rad/s).

    A raised-cosine transition from w_top to the stop frequency (2 w_top, at most 0.9 of
    Nyquist), designed by frequency sampling under a Hann window of a few transition
    periods.
    """
    top, stop, h = _band_edges(dt, w_top)
    w = np.linspace(0.0, math.pi / dt, 4096)
    lags = np.arange(-h, h + 1)
    b = np.trapezoid(taper(w, top, stop)[None, :] * np.cos(np.outer(lags * dt, w)), w, axis=1)
    b *= (dt / math.pi) * (0.5 + 0.5 * np.cos(math.pi * lags / (h + 1)))
    return b, stop


def predictor_taps(dt: float, spread: float) -> int:
    """Return the taps of a full predictor for copies shifted by +-``spread`` (rad/s).

    :data:`_PREDICTOR_TAPS`, or more where it spans less than
    :data:`_PREDICTOR_RESOLUTION` / ``spread`` seconds (a fine sampling, a long peak
    period), so that the copies are told apart; at most a quarter of
    :data:`PREDICTOR_WINDOW`.  ``dt`` is the sample interval (s).
    """
    if spread <= 0.0:
        return _PREDICTOR_TAPS
    memory = min(_PREDICTOR_RESOLUTION / spread, PREDICTOR_WINDOW / 4.0)
    return max(_PREDICTOR_TAPS, math.ceil(memory / dt - 1e-9))


def _taps(n_samples: int, horizon: int, half: int, most: int) -> int:
    """Most taps, up to ``most``, whose fit on n_samples has rows for them.

    Rows are the samples with their taps and, for every offset the predictor estimates
    (as many back as taps, ``horizon`` ahead), the ``half`` samples either side that
    band-limit it; with the two shifted copies, three per row, they must number the taps.
    """
    return min(most, int((n_samples - horizon - 2 * half + 1) // (4.0 / 3.0)))


def minimum_fit_samples(horizon: int, dt: float, w_top: float) -> int:
    """Return the fewest samples :func:`fit_predictor` takes for ``horizon`` steps ahead.

    Enough for :data:`_PREDICTOR_MIN_TAPS` taps: a short record is fitted with fewer taps
    (an early, rougher predictor), so that the model is forced a few seconds after the
    start.  ``dt`` (s) and ``w_top`` (rad/s) as for :func:`fit_predictor`.
    """
    half = _band_edges(dt, w_top)[2]
    n = horizon + 2 * half + _PREDICTOR_MIN_TAPS
    while _taps(n, horizon, half, _PREDICTOR_MIN_TAPS) < _PREDICTOR_MIN_TAPS:
        n += 1
    return n


def _stop_band_gram(taps: int, theta: float) -> np.ndarray:
    """Toeplitz (taps, taps): (1 / pi) int_theta^pi cos(t (j - k)) dt, the stop band's energy form.

    c' R c is the energy of the filter c above theta (rad per sample) as a fraction of
    the whole band's: R is the identity for theta = 0.
    """
    d = np.arange(taps, dtype=float)
    c = np.empty(taps)
    c[0] = (math.pi - theta) / math.pi
    c[1:] = -np.sin(theta * d[1:]) / (math.pi * d[1:])
    return c[np.abs(d[:, None] - d[None, :]).astype(int)]


def fit_predictor(samples: np.ndarray, horizon: int, dt: float, spread: float,
                  w_top: float, floor: float = ROBUST_FLOOR) -> Predictor:
    """Linear estimates of the band-limited elevation over the last samples and ahead.

    The target is the elevation band-limited to [0, w_top] (a zero-phase filter tapering
    to zero at 2 w_top, :func:`_band_limit`), at every offset from ``taps`` - 1 samples
    back to ``horizon`` ahead of a row; each is fitted by least squares on the last
    ``taps`` samples, one apart, over every row of ``samples`` that has them.  What the
    kernels are given near the newest sample is then a filter of the stream that passes
    little above the band, so that measurement noise and out-of-band content do not reach
    the model through the junction of data and forecast (docs/irregular.md), and the
    least-squares estimate composed with the kernels is the least-squares causal filter
    of each field (the fit is linear in its target), the floor of docs/irregular.md.

    Regularisation: the filters' response above twice the band is penalised
    (:data:`_PREDICTOR_STOP_WEIGHT`), and each offset's ridge is chosen from
    :data:`_PREDICTOR_RIDGES` not below ``floor`` by generalised cross-validation: a
    noisy record asks for more, a noise-free one for the floor, which bounds the forecast
    of waves the record does not hold (a least-squares predictor fitted on a few tones is
    exact for them and unbounded for others).  The record is fitted together with its
    copies shifted in frequency by +-``spread`` (x cos(spread t) and x sin(spread t),
    times sqrt 2), so that the forecast holds for frequencies within the spread of those
    in the record; the taps span enough time to tell the copies apart
    (:func:`predictor_taps`).

    Parameters
    ----------
    samples : np.ndarray of shape (n,)
        Elevation samples (m), oldest first, n >= :func:`minimum_fit_samples`.
    horizon : int
        Samples ahead, >= 1.
    dt : float
        Sample interval (s).
    spread : float
        Frequency shift of the copies (rad/s), >= 0.
    w_top : float
        Top of the band the estimates pass (rad/s): the kernels' taper end.
    floor : float
        Smallest ridge, relative to the mean diagonal of the normal equations:
        :data:`ROBUST_FLOOR` or :data:`SHARP_FLOOR`.

    Returns
    -------
    Predictor
        ``taps`` rows back (:func:`predictor_taps`, or fewer for a short record, at
        least :data:`_PREDICTOR_MIN_TAPS`) and ``horizon`` ahead.
    """
    return fit_predictors(samples, horizon, dt, spread, w_top, (floor,))[0]


def fit_predictors(samples: np.ndarray, horizon: int, dt: float, spread: float,
                   w_top: float, floors: tuple[float, ...]) -> tuple[Predictor, ...]:
    """:func:`fit_predictor` for each ridge floor of ``floors``, from one fit.

    The normal equations and their eigenvectors are shared: the floors change only which
    ridges cross-validation may choose.
    """
    samples = np.asarray(samples, float)
    b, stop = _band_limit(dt, w_top)
    half = (len(b) - 1) // 2
    n = len(samples)
    if n < minimum_fit_samples(horizon, dt, w_top):
        raise ValueError(f"{n} samples are too few for a predictor of {horizon} steps "
                         f"ahead (at least {minimum_fit_samples(horizon, dt, w_top)})")
    p = _taps(n, horizon, half, predictor_taps(dt, spread))
    offsets = np.arange(1 - p, horizon + 1)
    rows = np.arange(p - 1 + half, n - horizon - half)
    gram, rhs = np.zeros((p, p)), np.zeros((p, len(offsets)))
    energy = np.zeros(len(offsets))
    phase = spread * dt * np.arange(n)
    for x in (samples, math.sqrt(2.0) * np.cos(phase) * samples,
              math.sqrt(2.0) * np.sin(phase) * samples):
        limited = np.convolve(x, b, mode="valid")  # limited[i] is at sample i + half
        X = x[rows[:, None] - np.arange(p)]
        Y = limited[rows[:, None] + offsets - half]
        gram += X.T @ X
        rhs += X.T @ Y
        energy += np.sum(Y**2, axis=0)
    scale = np.trace(gram) / p
    if not scale > 0.0:  # a flat record predicts itself: zero
        return tuple(Predictor(np.zeros((len(offsets), p)), p, np.zeros(len(offsets)))
                     for _ in floors)
    normal = gram + _PREDICTOR_STOP_WEIGHT * scale * _stop_band_gram(p, stop * dt)
    # Generalised cross-validation of each offset's ridge, in the eigenvectors V of the
    # penalised normal equations: (normal + r I)^-1 = V (d + r)^-1 V'.
    d, V = np.linalg.eigh(normal)
    Z, G = V.T @ rhs, V.T @ gram @ V
    count = len(rows)  # the shifted copies add no independent rows
    scores, solutions = [], []
    for ridge in _PREDICTOR_RIDGES:
        inverse = 1.0 / (d + ridge * scale)
        W = Z * inverse[:, None]  # V' C, a column per offset
        residual = energy - 2.0 * np.sum(W * Z, axis=0) + np.sum(W * (G @ W), axis=0)
        scores.append(residual / (count - np.sum(np.diag(G) * inverse)) ** 2)
        solutions.append(W)
    scores, solutions, ridges = np.array(scores), np.array(solutions), np.array(_PREDICTOR_RIDGES)
    fits, chosen = {}, []  # by the ridges chosen: floors that choose alike share one
    for floor in floors:
        allowed = ridges >= floor * (1.0 - 1e-9)
        if not np.any(allowed):
            raise ValueError(f"ridge floor {floor} is above the largest ridge {ridges[-1]}")
        choice = int(np.argmax(allowed)) + np.argmin(scores[allowed], axis=0)
        key = choice.tobytes()
        if key not in fits:
            W = solutions[choice, :, np.arange(len(offsets))]  # (offsets, p)
            fits[key] = Predictor(W @ V.T, p, ridges[choice])
        chosen.append(fits[key])
    return tuple(chosen)


#: Offsets ahead of the newest sample whose forecasts :class:`ForecastCheck` scores, in
#: peak periods (each at least one sample, at most the predictors' horizon): the first
#: period ahead, where the kernels weigh the forecast most.
_CHECK_OFFSETS = (0.0, 0.25, 0.5, 0.75, 1.0)
#: Averaging time of the check's mean-square forecast errors, in peak periods.
_CHECK_PERIODS = 1.0
#: The sharp predictor is handed to the robust one once its mean-square forecast error
#: (of the next sample, or summed over the offsets) reaches SHARP_OFF times the robust
#: one's, and taken back once both are below SHARP_ON times: the gap is the hysteresis.
SHARP_OFF, SHARP_ON = 1.0, 0.5
#: Hand-over times (peak periods): to the robust predictor fast, for a sharp one that has
#: stopped matching the stream may be diverging; back to the sharp one slowly.
_TO_ROBUST, _TO_SHARP = 0.1, 1.0


class ForecastCheck:
    """The weight of the sharp predictor in the window: 1 while its forecast holds, else 0.

    After each sample arrives the sharp and the robust predictor in use forecast the
    samples :data:`_CHECK_OFFSETS` ahead; when a sample arrives, the squared errors of
    the forecasts made for it enter running means (exponential, over
    :data:`_CHECK_PERIODS` peak periods), one per predictor and offset.  Of the two ratios
    sharp / robust, of the next sample's means and of the sums over the offsets, the
    larger decides: the sharp predictor is handed to the robust one once it reaches
    :data:`SHARP_OFF`, and taken back once it is below :data:`SHARP_ON` (after an
    averaging time of samples scored); the weight moves linearly to its target, over
    :data:`_TO_ROBUST` or :data:`_TO_SHARP` peak periods.  The next sample's error is
    the first to show a sea the sharp fit does not hold; the sum weighs the forecast up
    to a period ahead, where the kernels need it.  Both predictors are scored on the same
    samples, so what neither can forecast (measurement noise, content outside the band)
    adds to both alike and only the difference the fits make decides.

    The forecasts come from the predictors' rows at the offsets
    (:meth:`set_predictors`), one product with the newest samples per sample.
    """

    def __init__(self):
        self.weight = 0.0  # of the sharp predictor, 0 .. 1
        self.sharp = False  # the weight's target
        k = len(_CHECK_OFFSETS)
        # Forecasts by the sample they are for: [sample % len, (sharp, robust), offset];
        # NaN where none was made (scored as no change).
        self._ring = np.full((2, 2, k), np.nan)
        self._at = np.zeros((2, 2 * k), int)  # [n % len]: where sample n's forecasts go
        self._mse = np.zeros((2, k))  # [(sharp, robust), offset]
        self._scored = 0  # samples scored
        self._alpha = 1.0
        self._steps = (1.0, 1.0)  # the weight's change per sample, to robust and to sharp
        self._window = 1  # samples scored before a decision
        self._rows: np.ndarray | None = None  # on the newest samples, oldest first
        self._blocks = 1  # pairs of predictors in the rows

    def set_predictors(self, predictors: list[Predictor], period: int) -> None:
        """Forecast with ``predictors`` from now on, on the scale of the peak ``period``.

        ``predictors``: the sharp and the robust predictor in use, then (during a
        cross-fade) the old sharp and robust ones.  ``period`` is the peak period
        (samples): the offsets, the averaging time and the hand-over times follow it.
        """
        period = max(1, int(period))
        horizon = max(1, min(P.horizon for P in predictors))
        offsets = np.clip(np.round(np.array(_CHECK_OFFSETS) * period).astype(int), 1, horizon)
        k = len(offsets)
        if len(self._ring) <= offsets.max():  # forecasts pending are dropped
            self._ring = np.full((2 * offsets.max(), 2, k), np.nan)
        n_ring = len(self._ring)
        # Flat indices in the ring of the forecasts made after sample r (r = n % len): the
        # sharp ones, then the robust ones, for samples r + offsets.
        row = (np.arange(n_ring)[:, None] + offsets[None, :]) % n_ring
        self._at = np.hstack([row * 2 * k + np.arange(k), row * 2 * k + k + np.arange(k)])
        taps = max(P.matrix.shape[1] for P in predictors)
        rows = np.zeros((k * len(predictors), taps))
        for i, P in enumerate(predictors):
            rows[i * k:(i + 1) * k, :P.matrix.shape[1]] = P.matrix[P.back - 1 + offsets]
        self._rows = np.ascontiguousarray(rows[:, ::-1])  # oldest sample first
        self._blocks = len(predictors) // 2
        self._alpha = 1.0 / max(1.0, _CHECK_PERIODS * period)
        self._steps = (1.0 / max(1.0, _TO_ROBUST * period),
                       1.0 / max(1.0, _TO_SHARP * period))
        self._window = max(1, round(_CHECK_PERIODS * period))

    def reset(self) -> None:
        """Use the robust predictor alone: no sharp one is given."""
        self.weight, self.sharp, self._rows = 0.0, False, None

    def push(self, eta: float, n: int, recent: np.ndarray, fade: float) -> float:
        """Score sample n (eta, m), decide, forecast from it; return the sharp weight.

        ``recent`` holds the newest samples, oldest first (at least the rows' taps);
        ``fade`` is the cross-fade's progress, the weight of the first two blocks.
        """
        ring, mse = self._ring, self._mse
        slot = n % len(ring)
        error = ring[slot] - eta
        error *= error
        error -= mse
        np.copyto(error, 0.0, where=np.isnan(error))
        error *= self._alpha
        mse += error
        ring[slot] = np.nan
        self._scored += 1
        if self._scored > self._window:
            sums = mse.sum(axis=1)
            worst = max(mse[0, 0] / max(mse[1, 0], 1e-300), sums[0] / max(sums[1], 1e-300))
            if self.sharp and worst >= SHARP_OFF:
                self.sharp = False
            elif not self.sharp and worst < SHARP_ON:
                self.sharp = True
        if self.sharp:
            self.weight = min(1.0, self.weight + self._steps[1])
        else:
            self.weight = max(0.0, self.weight - self._steps[0])
        forecast = np.dot(self._rows, recent[len(recent) - self._rows.shape[1]:])
        if self._blocks > 1:
            forecast = np.dot((fade, 1.0 - fade), forecast.reshape(2, -1))
        ring.put(self._at[slot], forecast)
        return self.weight


class ElevationWindow:
    """The elevation history around the sample the model steps at, with the future predicted.

    The model steps ``latency`` samples behind the stream: after sample n has arrived it
    steps at m = n - latency, whose kernels need eta[m - past .. m + future].  While some
    of those have not arrived yet (future > latency), the current :class:`Predictor`
    gives the samples ahead and replaces the last ones received by its band-limited
    estimates of them (so that data and forecast join without a step); a new predictor is
    cross-faded in over ``fade`` samples, so that a refit never puts a jump into the field.

    A refit may bring two predictors, the robust one and a sharp one (a lower ridge
    floor); the window then mixes them by the weight of :class:`ForecastCheck`, which
    moves continuously: the sharp one while its measured forecast beats the robust
    one's, else the robust one.

    Parameters
    ----------
    latency : int
        Samples the output lags the stream, >= 0.
    capacity : int
        Samples kept (the kernels' past and the predictor's fit window).
    fade : int
        Samples over which a new predictor replaces the old one, >= 1.
    """

    def __init__(self, latency: int, capacity: int, fade: int):
        self.latency = int(latency)
        self.capacity = int(capacity)
        self.fade = max(1, int(fade))
        self._buffer = np.zeros(2 * self.capacity)
        self._end = 0  # samples in the buffer; the newest at _end - 1
        self.count = 0  # samples received
        self._old: Predictor | None = None
        self._new: Predictor | None = None
        self._old_sharp: Predictor | None = None  # the sharp ones: the robust ones if none
        self._new_sharp: Predictor | None = None
        self._fading = 0  # samples into the cross-fade
        self.check = ForecastCheck()
        self._checking = False  # whether the predictors in use include a sharp one
        # (id(left), id(P)) -> (left, P, left @ A_P) of `coefficients`, while P is in use
        # (the identities held, so that an id is not reused while its entry lives).
        self._fused: dict[tuple[int, int], tuple] = {}

    def push(self, eta: float) -> None:
        """Append one sample (m)."""
        if self._end == len(self._buffer):
            keep = self.capacity
            self._buffer[:keep] = self._buffer[self._end - keep:self._end]
            self._end = keep
        self._buffer[self._end] = eta
        self._end += 1
        self.count += 1
        if self._fading < self.fade:
            self._fading += 1
        if self._checking:
            self.check.push(eta, self.count - 1, self._buffer[:self._end],
                            self._fading / self.fade)

    def history(self, n: int) -> np.ndarray:
        """Return the last n samples (m), oldest first (fewer if fewer have arrived); a copy."""
        return self._buffer[max(0, self._end - n):self._end].copy()

    @property
    def predicting(self) -> bool:
        """Whether a predictor has been set."""
        return self._new is not None

    @property
    def predictor(self) -> Predictor | None:
        """The predictor in use now (all the window mixes, by their weights), or None."""
        return None if self._new is None else _mix(self._in_use())

    @property
    def sharp_weight(self) -> float:
        """The sharp predictor's weight in the window now (0 .. 1, :class:`ForecastCheck`)."""
        return self.check.weight if self._checking else 0.0

    def set_predictor(self, P: Predictor, fused: list[tuple] = (),
                      sharp: Predictor | None = None, sharp_fused: list[tuple] = (),
                      period: int = 1) -> None:
        """Start the cross-fade to predictor P, and the sharp one with it, from those in use.

        ``fused`` holds products of P already formed for :meth:`coefficients`, each
        (left, past, future, first, :func:`window_operator`'s result for P);
        ``sharp_fused`` the same for ``sharp``, a predictor of P's shape fitted with a
        lower ridge floor, which :class:`ForecastCheck` mixes in while its forecast holds
        (none: P alone).  ``period`` is the peak period (samples), the check's scale.
        """
        b = self._fading / self.fade
        if self._new is not None and self._old is not None and b < 1.0:
            # A fade in progress goes on from where it is.
            old = _mix(((self._new, b), (self._old, 1.0 - b)))
            old_sharp = old if self._new_sharp is self._new and self._old_sharp is self._old \
                else _mix(((self._new_sharp, b), (self._old_sharp, 1.0 - b)))
            self._old, self._old_sharp = old, old_sharp
        else:
            self._old, self._old_sharp = self._new, self._new_sharp
        self._new, self._new_sharp = P, (P if sharp is None else sharp)
        self._fading = 0
        kept = (P, self._new_sharp, self._old, self._old_sharp)
        self._fused = {k: v for k, v in self._fused.items() if any(v[1] is x for x in kept)}
        for Q, products in ((P, fused), (sharp, sharp_fused)):
            for left, past, future, first, operator in products:
                self._fused[(id(left), id(Q), past, future, first)] = (left, Q, *operator)
        predictors = [self._new_sharp, P]
        if self._old is not None:
            predictors += [self._old_sharp, self._old]
        self._checking = any(S is not R for S, R in zip(predictors[::2], predictors[1::2],
                                                        strict=True))
        if self._checking:
            self.check.set_predictors(predictors, period)
        else:
            self.check.reset()

    def _in_use(self) -> list[tuple[Predictor, float]]:
        """Return the predictors the window mixes now and their weights (summing to 1).

        The cross-fade's progress b weighs the new pair against the old; within each pair
        the sharp weight s weighs the sharp predictor against the robust one.
        """
        b, s = self._fading / self.fade, self.sharp_weight
        pairs = [(self._new, self._new_sharp, 1.0)]
        if self._old is not None and b < 1.0:
            pairs = [(self._new, self._new_sharp, b), (self._old, self._old_sharp, 1.0 - b)]
        out = []
        for robust, sharp, weight in pairs:
            if s < 1.0:
                out.append((robust, weight * (1.0 - s)))
            if s > 0.0:
                out.append((sharp, weight * s))
        return out

    def _terms(self, past: int, future: int) -> tuple | None:
        """Return ((predictor or None, weight), ...) the window mixes, or None before it exists.

        None before sample m - past has arrived (m = count - 1 - latency), or while
        samples beyond the newest are needed and no predictor has been set.
        """
        m_end = self._end - self.latency  # buffer index one past m
        if self.count - self.latency - past < 1 or m_end - past - 1 < 0:
            return None
        if future <= self.latency:
            return ((None, 1.0),)
        if self._new is None:
            return None
        return self._in_use()

    def window(self, past: int, future: int) -> np.ndarray | None:
        """Return eta[m - past .. m + future] (m) for m = count - 1 - latency, or None.

        None before sample m - past has arrived, or while samples beyond the newest are
        needed and no predictor has been set.  Those samples, and the last ones received,
        come from the predictor (zero beyond its horizon, which a model built after the
        fit may exceed until the next one); during a cross-fade the old and the new
        predictor's windows are mixed, which is the mixed predictor's (it is linear).
        """
        n = past + future + 1
        return self.coefficients(np.eye(n), past, future)

    def coefficients(self, left: np.ndarray, past: int, future: int,
                     first: int = 0) -> np.ndarray | None:
        """Return left @ window(past, future)[first:first + w] through fused products.

        ``left`` (k, w) is a fixed matrix on rows ``first`` .. ``first`` + w - 1 of the
        window (a model's kernel factors' ``taps``, on its own span within the window of
        the longest span stepped).  Its product with each predictor in use
        (:func:`window_operator`) is formed at its first use and kept while that
        predictor is, so that a step is one product with the newest samples per
        predictor in the cross-fade.  None when :meth:`window` is.
        """
        terms = self._terms(past, future)
        if terms is None:
            return None
        out, buffer, end = None, self._buffer, self._end
        for P, weight in terms:
            key = (id(left), id(P), past, future, first)
            fused = self._fused.get(key)
            if fused is None or fused[0] is not left or fused[1] is not P:
                fused = (left, P, *window_operator(left, P, self.latency, past, future, first))
                if P is not None:  # without a predictor the operator is a view of left
                    self._fused[key] = fused
            M, lag = fused[2], fused[3]
            term = np.dot(M, buffer[end - lag - M.shape[1]:end - lag])
            if weight != 1.0:
                term *= weight
            if out is None:
                out = term
            else:
                out += term
        return out


def _mix(terms) -> Predictor:
    """Return the predictor that estimates what the window mixes of ((P, weight), ...).

    Each is mixed in as what the window takes from it: behind its ``back`` rows the data
    itself (a unit row), beyond its horizon zero; so a refit with more or fewer taps (a
    growing record, another band) fades in as smoothly as any other.  The weights sum
    to 1.
    """
    terms = [(P, weight) for P, weight in terms if weight != 0.0]
    if len(terms) == 1 and terms[0][1] == 1.0:
        return terms[0][0]
    back = max(P.back for P, _ in terms)
    ahead = max(P.horizon for P, _ in terms)
    taps = max(max(P.matrix.shape[1] for P, _ in terms), back)
    out, ridge = np.zeros((back + ahead, taps)), np.zeros(back + ahead)
    for P, weight in terms:
        rows = slice(back - P.back, back - P.back + P.matrix.shape[0])  # by offset
        out[rows, :P.matrix.shape[1]] += weight * P.matrix
        ridge[rows] = np.maximum(ridge[rows], P.ridge)
        data = np.arange(back - P.back)  # rows older than P's: lag back - 1 - row
        out[data, back - 1 - data] += weight
    return Predictor(out, back, ridge)


def window_operator(left: np.ndarray, P: Predictor | None, latency: int, past: int,
                    future: int, first: int = 0) -> tuple[np.ndarray, int]:
    """Return (left @ A, lag): A maps the newest samples to :meth:`ElevationWindow.window`.

    The window eta[m - past .. m + future] (m), m the newest sample less ``latency``, is
    A @ eta_tail, eta_tail the newest samples (m, oldest first) but the ``lag`` newest:
    the data up to the newest sample, the rows P estimates (offsets -(P.back - 1) ..
    P.horizon from the newest, on its taps newest first) replacing the last ones
    received and the samples ahead, zero beyond its horizon.  P is None when no sample
    ahead is needed (``future`` <= ``latency``): A is then a selection, and the result
    a view of ``left``.  ``left`` (k, w) multiplies the window's rows ``first`` ..
    ``first`` + w - 1; the result is formed on A's structure, without A.
    """
    k, w = left.shape
    if P is None:  # the newest sample is latency - future >= 0 beyond the window's end
        return left, past + latency - (first + w - 1)
    newest = past + latency  # index of the newest sample in the window
    n, taps = past + future + 1, P.matrix.shape[1]
    full = np.zeros((k, n))
    full[:, first:first + w] = left
    start = max(0, newest - (P.back - 1))
    last = min(n, newest + P.horizon + 1)
    L = max(newest + 1, taps)
    out = np.zeros((k, L))
    out[:, L - 1 - newest:L - 1 - newest + start] = full[:, :start]  # data behind P's rows
    row = P.back - 1 - newest
    out[:, L - taps:] += (full[:, start:last] @ P.matrix[start + row:last + row])[:, ::-1]
    # The oldest samples a model of a shorter span than the window's leaves out: zero
    # columns, dropped from the product.
    used = np.flatnonzero(np.any(out != 0.0, axis=0))
    return np.ascontiguousarray(out[:, used[0] if used.size else L:]), 0
