"""The mean second-order potential to first order in U, and its share of the mean force.

The mean (time-averaged) second-order potential psi = <phi2> is steady, so it enters
the mean pressure only through -rho grad Phi . grad psi.  The paper's eq. (13)
leaves it out.  With psi = O(1) and grad Phi = O(U) its force is formally O(U a^2);
the O(U) part is small (for the restrained body the far-field Stokes transports it
responds to balance, by energy conservation, at U = 0), and the O(U^2 a^2) part is
what the near field missed against the momentum flux (docs/drift.md, sections 2a
and 9).  To O(U) in psi (O(U^2) in the force) its
boundary-value problem is, derived in docs/drift.md from the exact free-surface
conditions about the double body (W = Phi_x on z = 0, Phi_zz = -Phi_xx there):

    Laplace in the fluid,
    free surface z = 0:  psi_z = dG/dx,   G = <zeta phi_x> - W <P2> / g,
        P2 = |grad phi|^2 / 2 + zeta (phi_tz + W phi_xz + Phi_zz phi_z),
        zeta = -(phi_t + W phi_x) / g   (the mean kinematic condition, in flux form),
    hull:  psi_n = -<n . (X . grad) grad phi> - 1/2 <n . (X . grad)^2 grad Phi>
           (the mean of the body condition on the moving hull; zero when restrained),
    far field (deep water): psi -> (q / pi) log r + const, r from the origin (inside
           the body, on z = 0), q the net flux the free surface and the hull put in,

phi the total first-order potential, X the first-order motion, n out of the fluid.
The force is F = -rho int_S0 (grad Phi . grad psi) n ds = -rho int V_t psi_s n ds
(psi_n, Phi_n: V_n = 0 on the hull).  Being linear in the data, it is a fixed linear
form in them: :meth:`MeanPotential.force_weights` gives it by one adjoint solve, so
that a time-domain run can add its instantaneous integrand to the other terms of the
second-order force and average the sum.

The far field: the net mean flux of the free surface (the difference of the Stokes
transports of the waves on the two sides) is not zero with current, and in deep water
it leaves as the line source (q / pi) log r, which no finite domain holds.  So
psi = psi' + q s with s = log(r) / pi (s_z = 0 on z = 0), and psi' = 0, which carries
no net flux and decays, on the truncation planes and the bottom.  (Held at psi = 0 on
the truncations and psi_n = 0 on the bottom instead, psi near the body depended on
the depth h of the domain at O(R/h): its vertical force by 5 % from 10 R to 40 R.)
The horizontal force hardly depends on it (docs/drift.md: a momentum identity gives it
as a free-surface integral, which the tests check against this).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as la

from .forces import HullPressure
from .geometry import Grid

#: Segments where psi is given (the outer boundary); psi_n is given on all others.
DIRICHLET_SEGMENTS = ("left", "right", "bottom")


class MeanPotential:
    """Mixed boundary-value problem for psi = <phi2> on a model's grid, factorised once.

    Parameters
    ----------
    grid : Grid
        The panels.
    pressure : HullPressure
        Hull panels with the steady velocity and the tangential derivative.
    influence : (np.ndarray, np.ndarray)
        Green's identity D psi = E psi_n on ``grid``
        (:func:`~cylinder_hydro.influence.influence_matrices`; a model's ``influence``).
    """

    def __init__(self, grid: Grid, pressure: HullPressure, influence):
        D, E = influence
        self.grid, self.pressure = grid, pressure
        self.dirichlet = grid.index(*DIRICHLET_SEGMENTS)
        self.neumann = np.setdiff1d(np.arange(grid.size), self.dirichlet)
        # Unknowns [psi on the Neumann panels, psi_n on the Dirichlet ones]:
        # D_N psi_N - E_D psin_D = E_N psin_N - D_D psi_D.
        self._D, self._E = D, E
        self._lu = la.lu_factor(np.hstack([D[:, self.neumann], -E[:, self.dirichlet]]))
        # The unit line source s = log(r) / pi at the origin, and s_n, on every panel.
        r = grid.midpoints
        r2 = np.sum(r * r, axis=1)
        self._source = 0.5 * np.log(r2) / np.pi
        self._source_n = np.sum(r * grid.normals, axis=1) / (np.pi * r2)
        self._lengths = grid.lengths[self.neumann]

    def net_flux(self, flux: np.ndarray) -> float:
        """Return q (m^2/s), the net inflow of ``flux`` (psi_n, m/s, on the Neumann panels)."""
        return -float(self._lengths @ flux)

    def solve(self, flux: np.ndarray, value: np.ndarray | None = None):
        """Return (psi, psi_n) on all panels (m^2/s, m/s).

        ``flux``: psi_n (m/s) on the Neumann panels, in the order of ``self.neumann``;
        ``value``: psi (m^2/s) on the outer panels, default the deep-water far field
        q log(r) / pi of :meth:`net_flux` (module docstring).
        """
        N, Dp = self.neumann, self.dirichlet
        q = self.net_flux(flux)
        if value is None:
            value = q * self._source[Dp]
        # psi' = psi - q s: its data, then its solve, then psi.
        flux_r = flux - q * self._source_n[N]
        value_r = np.asarray(value, float) - q * self._source[Dp]
        rhs = self._E[:, N] @ flux_r - self._D[:, Dp] @ value_r
        u = la.lu_solve(self._lu, rhs)
        psi, psin = np.empty(self.grid.size), np.empty(self.grid.size)
        psi[N], psi[Dp] = u[: len(N)] + q * self._source[N], value
        psin[N], psin[Dp] = flux, u[len(N) :] + q * self._source_n[Dp]
        return psi, psin

    def _force_rows(self) -> np.ndarray:
        """(2, N): F = rows @ psi, F = -rho int V_t psi_s n ds (N/m)."""
        P = self.pressure
        w = -P.rho * (P.normals * (P.lengths * P.v_t)[:, None]).T  # (2, n_hull)
        return np.asarray(P.ds.T @ w.T).T

    def force(self, psi: np.ndarray) -> np.ndarray:
        """Force [Fx, Fz] (N/m) of the pressure -rho grad Phi . grad psi on the mean hull."""
        return self._force_rows() @ psi

    def force_weights(self) -> np.ndarray:
        """(2, N) weights on psi_n data: F = W[:, neumann] @ flux, with the default far field.

        Columns of the outer panels are zero.  One adjoint solve of the factorised
        matrix.
        """
        L = self._force_rows()
        N = self.neumann
        # psi'_N = u_N with A u = E_N flux': F' = (A^-T [L_N, 0]^T)^T E_N flux'.
        rhs = np.zeros((len(N) + len(self.dirichlet), 2))
        rhs[: len(N)] = L[:, N].T
        y = la.lu_solve(self._lu, rhs, trans=1)
        w = (self._E[:, N].T @ y).T
        # flux' = flux - q s_n and psi = psi' + q s, q = -lengths . flux: linear in flux.
        per_q = L[:, N] @ self._source[N] - w @ self._source_n[N]
        W = np.zeros((2, self.grid.size))
        W[:, N] = w - per_q[:, None] * self._lengths[None, :]
        return W
