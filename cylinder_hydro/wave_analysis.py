"""Online identification of the incident wave from an elevation stream.

The stream carries one elevation sample (m) per solver step, at a fixed step
dt (s). Sample n is taken at t_n = t_0 + n dt, t_0 being the time passed with
the first sample (0 when none is passed). Every fit is reported as

    eta(t) ~ mean + sum_j a_j cos(w_j t + p_j),

with a_j in m, w_j the ENCOUNTER frequency in rad/s (the one a body fixed in
the current sees), p_j in rad, wrapped to [-pi, pi], and t on the time axis of
the samples. `cylinder_hydro.waves.intrinsic_frequency` converts w_j to the intrinsic frequency w0
(from which k = w0^2 / g) once the current U is known.

Method. A Hann-windowed, zero-padded FFT locates each frequency to a small
fraction of a bin (quadratic interpolation of the log-magnitude peak); a joint
nonlinear least-squares fit of mean, a_j cos + b_j sin and w_j on the raw,
unwindowed samples then removes what leakage and interpolation leave.
`SpectralDecomposer` repeats this on the residual, adding peaks until none
above its threshold is left. A fixed frequency grid with linear least squares
was rejected: it cannot report a frequency between its grid lines (0.2 % needs
lines far closer than the 2 pi / T resolution of a window of T seconds, and so
close lines make the linear problem ill-conditioned), and it spreads one
sinusoid over several lines, which blurs the peak frequency used to tune the
absorbing conditions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

_MIN_FIT_SAMPLES = 8  # a one-tone fit has 4 unknowns; fewer samples cannot constrain it
_PAD = 4  # FFT length >= 4 x window: the 3-point peak interpolation starts within ~1% of a bin
_TIME_TOLERANCE = 1e-3  # fraction of dt by which an explicit sample time may miss n dt
_WARM_START_QUALITY = 0.2  # a previous fit this good seeds the next one instead of an FFT
_MAX_ITERATIONS = 100  # Levenberg-Marquardt steps; a good start converges in under 10
_PASS_ITERATIONS = 10  # per intermediate decomposition pass: it only has to expose the residual
_MIN_DAMPING, _MAX_DAMPING = 1e-12, 1e12  # Marquardt damping range; at the top no step helps
_CONVERGED = 1e-6  # relative decrease of the sum of squares at which a fit stops
_ROUND_OFF = 1e-13  # residual / signal norm at which a fit is exact to round-off
_SEPARATION = 0.5  # least gap between tones of one decomposition, in bins of 2 pi / T
_PEAK_FRACTION = 0.1  # peaks below this share of the largest are left for a later pass:
# Hann side lobes sit at -31 dB (0.03) and must not be taken for waves


@dataclass(frozen=True)
class RegularWaveFit:
    """A regular-wave fit eta(t) ~ mean + amplitude cos(frequency t + phase).

    Attributes
    ----------
    amplitude : float
        a (m).
    frequency : float
        Encounter frequency w (rad/s).
    phase : float
        p (rad), in [-pi, pi], referred to t = 0 of the sample time axis.
    mean : float
        Offset of the samples (m).
    quality : float
        rms residual of the fit / amplitude (dimensionless, inf for a zero
        amplitude); about the noise-to-amplitude ratio for a good fit.
    span : float
        Length of the data fitted (s): number of samples x dt.
    t_end : float
        Time of the last sample fitted (s).
    """

    amplitude: float
    frequency: float
    phase: float
    mean: float
    quality: float
    span: float
    t_end: float

    def elevation(self, t):
        """Return the fitted elevation (m) at time(s) `t` (s)."""
        return self.mean + self.amplitude * np.cos(self.frequency * np.asarray(t) + self.phase)


@dataclass(frozen=True)
class SpectralComponent:
    """One fitted component a cos(w t + p).

    Attributes
    ----------
    frequency : float
        Encounter frequency w (rad/s).
    amplitude : float
        a (m).
    phase : float
        p (rad), in [-pi, pi], referred to t = 0 of the sample time axis.
    """

    frequency: float
    amplitude: float
    phase: float


@dataclass(frozen=True)
class SpectralFit:
    """A decomposition eta(t) ~ mean + sum_j a_j cos(w_j t + p_j) of one window.

    Attributes
    ----------
    components : tuple of SpectralComponent
        Sorted by increasing frequency; empty when no oscillation above the
        threshold was found.
    mean : float
        Offset of the samples (m).
    rms_residual : float
        rms of samples minus the fit over the window (m).
    peak_frequency : float or None
        Encounter frequency (rad/s) of the largest-amplitude component, None
        without components.
    span : float
        Length of the window (s): number of samples x dt.
    t_end : float
        Time of the last sample in the window (s).
    """

    components: tuple[SpectralComponent, ...]
    mean: float
    rms_residual: float
    peak_frequency: float | None
    span: float
    t_end: float

    def elevation(self, t):
        """Return the fitted elevation (m) at time(s) `t` (s); a float for scalar `t`."""
        t_arr = np.asarray(t, dtype=float)
        eta = np.full_like(t_arr, self.mean)
        for c in self.components:
            eta += c.amplitude * np.cos(c.frequency * t_arr + c.phase)
        return float(eta) if eta.ndim == 0 else eta


class _SampleWindow:
    """The last `size` samples of a stream at fixed step dt, with their time axis."""

    def __init__(self, dt: float, window_s: float):
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be finite and > 0 s, got {dt}")
        if not (math.isfinite(window_s) and window_s > 0.0):
            raise ValueError(f"window_s must be finite and > 0 s, got {window_s}")
        self.dt = float(dt)
        self.size = int(round(window_s / dt))
        if self.size < _MIN_FIT_SAMPLES:
            raise ValueError(
                f"window_s / dt = {window_s / dt:.1f} samples; need at least {_MIN_FIT_SAMPLES}"
            )
        self._buffer = np.zeros(self.size)
        self.count = 0
        self._t0 = 0.0

    def push(self, sample: float, t: float | None) -> None:
        """Append one sample (m) taken at time `t` (s) or, if None, at t_0 + count dt."""
        value = float(sample)
        if not math.isfinite(value):
            raise ValueError(f"elevation sample must be finite, got {value}")
        t0 = self._t0
        if t is not None:
            t = float(t)
            if not math.isfinite(t):
                raise ValueError(f"sample time must be finite, got {t}")
            if self.count == 0:
                t0 = t
            elif abs(t - (t0 + self.count * self.dt)) > _TIME_TOLERANCE * self.dt:
                raise ValueError(
                    f"sample time {t} s is not t_0 + n dt = {t0 + self.count * self.dt} s: "
                    "samples must come one per step of dt, none missing"
                )
        # State changes only after every check has passed.
        self._t0 = t0
        self._buffer[self.count % self.size] = value
        self.count += 1

    @property
    def full(self) -> bool:
        return self.count >= self.size

    def data(self) -> tuple[float, np.ndarray]:
        """Return (t_first, y): the oldest stored sample's time (s), samples (m) oldest first."""
        m = min(self.count, self.size)
        head = self.count % self.size
        if self.count <= self.size:
            y = self._buffer[:m].copy()
        else:  # np.roll(buffer, -head) without its generic layers: the same values
            y = np.concatenate((self._buffer[head:], self._buffer[:head]))
        return self._t0 + (self.count - m) * self.dt, y

    @property
    def t_last(self) -> float:
        return self._t0 + (self.count - 1) * self.dt


