"""Deterministic incident-wave elevation signals at the body, x = 0.

Conventions (axes fixed to the body, deep water):

- The current U (m/s) flows along +x; every incident wave travels along +x.
- A component has amplitude a (m), intrinsic frequency w0 (rad/s, seen moving
  with the current) and phase p (rad). Its wavenumber is k = w0^2 / g (rad/m)
  and its encounter frequency, the one the body sees, is w = w0 + k U.
- Its elevation is a cos(w t - k x + p), so at the body
  eta(t) = sum_j a_j cos(w_j t + p_j), t in s.
- The solver's linear theory needs tau = U w / g < 1/4, where the dispersion
  relation in current has four real roots. With an opposing current (U < 0) a
  component must also stay below the blocking frequency, 1 + 2 w0 U / g > 0
  (group velocity past the body g / (2 w0) + U > 0), or its energy could not
  reach the body from x < 0. Both are checked; violations raise ValueError.

`elevation` holds U constant over the times it is given; a `CurrentSchedule`
says which U applies when (steps, or ramps with ``linear``), and
`schedule_elevation` is the elevation at the body in a current that changes: each
wave keeps its wavenumber k, its encounter frequency w0 + k U(t) follows the current,
and its phase w0 t + k X(t) + p, X(t) the integral of U, stays continuous.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy import integrate

from cylinder_hydro.physics import WATER
from cylinder_hydro.waves import check_tau

G = WATER.g
"""Default gravitational acceleration (m/s^2)."""

_SIGMA_LOW = 0.07
_SIGMA_HIGH = 0.09


@dataclass(frozen=True)
class WaveComponent:
    """One regular incident wave.

    Attributes
    ----------
    amplitude : float
        Elevation amplitude a (m), >= 0.
    w0 : float
        Intrinsic frequency (rad/s), > 0, seen moving with the current.
    phase : float
        Phase p (rad) of a cos(w t + p) at x = 0, w the encounter frequency.
    """

    amplitude: float
    w0: float
    phase: float = 0.0

    def __post_init__(self) -> None:
        """Reject non-finite values, a negative amplitude and a non-positive w0."""
        if not (math.isfinite(self.amplitude) and self.amplitude >= 0.0):
            raise ValueError(f"amplitude must be finite and >= 0 m, got {self.amplitude}")
        if not (math.isfinite(self.w0) and self.w0 > 0.0):
            raise ValueError(f"w0 must be finite and > 0 rad/s, got {self.w0}")
        if not math.isfinite(self.phase):
            raise ValueError(f"phase must be finite, got {self.phase}")


def encounter_frequency(w0, U: float, g: float = G):
    """Encounter frequency w = w0 + w0^2 U / g of waves travelling along +x.

    Parameters
    ----------
    w0 : float or array_like
        Intrinsic frequency (rad/s), > 0.
    U : float
        Current speed along +x (m/s); negative for an opposing current.
    g : float
        Gravitational acceleration (m/s^2).

    Returns
    -------
    float or np.ndarray
        w (rad/s), a float for scalar `w0`.

    Raises
    ------
    ValueError
        If tau = U w / g >= 1/4, or, for U < 0, if w0 is at or above the
        blocking frequency -g / (2 U).
    """
    w0_arr = np.asarray(w0, dtype=float)
    if np.any(~np.isfinite(w0_arr)) or np.any(w0_arr <= 0.0):
        raise ValueError("w0 must be finite and > 0 rad/s")
    if np.any(1.0 + 2.0 * w0_arr * U / g <= 0.0):
        raise ValueError(
            f"w0 = {float(np.max(w0_arr)):.4f} rad/s is at or above the blocking frequency "
            f"-g / (2 U) = {-g / (2.0 * U):.4f} rad/s of the opposing current U = {U} m/s"
        )
    w = w0_arr + w0_arr**2 * U / g
    check_tau(float(np.ravel(w)[np.argmax(U * np.ravel(w))]), U, g)  # the largest tau
    return float(w) if w.ndim == 0 else w


def regular(a: float, w0: float, phase: float = 0.0) -> list[WaveComponent]:
    """Return a regular wave: amplitude `a` (m), intrinsic frequency `w0` (rad/s), phase (rad)."""
    return [WaveComponent(a, w0, phase)]


def bichromatic(
    a1: float, w01: float, a2: float, w02: float, phase1: float = 0.0, phase2: float = 0.0
) -> list[WaveComponent]:
    """Return two regular waves (amplitudes m, intrinsic frequencies rad/s, phases rad)."""
    return [WaveComponent(a1, w01, phase1), WaveComponent(a2, w02, phase2)]


@functools.lru_cache(maxsize=16)
def _jonswap_shape_integral(gamma: float) -> float:
    """Integral over x = w / wp in (0, inf) of x^-5 exp(-5/4 x^-4) gamma^r(x)."""

    def shape(x: float) -> float:
        sigma = _SIGMA_LOW if x <= 1.0 else _SIGMA_HIGH
        r = math.exp(-((x - 1.0) ** 2) / (2.0 * sigma**2))
        return x**-5 * math.exp(-1.25 * x**-4) * gamma**r

    # Split at the peak, where sigma jumps, so quad sees smooth integrands.
    low, _ = integrate.quad(shape, 0.0, 1.0, epsabs=0.0, epsrel=1e-12, limit=200)
    high, _ = integrate.quad(shape, 1.0, np.inf, epsabs=0.0, epsrel=1e-12, limit=200)
    return low + high


def jonswap_spectrum(w, hs: float, tp: float, gamma: float = 3.3) -> np.ndarray:
    """JONSWAP spectral density S(w) (m^2 s/rad) at intrinsic frequencies w (rad/s).

    S(w) = C hs^2 wp^4 w^-5 exp(-5/4 (wp / w)^4) gamma^r,
    r = exp(-(w - wp)^2 / (2 sigma^2 wp^2)), sigma = 0.07 for w <= wp and 0.09
    above, wp = 2 pi / tp. C is fixed by numerical quadrature so that the zeroth
    moment over (0, inf) is exactly hs^2 / 16 (C = 5/16 for gamma = 1, the
    Pierson-Moskowitz spectrum), rather than by the approximate factor
    1 - 0.287 ln(gamma).

    Parameters
    ----------
    w : float or array_like
        Intrinsic frequency (rad/s), >= 0 (S(0) = 0).
    hs : float
        Significant wave height (m), > 0.
    tp : float
        Peak period (s), > 0.
    gamma : float
        Peak enhancement factor, >= 1.
    """
    _check_sea_state(hs, tp, gamma)
    wp = 2.0 * math.pi / tp
    x = np.asarray(w, dtype=float) / wp
    if np.any(x < 0.0):
        raise ValueError("frequencies must be >= 0 rad/s")
    s = np.zeros_like(x)
    pos = x > 0.0
    xp = x[pos]
    sigma = np.where(xp <= 1.0, _SIGMA_LOW, _SIGMA_HIGH)
    r = np.exp(-((xp - 1.0) ** 2) / (2.0 * sigma**2))
    s[pos] = xp**-5 * np.exp(-1.25 * xp**-4) * gamma**r
    return hs**2 / (16.0 * _jonswap_shape_integral(float(gamma)) * wp) * s


def jonswap(
    hs: float,
    tp: float,
    gamma: float = 3.3,
    n_components: int = 100,
    w_min: float | None = None,
    w_max: float | None = None,
    seed: int = 0,
) -> list[WaveComponent]:
    """Random-phase components of a JONSWAP sea.

    The band [w_min, w_max] of intrinsic frequency is cut into `n_components`
    equal intervals dw; component j sits at the midpoint w_j with amplitude
    sqrt(2 S(w_j) dw) and a phase drawn uniformly in [0, 2 pi) from
    numpy.random.default_rng(seed), so equal arguments give equal signals. The
    record repeats after 2 pi / dw seconds.

    Parameters
    ----------
    hs : float
        Significant wave height (m).
    tp : float
        Peak period (s).
    gamma : float
        Peak enhancement factor, >= 1.
    n_components : int
        Number of components, >= 1.
    w_min, w_max : float, optional
        Band of intrinsic frequency (rad/s); defaults 0.5 wp and 3 wp
        (wp = 2 pi / tp), which hold about 99 % of hs^2 / 16 for gamma = 3.3.
    seed : int
        Seed of the phase generator.
    """
    _check_sea_state(hs, tp, gamma)
    wp = 2.0 * math.pi / tp
    lo = 0.5 * wp if w_min is None else float(w_min)
    hi = 3.0 * wp if w_max is None else float(w_max)
    if not (0.0 < lo < hi and math.isfinite(hi)):
        raise ValueError(f"need 0 < w_min < w_max, got w_min = {lo}, w_max = {hi} rad/s")
    if n_components < 1:
        raise ValueError(f"n_components must be >= 1, got {n_components}")
    dw = (hi - lo) / n_components
    w = lo + dw * (np.arange(n_components) + 0.5)
    amplitude = np.sqrt(2.0 * jonswap_spectrum(w, hs, tp, gamma) * dw)
    phase = np.random.default_rng(seed).uniform(0.0, 2.0 * math.pi, n_components)
    return [
        WaveComponent(float(a), float(f), float(p))
        for a, f, p in zip(amplitude, w, phase, strict=True)
    ]


def _check_sea_state(hs: float, tp: float, gamma: float) -> None:
    if not (math.isfinite(hs) and hs > 0.0):
        raise ValueError(f"hs must be finite and > 0 m, got {hs}")
    if not (math.isfinite(tp) and tp > 0.0):
        raise ValueError(f"tp must be finite and > 0 s, got {tp}")
    if not (math.isfinite(gamma) and gamma >= 1.0):
        raise ValueError(f"gamma must be finite and >= 1, got {gamma}")


def elevation(components, t, U: float = 0.0, g: float = G):
    """Incident elevation at the body, eta(t) = sum a_j cos(w_j t + p_j) (m).

    Parameters
    ----------
    components : iterable of WaveComponent
        The incident waves.
    t : float or array_like
        Times (s), any shape.
    U : float
        Current speed along +x (m/s), constant over `t`.
    g : float
        Gravitational acceleration (m/s^2).

    Returns
    -------
    float or np.ndarray
        eta (m), a float for scalar `t`, otherwise an array shaped like `t`.

    Raises
    ------
    ValueError
        If any component violates tau < 1/4 or the blocking limit at this U.
    """
    comps = list(components)
    t_arr = np.asarray(t, dtype=float)
    eta = np.zeros_like(t_arr)
    if comps:
        w = np.atleast_1d(encounter_frequency([c.w0 for c in comps], U, g))
        for c, wj in zip(comps, w, strict=True):
            eta += c.amplitude * np.cos(wj * t_arr + c.phase)
    return float(eta) if eta.ndim == 0 else eta


@dataclass(frozen=True)
class CurrentSchedule:
    """Current speed in time: piecewise constant (steps), or piecewise linear (ramps).

    Attributes
    ----------
    segments : tuple of (t_start, U)
        Times (s) and current speeds along +x (m/s). Steps (``linear`` False): start
        times strictly increasing, segment i holds for t_start[i] <= t < t_start[i + 1],
        the last one for ever after. Ramps (``linear`` True): U is linear between
        consecutive points, constant after the last; times non-decreasing, a time given
        twice is a step there (the second speed from that time on).
    linear : bool
        Ramps between the points instead of steps.
    """

    segments: tuple[tuple[float, float], ...]
    linear: bool = False

    def __post_init__(self) -> None:
        """Store the segments as a tuple of float pairs, checked."""
        segs = tuple((float(t0), float(u)) for t0, u in self.segments)
        if not segs:
            raise ValueError("a current schedule needs at least one (t_start, U) segment")
        starts = np.array([s[0] for s in segs])
        speeds = np.array([s[1] for s in segs])
        if not (np.all(np.isfinite(starts)) and np.all(np.isfinite(speeds))):
            raise ValueError("segment start times and speeds must be finite")
        if self.linear:
            if np.any(np.diff(starts) < 0.0):
                raise ValueError("ramp times must not decrease")
            same = np.diff(starts) == 0
            if np.any(same[1:] & same[:-1]):
                raise ValueError("a ramp time may be given at most twice (a step)")
        elif np.any(np.diff(starts) <= 0.0):
            raise ValueError("segment start times must be strictly increasing")
        object.__setattr__(self, "segments", segs)

    def _locate(self, t):
        starts = np.array([s[0] for s in self.segments])
        speeds = np.array([s[1] for s in self.segments])
        t_arr = np.asarray(t, dtype=float)
        if not np.all(np.isfinite(t_arr)):
            raise ValueError("times must be finite")
        index = np.searchsorted(starts, t_arr, side="right") - 1
        if np.any(index < 0):
            raise ValueError(f"time before the first segment start {starts[0]} s")
        return starts, speeds, t_arr, index

    def displacement(self, t):
        """Return X(t) = integral of U from the first time to t (m); a float for scalar t.

        Raises ValueError for a time before the first point.
        """
        starts, speeds, t_arr, index = self._locate(t)
        dt = np.diff(starts)
        if self.linear:
            slopes = np.divide(np.diff(speeds), dt, out=np.zeros_like(dt), where=dt > 0)
            whole = 0.5 * (speeds[:-1] + speeds[1:]) * dt
            whole = np.where(dt > 0, whole, 0.0)
        else:
            slopes = np.zeros_like(dt)
            whole = speeds[:-1] * dt
        cumulative = np.concatenate([[0.0], np.cumsum(whole)])
        tau = t_arr - starts[index]
        slope = np.concatenate([slopes, [0.0]])[index]
        x = cumulative[index] + speeds[index] * tau + 0.5 * slope * tau**2
        return float(x) if x.ndim == 0 else x

    def speed(self, t):
        """Return the current speed U (m/s) at time(s) `t` (s); a float for scalar `t`.

        Raises ValueError for a time before the first segment starts.
        """
        starts, speeds, t_arr, index = self._locate(t)
        u = speeds[index]
        if self.linear:
            nxt = np.minimum(index + 1, len(starts) - 1)
            span = starts[nxt] - starts[index]
            frac = np.divide(t_arr - starts[index], span, out=np.zeros_like(span, dtype=float),
                             where=span > 0)
            u = u + frac * (speeds[nxt] - u)
        return float(u) if np.ndim(u) == 0 else u


def schedule_elevation(components, t, schedule: CurrentSchedule, g: float = G):
    """Incident elevation at the body in a changing current (m), phase-continuous.

    eta(t) = sum a_j cos(w0_j t + k_j X(t) + p_j), k_j = w0_j^2 / g and X(t) the
    integral of the current (:meth:`CurrentSchedule.displacement`): each wave keeps its
    wavenumber, its encounter frequency d/dt of the phase is w0_j + k_j U(t). For a
    constant current from t = 0 this is `elevation`.

    Parameters
    ----------
    components : iterable of WaveComponent
        The incident waves.
    t : float or array_like
        Times (s), at or after the schedule's first time.
    schedule : CurrentSchedule
        The current; each of its speeds must carry every component (checked).
    g : float
        Gravitational acceleration (m/s^2).

    Raises
    ------
    ValueError
        If a component violates tau < 1/4 or the blocking limit at a speed of the
        schedule (a ramp between valid speeds stays valid).
    """
    comps = list(components)
    t_arr = np.asarray(t, dtype=float)
    x = np.asarray(schedule.displacement(t_arr))
    eta = np.zeros_like(t_arr)
    if comps:
        w0 = np.array([c.w0 for c in comps])
        for _, u in schedule.segments:
            encounter_frequency(w0, u, g)  # raises for tau >= 1/4 or blocking
        for c in comps:
            eta += c.amplitude * np.cos(c.w0 * t_arr + c.w0**2 / g * x + c.phase)
    return float(eta) if eta.ndim == 0 else eta
