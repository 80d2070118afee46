"""Boundary conditions as explicit formulas for phi_n at the new time level.

Every boundary condition of the model is written as

    phi_n(i+1) = sum_{m>=0} P_m phi(i+1-m) + sum_{m>=1} Q_m phi_n(i+1-m) + s * f(i+1),

with sparse P_m, Q_m (rows only where the condition lives) and a forcing f in
the units of each condition, scaled by s.  Substituting this into
D phi = E phi_n removes phi_n from the unknowns (the paper's remedy for the
instability of the obvious scheme); :mod:`cylinder_hydro.stepper` does that.

Free surface (z = 0, phi_n = phi_z), in the form

    phi_tt + a1 phi_xt + a2 phi_t + a3 phi_xx + a4 phi_x + g_e phi_z = f,

    Neumann-Kelvin:    a1 = 2U, a3 = U^2, a2 = a4 = 0, g_e = g;
    linear in U:       a1 = 2W, a2 = W', a3 = a4 = 0, g_e = g;
    second order in U: a1 = 2W, a2 = W', a3 = (3 W^2 - U^2) / 2, a4 = 3 W W',
                       g_e = g - zeta0 w^2,  zeta0 = (U^2 - W^2) / (2 g),

W(x) being the double-body speed on z = 0 (docs/free_surface.md derives them).
Optionally (beyond the paper), damping zones at both ends of the free surface add
2 nu (phi_t + W phi_x) + nu^2 phi to the left-hand side for the model's own
potential, with nu(x) rising from 0 to nu_max over the zone (:func:`beach_damping`):
Rayleigh damping of the kinematic and dynamic conditions in the frame moving with
the water, (d/dt + W d/dx + nu)^2 phi where the flow is uniform. It absorbs the waves
the absorbing conditions, tuned to one frequency, would reflect. The incident wave
is not damped: its forcing f = -L[phi_inc] uses the undamped condition.
The last term stands for zeta0 phi_ttz, the steady elevation's share, taken
at the tuning frequency w: written with a time difference, it makes the
effective gravity g - zeta0 s^2 negative for the fast modes s > sqrt(g / zeta0)
that a small step resolves, and they grow.
Vertical boundaries: phi_tt + (c_a + c_b) phi_nt - c_a c_b phi_zz = 0, the
paper's eq. (11) with phi_nn = -phi_zz.  Hull: phi_n = f (the body condition).
Bottom: phi_n = 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .differences import arc_length, derivative_stencils, fornberg_weights, time_stencils
from .geometry import Grid
from .steady_flow import surface_speed
from .waves import AbsorbingSpeeds


@dataclass(frozen=True)
class FreeSurfaceCoefficients:
    """Coefficients a1..a4 (SI) and g_e (m/s^2) of the free-surface condition, (n_fs,) each."""

    a1: np.ndarray
    a2: np.ndarray
    a3: np.ndarray
    a4: np.ndarray
    gravity: np.ndarray

    @classmethod
    def build(cls, flow, x: np.ndarray, fs_condition: str, g: float, omega: float):
        """Coefficients at abscissae x (m) for the steady ``flow``, tuned to omega (rad/s)."""
        U = flow.current
        zero = np.zeros_like(x)
        if fs_condition == "nk":
            return cls(2 * U + zero, zero, U * U + zero, zero, g + zero)
        W, dW = surface_speed(flow, x)
        if fs_condition == "linear":
            return cls(2 * W, dW, zero, zero, g + zero)
        if fs_condition == "second-order":
            zeta0 = (U * U - W * W) / (2 * g)
            return cls(2 * W, dW, 0.5 * (3 * W * W - U * U), 3 * W * dW, g - zeta0 * omega**2)
        raise ValueError(f"unknown free-surface condition {fs_condition!r}")

    def apply(self, d: dict[str, np.ndarray]) -> np.ndarray:
        """Left-hand side of the condition for analytic derivatives ``d`` (see IncidentWave)."""
        return (
            d["tt"]
            + self.a1 * d["xt"]
            + self.a2 * d["t"]
            + self.a3 * d["xx"]
            + self.a4 * d["x"]
            + self.gravity * d["z"]
        )


@dataclass(frozen=True)
class BoundaryOperators:
    """The sparse operators P_m, Q_m and the forcing scale s (see module docstring).

    Attributes
    ----------
    P : list of scipy.sparse.csr_matrix, each (N, N)
        Coefficients of phi(i+1-m), m = 0 .. L-1.
    Q : list of scipy.sparse.csr_matrix, each (N, N)
        Coefficients of phi_n(i+1-m); Q[0] is zero.
    scale : np.ndarray of shape (N,)
        Multiplies the forcing f of each row.
    fs : FreeSurfaceCoefficients
        The free-surface coefficients, for forcing terms built elsewhere.
    dt1 : np.ndarray
        Weights of d/dt at the newest level, (phi(i+1), phi(i), ...) (1/s).
    """

    P: list
    Q: list
    scale: np.ndarray
    fs: FreeSurfaceCoefficients
    dt1: np.ndarray

    @property
    def levels(self) -> int:
        """Number of time levels L the scheme couples."""
        return len(self.P)


#: The segments met at the (start, end) of each segment along the contour.  Values
#: at a corner come from the segment met there, as the paper does ("edge values
#: extrapolated from the intersecting boundary"); at the bottom, a wall, the
#: corner is a mirror node (phi_n = 0).  One-sided stencils at the inflow end
#: of the free surface instead let boundary modes grow for U != 0.
CROSSING = {
    "fs_up": ("left", "hull"),
    "hull": ("fs_up", "fs_down"),
    "fs_down": ("hull", "right"),
    "right": ("fs_down", "bottom"),
    "left": ("bottom", "fs_up"),
}


def _corner_columns(grid: Grid, crossing: str, corner: np.ndarray) -> list[tuple[int, float]]:
    """Columns and weights extrapolating phi to ``corner`` along ``crossing``.

    Quadratic, so that a second difference through the corner stays consistent.
    """
    idx = grid.index(crossing)
    dist = np.hypot(*(grid.midpoints[idx] - corner).T)
    near = np.argsort(dist)[:3]
    weights = fornberg_weights(0.0, dist[near], 0)
    return [(int(idx[k]), float(w)) for k, w in zip(near, weights, strict=True)]


def segment_derivative(grid: Grid, name: str, order: int, upwind: int = 0) -> sp.csr_matrix:
    """d^order/ds^order along segment ``name`` in the contour direction, shape (N, N).

    s is arc length (m); on the free surface d/ds = d/dx, on the vertical
    boundaries d2/ds2 = d2/dz2.  Rows outside the segment are zero.
    """
    idx = grid.index(name)
    s_nodes = arc_length(np.vstack([grid.start[idx[0]], grid.midpoints[idx], grid.end[idx[-1]]]))
    columns = [[(int(j), 1.0)] for j in idx]
    s_own = list(s_nodes[1:-1])
    first, last = CROSSING[name]
    nodes, cols = [], []
    for end, crossing in ((0, first), (1, last)):
        corner = grid.start[idx[0]] if end == 0 else grid.end[idx[-1]]
        s_corner = s_nodes[0] if end == 0 else s_nodes[-1]
        if crossing == "bottom":  # mirror node across the wall
            j = 0 if end == 0 else -1
            nodes.append(2.0 * s_corner - s_own[j])
            cols.append(columns[j])
        else:
            nodes.append(s_corner)
            cols.append(_corner_columns(grid, crossing, corner))
    s_all = np.array([nodes[0], *s_own, nodes[1]])
    col_all = [cols[0], *columns, cols[1]]
    order_idx = np.argsort(s_all)
    s_all = s_all[order_idx]
    col_all = [col_all[k] for k in order_idx]
    # The derivative's rows at the segment's own nodes, each node column spread onto the
    # grid columns it stands for (a corner node is a combination of its neighbours').
    position = np.empty(len(s_all), dtype=int)
    position[order_idx] = np.arange(len(s_all))
    grid_row = np.full(len(s_all), -1)
    grid_row[position[1:-1]] = idx
    width = np.array([len(node) for node in col_all])
    node_cols = np.array([j for node in col_all for j, _ in node])
    node_weights = np.array([w for node in col_all for _, w in node])
    first_entry = np.cumsum(width) - width
    r, q, v = derivative_stencils(s_all, order, upwind)
    own = grid_row[r] >= 0
    r, q, v = r[own], q[own], v[own]
    counts = width[q]
    each = np.repeat(np.arange(len(q)), counts)  # stencil entry of each product entry
    within = np.arange(len(each)) - np.repeat(np.cumsum(counts) - counts, counts)
    entry = first_entry[q][each] + within
    return sp.csr_matrix((v[each] * node_weights[entry], (grid_row[r][each], node_cols[entry])),
                         shape=(grid.size, grid.size))


def hull_tangential_derivative(grid: Grid) -> sp.csr_matrix:
    """d/ds along the hull in the contour direction, rows of the hull panels, (n_hull, N)."""
    return segment_derivative(grid, "hull", 1)[grid.index("hull")]


def beach_damping(grid: Grid, zones: tuple[float, float], nu_max: float) -> np.ndarray:
    """Damping rate nu (1/s) on the free-surface panels: quadratic ramps at both ends.

    nu = nu_max ((x - x_start) / L)^2 within the outer L = ``zones`` (upstream,
    downstream) metres of each side, 0 elsewhere; in the order of ``grid.free_surface``.
    """
    x = grid.midpoints[grid.free_surface, 0]
    x_left, x_right = grid.start[:, 0].min(), grid.start[:, 0].max()
    nu = np.zeros_like(x)
    for length, into in ((zones[0], x_left + zones[0] - x), (zones[1], x - x_right + zones[1])):
        if length > 0:
            inside = into > 0
            nu[inside] += nu_max * (into[inside] / length) ** 2
    return nu


def boundary_operators(
    grid: Grid,
    flow,
    fs_condition: str,
    speeds: tuple[AbsorbingSpeeds, AbsorbingSpeeds],
    omega: float,
    dt: float,
    scheme: str,
    g: float,
    damping: np.ndarray | None = None,
) -> BoundaryOperators:
    """Assemble P_m, Q_m and s for the whole contour (see module docstring).

    Parameters
    ----------
    speeds : (upstream, downstream) AbsorbingSpeeds
        Tuning of the vertical boundaries.
    omega : float
        Tuning (encounter) frequency (rad/s).
    dt : float
        Time step (s).
    scheme : str
        "backward1" or "backward2", see :data:`cylinder_hydro.differences.TIME_SCHEMES`.
    damping : np.ndarray, optional
        Damping rate nu (1/s) of the damping zones on the free-surface panels
        (:func:`beach_damping`); none when omitted.
    """
    c1, c2 = time_stencils(scheme, dt)
    n, levels = grid.size, len(c2)
    fs = grid.free_surface
    on_fs = np.zeros(n)
    on_fs[fs] = 1.0

    x_fs = grid.midpoints[fs, 0]
    coef = FreeSurfaceCoefficients.build(flow, x_fs, fs_condition, g, omega)

    def spread(values):  # free-surface values onto a diagonal of the full size
        full = np.zeros(n)
        full[fs] = values
        return sp.diags(full)

    up = int(np.sign(flow.current))  # the steady flow on z = 0 never reverses
    Dx = segment_derivative(grid, "fs_up", 1, up) + segment_derivative(grid, "fs_down", 1, up)
    Dxx = segment_derivative(grid, "fs_up", 2) + segment_derivative(grid, "fs_down", 2)
    inv_fs = spread(1.0 / coef.gravity)
    nu = np.zeros_like(x_fs) if damping is None else np.asarray(damping, float)
    # The damping zones' 2 nu (phi_t + W phi_x) + nu^2 phi, W = a1 / 2 in every variant.
    a1, a2, a3, a4, a0 = (spread(v) for v in (
        coef.a1, coef.a2 + 2 * nu, coef.a3, coef.a4 + nu * coef.a1, nu * nu))
    fs_rows = sp.diags(on_fs)

    # Vertical boundaries: S phi_nt = -phi_tt + P phi_zz.
    S = np.zeros(n)
    Pc = np.zeros(n)
    on_v = np.zeros(n)
    for name, spd in (("left", speeds[0]), ("right", speeds[1])):
        idx = grid.index(name)
        S[idx], Pc[idx], on_v[idx] = spd.sum, spd.product, 1.0
    if np.any(S[on_v > 0] <= 0):
        raise ValueError("absorbing condition needs c_a + c_b > 0 on both boundaries")
    Dzz = segment_derivative(grid, "left", 2) + segment_derivative(grid, "right", 2)
    inv_v = sp.diags(np.where(on_v > 0, 1.0 / (np.where(S > 0, S, 1.0) * c1[0]), 0.0))
    v_rows = sp.diags(on_v)

    P, Q = [], []
    for m in range(levels):
        fs_op = c2[m] * fs_rows + c1[m] * (a1 @ Dx + a2)
        v_op = c2[m] * v_rows
        if m == 0:
            fs_op = fs_op + a3 @ Dxx + a4 @ Dx + a0
            v_op = v_op - sp.diags(Pc) @ Dzz
        P.append((-(inv_fs @ fs_op) - inv_v @ v_op).tocsr())
        if m == 0:
            Q.append(sp.csr_matrix((n, n)))
        else:
            Q.append((-(inv_v @ sp.diags(S * c1[m]))).tocsr())

    scale = np.ones(n)
    scale[fs] = 1.0 / coef.gravity
    scale[on_v > 0] = 0.0
    scale[grid.index("bottom")] = 0.0
    return BoundaryOperators(P, Q, scale, coef, c1)
