"""Pressure integration over the wetted hull.

The first-order force on the body is, with n out of the fluid (into the body),

    F1 = -rho int_H (phi_t + grad Phi . grad phi + grad Phi . (X . grad) grad Phi) n ds.

On a panel grad phi = phi_s t + phi_n n: phi_s by differences along the hull,
phi_n from the body condition.  The last term is proportional to the motion X
and belongs in the restoring matrix (:meth:`HullPressure.steady_restoring`).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .conditions import hull_tangential_derivative
from .geometry import Grid
from .stepper import canonical_csr


class HullPressure:
    """Linear pressure and force on the hull panels of a grid.

    Parameters
    ----------
    grid : Grid
        The panels.
    flow : UniformFlow or DoubleBodyFlow
        Steady flow.
    rho : float
        Water density (kg/m^3).
    """

    def __init__(self, grid: Grid, flow, rho: float):
        self.rows = grid.index("hull")
        self.points = grid.midpoints[self.rows]
        self.normals = grid.normals[self.rows]
        self.tangents = grid.tangents[self.rows]
        self.lengths = grid.lengths[self.rows]
        self.rho = rho
        self.ds = hull_tangential_derivative(grid)
        self.velocity = flow.velocity(self.points)
        self.hessian = flow.hessian(self.points)
        self.v_t = np.sum(self.velocity * self.tangents, axis=1)
        self.v_n = np.sum(self.velocity * self.normals, axis=1)
        self._weights = self.normals * self.lengths[:, None]  # n ds, shape (n_hull, 2)

    def pressure(self, phi_t: np.ndarray, phi: np.ndarray, phin: np.ndarray) -> np.ndarray:
        """Linear dynamic pressure -rho (phi_t + grad Phi . grad phi) (Pa) on the hull.

        phi_t and phin are hull values; phi is on all panels, since the tangential
        derivative at the waterline uses the free-surface values beyond it.
        """
        return -self.rho * (phi_t + self.v_t * (self.ds @ phi) + self.v_n * phin)

    def state_operator(self, dt1: np.ndarray, levels: int, n: int) -> sp.csr_matrix:
        """:meth:`pressure` as one sparse matrix on the stepper's state vector, (n_hull, 2 L N).

        The state is [phi(i), phi_n(i), phi(i-1), phi_n(i-1), ...] over L = ``levels``
        levels of N = ``n`` panels (:meth:`cylinder_hydro.stepper.Stepper.state`);
        phi_t = sum_m dt1[m] phi(i-m) with the weights dt1 (1/s).  The product is
        the pressure (Pa) on the hull panels.
        """
        if len(dt1) > levels:
            raise ValueError(f"{len(dt1)} time weights need at least as many levels, not {levels}")
        hull = np.arange(n)[self.rows]
        m_hull = len(hull)
        eye = sp.csr_matrix((np.ones(m_hull), (np.arange(m_hull), hull)), shape=(m_hull, n))
        blocks = [[None] * (2 * levels)]
        for m, w in enumerate(dt1):
            blocks[0][2 * m] = w * eye
        blocks[0][0] = blocks[0][0] + sp.diags(self.v_t) @ self.ds
        blocks[0][1] = sp.diags(self.v_n) @ eye
        for j in range(2 * levels):
            if blocks[0][j] is None:
                blocks[0][j] = sp.csr_matrix((m_hull, n))
        return canonical_csr(-self.rho * sp.bmat(blocks))

    def integrate(self, pressure: np.ndarray) -> np.ndarray:
        """Force (N/m) on the body, [Fx, Fz], from panel pressures (Pa)."""
        return pressure @ self._weights

    def force_rows(self, rows):
        """Return ``integrate`` folded into ``rows`` (n_hull, k) of panel pressures: (2, k).

        ``rows`` @ x is a pressure (Pa) on the hull panels, dense or sparse (CSR); the
        result @ x is its force [Fx, Fz] (N/m), in one product of two rows.
        """
        if sp.issparse(rows):
            return canonical_csr(sp.csr_matrix(self._weights.T) @ rows)
        return self._weights.T @ rows

    def m_terms(self) -> np.ndarray:
        """(n . grad) grad Phi on the hull panels (1/s), shape (n_hull, 2)."""
        return np.einsum("pij,pj->pi", self.hessian, self.normals)

    def steady_restoring(self) -> np.ndarray:
        """Matrix C (N/m^2) with F = -C X from -rho grad Phi . (X . grad) grad Phi."""
        # grad Phi . (X . grad) grad Phi = sum_k X_k V_i H_ik.
        vh = np.einsum("pi,pik->pk", self.velocity, self.hessian)
        return self.rho * np.einsum("pk,pi->ik", vh, self._weights)
