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
window of the elevation history.  Nothing in it is refitted: a new identification of
the wave or a retuned model never puts a jump into the forcing, and any sea in the
band, regular, chirped or irregular, is represented alike.

The kernels are not causal.  A point upstream of x = 0 sees the wave before x = 0
does, and the hull's diffraction forcing spreads the wave's arrival over its group
delay |x| / c_g: the value at sample m needs eta up to m + F (F ``future`` samples).
With a latency of L samples (:class:`ElevationWindow`), the estimate for sample m is
made when sample m + L has arrived; the taps beyond it, F - L of them, are filled by
a linear predictor of the elevation fitted on the stream (:class:`ElevationPredictor`),
refitted off the stepping path and cross-faded between fits.  At L >= F no prediction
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
                   future: int, past: int) -> np.ndarray:
    """FIR kernels of the incident field on a window of elevation samples.

    Weighted least squares in frequency: sum_i K[p, i] exp(-i w (past - i) dt) matches
    H_p(w) times the :func:`taper` of the :func:`band` on a grid of encounter
    frequencies up to the Nyquist frequency, the stop band (target zero) weighted
    :data:`_STOP_WEIGHT`.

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

    Returns
    -------
    np.ndarray of shape (n_points, future + past + 1)
        Column i multiplies eta[m - past + i] (oldest first).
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
    rhs = np.hstack([(H * weight).real, (H * weight).imag]) @ A_real  # (n_points, n_taps)
    return np.linalg.solve(normal, rhs.T).T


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
#: Past taps of the predictor, and their spacing (samples): 6 s of history at 0.05 s.
_PREDICTOR_TAPS = 60
_PREDICTOR_MIN_TAPS = 10
_PREDICTOR_STRIDE = 2
#: Ridge of the predictor's normal equations, relative to their mean diagonal.
_PREDICTOR_RIDGE = 1e-10
#: Frequency shift of the predictor's fit copies over the peak frequency (fit_predictor).
PREDICTOR_SPREAD = 0.035


def _taps(n_samples: int, horizon: int) -> int:
    """Most taps, up to :data:`_PREDICTOR_TAPS`, whose fit on n_samples has rows for them.

    The rows of the fit (with the two shifted copies, three per sample that has its taps
    and targets) must at least number the taps.
    """
    s = _PREDICTOR_STRIDE
    return min(_PREDICTOR_TAPS, int((n_samples - horizon + s) // (s + 1.0 / 3.0)))


def minimum_fit_samples(horizon: int) -> int:
    """Return the fewest samples :func:`fit_predictor` takes for ``horizon`` steps ahead.

    Enough for :data:`_PREDICTOR_MIN_TAPS` taps: a short record is fitted with fewer taps
    (an early, rougher predictor; exact all the same for a regular wave), so that the
    model is forced a few seconds after the start.
    """
    n = horizon + (_PREDICTOR_MIN_TAPS - 1) * _PREDICTOR_STRIDE
    while _taps(n, horizon) < _PREDICTOR_MIN_TAPS:
        n += 1
    return n


def fit_predictor(samples: np.ndarray, horizon: int, dt: float, spread: float) -> np.ndarray:
    """Direct multi-step linear predictor of the elevation, by least squares.

    eta[r + q] ~ sum_o P[q - 1, o] eta[r - stride o] for q = 1 .. horizon, fitted on
    every r of ``samples`` that has its taps and targets, ridge :data:`_PREDICTOR_RIDGE`.
    The least-squares predictor composed with the kernels' future taps is the
    least-squares causal filter of the field (the fit is linear in its target), the
    floor of docs/irregular.md.

    The record is fitted together with its copies shifted in frequency by +-``spread``
    (x cos(spread t) and x sin(spread t), times sqrt 2): fitted on a regular wave
    alone, the predictor is exact for that wave and unbounded for any other, so that
    a wave whose frequency starts to change would be forecast with errors of the
    size of the wave itself; the shifted copies make it hold for frequencies within
    the spread of those in the record.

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

    Returns
    -------
    np.ndarray of shape (horizon, taps)
        Column o multiplies eta[r - stride o]; taps is :data:`_PREDICTOR_TAPS`, or fewer
        for a short record (at least :data:`_PREDICTOR_MIN_TAPS`).
    """
    samples = np.asarray(samples, float)
    p, s = _taps(len(samples), horizon), _PREDICTOR_STRIDE
    if len(samples) < minimum_fit_samples(horizon):
        raise ValueError(f"{len(samples)} samples are too few for a predictor of "
                         f"{p} taps and {horizon} steps ahead")
    rows = np.arange((p - 1) * s, len(samples) - horizon)
    phase = spread * dt * np.arange(len(samples))
    normal, rhs = np.zeros((p, p)), np.zeros((p, horizon))
    for x in (samples, math.sqrt(2.0) * np.cos(phase) * samples,
              math.sqrt(2.0) * np.sin(phase) * samples):
        X = x[rows[:, None] - s * np.arange(p)]
        normal += X.T @ X
        rhs += X.T @ x[rows[:, None] + np.arange(1, horizon + 1)]
    scale = np.trace(normal) / p
    if not scale > 0.0:
        return np.zeros((horizon, p))  # a flat record predicts itself: zero
    normal += _PREDICTOR_RIDGE * scale * np.eye(p)
    return np.linalg.solve(normal, rhs).T


class ElevationWindow:
    """The elevation history around the sample the model steps at, with the future predicted.

    The model steps ``latency`` samples behind the stream: after sample n has arrived it
    steps at m = n - latency, whose kernels need eta[m - past .. m + future].  What has
    not arrived yet (future - latency samples, if positive) is filled in by the current
    predictor (:func:`fit_predictor`); a new predictor is cross-faded in over ``fade``
    samples, so that a refit never puts a jump into the field.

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
        self._old: np.ndarray | None = None
        self._new: np.ndarray | None = None
        self._fading = 0  # samples into the cross-fade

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

    def history(self, n: int) -> np.ndarray:
        """Return the last n samples (m), oldest first (fewer if fewer have arrived); a copy."""
        return self._buffer[max(0, self._end - n):self._end].copy()

    @property
    def predicting(self) -> bool:
        """Whether a predictor has been set."""
        return self._new is not None

    def set_predictor(self, P: np.ndarray) -> None:
        """Start the cross-fade to predictor P (horizon, taps) from the one in use."""
        if self._new is not None and self._fading < self.fade:
            self._old = self._blend()  # a fade in progress goes on from where it is
        else:
            self._old = self._new
        self._new = np.asarray(P, float)
        self._fading = 0

    def _blend(self) -> np.ndarray:
        """Return the predictor in use now: old and new mixed by the cross-fade's progress."""
        new, old = self._new, self._old
        b = self._fading / self.fade
        if old is None or b >= 1.0:
            return new
        q, p = max(new.shape[0], old.shape[0]), max(new.shape[1], old.shape[1])
        out = np.zeros((q, p))
        out[:new.shape[0], :new.shape[1]] += b * new
        out[:old.shape[0], :old.shape[1]] += (1.0 - b) * old
        return out

    def window(self, past: int, future: int) -> np.ndarray | None:
        """Return eta[m - past .. m + future] (m) for m = count - 1 - latency, or None.

        None before sample m - past has arrived, or while samples beyond the newest are
        needed and no predictor has been set.  Those samples come from the predictor
        (zero beyond its horizon, which a model built after the fit may exceed until
        the next one).
        """
        m_end = self._end - self.latency  # buffer index one past m
        if self.count - self.latency - past < 1 or m_end - past - 1 < 0:
            return None
        known = min(future, self.latency)
        out = np.empty(past + future + 1)
        start = m_end - 1 - past
        out[:past + 1 + known] = self._buffer[start:m_end + known]
        missing = future - known
        if missing > 0 and self._new is None:
            return None
        if missing > 0:
            out[past + 1 + known:] = 0.0
            P = self._blend()
            s = _PREDICTOR_STRIDE
            span = (P.shape[1] - 1) * s
            taps = self._buffer[self._end - 1 - span:self._end][::-1][::s]
            q = min(missing, P.shape[0])
            out[past + 1 + known:past + 1 + known + q] = P[:q] @ taps
        return out
