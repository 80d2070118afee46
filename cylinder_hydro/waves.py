"""Deep-water waves in a uniform current: dispersion, phase speeds, incident field.

Axes: x along the current and the incident waves, z up, still water z = 0.
The frame moves with the body, so the fluid far away streams at U in +x and a
wave of wave number k and intrinsic frequency w0 = sqrt(g k) is seen at the
encounter frequency w = w0 + k U.  Complex amplitudes use exp(+i w t): a
quantity q(t) = Re[q_hat exp(i w t)].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Free-surface conditions; see docs/free_surface.md for their derivation.
FS_CONDITIONS = ("nk", "linear", "second-order")


def tau(omega_e: float, current: float, g: float) -> float:
    """Return the parameter tau = U w / g (dimensionless)."""
    return current * omega_e / g


def check_tau(omega_e: float, current: float, g: float) -> None:
    """Raise ValueError when tau = U w / g is outside [-1/4, 1/4).

    For tau >= 1/4 only two of the four wave numbers of the dispersion relation
    are real and the two-speed absorbing condition of the model does not exist.
    """
    t = tau(omega_e, current, g)
    if not np.isfinite(t) or t >= 0.25:
        raise ValueError(
            f"tau = U*omega/g = {t:.4g} must be below 1/4 "
            f"(U = {current:.4g} m/s, omega = {omega_e:.4g} rad/s)"
        )


def wavenumber(omega0: float, current: float, g: float, fs_condition: str) -> float:
    """Wave number k (rad/m) of the incident wave of intrinsic frequency omega0 (rad/s).

    For the Neumann-Kelvin and the second-order double-body conditions the far
    field obeys (w - k U)^2 = g k, so k = w0^2 / g.  The condition linear in U
    drops U^2 phi_xx, its far field obeys w^2 - 2 U k w = g k; with w = w0 + k U
    that is w0^2 = g k + U^2 k^2.  Using each condition's own dispersion keeps
    the incident wave an exact solution of it far from the body.
    """
    if fs_condition not in FS_CONDITIONS:
        raise ValueError(f"fs_condition must be one of {FS_CONDITIONS}, not {fs_condition!r}")
    if fs_condition == "linear" and current != 0.0:
        return (-g + np.sqrt(g * g + 4.0 * current**2 * omega0**2)) / (2.0 * current**2)
    return omega0**2 / g


def encounter_frequency(omega0: float, current: float, g: float, fs_condition: str) -> float:
    """Encounter frequency w = w0 + k U (rad/s) of the incident wave."""
    return omega0 + wavenumber(omega0, current, g, fs_condition) * current


def intrinsic_frequency(w_e, U: float, g: float, fs_condition: str = "second-order"):
    """Intrinsic frequency w0 (rad/s) of the incident wave seen at encounter frequency w_e.

    Inverts :func:`encounter_frequency` with each free-surface condition's own
    dispersion relation: w_e = w0 + w0^2 U / g for "nk" and "second-order", whose
    root w0 = 2 w_e / (1 + sqrt(1 + 4 tau)) is the wave travelling along +x with
    the current (d w_e / d w0 > 0; the other root is, for U > 0, a short wave whose
    phase runs upstream and, for U < 0, a wave above the blocking frequency); for
    "linear" Newton's method from that root.

    Parameters
    ----------
    w_e : float or array_like
        Encounter frequencies (rad/s), > 0; the result has the same shape.
    U : float
        Current (m/s).
    g : float
        Gravity (m/s^2).
    fs_condition : str
        Free-surface condition.

    Raises
    ------
    ValueError
        If tau >= 1/4, or no wave against the current has this encounter frequency.
    """
    w_arr = np.atleast_1d(np.asarray(w_e, float))
    if np.any(~np.isfinite(w_arr)) or np.any(w_arr <= 0.0):
        raise ValueError("encounter frequencies must be finite and > 0 rad/s")
    out = np.empty_like(w_arr)
    for j, w in enumerate(w_arr):
        check_tau(float(w), U, g)
        disc = 1.0 + 4.0 * U * w / g
        if disc <= 0.0:
            raise ValueError(
                f"tau = U w / g = {U * w / g:.4f} <= -1/4 (U = {U} m/s): no incident wave "
                f"against this current reaches an encounter frequency above "
                f"-g / (4 U) = {-g / (4.0 * U):.4f} rad/s"
            )
        w0 = 2.0 * w / (1.0 + np.sqrt(disc))
        if fs_condition == "linear" and U != 0.0:
            for _ in range(50):
                h = 1e-7 * w0
                f = encounter_frequency(w0, U, g, fs_condition) - w
                df = (encounter_frequency(w0 + h, U, g, fs_condition) - f - w) / h
                step = f / df
                w0 -= step
                if abs(step) < 1e-13 * w0:
                    break
        out[j] = w0
    return float(out[0]) if np.ndim(w_e) == 0 else out.reshape(np.shape(w_e))


@dataclass(frozen=True)
class AbsorbingSpeeds:
    """Coefficients of (d/dt + c_a d/dn)(d/dt + c_b d/dn) on one vertical boundary.

    Attributes
    ----------
    sum : float
        c_a + c_b (m/s).
    product : float
        c_a c_b (m^2/s^2).
    """

    sum: float
    product: float


#: Choices of the upstream absorbing condition, see :func:`absorbing_speeds`.
UPSTREAM_ABSORBING = ("energy", "paper")


def absorbing_speeds(
    omega_e: float, current: float, g: float, fs_condition: str, upstream: str = "energy"
) -> tuple[AbsorbingSpeeds, AbsorbingSpeeds]:
    """Phase speeds of the outgoing waves on the (left, right) boundaries.

    Written for U >= 0, where left is upstream; for U < 0 the sides swap.

    From (w - k U)^2 = g |k| with c = w / k: downstream c^2 - (2U + g/w) c + U^2 = 0,
    upstream (phase moving in -x) c^2 - (g/w - 2U) c + U^2 = 0: the paper's
    eq. (11), both roots on each side.  Upstream, though, only the longer of the
    two waves carries its energy upstream (group velocity U - sqrt(g/k)/2 < 0);
    the shorter one carries it downstream, into the domain.  ``upstream="paper"``
    lets both pass; ``"energy"`` (the default) absorbs only the longer one, with
    (d/dt + c d/dn).  The two agree while the short wave is too short for the
    grid; near tau = 1/4 the short wave is resolved and the paper's choice feeds
    energy in through the boundary (docs/validation.md shows the growth).
    The condition linear in U has no U^2 term; its single outgoing wave per side
    has c = g/w +- 2U, which the same operator absorbs with product 0.
    """
    check_tau(omega_e, current, g)
    if upstream not in UPSTREAM_ABSORBING:
        raise ValueError(f"upstream must be one of {UPSTREAM_ABSORBING}, not {upstream!r}")
    product = 0.0 if fs_condition == "linear" else current**2
    left = AbsorbingSpeeds(g / omega_e - 2.0 * current, product)
    right = AbsorbingSpeeds(g / omega_e + 2.0 * current, product)
    if upstream == "energy" and product > 0.0:
        def longer(s):
            return AbsorbingSpeeds(0.5 * (s.sum + np.sqrt(max(s.sum**2 - 4 * product, 0.0))), 0.0)

        left, right = (longer(left), right) if current > 0 else (left, longer(right))
    return left, right


def outgoing_wavenumbers(omega_e: float, current: float, g: float) -> tuple[float, float]:
    """Wave numbers (rad/m) of the longest upstream and downstream waves at encounter w.

    These set the wavelengths of the computational domain on each side.  They are
    the roots of (w - k U)^2 = g |k| closest to zero on each side of k = 0.
    """
    check_tau(omega_e, current, g)
    if current == 0.0:
        k = omega_e**2 / g
        return k, k
    # c = w/k solves c^2 - (g/w -+ 2U) c + U^2 = 0; the larger c is the longer wave.
    out = []
    for s in (-1.0, 1.0):
        b = g / omega_e + 2.0 * s * current
        disc = b * b - 4.0 * current**2
        c = 0.5 * (b + np.sqrt(max(disc, 0.0)))
        out.append(omega_e / c)
    return out[0], out[1]


def outgoing_group_velocities(omega_e: float, current: float, g: float) -> tuple[float, float]:
    """Group velocities (m/s, body frame) of the waves of :func:`outgoing_wavenumbers`.

    Returns (left, right), negative and positive: cg = U -+ g / (2 sigma), sigma =
    omega_e +- k U the intrinsic frequency of the wave leaving to that side.  Near
    tau = 1/4 the upstream one goes to zero: that wave takes longest to leave.
    """
    k_left, k_right = outgoing_wavenumbers(omega_e, current, g)
    sigma_left, sigma_right = omega_e + k_left * current, omega_e - k_right * current
    return current - g / (2.0 * sigma_left), current + g / (2.0 * sigma_right)


@dataclass(frozen=True)
class IncidentWave:
    """Sum of regular incident waves travelling in +x in a current.

    Elevation zeta(x, t) = sum_j a_j cos(w_j t - k_j x + psi_j), potential
    phi = sum_j (a_j g / w0_j) exp(k_j z) sin(k_j x - w_j t - psi_j), which obeys
    g zeta = -(phi_t + U phi_x) on z = 0.

    Attributes
    ----------
    amplitude, omega0, phase : np.ndarray of shape (n,)
        Amplitudes (m), intrinsic frequencies (rad/s) and phases (rad).
    current, g : float
        Current speed (m/s) and gravity (m/s^2).
    fs_condition : str
        Selects the dispersion relation, see :func:`wavenumber`.
    """

    amplitude: np.ndarray
    omega0: np.ndarray
    phase: np.ndarray
    current: float
    g: float
    fs_condition: str = "second-order"

    @classmethod
    def regular(cls, amplitude, omega0, current, g, fs_condition="second-order", phase=0.0):
        """Return a single regular wave."""
        return cls(
            np.atleast_1d(np.asarray(amplitude, float)),
            np.atleast_1d(np.asarray(omega0, float)),
            np.atleast_1d(np.asarray(phase, float)),
            current,
            g,
            fs_condition,
        )

    @property
    def k(self) -> np.ndarray:
        """Wave numbers (rad/m), shape (n,)."""
        return np.array(
            [wavenumber(w0, self.current, self.g, self.fs_condition) for w0 in self.omega0]
        )

    @property
    def omega_e(self) -> np.ndarray:
        """Encounter frequencies (rad/s), shape (n,)."""
        return self.omega0 + self.k * self.current

    def elevation(self, x, t) -> np.ndarray:
        """Elevation (m) at positions x (m) and time t (s), broadcast together."""
        x = np.asarray(x, float)[..., None]
        theta = self.omega_e * t - self.k * x + self.phase
        return np.sum(self.amplitude * np.cos(theta), axis=-1)

    def derivatives(self, x, z, t) -> dict[str, np.ndarray]:
        """Potential and the derivatives the model needs at points (x, z) at time t.

        Returns a dict of arrays shaped like x with keys 'phi', 't', 'tt', 'x', 'z',
        'xx', 'xt', 'zt', 'ttz', 'xz' (subscripts are partial derivatives; SI units).
        """
        x = np.asarray(x, float)[..., None]
        z = np.asarray(z, float)[..., None]
        k, w = self.k, self.omega_e
        amp = self.amplitude * self.g / self.omega0 * np.exp(k * z)
        theta = k * x - w * t - self.phase
        s, c = amp * np.sin(theta), amp * np.cos(theta)
        out = {
            "phi": s,
            "t": -w * c,
            "tt": -(w**2) * s,
            "x": k * c,
            "z": k * s,
            "xx": -(k**2) * s,
            "xt": k * w * s,
            "zt": -k * w * c,
            "ttz": -k * w**2 * s,
            "xz": k**2 * c,
        }
        return {key: np.sum(val, axis=-1) for key, val in out.items()}


#: Keys of :meth:`IncidentWave.derivatives` and, per key, the factors (on sin, on cos
#: of theta = k x - w t - psi) as functions of (k, w): key = f_s * A sin + f_c * A cos.
_DERIVATIVE_FACTORS = {
    "phi": lambda k, w: (1.0, 0.0),
    "t": lambda k, w: (0.0, -w),
    "tt": lambda k, w: (-(w**2), 0.0),
    "x": lambda k, w: (0.0, k),
    "z": lambda k, w: (k, 0.0),
    "xx": lambda k, w: (-(k**2), 0.0),
    "xt": lambda k, w: (k * w, 0.0),
    "zt": lambda k, w: (0.0, -k * w),
    "ttz": lambda k, w: (-k * w**2, 0.0),
    "xz": lambda k, w: (0.0, k**2),
}


def _phasor_factor(key: str, k: np.ndarray, w: np.ndarray) -> np.ndarray:
    """f_c - i f_s of :data:`_DERIVATIVE_FACTORS`: derivative[key] = Re((f_c - i f_s) c E)."""
    fs, fc = _DERIVATIVE_FACTORS[key](k, w)
    return np.asarray(fc, float) - 1j * np.asarray(fs, float)


class PointPhasors:
    """Fixed linear combinations of incident-wave derivatives at fixed points, as phasors.

    With E_j(p) = exp(k_j z + i k_j x) and the complex coefficient
    c_j(t) = (a_j g / w0_j) exp(-i (w_j t + psi_j)), A sin(theta) = Im(c E) and
    A cos(theta) = Re(c E), so every derivative and every fixed combination of them
    is Re(V . c(t)) with a complex (n_points, n_waves) V that depends only on the wave
    numbers and encounter frequencies: amplitudes and phases enter through c alone.
    The V of the last few frequency sets are kept (keyed by the exact floats of k and
    w_e), so a new :class:`IncidentWave` of the same frequencies (a refit of the
    amplitude and phase) reuses them.

    Parameters
    ----------
    x, z : array_like of shape (n_points,)
        Points (m).
    combinations : dict
        Name to a weights dict: keys of :meth:`IncidentWave.derivatives` to scalars or
        (n_points,) arrays; a combination's values have the units of weight times
        derivative.
    cache_size : int
        Frequency sets kept.
    """

    def __init__(self, x, z, combinations: dict, cache_size: int = 4):
        self._x = np.asarray(x, float)[:, None]
        self._z = np.asarray(z, float)[:, None]
        self._combinations = {
            name: [(key, np.asarray(wgt, float).reshape(-1, 1) if np.ndim(wgt) else float(wgt))
                   for key, wgt in weights.items()]
            for name, weights in combinations.items()
        }
        self._cache: dict = {}  # (k bytes, w bytes) -> {name: V}; insertion ordered
        self._cache_size = int(cache_size)
        self._last = (None, None)  # (IncidentWave, (its vectors, coefficient constants))

    def __getstate__(self) -> dict:
        """State without the caches: a model built in a worker process is sent back lighter."""
        state = self.__dict__.copy()
        state["_cache"], state["_last"] = {}, (None, None)
        return state

    def vectors(self, k: np.ndarray, w: np.ndarray) -> dict[str, np.ndarray]:
        """Return each combination's complex (n_points, n_waves) V, cached per frequency set.

        For wave numbers k (rad/m) and encounter frequencies w (rad/s).
        """
        key = (k.tobytes(), w.tobytes())
        out = self._cache.get(key)
        if out is None:
            E = np.exp(self._z * k + 1j * (self._x * k))
            factors: dict[str, np.ndarray] = {}
            out = {}
            for name, weights in self._combinations.items():
                acc = 0.0
                for dkey, wgt in weights:
                    f = factors.get(dkey)
                    if f is None:
                        f = factors[dkey] = _phasor_factor(dkey, k, w)
                    acc = acc + wgt * f
                out[name] = np.ascontiguousarray(acc * E)
            cache = dict(self._cache)  # replaced whole: safe for a reader in another thread
            while len(cache) >= self._cache_size:
                del cache[next(iter(cache))]
            cache[key] = out
            self._cache = cache
        return out

    def bind(self, wave: IncidentWave):
        """(vectors of ``wave``'s frequencies, (a g / w0, w_e, psi)), the last wave kept."""
        cached, data = self._last
        if wave is not cached:
            k = wave.k
            w = wave.omega0 + k * wave.current
            data = (self.vectors(k, w),
                    (wave.amplitude * wave.g / wave.omega0, w, np.asarray(wave.phase, float)))
            self._last = (wave, data)
        return data

    @staticmethod
    def coefficients(constants, t: float) -> np.ndarray:
        """c(t) = (a g / w0) exp(-i (w_e t + psi)), shape (n_waves,)."""
        amp, w, psi = constants
        return amp * np.exp(-1j * (w * t + psi))

    @staticmethod
    def values(V: np.ndarray, c: np.ndarray) -> np.ndarray:
        """Re(V . c): the values of a combination's V for coefficients c.

        One BLAS product. With several waves and a thousand rows a multithreaded BLAS
        starts threads for it, which can wait milliseconds for a busy core (the
        estimator's decomposition worker): latency-bound callers run BLAS on one
        thread, as the wave-load node does.
        """
        return (V @ c).real

    def __call__(self, wave: IncidentWave, t: float) -> dict[str, np.ndarray]:
        """Each combination's values (n_points,) of ``wave`` at time t (s)."""
        vectors, constants = self.bind(wave)
        c = self.coefficients(constants, t)
        return {name: self.values(V, c) for name, V in vectors.items()}