def _centred_axis(n: int, dt: float, t_first: float) -> tuple[float, np.ndarray]:
    """(t_mid, tau): centre time (s) of n samples from t_first and their times from it (s).

    Fitting in tau rather than t keeps w and the phase uncorrelated and the phase
    free of the round-off of w t at large t.
    """
    return t_first + 0.5 * (n - 1) * dt, (np.arange(n) - 0.5 * (n - 1)) * dt


def _hann_peaks(y: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Local maxima of the Hann-windowed amplitude spectrum of `y` (sampled at dt, s).

    Returns (frequency rad/s, amplitude m), largest amplitude first, each peak
    refined by a parabola through the log magnitudes of its three bins (exact
    for a Gaussian lobe, close for the Hann lobe).
    """
    n = y.size
    window = np.hanning(n)
    nfft = _PAD * 2 ** math.ceil(math.log2(n))
    mag = np.abs(np.fft.rfft((y - y.mean()) * window, nfft)) * (2.0 / window.sum())
    k = np.flatnonzero((mag[1:-1] > mag[:-2]) & (mag[1:-1] >= mag[2:])) + 1
    if k.size == 0:
        return np.empty(0), np.empty(0)
    log_mag = np.log(np.maximum(mag, np.finfo(float).tiny))
    lm, l0, lp = log_mag[k - 1], log_mag[k], log_mag[k + 1]
    curvature = lm - 2.0 * l0 + lp
    with np.errstate(divide="ignore", invalid="ignore"):
        delta = np.where(curvature < 0.0, 0.5 * (lm - lp) / curvature, 0.0)
    frequency = (k + delta) * (2.0 * math.pi / (nfft * dt))
    amplitude = np.exp(l0 - 0.25 * (lm - lp) * delta)
    order = np.argsort(-amplitude)
    return frequency[order], amplitude[order]


@dataclass(frozen=True)
class _ToneFit:
    """Least-squares fit mean + sum a_j cos(w_j tau) + b_j sin(w_j tau) and its residual."""

    mean: float
    a: np.ndarray
    b: np.ndarray
    w: np.ndarray
    residual: np.ndarray  # samples minus fit (m)
    at_bound: bool

    @cached_property
    def rms(self) -> float:
        return float(np.sqrt(np.mean(self.residual**2)))

    @property
    def amplitude(self) -> np.ndarray:
        return np.hypot(self.a, self.b)

    def phase(self, t_mid: float) -> np.ndarray:
        """Phases (rad) on the absolute time axis: tau = t - t_mid."""
        local = np.arctan2(-self.b, self.a)
        return np.array([math.remainder(p, 2.0 * math.pi) for p in local - self.w * t_mid])


#: Designs of the last few (time axis, frequencies) pairs and their pseudo-inverses: a
#: sliding window has the same centred axis at every sample, and a steady fit the same
#: frequency, so a refit is one (2m + 1, n) by (n,) product (docs/benchmarks.md, "node").
_DESIGN_CACHE: dict = {}
_DESIGN_CACHE_SIZE = 8


def _design(tau: np.ndarray, w: np.ndarray):
    """(design [1, cos, sin], its pseudo-inverse, cos(w tau), sin(w tau)), cached.

    The pseudo-inverse is that of ``np.linalg.lstsq(design, y, rcond=None)``: singular
    values below eps max(n, 2m + 1) times the largest are dropped.
    """
    key = (tau.tobytes(), w.tobytes())
    entry = _DESIGN_CACHE.get(key)
    if entry is None:
        phase = np.outer(tau, w)
        cos, sin = np.cos(phase), np.sin(phase)
        design = np.hstack([np.ones((tau.size, 1)), cos, sin])
        u, sv, vt = np.linalg.svd(design, full_matrices=False)
        cutoff = np.finfo(float).eps * max(design.shape) * (sv[0] if sv.size else 0.0)
        inverse = np.divide(1.0, sv, out=np.zeros_like(sv), where=sv > cutoff)
        entry = (design, np.ascontiguousarray((vt.T * inverse) @ u.T), cos, sin)
        cache = dict(_DESIGN_CACHE)  # replaced whole: fits run in worker threads too
        while len(cache) >= _DESIGN_CACHE_SIZE:
            del cache[next(iter(cache))]
        cache[key] = entry
        globals()["_DESIGN_CACHE"] = cache
    return entry


def _linear_fit(tau: np.ndarray, y: np.ndarray, w: np.ndarray) -> _ToneFit:
    """Mean and a_j, b_j at fixed frequencies w (rad/s), by linear least squares."""
    design, pseudo_inverse, _, _ = _design(tau, w)
    coef = pseudo_inverse @ y
    m = w.size
    return _ToneFit(
        float(coef[0]), coef[1 : m + 1], coef[m + 1 :], w.copy(), y - design @ coef, False
    )


def _frequency_bounds(
    w: np.ndarray, half_width: float, separation: float
) -> tuple[np.ndarray, np.ndarray]:
    """Return (lower, upper) bounds (rad/s) for tones starting at frequencies w (rad/s).

    Each tone stays within `half_width` of its start and above half of it; tones that
    start at least `separation` apart end so too. Tones much closer than a bin are
    nearly collinear, and the fit could trade them for a pair of large, opposite
    amplitudes; these bounds prevent it.
    """
    if w.size == 1:  # one tone: no neighbours, the same bounds without the sorting
        return np.maximum(w - half_width, 0.5 * w), w + half_width
    order = np.argsort(w)
    ws = w[order]
    lower = np.maximum(ws - half_width, 0.5 * ws)
    upper = ws + half_width
    room = np.maximum(0.5 * (np.diff(ws) - separation), 0.0)
    upper[:-1] = np.minimum(upper[:-1], ws[:-1] + room)
    lower[1:] = np.maximum(lower[1:], ws[1:] - room)
    out_lower, out_upper = np.empty_like(ws), np.empty_like(ws)
    out_lower[order], out_upper[order] = lower, upper
    return out_lower, out_upper


def _fit_tones(
    tau: np.ndarray,
    y: np.ndarray,
    w_init,
    half_width: float,
    separation: float = 0.0,
    max_iterations: int = _MAX_ITERATIONS,
) -> _ToneFit:
    """Joint nonlinear least squares over mean, a_j, b_j and w_j within `_frequency_bounds`.

    Levenberg-Marquardt on unit-norm Jacobian columns; frequencies are projected onto
    their bounds after each step, and held for a step where they sit on a bound the
    gradient pushes them through. It stops when a step lowers the sum of squares by less than
    a relative `_CONVERGED`, the residual reaches round-off or after `max_iterations`.
    Starts from a linear fit at w_init; `at_bound` reports frequencies that ended on a
    bound.
    """
    w_start = np.asarray(w_init, dtype=float)
    m = w_start.size
    lower, upper = _frequency_bounds(w_start, half_width, separation)
    start = _linear_fit(tau, y, w_start)
    x = np.concatenate([[start.mean], start.a, start.b, w_start])
    ones = np.ones((tau.size, 1))

    def trig(x):
        phase = np.outer(tau, x[2 * m + 1 :])
        return np.cos(phase), np.sin(phase)

    def residual(x, cos, sin):
        return x[0] + cos @ x[1 : m + 1] + sin @ x[m + 1 : 2 * m + 1] - y

    def jacobian(x, cos, sin):
        a, b = x[1 : m + 1], x[m + 1 : 2 * m + 1]
        return np.hstack([ones, cos, sin, tau[:, None] * (b * cos - a * sin)])

    # The cosines and sines of the accepted point serve its Jacobian: they are most of
    # the cost of an iteration (docs/benchmarks.md, worker jobs).
    _, _, cos, sin = _design(tau, w_start)
    r = residual(x, cos, sin)
    cost = r @ r
    floor = (_ROUND_OFF * np.linalg.norm(y)) ** 2
    damping = 1e-3
    identity = np.eye(x.size)
    for _ in range(max_iterations):
        if cost <= floor:
            break
        jac = jacobian(x, cos, sin)
        scale = np.linalg.norm(jac, axis=0)
        scale[scale == 0.0] = 1.0
        jac /= scale
        normal, gradient = jac.T @ jac, jac.T @ r
        # A frequency on a bound that the gradient pushes outward is held for this step:
        # clipping its step instead would spoil the others' and stall the iteration.
        w_now, g_w = x[2 * m + 1 :], gradient[2 * m + 1 :]
        outward = ((w_now <= lower) & (g_w > 0.0)) | ((w_now >= upper) & (g_w < 0.0))
        frozen = np.flatnonzero(outward) + 2 * m + 1
        normal[frozen, :] = 0.0
        normal[:, frozen] = 0.0
        gradient[frozen] = 0.0
        while damping < _MAX_DAMPING:
            trial = x + np.linalg.solve(normal + damping * identity, -gradient) / scale
            trial[2 * m + 1 :] = np.clip(trial[2 * m + 1 :], lower, upper)
            trig_trial = trig(trial)
            r_trial = residual(trial, *trig_trial)
            cost_trial = r_trial @ r_trial
            if cost_trial < cost:
                break
            damping *= 10.0
        else:
            break
        decrease = cost - cost_trial
        x, r, cost, (cos, sin) = trial, r_trial, cost_trial, trig_trial
        damping = max(damping / 3.0, _MIN_DAMPING)
        if decrease <= _CONVERGED * (cost + decrease):
            break
    w = x[2 * m + 1 :]
    margin = 1e-6 * (upper - lower)
    at_bound = bool(np.any(w - lower <= margin) or np.any(upper - w <= margin))
    return _ToneFit(float(x[0]), x[1 : m + 1], x[m + 1 : 2 * m + 1], w, -r, at_bound)


class RegularWaveEstimator:
    """Amplitude, encounter frequency and phase of a regular wave from a sample stream.

    Call `push` once per solver step. Every `update_every` samples the last
    `window_s` seconds of samples (fewer during warm-up) are fitted by
    eta(t) ~ mean + a cos(w t + p); see the module docstring for the time axis.

    - `frequency` given: w is that value and a, p, mean come from linear least
      squares.
    - `frequency` None: w comes from the previous fit when that one was good
      (quality <= 0.2) and its refinement stays so, otherwise from the Hann FFT
      peak; in both cases refined jointly with a, p, mean by nonlinear least
      squares. The FFT is O(N log N) for N window samples; the steady warm-started
      updates cost O(N) per Levenberg-Marquardt iteration, a few iterations each.

    Parameters
    ----------
    dt : float
        Sample step (s).
    window_s : float
        Length of the sliding window (s); >= 4 periods gives better than 0.1 %
        in w and 0.5 % in a on a clean sine sampled 20+ times a period.
    frequency : float, optional
        Known encounter frequency (rad/s).
    update_every : int
        Refit every this many samples (>= 1), to bound the cost per step.
    warmup_periods : float
        `ready` waits until the data fitted span this many periods of the
        fitted frequency; a window shorter than that is never ready.
    """

    def __init__(
        self,
        dt: float,
        window_s: float,
        frequency: float | None = None,
        update_every: int = 1,
        warmup_periods: float = 2.0,
    ):
        self._window = _SampleWindow(dt, window_s)
        if frequency is not None and not (math.isfinite(frequency) and frequency > 0.0):
            raise ValueError(f"frequency must be finite and > 0 rad/s, got {frequency}")
        if update_every < 1:
            raise ValueError(f"update_every must be >= 1, got {update_every}")
        if not (math.isfinite(warmup_periods) and warmup_periods > 0.0):
            raise ValueError(f"warmup_periods must be finite and > 0, got {warmup_periods}")
        if frequency is not None and window_s < warmup_periods * 2.0 * math.pi / frequency:
            raise ValueError(
                f"window_s = {window_s} s is shorter than warmup_periods = {warmup_periods} "
                f"periods of {2.0 * math.pi / frequency:.4g} s: the fit would never be ready"
            )
        self._frequency = None if frequency is None else float(frequency)
        self._update_every = int(update_every)
        self._warmup_periods = float(warmup_periods)
        self._fit: RegularWaveFit | None = None

    def push(self, sample: float, t: float | None = None) -> bool:
        """Add one elevation sample (m) at time `t` (s, default t_0 + n dt).

        Returns True when this sample triggered a refit. Raises ValueError for
        a non-finite sample or a time off the fixed-step axis, leaving the
        estimator unchanged.
        """
        self._window.push(sample, t)
        count = self._window.count
        if count < _MIN_FIT_SAMPLES or count % self._update_every != 0:
            return False
        self._fit = self._refit()
        return True

    @property
    def fit(self) -> RegularWaveFit | None:
        """Latest fit (even during warm-up), None before the first or for a flat window."""
        return self._fit

    @property
    def ready(self) -> bool:
        """True once the latest fit spans at least `warmup_periods` of its period."""
        fit = self._fit
        return fit is not None and (
            fit.span * fit.frequency >= 2.0 * math.pi * self._warmup_periods
        )

    def _refit(self) -> RegularWaveFit | None:
        t_first, y = self._window.data()
        t_mid, tau = _centred_axis(y.size, self._window.dt, t_first)
        span = y.size * self._window.dt
        if self._frequency is not None:
            tones = _linear_fit(tau, y, np.array([self._frequency]))
        else:
            tones = self._fit_unknown_frequency(tau, y, 2.0 * math.pi / span)
            if tones is None:
                return None
        amplitude = float(tones.amplitude[0])
        quality = tones.rms / amplitude if amplitude > 0.0 else math.inf
        return RegularWaveFit(
            amplitude=amplitude,
            frequency=float(tones.w[0]),
            phase=float(tones.phase(t_mid)[0]),
            mean=tones.mean,
            quality=quality,
            span=span,
            t_end=self._window.t_last,
        )

    def _fit_unknown_frequency(self, tau, y, bin_width: float) -> _ToneFit | None:
        previous = self._fit
        warm = None
        if previous is not None and previous.quality <= _WARM_START_QUALITY:
            warm = _fit_tones(tau, y, [previous.frequency], bin_width)
            if not warm.at_bound and warm.rms <= _WARM_START_QUALITY * warm.amplitude[0]:
                return warm
        frequency, _ = _hann_peaks(y, self._window.dt)
        if frequency.size == 0:
            return warm
        cold = _fit_tones(tau, y, frequency[:1], bin_width)
        return cold if warm is None or cold.rms <= warm.rms else warm


def decompose_window(
    samples,
    dt: float,
    t0: float = 0.0,
    max_components: int = 20,
    min_amplitude: float = 0.0,
) -> SpectralFit:
    """Decompose equally spaced samples into mean + sum_j a_j cos(w_j t + p_j).

    Passes: take the Hann FFT peaks of the residual that are at least
    `min_amplitude` and at least a tenth of the largest one, more than half a
    bin (2 pi / T, T the window length) from every tone already held; refit all
    tones jointly by nonlinear least squares on the raw samples; repeat until
    no peak qualifies or `max_components` tones are held. Each tone's frequency
    may move by one bin per refit and no two come closer than half a bin. The
    last fit is converged fully; tones that end below `min_amplitude` are then
    dropped and the rest refitted, until none is below.

    Parameters
    ----------
    samples : array_like
        Elevation (m), oldest first, all finite.
    dt : float
        Sample step (s).
    t0 : float
        Time of the first sample (s); phases refer to t = 0 on this axis.
    max_components : int
        Most tones to fit (>= 1).
    min_amplitude : float
        Smallest amplitude kept (m, >= 0).
    """
    y = np.asarray(samples, dtype=float)
    if y.ndim != 1 or y.size < _MIN_FIT_SAMPLES:
        raise ValueError(f"need a 1-D array of at least {_MIN_FIT_SAMPLES} samples")
    if not np.all(np.isfinite(y)):
        raise ValueError("samples must be finite")
    if not (math.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt must be finite and > 0 s, got {dt}")
    if max_components < 1:
        raise ValueError(f"max_components must be >= 1, got {max_components}")
    if not (math.isfinite(min_amplitude) and min_amplitude >= 0.0):
        raise ValueError(f"min_amplitude must be finite and >= 0 m, got {min_amplitude}")
    n = y.size
    t_mid, tau = _centred_axis(n, dt, t0)
    bin_width = 2.0 * math.pi / (n * dt)
    separation = _SEPARATION * bin_width

    tones = _linear_fit(tau, y, np.empty(0))
    while tones.w.size < max_components:
        frequency, amplitude = _hann_peaks(tones.residual, dt)
        if frequency.size == 0:
            break
        floor = max(min_amplitude, _PEAK_FRACTION * amplitude[0])
        held = list(tones.w)
        for f, a in zip(frequency, amplitude, strict=True):
            if len(held) == max_components or a < floor:
                break
            if np.all(np.abs(f - np.asarray(held)) > separation):
                held.append(f)
        if len(held) == tones.w.size:
            break
        tones = _fit_tones(tau, y, held, bin_width, separation, _PASS_ITERATIONS)

    # Converge fully, then drop what fell below min_amplitude and refit until none does.
    w = tones.w
    while True:
        tones = _fit_tones(tau, y, w, bin_width, separation) if w.size else _linear_fit(tau, y, w)
        keep = tones.amplitude >= min_amplitude
        if np.all(keep):
            break
        w = tones.w[keep]

    amplitude = tones.amplitude
    phase = tones.phase(t_mid)
    order = np.argsort(tones.w)
    components = tuple(
        SpectralComponent(float(tones.w[j]), float(amplitude[j]), float(phase[j])) for j in order
    )
    peak = float(tones.w[np.argmax(amplitude)]) if amplitude.size else None
    return SpectralFit(components, tones.mean, tones.rms, peak, n * dt, t0 + (n - 1) * dt)


class SpectralDecomposer:
    """Sliding-window decomposition of an elevation stream into tones.

    Call `push` once per solver step; every `update_every` samples, once the
    window is full, the window is decomposed by `decompose_window`, inside
    `push`. A decomposition is several nonlinear least-squares fits with up to
    3 `max_components` + 1 unknowns on the window: about 0.1 to 0.3 s for 320
    samples and 20 tones on one core (more with multithreaded BLAS on a busy
    machine), so keep `update_every` large.

    Parameters
    ----------
    dt : float
        Sample step (s).
    window_s : float
        Window length (s); tones closer than about 2 pi / window_s rad/s are not
        separated. 8+ periods of the lowest tone resolve a frequency ratio of 1.2.
    max_components : int
        Most tones per decomposition.
    min_amplitude : float
        Smallest amplitude kept (m).
    update_every : int, optional
        Samples between decompositions (default: a quarter of the window).
    """

    def __init__(
        self,
        dt: float,
        window_s: float,
        max_components: int = 20,
        min_amplitude: float = 0.0,
        update_every: int | None = None,
    ):
        self._window = _SampleWindow(dt, window_s)
        if max_components < 1:
            raise ValueError(f"max_components must be >= 1, got {max_components}")
        if not (math.isfinite(min_amplitude) and min_amplitude >= 0.0):
            raise ValueError(f"min_amplitude must be finite and >= 0 m, got {min_amplitude}")
        every = max(1, self._window.size // 4) if update_every is None else int(update_every)
        if every < 1:
            raise ValueError(f"update_every must be >= 1, got {update_every}")
        self._max_components = int(max_components)
        self._min_amplitude = float(min_amplitude)
        self._update_every = every
        self._fit: SpectralFit | None = None

    def push(self, sample: float, t: float | None = None) -> bool:
        """Add one elevation sample (m) at time `t` (s, default t_0 + n dt).

        Returns True when this sample triggered a decomposition. Raises
        ValueError for a non-finite sample or a time off the fixed-step axis,
        leaving the decomposer unchanged.
        """
        self._window.push(sample, t)
        window = self._window
        if not window.full or (window.count - window.size) % self._update_every != 0:
            return False
        t_first, y = window.data()
        self._fit = decompose_window(
            y, window.dt, t_first, self._max_components, self._min_amplitude
        )
        return True

    @property
    def fit(self) -> SpectralFit | None:
        """Latest decomposition, None until the window has filled."""
        return self._fit

    @property
    def ready(self) -> bool:
        """True once a decomposition of a full window exists."""
        return self._fit is not None
