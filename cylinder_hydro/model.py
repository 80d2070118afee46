"""The discrete time-domain model for one current speed, tuning frequency and step.

:class:`TimeDomainModel` panels the domain for the waves of the tuning
frequency, builds the steady flow, the influence matrices and the boundary
operators, factorises D1 once (in its :class:`~cylinder_hydro.stepper.Stepper`)
and turns body motions and incident waves into the forcing of each step.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from .conditions import beach_damping, boundary_operators
from .forces import HullPressure
from .geometry import GridSpec, Hull, build_grid
from .influence import influence_matrices
from .physics import WATER, Physics
from .steady_flow import make_steady_flow
from .stepper import Stepper, sparse_matvec_add
from .waves import (
    FS_CONDITIONS,
    IncidentWave,
    PointPhasors,
    absorbing_speeds,
    check_tau,
    outgoing_wavenumbers,
)

#: Neumann-Kelvin runs grow for tau >= 0.19 (Fn = 0.14, w0 sqrt(R/g) = 1.15, any step)
#: and by 2% in 50 periods at tau = 0.16: the uniform stream through the hull makes
#: the waterline an inflow boundary the discrete condition cannot close.  Refused.
NK_TAU_LIMIT = 0.15

#: Largest damping rate of the damping zones over the tuning frequency (docs/free_surface.md).
BEACH_STRENGTH = 0.4


def check_damping_zone(zone, grid: GridSpec) -> None:
    """Raise ValueError unless 0 <= ``zone`` <= grid.domain_wavelengths (wavelengths)."""
    if not (isinstance(zone, int | float) and np.isfinite(zone)
            and 0.0 <= zone <= grid.domain_wavelengths):
        raise ValueError(f"damping_zone must lie in [0, {grid.domain_wavelengths}] "
                         f"wavelengths, got {zone!r}")


@dataclass(frozen=True)
class ModelSpec:
    """Everything that fixes D1.

    Attributes
    ----------
    hull : Hull
        The body.
    current : float
        U (m/s), positive along the waves.
    omega_e : float
        Encounter frequency (rad/s) the domain and the absorbing conditions are tuned to.
    dt : float
        Time step (s).
    fs_condition : str
        "nk", "linear" or "second-order".
    scheme : str
        Time differences, "backward1" (the paper's) or "backward2".
    upstream_absorbing : str
        "energy" or "paper", see :func:`cylinder_hydro.waves.absorbing_speeds`.
    grid : GridSpec
        Resolution.
    rho, g : float
        Density (kg/m^3) and gravity (m/s^2); with ``hull``, `physics`.
    damping_zone : float
        Length of the damping zones at both ends of the free surface, in wavelengths
        of each side's wave at the tuning frequency (beyond the paper; 0 = none, the
        paper's method), at most ``grid.domain_wavelengths``; see
        :mod:`cylinder_hydro.conditions`. For waves of other frequencies than the
        tuning one, which the absorbing conditions would partly reflect.
    """

    hull: Hull = WATER.hull
    current: float = 0.0
    omega_e: float = 3.13
    dt: float = 0.04
    fs_condition: str = "second-order"
    scheme: str = "backward2"
    upstream_absorbing: str = "energy"
    grid: GridSpec = field(default_factory=GridSpec)
    rho: float = WATER.rho
    g: float = WATER.g
    damping_zone: float = 0.0

    def __post_init__(self):
        if self.fs_condition not in FS_CONDITIONS:
            raise ValueError(
                f"fs_condition must be one of {FS_CONDITIONS}, not {self.fs_condition!r}"
            )
        for name in ("omega_e", "dt"):
            val = getattr(self, name)
            if not (np.isfinite(val) and val > 0):
                raise ValueError(f"{name} must be positive and finite, not {val}")
        Physics(self.rho, self.g, self.hull)  # raises for rho or g not positive and finite
        if not np.isfinite(self.current):
            raise ValueError(f"current must be finite, not {self.current}")
        check_damping_zone(self.damping_zone, self.grid)
        check_tau(self.omega_e, self.current, self.g)
        t = self.current * self.omega_e / self.g
        if self.fs_condition == "nk" and t >= NK_TAU_LIMIT:
            raise ValueError(
                f"the Neumann-Kelvin condition is unstable here: tau = {t:.3f} >= "
                f"{NK_TAU_LIMIT} (forced heave grows without bound from tau = 0.19); "
                "use fs_condition 'second-order'"
            )

    @property
    def physics(self) -> Physics:
        """Density, gravity and hull."""
        return Physics(self.rho, self.g, self.hull)


class TimeDomainModel:
    """Assembled model: grid, steady flow, operators, factorised stepper, pressure.

    Parameters
    ----------
    spec : ModelSpec
        What fixes D1.
    step_path : str
        "folded" (default) or "lu", see :class:`~cylinder_hydro.stepper.Stepper`.
    """

    def __init__(self, spec: ModelSpec, step_path: str = "folded"):
        self.spec = spec
        k_up, k_down = outgoing_wavenumbers(spec.omega_e, spec.current, spec.g)
        self.grid = build_grid(spec.hull, spec.grid, 2 * np.pi / k_up, 2 * np.pi / k_down)
        self.flow = make_steady_flow(spec.hull, spec.current, spec.fs_condition)
        D, E = influence_matrices(self.grid)
        # Kept for the steady problems solved on the same grid (the mean second-order
        # potential of the drift, mean_potential); E is the stepper's own array.
        self.influence = (D, E)
        speeds = absorbing_speeds(
            spec.omega_e, spec.current, spec.g, spec.fs_condition, spec.upstream_absorbing
        )
        damping = None
        if spec.damping_zone > 0:
            zones = (spec.damping_zone * 2 * np.pi / k_up, spec.damping_zone * 2 * np.pi / k_down)
            damping = beach_damping(self.grid, zones, BEACH_STRENGTH * spec.omega_e)
        self.operators = boundary_operators(
            self.grid, self.flow, spec.fs_condition, speeds, spec.omega_e, spec.dt, spec.scheme,
            spec.g, damping,
        )
        self.stepper = Stepper(D, E, self.operators, path=step_path)
        self.pressure = HullPressure(self.grid, self.flow, spec.rho)
        self.hull_rows = _as_slice(self.pressure.rows)
        self.fs_rows = _as_slice(self.grid.free_surface)
        self._m = self.pressure.m_terms()
        self._pressure_op = self.pressure.state_operator(
            self.operators.dt1, self.operators.levels, self.grid.size
        )
        self._force_op = self.pressure.force_rows(self._pressure_op)  # (2, 2 L N)
        self._phasors = None  # (hull, free-surface) PointPhasors, built on first use
        self._wave_cache = (None, None, None)  # (IncidentWave, t, its values), one attribute

    @property
    def time(self) -> float:
        """Time (s) of the newest level."""
        return self.stepper.index * self.spec.dt

    @property
    def pressure_operator(self) -> sp.csr_matrix:
        """Hull pressure (Pa) as one sparse matrix on the stepper's state.

        :meth:`~cylinder_hydro.forces.HullPressure.state_operator` of the model's levels.
        """
        return self._pressure_op

    def body_forcing(self, X: np.ndarray, X_dot: np.ndarray, out: np.ndarray) -> None:
        """Add the body condition dX/dt . n - X . m (m/s) of motion X (m) to ``out``."""
        n = self.pressure.normals
        out[self.hull_rows] += n @ X_dot - self._m @ X

    def _incident_phasors(self) -> PointPhasors:
        """Return the incident-wave phasors of the forcing and the hull pressure (built once).

        The forcing on every panel in the grid's order: -d phi_inc / dn on the hull,
        -L[phi_inc] on the free surface (none for "nk"), zero on the bottom and the
        vertical boundaries; then the pressure -rho (phi_t + grad Phi . grad phi_inc) at
        the hull points. One combination over these N + n_hull points, so that a step's
        incident terms are one complex product (:class:`~cylinder_hydro.waves.PointPhasors`,
        reused across waves of the same frequencies).
        """
        phasors = self._phasors
        if phasors is None:
            n, rows, fs = self.grid.size, self.hull_rows, self.fs_rows
            pts, normals = self.pressure.points, self.pressure.normals
            v, rho = self.pressure.velocity, self.spec.rho
            x = np.concatenate([self.grid.midpoints[:, 0], pts[:, 0]])
            z = np.concatenate([self.grid.midpoints[:, 1], pts[:, 1]])
            z[fs] = 0.0  # the free-surface condition is taken on z = 0
            weights = {key: np.zeros(n + len(pts)) for key in ("t", "x", "z")}
            press = slice(n, None)
            weights["x"][rows], weights["z"][rows] = -normals[:, 0], -normals[:, 1]
            weights["t"][press] = -rho
            weights["x"][press], weights["z"][press] = -rho * v[:, 0], -rho * v[:, 1]
            if self.spec.fs_condition != "nk":
                c = self.operators.fs
                for key, coefficient in (("tt", -1.0), ("xt", -c.a1), ("t", -c.a2),
                                         ("xx", -c.a3), ("x", -c.a4), ("z", -c.gravity)):
                    weights.setdefault(key, np.zeros(n + len(pts)))[fs] = coefficient
            phasors = PointPhasors(x, z, {"all": weights})
            self._phasors = phasors
        return phasors

    def incident_vectors(self, k: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Phasor vectors (N + n_hull, len(k)) of the forcing on all panels and the hull pressure.

        For wave numbers k (rad/m) and encounter frequencies w (rad/s); the terms of
        :meth:`incident_forcing` and :meth:`incident_pressure` are Re(V c) of a tone of
        coefficient c (:class:`~cylinder_hydro.waves.PointPhasors`).
        """
        return self._incident_phasors().vectors(k, w)["all"]

    def _incident_terms(self, wave: IncidentWave, t: float):
        """Return (forcing on all panels, hull pressure) of ``wave`` at t (s), one array's views.

        Re(V . c(t)) of the cached phasors; the last time's values are kept (by wave
        identity and t), so the forcing and the pressure of one step share one product.
        The cache is one tuple, replaced whole, safe for a reader in another thread.
        """
        cached = self._wave_cache
        if cached[0] is wave and cached[1] == t:
            return cached[2]
        vectors, constants = self._incident_phasors().bind(wave)
        values = PointPhasors.values(vectors["all"], PointPhasors.coefficients(constants, t))
        n = self.grid.size
        terms = (values[:n], values[n:])
        self._wave_cache = (wave, t, terms)
        return terms

    def incident_forcing(self, wave: IncidentWave, t: float, gain: float, out: np.ndarray):
        """Add the diffraction forcing of ``wave`` at time t (s), times ``gain``, to ``out``.

        Hull: phi_n = -d phi_inc / dn.  Free surface: f = -L[phi_inc], zero for the
        Neumann-Kelvin condition, which the incident wave satisfies exactly.
        """
        out += gain * self._incident_terms(wave, t)[0]

    def incident_pressure(self, wave: IncidentWave, t: float) -> np.ndarray:
        """Pressure -rho (phi_t + grad Phi . grad phi_inc) (Pa) of the wave on the hull."""
        return self._incident_terms(wave, t)[1].copy()

    def step(self, forcing: np.ndarray) -> np.ndarray:
        """Advance one step; return the dynamic pressure (Pa) on the hull panels (a new array)."""
        st = self.stepper
        st.advance(forcing)
        p = np.zeros(self._pressure_op.shape[0])
        sparse_matvec_add(self._pressure_op, st.state(), p)
        return p

    def step_force(self, forcing: np.ndarray) -> np.ndarray:
        """Advance one step; return the force [Fx, Fz] (N/m) of the dynamic pressure (a new array).

        ``pressure.integrate(step(forcing))`` as one product of two rows on the state.
        """
        st = self.stepper
        st.advance(forcing)
        f = np.zeros(2)
        sparse_matvec_add(self._force_op, st.state(), f)
        return f


def _as_slice(idx: np.ndarray) -> np.ndarray | slice:
    """Return a slice for consecutive indices (views, no gather), else the indices."""
    idx = np.asarray(idx)
    if idx.size and np.array_equal(idx, np.arange(idx[0], idx[0] + idx.size)):
        return slice(int(idx[0]), int(idx[0]) + idx.size)
    return idx
