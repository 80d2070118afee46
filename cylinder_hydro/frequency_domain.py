"""The harmonic boundary-value problem on the time-domain model's panels.

A second path to added mass, damping and exciting forces, in current as at U = 0:
the same panels, influence matrices, steady flow, free-surface coefficients and
x-differences as :class:`~cylinder_hydro.model.TimeDomainModel`, but every
quantity is a complex amplitude of exp(+i w t) at the encounter frequency w, so
d/dt is exactly i w. No time stepping, no ramp, no fit: one complex dense solve.
What differs from the time-domain path is then the time discretisation
(BDF2), the start from rest and the harmonic fit alone.

Boundary conditions as phi_n = P phi + q (P complex, sparse):

- free surface, z = 0 (:mod:`cylinder_hydro.conditions`):
  (-w^2 + i w a1 Dx + i w a2 + a3 Dxx + a4 Dx) phi + g_e phi_n = f, with
  f = -L[phi_inc] for diffraction (undamped, zero for "nk"), 0 for radiation,
  and on the left the damping zones' 2 nu (i w phi + W phi_x) + nu^2 phi, which
  the harmonic solve always has (:data:`DAMPING_ZONE` for a case without);
- vertical boundaries, eq. (11) with phi_nn = -phi_zz:
  -w^2 phi + i w (c_a + c_b) phi_n - c_a c_b phi_zz = 0, the outgoing speeds
  of :func:`cylinder_hydro.waves.absorbing_speeds`;
- hull: radiation of mode j with X_j = 1 m, phi_n = i w n_j - m_j (the m-terms);
  diffraction, phi_n = -d phi_inc / dn;
- bottom: phi_n = 0.

With D phi = E phi_n this is (D - E P) phi = E q, factorised once per (U, w)
and solved for the three right-hand sides (sway, heave, diffraction).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import scipy.linalg as la
import scipy.sparse as sp

from .coefficients import DAMPING_ZONE, Case, Coefficients
from .conditions import FreeSurfaceCoefficients, beach_damping, segment_derivative
from .forces import HullPressure
from .geometry import build_grid
from .influence import influence_matrices
from .model import BEACH_STRENGTH, check_damping_zone, check_zone_frequency, zone_layout
from .steady_flow import make_steady_flow
from .waves import (
    FS_CONDITIONS,
    absorbing_speeds,
    check_tau,
    outgoing_wavenumbers,
    wavenumber,
)


def incident_amplitudes(case: Case, x: np.ndarray, z: np.ndarray) -> dict[str, np.ndarray]:
    """Return complex amplitudes (exp(+i w t)) of the unit incident potential and derivatives.

    Elevation cos(w t - k x) (1 m), potential phi = i (g / w0) e^{kz} e^{-ikx}; d/dt is
    i w, d/dx is -i k, d/dz is k.  Keys as :meth:`cylinder_hydro.waves.IncidentWave.derivatives`
    ('phi', 't', 'tt', 'x', 'z', 'xx', 'xt', 'zt', 'xz'); SI units per metre of wave
    amplitude, at points x, z (m).
    """
    k = wavenumber(case.omega0, case.current, case.g, case.fs_condition)
    w = case.omega_e
    phi = 1j * case.g / case.omega0 * np.exp(k * np.asarray(z, float) - 1j * k * np.asarray(x))
    dt, dx = 1j * w, -1j * k
    return {"phi": phi, "t": dt * phi, "tt": dt * dt * phi, "x": dx * phi, "z": k * phi,
            "xx": dx * dx * phi, "xt": dx * dt * phi, "zt": k * dt * phi, "xz": dx * k * phi}


class FrequencyDomainModel:
    """The assembled harmonic problem of one case: grid, operators, LU factors, pressure.

    Parameters
    ----------
    case : Case
        The case; its run settings and time scheme play no part.

    Attributes
    ----------
    grid : Grid
        The panels, those of the time-domain model of the same case.
    boundary : scipy.sparse.csr_matrix, complex, (N, N)
        P of phi_n = P phi + q (1/m).
    forcing_scale : np.ndarray of shape (N,)
        1 / g_e (s^2/m) on the free surface, where q = f / g_e; 1 elsewhere.
    lu : tuple
        LU factors of D - E P (:func:`scipy.linalg.lu_factor`).
    pressure : HullPressure
        Pressure and force on the hull.
    """

    def __init__(self, case: Case):
        if case.fs_condition not in FS_CONDITIONS:
            raise ValueError(
                f"fs_condition must be one of {FS_CONDITIONS}, not {case.fs_condition!r}"
            )
        for name in ("omega0", "rho", "g"):
            val = getattr(case, name)
            if not (np.isfinite(val) and val > 0):
                raise ValueError(f"{name} must be positive and finite, not {val}")
        if not np.isfinite(case.current):
            raise ValueError(f"current must be finite, not {case.current}")
        check_damping_zone(case.damping_zone, case.grid)
        check_zone_frequency(case.zone_frequency)
        w, U, g = case.omega_e, case.current, case.g
        check_tau(w, U, g)
        self.case = case
        k_up, k_down = outgoing_wavenumbers(w, U, g)
        zones, layout = zone_layout(case, k_up, k_down)
        grid = build_grid(case.hull, case.grid, 2 * np.pi / k_up, 2 * np.pi / k_down, layout)
        self.grid = grid
        flow = make_steady_flow(case.hull, U, case.fs_condition)
        n, fs = grid.size, grid.free_surface
        self.fs_coefficients = FreeSurfaceCoefficients.build(
            flow, grid.midpoints[fs, 0], case.fs_condition, g, w)
        c = self.fs_coefficients
        nu = np.zeros(len(fs))
        if zones is not None:
            nu = beach_damping(grid, zones, BEACH_STRENGTH * w)

        def spread(values):  # free-surface values onto a diagonal of the full size
            full = np.zeros(n, dtype=np.result_type(values, float))
            full[fs] = values
            return sp.diags(full)

        up = int(np.sign(U))  # upwind first differences, as the time-domain model
        Dx = segment_derivative(grid, "fs_up", 1, up) + segment_derivative(grid, "fs_down", 1, up)
        Dxx = segment_derivative(grid, "fs_up", 2) + segment_derivative(grid, "fs_down", 2)
        # The damping zones' 2 nu (phi_t + W phi_x) + nu^2 phi, W = a1 / 2.
        on_fs = np.zeros(n)
        on_fs[fs] = 1.0
        fs_op = (spread(-w * w + 1j * w * (c.a2 + 2 * nu) + nu * nu)
                 + spread(1j * w * c.a1 + c.a4 + nu * c.a1) @ Dx + spread(c.a3) @ Dxx)
        P = -(spread(1.0 / c.gravity) @ fs_op)
        speeds = absorbing_speeds(w, U, g, case.fs_condition, case.upstream_absorbing)
        for name, spd in (("left", speeds[0]), ("right", speeds[1])):
            if spd.sum <= 0:
                raise ValueError("absorbing condition needs c_a + c_b > 0 on both boundaries")
            rows = np.zeros(n)
            rows[grid.index(name)] = 1.0
            Dzz = segment_derivative(grid, name, 2)
            P = P + (sp.diags(rows * w * w) + spd.product * Dzz) / (1j * w * spd.sum)
        self.boundary = sp.csr_matrix(P)
        self.forcing_scale = np.ones(n)
        self.forcing_scale[fs] = 1.0 / c.gravity
        D, E = influence_matrices(grid)
        self._E = E
        # E P by the sparse P (nnz x N), not as a dense N x N x N product.
        self.lu = la.lu_factor(D - (self.boundary.T @ E.T).T, check_finite=True)
        self.pressure = HullPressure(grid, flow, case.rho)
        self._hull = grid.index("hull")

    def solve(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return phi (m^2/s) and phi_n (m/s) on all panels for data q (m/s), (N, m) or (N,)."""
        phi = la.lu_solve(self.lu, self._E @ q, check_finite=False)
        return phi, self.boundary @ phi + q

    def hull_force(self, phi: np.ndarray, phin: np.ndarray) -> np.ndarray:
        """Return [Fx, Fz] (N/m) of -rho (i w phi + grad Phi . grad phi) on the hull."""
        h = self._hull
        p = self.pressure.pressure(1j * self.case.omega_e * phi[h], phi, phin[h])
        return self.pressure.integrate(p)

    def radiation_data(self) -> np.ndarray:
        """Return the body data i w n_j - m_j (m/s) of X_j = 1 m, sway and heave, (N, 2)."""
        q = np.zeros((self.grid.size, 2), complex)
        q[self._hull] = 1j * self.case.omega_e * self.pressure.normals - self.pressure.m_terms()
        return q

    def diffraction_data(self) -> np.ndarray:
        """Return the data of the restrained body in the unit incident wave, (N,) complex.

        -d phi_inc / dn (m/s) on the hull; -L[phi_inc] / g_e (m/s) on the free surface,
        the undamped condition on z = 0 (zero for "nk", which the wave satisfies).
        """
        grid, fs, h = self.grid, self.grid.free_surface, self._hull
        q = np.zeros(grid.size, complex)
        d = incident_amplitudes(self.case, *grid.midpoints[h].T)
        q[h] = -(self.pressure.normals[:, 0] * d["x"] + self.pressure.normals[:, 1] * d["z"])
        if self.case.fs_condition != "nk":
            d = incident_amplitudes(self.case, grid.midpoints[fs, 0], np.zeros(len(fs)))
            q[fs] = -self.fs_coefficients.apply(d) * self.forcing_scale[fs]
        return q

    def coefficients(self, phi: np.ndarray, phin: np.ndarray) -> Coefficients:
        """Return A, B, F_exc from the solutions (N, 3) of sway, heave and diffraction.

        Conventions of :func:`solve_frequency_domain`; ``phi``, ``phin`` as :meth:`solve`
        returns them for the data [:meth:`radiation_data`, :meth:`diffraction_data`].
        """
        w = self.case.omega_e
        A, B = np.zeros((2, 2)), np.zeros((2, 2))
        for j in range(2):
            # X_j = 1: F_i = (w^2 A_ij - i w B_ij).
            F = self.hull_force(phi[:, j], phin[:, j])
            A[:, j] = F.real / w**2
            B[:, j] = -F.imag / w
        exciting = self.hull_force(phi[:, 2], phin[:, 2]) + self.incident_force()
        return Coefficients(self.case, A, B, exciting)

    def incident_force(self) -> np.ndarray:
        """Return the force (N/m per m) of the incident wave's own pressure on the hull, (2,)."""
        pr = self.pressure
        d = incident_amplitudes(self.case, *pr.points.T)
        p = -pr.rho * (d["t"] + pr.velocity[:, 0] * d["x"] + pr.velocity[:, 1] * d["z"])
        return pr.integrate(p)


def solve_frequency_domain(case: Case) -> Coefficients:
    """Return A, B and the exciting force of ``case`` from the harmonic problem.

    The result type and conventions are those of
    :func:`cylinder_hydro.coefficients.solve_case`: A_ij (kg/m), B_ij (kg/(m s)),
    index 0 sway, 1 heave, from F_i = -A_ij X_j'' - B_ij X_j' (the steady restoring
    term excluded); exciting force (N/m per m of wave amplitude), exp(+i w t), phase
    relative to the incident elevation at x = 0.  A case without damping zones is
    solved with :data:`~cylinder_hydro.coefficients.DAMPING_ZONE`, and the result's
    ``case`` says so: the harmonic solution is the settled state, and without zones the
    waves the absorbing conditions reflect stand between the body and the truncations.
    """
    if case.damping_zone == 0:
        case = replace(case, damping_zone=DAMPING_ZONE)
    model = FrequencyDomainModel(case)
    q = np.column_stack([model.radiation_data(), model.diffraction_data()])
    return model.coefficients(*model.solve(q))
