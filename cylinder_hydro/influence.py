"""Rankine influence matrices of constant-strength straight panels.

Green's second identity with G = ln|x - xi| / (2 pi) and n out of the fluid,
collocated at panel midpoints (Yeung 1973), reads D phi = E phi_n with

    D_ij = delta_ij / 2 - int_j dG/dn_xi ds,    E_ij = -int_j G ds.

Both integrals are exact for straight panels: in panel coordinates (u along
the panel from the foot of the collocation point, eta its signed distance
along n), int ln r ds = [u ln r - u] + eta theta and
int dG/dn ds = -theta / (2 pi), theta being the angle that panel j subtends.
The self term of the dipole integral is its principal value, zero.
"""

from __future__ import annotations

import numpy as np

from .geometry import Grid


def influence_matrices(grid: Grid) -> tuple[np.ndarray, np.ndarray]:
    """Return (D, E), both of shape (N, N), for the collocation points of ``grid``."""
    # x and z components as separate (N, N) arrays: reductions over a length-2 last axis
    # and (N, N, 2) temporaries cost several times the arctan2 and log themselves.
    (px, pz), (ax, az) = grid.midpoints.T[:, :, None], grid.start.T[:, None, :]
    (tx, tz), (nx, nz) = grid.tangents.T[:, None, :], grid.normals.T[:, None, :]
    h = grid.lengths[None, :]

    dx, dz = px - ax, pz - az
    u1 = -(dx * tx + dz * tz)  # panel start relative to the foot of p
    u2 = u1 + h
    eta = dx * nx + dz * nz
    eta2 = eta * eta
    theta = np.arctan2(eta * (u2 - u1), eta2 + u1 * u2)
    np.fill_diagonal(theta, 0.0)

    def antiderivative(u):
        r2 = u * u + eta2
        with np.errstate(divide="ignore", invalid="ignore"):
            val = 0.5 * u * np.log(r2) - u
        val[r2 == 0.0] = 0.0
        return val

    source = (antiderivative(u2) - antiderivative(u1) + eta * theta) / (2.0 * np.pi)
    D = theta / (2.0 * np.pi)  # -int dG/dn ds off the diagonal, 1/2 on it
    D[np.diag_indices(grid.size)] += 0.5
    E = -source
    return D, E
