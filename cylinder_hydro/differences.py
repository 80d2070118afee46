"""Finite differences: backward stencils in time, Fornberg weights along a boundary."""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp

#: Backward differences of d/dt at level i+1, coefficients of phi(i+1), phi(i), ...:
#: "backward1" is the paper's first-order difference, "backward2" is BDF2.
TIME_SCHEMES = {
    "backward1": np.array([1.0, -1.0]),
    "backward2": np.array([1.5, -2.0, 0.5]),
}


def time_stencils(scheme: str, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Weights (c1 / dt, c2 / dt^2) of d/dt and d2/dt2 at the newest level, same length.

    d2/dt2 is the d/dt difference applied twice (c2 = c1 * c1, a convolution).  For
    the first-order scheme that is the usual (1, -2, 1).  Keeping d2/dt2 the square
    of d/dt keeps (d/dt + U d/dx)^2, the far-field free-surface operator, a perfect
    square after discretisation; a four-point d2/dt2 beside BDF2 breaks it, and
    then boundary modes grow for U != 0 at small steps.
    """
    if scheme not in TIME_SCHEMES:
        raise ValueError(f"time scheme must be one of {sorted(TIME_SCHEMES)}, not {scheme!r}")
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"time step must be positive and finite, not {dt}")
    c1 = TIME_SCHEMES[scheme]
    c2 = np.convolve(c1, c1)
    return np.pad(c1, (0, len(c2) - len(c1))) / dt, c2 / dt**2


def fornberg_weights(x0: float, x: np.ndarray, order: int) -> np.ndarray:
    """Weights of the ``order``-th derivative at x0 from values at nodes x (Fornberg 1988)."""
    n = len(x)
    c = np.zeros((n, order + 1))
    c1, c4 = 1.0, x[0] - x0
    c[0, 0] = 1.0
    for i in range(1, n):
        mn = min(i, order)
        c2, c5, c4 = 1.0, c4, x[i] - x0
        for j in range(i):
            c3 = x[i] - x[j]
            c2 *= c3
            if j == i - 1:
                for k in range(mn, 0, -1):
                    c[i, k] = c1 * (k * c[i - 1, k - 1] - c5 * c[i - 1, k]) / c2
                c[i, 0] = -c1 * c5 * c[i - 1, 0] / c2
            for k in range(mn, 0, -1):
                c[j, k] = (c4 * c[j, k] - k * c[j, k - 1]) / c3
            c[j, 0] = c4 * c[j, 0] / c3
        c1 = c2
    return c[:, order]


def derivative_matrix(s: np.ndarray, order: int, upwind: int = 0) -> sp.csr_matrix:
    """Sparse matrix of the ``order``-th derivative along nodes s (increasing).

    The entries of :func:`derivative_stencils`, shape (len(s), len(s)).
    """
    rows, cols, vals = derivative_stencils(s, order, upwind)
    return sp.csr_matrix((vals, (rows, cols)), shape=(len(s), len(s)))


def derivative_stencils(s: np.ndarray, order: int,
                        upwind: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows, columns and weights of the ``order``-th derivative along nodes s (increasing).

    Three-point stencils, centred inside and one-sided at the ends, where the
    second derivative takes four points so that it stays first-order accurate
    or better on any grid (second order on a uniform one).  ``upwind`` = +1
    (flow towards increasing s) or -1 shifts first-derivative stencils upstream,
    (i-2, i-1, i) or (i, i+1, i+2): second order, and dissipative for the short
    waves that central differences leave undamped (as Dawson's upstream
    differences for steady ship waves).

    The weights of every row are those of :func:`fornberg_weights`, found at once as
    the solutions of the rows' small Vandermonde systems (the moment conditions
    sum_j w_j h_j^m = order! delta_m,order for h_j = s_j - s_i), in units of the local
    spacing so that every system is well conditioned.
    """
    s = np.asarray(s, float)
    n = len(s)
    i = np.arange(n)
    width = np.where((order == 1) | ((i > 0) & (i < n - 1)), 3, 4)
    shift = upwind if order == 1 else 0
    rows, cols, vals = [], [], []
    for w in np.unique(width):
        at = i[width == w]
        lo = np.clip(at - w // 2 - shift, 0, n - w)
        idx = lo[:, None] + np.arange(w)
        h = s[idx] - s[at, None]
        scale = np.abs(h).max(axis=1, keepdims=True)
        powers = (h / scale)[:, None, :] ** np.arange(w)[None, :, None]
        rhs = np.zeros((len(at), w))
        rhs[:, order] = math.factorial(order)
        weights = np.linalg.solve(powers, rhs[..., None])[..., 0] / scale**order
        rows.append(np.repeat(at, w))
        cols.append(idx.ravel())
        vals.append(weights.ravel())
    return np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)


def arc_length(points: np.ndarray) -> np.ndarray:
    """Cumulative distance (m) along a polyline of shape (n, 2), starting at 0."""
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))])
