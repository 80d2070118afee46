"""The instantaneous second-order force on the hull, one model step at a time.

Near field (the paper's eq. (13), derived in docs/drift.md): with n the hull
normal into the body, S0 the mean wetted hull, X = (X1, X3) the first-order
motion, phi the total first-order unsteady potential (incident + diffracted +
radiated) and Phi the steady potential,

    F2 = int_S0 [ -rho/2 |grad phi|^2 + X . grad p1 + 1/2 X X : grad grad p_s ] n ds
         + sum over the two waterline points of 1/2 rho g zeta_r^2 n / |t_z|,

    p1 = -rho (phi_t + grad Phi . grad phi),   p_s = -rho/2 (|grad Phi|^2 - U^2),
    zeta_r = -(phi_t + grad Phi . grad phi) / g - X3 - X . grad(|grad Phi|^2 / 2) / g,

t_z being the vertical component of the hull tangent at the waterline, plus two
O(U^2 a^2) terms beyond the paper that make it consistent to O(U^2) (docs/drift.md,
section 2): the mean second-order potential's -rho int grad Phi . grad <phi2> n ds
(:mod:`cylinder_hydro.mean_potential`; up to 25 % of the drift at Fn = 0.14) and the
strip up to the steady set-up zeta0 at the waterline,
zeta0 (<p2 + X . grad p1> + <zeta_r dp1/dz>) n / |t_z| per waterline, with the turn of
the hull over it in Fz.  Its time average is the mean drift force; the offline runs
that take it are in :mod:`cylinder_hydro.drift`, the node's running mean in
:mod:`cylinder_hydro.loads`.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .conditions import segment_derivative
from .differences import derivative_matrix, fornberg_weights
from .mean_potential import MeanPotential
from .model import TimeDomainModel
from .stepper import canonical_csr, sparse_matvec_add
from .waves import IncidentWave, PointPhasors

#: Incident-wave derivatives the second-order force uses, in their stacked order.
_INCIDENT_KEYS = ("t", "x", "z", "xt", "zt", "xz", "xx")


def _hessian_gradient(flow, points: np.ndarray, h: float) -> np.ndarray:
    """Return dH_ik/dx_j of the steady Hessian at points, central differences, (n, 2, 2, 2).

    Index order [p, j, i, k], j the direction of the derivative; units 1/(m s).
    """
    out = np.empty((len(points), 2, 2, 2))
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        out[:, j] = (flow.hessian(points + e) - flow.hessian(points - e)) / (2.0 * h)
    return out


def _select(n_rows: int, n_cols: int, columns) -> sp.csr_matrix:
    """Sparse (n_rows, n_cols) matrix picking ``columns`` (one per row), with unit weights."""
    return sp.csr_matrix((np.ones(n_rows), (np.arange(n_rows), np.asarray(columns))),
                         shape=(n_rows, n_cols))


@dataclass(frozen=True)
class _Layout:
    """Where the force reads its fields: panels, waterline points, differences, steady flow.

    Attributes
    ----------
    fs : np.ndarray
        Free-surface panel indices, upstream to downstream.
    up, down : np.ndarray
        Panel indices of the upstream and downstream free surface.
    wl : np.ndarray of shape (4,)
        The two free-surface panels next to each waterline (upstream pair first).
    wl_w : list of two np.ndarray of shape (2,)
        Their linear extrapolation weights onto each waterline (-).
    at : np.ndarray of shape (4,)
        ``wl`` as positions within ``fs``.
    wl_factor : np.ndarray of shape (2, 2)
        n / |t_z| at each waterline (-): the strip of height h there has force h n / |t_z|.
    wl_W, wl_Q : np.ndarray of shape (2, 2)
        Steady velocity (m/s) and grad(|grad Phi|^2 / 2) (m/s^2) at each waterline
        (:func:`_waterline_velocity`).
    dx : scipy.sparse.csr_matrix
        Free-surface x-derivative (1/m) on all panels, corner values from the hull and the
        vertical boundaries.
    dx_fs : scipy.sparse.csr_matrix
        x-derivative (1/m) of what is known on the free-surface panels alone, one-sided
        at the segment ends.
    ds_hull : scipy.sparse.csr_matrix
        Derivative (1/m) along the hull panels alone, one-sided at the waterlines.
    hull_ends : list of two np.ndarray of shape (2,)
        Linear extrapolation weights (-) of the two hull panels at each end (upstream
        waterline first) onto that waterline, along the hull.
    flux_fs, flux_wl : scipy.sparse.csr_matrix
        The mean potential's free-surface data psi_z = dG/dx (1/m) in flux form,
        flux_fs @ G + flux_wl @ G_wl: on each panel the difference of G across its two
        ends over its length, G at the ends between panels interpolated linearly, at the
        waterline G_wl (the two waterlines, upstream first), at the truncation
        extrapolated.  Its sum over the panels times their lengths is exactly G's
        difference between the outer ends and the waterlines.
    hull_flux, hull_flux_wl : scipy.sparse.csr_matrix
        Derivative (1/m) along the hull in the same flux form, both ends given: on the
        panel values (n_hull, n_hull) and on the two waterlines' values (n_hull, 2).
    rest, rest_z : scipy.sparse.csr_matrix, np.ndarray
        E, the model's free-surface condition less the one the mean potential's data are
        derived from (a1 = 2W, a2 = W', g), over g, on the free-surface panels (m/s):
        rest @ phi ((n_fs, N), 1/m: (a3 phi_xx + a4 phi_x) / g with the model's own
        differences, corner values included) + rest_z phi_z ((n_fs,), -: g_e / g - 1).
        Zero for the "linear" condition; the set-up terms of the "second-order" one.
    rest_x, rest_xx : np.ndarray
        The same on the incident wave's analytic phi_x (a4 / g, -) and phi_xx (a3 / g, m),
        (n_fs,) each.
    W_fs : np.ndarray
        Steady horizontal velocity (m/s) on z = 0 at the free-surface panels.
    H_fs : np.ndarray of shape (n_fs, 2, 2)
        Steady Hessian (1/s) there.
    dH : np.ndarray of shape (n_hull, 2, 2, 2)
        Gradient of the steady Hessian at the hull points (:func:`_hessian_gradient`).
    """

    fs: np.ndarray
    up: np.ndarray
    down: np.ndarray
    wl: np.ndarray
    wl_w: list
    at: np.ndarray
    wl_factor: np.ndarray
    wl_W: np.ndarray
    wl_Q: np.ndarray
    dx: sp.csr_matrix
    dx_fs: sp.csr_matrix
    ds_hull: sp.csr_matrix
    hull_ends: list
    flux_fs: sp.csr_matrix
    flux_wl: sp.csr_matrix
    hull_flux: sp.csr_matrix
    hull_flux_wl: sp.csr_matrix
    rest: sp.csr_matrix
    rest_z: np.ndarray
    rest_x: np.ndarray
    rest_xx: np.ndarray
    W_fs: np.ndarray
    H_fs: np.ndarray
    dH: np.ndarray

    @classmethod
    def of(cls, model: TimeDomainModel) -> _Layout:
        """Return the layout of ``model``'s grid and steady flow."""
        grid, hull, flow = model.grid, model.spec.hull, model.flow
        c, zc, r = hull.half_beam, hull.centre_z, hull.radius
        up, down = grid.index("fs_up"), grid.index("fs_down")
        fs = np.asarray(grid.free_surface)
        # Free-surface x-derivative (all panels), for the elevation: at the ends of each
        # segment it takes phi's corner value from the hull or the vertical boundary.
        dx = (segment_derivative(grid, "fs_up", 1)
              + segment_derivative(grid, "fs_down", 1)).tocsr()
        # The x-derivative of what is known on the free-surface panels alone (phi and phi_n
        # for the mean potential's data), one-sided at the segment ends: phi_n on the hull is
        # not phi_z.
        dx_fs = sp.block_diag(
            [derivative_matrix(grid.midpoints[grid.index(name), 0], 1)
             for name in ("fs_up", "fs_down")]).tocsr()
        # The discrete potential is not continuous at the waterline corner: the value each
        # side extrapolates to the corner differs by a fraction of a panel times phi's
        # gradient, so a difference across the corner errs by that over the panel size,
        # which grows as the other side is refined.  The derivatives there are taken on each
        # side alone, and the mean potential's data end at the corner's gradient and
        # transport read where they are normal derivatives (docs/drift.md, section 2a).
        lengths = model.pressure.lengths
        s_hull = 0.5 * lengths[0] + np.concatenate(
            [[0.0], np.cumsum(0.5 * (lengths[1:] + lengths[:-1]))])
        ds_hull = derivative_matrix(s_hull, 1).tocsr()
        hull_ends = [fornberg_weights(0.0, s_hull[:2], 0),
                     fornberg_weights(lengths.sum(), s_hull[-2:], 0)]
        flux_fs, flux_wl = _flux_form(grid)
        hull_flux, hull_flux_wl = _flux_derivative(lengths, (True, True))
        # The model's free-surface condition beyond the one G is derived from (the set-up
        # terms of the second-order condition), with the model's own x-differences.
        coef, g = model.operators.fs, model.spec.g
        upwind = int(np.sign(flow.current))
        d1 = (segment_derivative(grid, "fs_up", 1, upwind)
              + segment_derivative(grid, "fs_down", 1, upwind)).tocsr()[fs]
        d2 = (segment_derivative(grid, "fs_up", 2)
              + segment_derivative(grid, "fs_down", 2)).tocsr()[fs]
        rest = (sp.diags(coef.a3 / g) @ d2 + sp.diags(coef.a4 / g) @ d1).tocsr()
        # Waterline points (upstream, downstream), the two free-surface panels next to each,
        # and the linear extrapolation weights onto the waterline.
        wl = np.concatenate([up[-2:], down[:2]])
        wl_w = [fornberg_weights(-c, grid.midpoints[up[-2:], 0], 0),
                fornberg_weights(c, grid.midpoints[down[:2], 0], 0)]
        # Exact hull at the waterline: normal into the body n = -(x, z - zc) / R; the strip
        # of height zeta_r has length zeta_r / |t_z| with |t_z| = c / R.
        n_wl = -np.array([[-c, -zc], [c, -zc]]) / r
        fs_points = np.column_stack([grid.midpoints[fs, 0], np.zeros(len(fs))])
        wl_W, wl_Q = _waterline_velocity(model)
        return cls(
            fs=fs, up=up, down=down, wl=wl, wl_w=wl_w,
            at=np.array([np.flatnonzero(fs == i)[0] for i in wl]),
            wl_factor=n_wl / (c / r), wl_W=wl_W, wl_Q=wl_Q, dx=dx, dx_fs=dx_fs, ds_hull=ds_hull,
            hull_ends=hull_ends, flux_fs=flux_fs, flux_wl=flux_wl, hull_flux=hull_flux,
            hull_flux_wl=sp.csr_matrix(hull_flux_wl), rest=rest, rest_z=coef.gravity / g - 1.0,
            rest_x=coef.a4 / g, rest_xx=coef.a3 / g,
            W_fs=flow.velocity(fs_points)[:, 0], H_fs=flow.hessian(fs_points),
            dH=_hessian_gradient(flow, model.pressure.points, 1e-4 * r),
        )


def _flux_derivative(h: np.ndarray,
                     given: tuple[bool, bool]) -> tuple[sp.csr_matrix, np.ndarray]:
    """Return the derivative (1/m) in flux form along a line of panels of lengths h (m).

    On each panel the difference of the values at its two ends over its length: the values
    at the ends between panels interpolated linearly from the two panels' values, at the
    line's first and last end given (``given``) or extrapolated linearly from the two panels
    there.  Returns the matrix on the panel values (n, n) and the columns (n, 2) on the two
    given end values (zero for an end that is not given).  The sum of the derivative times
    h is exactly the difference of the two end values.
    """
    n = len(h)
    x = np.cumsum(h) - 0.5 * h  # midpoints, from the first end
    ends = sp.lil_matrix((n + 1, n))
    for i in range(n - 1):
        ends[i + 1, i] = h[i + 1] / (h[i] + h[i + 1])
        ends[i + 1, i + 1] = h[i] / (h[i] + h[i + 1])
    columns = np.zeros((n + 1, 2))
    last = (n, [n - 2, n - 1], x[-1] + 0.5 * h[-1])
    for side, (row, pair, at) in enumerate(((0, [0, 1], 0.0), last)):
        if given[side]:
            columns[row, side] = 1.0
        else:
            ends[row, pair] = fornberg_weights(at, x[pair], 0)
    diff = sp.diags([-1.0 / h, 1.0 / h], [0, 1], shape=(n, n + 1)).tocsr()
    return (diff @ ends.tocsr()).tocsr(), diff @ columns


def _flux_form(grid) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Return d/dx on the free surface in flux form, (n_fs, n_fs) and (n_fs, 2), 1/m.

    :func:`_flux_derivative` along each side, its end at the waterline given (second
    matrix: on the upstream and the downstream waterline's value), the outer end
    extrapolated.  See :class:`_Layout`.
    """
    D_up, wl_up = _flux_derivative(grid.lengths[grid.index("fs_up")], (False, True))
    D_down, wl_down = _flux_derivative(grid.lengths[grid.index("fs_down")], (True, False))
    wl = np.vstack([np.column_stack([wl_up[:, 1], 0 * wl_up[:, 1]]),
                    np.column_stack([0 * wl_down[:, 0], wl_down[:, 0]])])
    return sp.block_diag([D_up, D_down]).tocsr(), sp.csr_matrix(wl)


def _waterline_velocity(model: TimeDomainModel) -> tuple[np.ndarray, np.ndarray]:
    """Steady velocity (m/s) and grad(|grad Phi|^2 / 2) (m/s^2) at the two waterlines, (2, 2) each.

    The waterline is a vertex of the double body where the closed form is singular: both
    are extrapolated linearly from two points 1 % and 2 % of c off the vertex on z = 0.
    """
    c = model.spec.hull.half_beam
    waterline = np.array([[-c, 0.0], [c, 0.0]])
    W, Q = [], []
    for delta in (0.01 * c, 0.02 * c):
        pts = waterline + np.array([[-delta, 0.0], [delta, 0.0]])
        v, H = model.flow.velocity(pts), model.flow.hessian(pts)
        W.append(v)
        Q.append(np.einsum("pi,pik->pk", v, H))
    return 2.0 * W[0] - W[1], 2.0 * Q[0] - Q[1]


def _state_primitives(model: TimeDomainModel, lay: _Layout) -> dict:
    """Primitive first-order fields as sparse operators on the stepper's state vector.

    The state is [phi(i), phi_n(i), phi(i-1), phi_n(i-1), ...] (2 L N columns,
    :meth:`~cylinder_hydro.stepper.Stepper.state`); phi_t by the scheme's backward
    difference.  Keys as :func:`_fields_of` reads (:func:`_primitives`).
    """
    n, levels = model.grid.size, model.operators.levels
    dt1 = np.asarray(model.operators.dt1, float)
    size = 2 * levels * n
    every = np.arange(n)

    def level(m: int, which: int) -> sp.csr_matrix:
        return _select(n, size, 2 * m * n + which * n + every)

    return _primitives(model, lay, level(0, 0), level(0, 1),
                       sum(w * level(m, 0) for m, w in enumerate(dt1)),
                       sum(w * level(m, 1) for m, w in enumerate(dt1)))


def _amplitude_primitives(model: TimeDomainModel, lay: _Layout) -> dict:
    """Return the primitive fields as operators on [phi, phi_n, phi_t, phi_n,t] (4 N columns).

    For complex amplitudes of a harmonic solution, whose phi_t is i w phi exactly.
    """
    n = model.grid.size
    blocks = [_select(n, 4 * n, b * n + np.arange(n)) for b in range(4)]
    return _primitives(model, lay, *blocks)


def _primitives(model: TimeDomainModel, lay: _Layout, phi0, phin0, phi_t, phin_t) -> dict:
    """Primitive first-order fields from operators giving phi, phi_n, phi_t, phi_n,t (N rows).

    grad phi on the hull = phi_s t + phi_n n ("grad_own" with phi_s from the hull panels
    alone, for the Hessian); x-derivatives on the free surface from its panels alone.
    Keys as :func:`_fields_of` reads.
    """
    P, fs, wl = model.pressure, lay.fs, lay.wl
    hull_cols = np.arange(model.grid.size)[model.hull_rows]
    t, nrm = P.tangents, P.normals
    diag = sp.diags
    phi_s, ds_phi_t, phin = P.ds @ phi0, P.ds @ phi_t, phin0[hull_cols]
    own_s = lay.ds_hull @ phi0[hull_cols]  # phi_s of the hull's own values
    fs_x = lay.dx_fs @ phi0[fs]
    return {
        "grad": [diag(t[:, i]) @ phi_s + diag(nrm[:, i]) @ phin for i in range(2)],
        "grad_own": [diag(t[:, i]) @ own_s + diag(nrm[:, i]) @ phin for i in range(2)],
        "grad_t": [diag(t[:, i]) @ ds_phi_t + diag(nrm[:, i]) @ phin_t[hull_cols]
                   for i in range(2)],
        "wl_t": phi_t[wl], "wl_x": fs_x[lay.at],
        "fs_t": phi_t[fs], "fs_x": fs_x, "fs_z": phin0[fs],
        "fs_zt": phin_t[fs], "fs_xz": lay.dx_fs @ phin0[fs], "fs_xt": lay.dx_fs @ phi_t[fs],
        "fs_rest": lay.rest @ phi0 + diag(lay.rest_z) @ phin0[fs],
    }


def _incident_primitives(n_hull: int, lay: _Layout) -> dict:
    """Return the same primitive fields as selections of the stacked incident values.

    Values 't', 'x', 'z', 'xt', 'zt', 'xz', 'xx' (:data:`_INCIDENT_KEYS`, stacked in that order)
    at the hull points, the four waterline columns and the free-surface panels.
    """
    n_wl = len(lay.wl)
    n_points = n_hull + n_wl + len(lay.fs)
    width = len(_INCIDENT_KEYS) * n_points

    def key(name: str, part: slice) -> sp.csr_matrix:
        cols = _INCIDENT_KEYS.index(name) * n_points + np.arange(n_points)[part]
        return _select(len(cols), width, cols)

    h, w_part, f_part = (slice(0, n_hull), slice(n_hull, n_hull + n_wl),
                         slice(n_hull + n_wl, None))
    return {"grad": [key("x", h), key("z", h)], "grad_own": [key("x", h), key("z", h)],
            "grad_t": [key("xt", h), key("zt", h)],
            "wl_t": key("t", w_part), "wl_x": key("x", w_part),
            "fs_t": key("t", f_part), "fs_x": key("x", f_part), "fs_z": key("z", f_part),
            "fs_zt": key("zt", f_part), "fs_xz": key("xz", f_part), "fs_xt": key("xt", f_part),
            "fs_rest": (sp.diags(lay.rest_xx) @ key("xx", f_part)
                        + sp.diags(lay.rest_x) @ key("x", f_part)
                        + sp.diags(lay.rest_z) @ key("z", f_part))}


def _fields_of(f: dict, model: TimeDomainModel, lay: _Layout,
               hull_w: np.ndarray) -> sp.csr_matrix:
    """Combine primitive fields ``f`` into the force's linear fields, one stacked operator.

    The fields: grad phi (2 n_hull rows), the linear waterline elevation
    -(phi_t + W phi_x) / g (2), sum_p n ds . grad p1 with
    grad p1 = -rho (grad phi_t + H_s grad phi + H_phi V) (4, [k, j] of F_k = sum_j X_j),
    the mean potential's hull data weighted by ``hull_w`` (4, the same [k, j]), r at
    the two waterlines (2), on the free surface zeta, phi_x, phi_z, q (4 n_fs), phi_x at
    the two waterlines from the hull's own grad phi (2) and E there (2, :class:`_Layout`).
    The Hessian of phi on the hull, symmetric and traceless, from H t = d(grad phi)/ds.
    """
    P, rho, g = model.pressure, model.spec.rho, model.spec.g
    wl_w, at, wl_W, W_fs, H_fs = lay.wl_w, lay.at, lay.wl_W, lay.W_fs, lay.H_fs
    weights = P.normals * P.lengths[:, None]
    t, nrm, V, H = P.tangents, P.normals, P.velocity, P.hessian
    diag = sp.diags
    tt_nn = np.einsum("pi,pj->pij", t, t) - np.einsum("pi,pj->pij", nrm, nrm)
    tn = np.einsum("pi,pj->pij", t, nrm)
    tt_nn_v = np.einsum("pij,pj->pi", tt_nn, V)
    tn_nt_v = np.einsum("pij,pj->pi", tn + tn.transpose(0, 2, 1), V)
    gx, gz = f["grad"]
    zeta = [-(sp.csr_matrix(w) @ (f["wl_t"][2 * j : 2 * j + 2]
                                  + wl_W[j, 0] * f["wl_x"][2 * j : 2 * j + 2])) / g
            for j, w in enumerate(wl_w)]
    ht = [lay.ds_hull @ g_own for g_own in f["grad_own"]]  # H t
    a = diag(t[:, 0]) @ ht[0] + diag(t[:, 1]) @ ht[1]
    b = diag(nrm[:, 0]) @ ht[0] + diag(nrm[:, 1]) @ ht[1]
    grad_p1 = [-rho * (f["grad_t"][i] + diag(H[:, i, 0]) @ gx
                       + diag(H[:, i, 1]) @ gz + diag(tt_nn_v[:, i]) @ a
                       + diag(tn_nt_v[:, i]) @ b) for i in range(2)]
    motion = [sp.csr_matrix(weights[:, k]) @ grad_p1[j] for k in range(2) for j in range(2)]
    # On the free surface zeta, phi_x, phi_z and q = phi_zt + W phi_xz + Phi_zz phi_z,
    # so that P2 = |grad phi|^2 / 2 + zeta q.
    zeta_fs = -(f["fs_t"] + diag(W_fs) @ f["fs_x"]) / g
    q = f["fs_zt"] + diag(W_fs) @ f["fs_xz"] + diag(H_fs[:, 1, 1]) @ f["fs_z"]
    # The hull data psi_n = a (n . X) - b (t . X) weighted: [k, j] of F_k = sum_j X_j, with H t
    # in flux form ending at the corner's gradient (V, phi_z): phi_x the wall's, read on the
    # hull (the body condition), phi_z the free surface's own phi_n, so that the hull's
    # inflow is exactly X1 times phi_z's difference between the corners.
    own_x = f["grad_own"][0]
    wall = [[sp.csr_matrix(lay.hull_ends[0]) @ own_x[:2],
             sp.csr_matrix(lay.hull_ends[1]) @ own_x[-2:]],
            [sp.csr_matrix(w) @ f["fs_z"][at[2 * j : 2 * j + 2]] for j, w in enumerate(wl_w)]]
    ht_c = [lay.hull_flux @ g_own + lay.hull_flux_wl @ sp.vstack(wall[i])
            for i, g_own in enumerate(f["grad_own"])]
    a_c = diag(t[:, 0]) @ ht_c[0] + diag(t[:, 1]) @ ht_c[1]
    b_c = diag(nrm[:, 0]) @ ht_c[0] + diag(nrm[:, 1]) @ ht_c[1]
    psi_hull = [sp.csr_matrix(hull_w[k] * nrm[:, j]) @ a_c
                - sp.csr_matrix(hull_w[k] * t[:, j]) @ b_c for k in range(2) for j in range(2)]
    r_fs = f["fs_xt"] + diag(H_fs[:, 0, 0]) @ f["fs_x"] + diag(H_fs[:, 0, 1]) @ f["fs_z"]
    r_wl = [sp.csr_matrix(w) @ r_fs[at[2 * j : 2 * j + 2]] for j, w in enumerate(wl_w)]
    # The rest of the model's free-surface condition at each waterline (E = rest above).
    rest_wl = [sp.csr_matrix(w) @ f["fs_rest"][at[2 * j : 2 * j + 2]] for j, w in enumerate(wl_w)]
    return canonical_csr(sp.vstack([gx, gz, *zeta, *motion, *psi_hull, *r_wl, zeta_fs,
                                    f["fs_x"], f["fs_z"], q, *wall[0], *rest_wl]))


class SecondOrderForce:
    """Instantaneous second-order force on the hull from the model's newest step.

    Every term of the force is a quadratic form in first-order fields that are linear in
    the stepper's state and in the incident wave: on the hull panels grad phi, and the
    combinations of grad phi_t and the Hessian of phi that the motion term sums, at the
    waterline the elevation.  These fields are assembled once as two sparse operators,
    one on the state vector (:meth:`~cylinder_hydro.stepper.Stepper.state`), one on the
    incident-wave values at the hull, waterline and free-surface points, so that a step
    is one sparse product on the state, the wave's values (one complex product, or the
    node's filter output), and one sparse product of the total form below.
    On a hull panel grad phi = phi_s t + phi_n n, phi_s by differences along the hull;
    the Hessian, symmetric and traceless, from H t = d(grad phi)/ds; phi_t by the
    scheme's backward difference.  The mean potential's term is a fixed linear form in
    its boundary data (one adjoint solve at construction), whose products of fields are
    formed each step: its instantaneous value is not a force, its time mean is.

    :meth:`components` evaluates the terms one by one from their weights; the total
    (:meth:`instantaneous`) is the same terms folded into one quadratic form
    z^T A_k z in z = (fields, X), a sparse matrix applied once per step.

    The constructor sequences the builders, one per part: the layout (:class:`_Layout`),
    the waterline term, the quadratic-velocity quadrature, the steady term, the mean
    potential's data, the set-up strip, the field operators, and the total form.

    Parameters
    ----------
    model : TimeDomainModel
        The model whose stepper holds the scattered/radiated potential.

    Attributes
    ----------
    fs_current : np.ndarray
        Double-body speed W (m/s) on z = 0 at the free-surface panels.
    incident_points : (np.ndarray, np.ndarray)
        x, z (m) where the fields read the incident wave: the hull points, the four
        waterline columns (z = 0) and the free-surface panels (z = 0).
    """

    def __init__(self, model: TimeDomainModel):
        self.model = model
        self.rho, self.g = model.spec.rho, model.spec.g
        self._n_hull = len(model.pressure.points)
        lay = _Layout.of(model)
        self._dx = lay.dx
        self.fs_current = lay.W_fs
        self._build_waterline(lay)
        self._build_quadratic_velocity(model)
        self._build_steady_term(model, lay)
        hull_w = self._build_mean_potential(model, lay)
        self._build_setup_strip(model, lay)
        self._build_field_operators(model, lay, hull_w)
        self._build_total_form()
        self._buffers()
        self._vectors = None  # the last PointPhasors vectors, and the fields' V of them
        self._field_vectors = None

    # -- builders, one part of the force each ---------------------------------------------

    def _build_waterline(self, lay: _Layout) -> None:
        """Build the relative-elevation term: 1/2 rho g zeta_r^2 n / |t_z| at each waterline.

        zeta_r = zeta - X3 - X . grad(|grad Phi|^2 / 2) / g = zeta - wl_motion @ X.
        """
        self._wl_motion = np.array([0.0, 1.0]) + lay.wl_Q / self.g
        self._wl_weights = 0.5 * self.rho * self.g * lay.wl_factor

    def _build_quadratic_velocity(self, model: TimeDomainModel) -> None:
        """Build -rho/2 |grad phi|^2 n ds as one product on the squares of (grad_x; grad_z)."""
        P = model.pressure
        weights = P.normals * P.lengths[:, None]
        self._quadratic_weights = -0.5 * self.rho * np.vstack([weights, weights])

    def _build_steady_term(self, model: TimeDomainModel, lay: _Layout) -> None:
        """Build the steady term 1/2 X X : grad grad p_s summed over the hull, X^T S_k X.

        p_s'' X X = -rho (|H X|^2 + V . (X . grad H) X).
        """
        P = model.pressure
        weights = P.normals * P.lengths[:, None]
        quad = (np.einsum("pij,pik->pjk", P.hessian, P.hessian)
                + np.einsum("pi,pjik->pjk", P.velocity, lay.dH))
        self._steady = -0.5 * self.rho * np.einsum("pk,pjl->kjl", weights, quad)

    def _build_mean_potential(self, model: TimeDomainModel, lay: _Layout) -> np.ndarray:
        """Build the mean second-order potential's force, a fixed linear form in its data.

        On the free surface in G = zeta phi_x - W P2 / g through psi_z = dG/dx in flux form
        (:class:`_Layout`), with G at each waterline zeta phi_x of the wall plus X1 E
        (W = 0 there, a stagnation point of the double body; E the rest of the model's
        free-surface condition, :class:`_Layout`); on the hull in psi_n = -n . H_phi X
        - 1/2 X X : n . grad H (:mod:`cylinder_hydro.mean_potential`), H_phi t in flux
        form ending at the corner's gradient.  Returns the weights (2, n_hull) on the hull
        data psi_n.
        """
        fs = lay.fs
        psi_weights = MeanPotential(model.grid, model.pressure, model.influence).force_weights()
        # The data conserve mass: what flows into the hull is the Stokes transport that the
        # surface layer carries at the waterline, where phi_x is the wall's velocity (an
        # identity of harmonic phi, docs/drift.md section 2a).  A net flux left at the corner
        # would act as a line source, whose force in the stream is rho U q.  The panels next
        # to the corner get phi_x from differences of a potential whose discrete error there
        # is a fixed fraction of a panel times its gradient, so G read from them misses the
        # corner's transport by a few per cent at any panel size; the flux form takes G at
        # the waterline from the wall and telescopes, so the free surface's net flux is
        # exactly G's difference between the far ends and the waterlines.
        w_fs = psi_weights[:, fs]
        w_G = np.asarray((lay.flux_fs.T @ w_fs.T).T)  # (2, n_fs), on G
        self._wl_transport = np.asarray((lay.flux_wl.T @ w_fs.T).T)  # (2, 2), on G_wl
        # On the products (zeta phi_x, phi_x^2, phi_z^2, zeta q) of the free-surface fields:
        # G = zeta phi_x - W (|grad phi|^2 / 2 + zeta q) / g.
        w_W = w_G * (lay.W_fs / self.g)
        self._fs_products = np.hstack([w_G, -0.5 * w_W, -0.5 * w_W, -w_W])
        panel = np.tile(np.arange(len(fs)), 4)
        self._fs_pairs = tuple(np.repeat(f, len(fs)) * len(fs) + panel
                               for f in ([0, 1, 2, 0], [1, 1, 2, 3]))
        hull_w = psi_weights[:, model.hull_rows]  # on psi_n
        self._psi_steady = -0.5 * np.einsum("kp,pi,pjil->kjl", hull_w, model.pressure.normals,
                                            lay.dH)
        return hull_w

    def _build_setup_strip(self, model: TimeDomainModel, lay: _Layout) -> None:
        """Build the strip up to the steady set-up zeta0 = (U^2 - |grad Phi|^2) / (2 g).

        At each waterline it adds zeta0 (<p2 + X . grad p1> + <zeta_r dp1/dz>) n / |t_z|, with
        p2 = -rho |grad phi|^2 / 2, grad p1 = -rho (r, q), r = phi_xt + Phi_xx phi_x
        + Phi_xz phi_z and q = dp1/dz / -rho there (grad Phi = 0), extrapolated from the
        two panels next to the hull.
        """
        hull = model.spec.hull
        c, r = hull.half_beam, hull.radius
        zeta0 = (model.spec.current**2 - np.sum(lay.wl_W**2, axis=1)) / (2.0 * self.g)
        self._setup_weights = (zeta0[:, None] * lay.wl_factor) * self.rho  # (2 waterlines, 2)
        # The hull turns over the strip: n ds/dz = (-+1, -(z - zc)/|x|) changes by
        # (0, -R^2/c^3) per metre up, which on the strip of height zeta0 + zeta_r adds
        # 1/2 rho g zeta0 <zeta_r^2> (0, -R^2/c^3) per waterline (Fz only).
        self._setup_turn = -0.5 * self.rho * self.g * zeta0 * r**2 / c**3  # (2 waterlines,)
        # phi_x, phi_z, q on the two panels next to each waterline, as indices into the
        # free-surface block [zeta, phi_x, phi_z, q] and their extrapolation weights.
        self._setup_rows = (np.arange(1, 4)[:, None] * len(lay.fs) + lay.at).ravel()
        self._setup_extrapolation = np.tile(np.concatenate(lay.wl_w), 3)

    def _build_field_operators(self, model: TimeDomainModel, lay: _Layout,
                               hull_w: np.ndarray) -> None:
        """Build the linear fields (:func:`_fields_of`) on the state and the incident values.

        The incident values are the derivatives 't', 'x', 'z', 'xt', 'zt', 'xz' (stacked in
        that order) at the hull points, the four waterline columns and the free-surface
        panels, one :class:`~cylinder_hydro.waves.PointPhasors` combination.
        """
        P, grid, fs, wl = model.pressure, model.grid, lay.fs, lay.wl
        self._state_rows = _fields_of(_state_primitives(model, lay), model, lay, hull_w)
        self._incident_rows = _fields_of(_incident_primitives(self._n_hull, lay), model, lay,
                                         hull_w)
        self._amplitude_inputs = (lay, hull_w)  # for the harmonic fields, built on first use
        self._amplitude_rows = None
        n_points = self._n_hull + len(wl) + len(fs)
        self.incident_points = (
            np.concatenate([P.points[:, 0], grid.midpoints[wl, 0], grid.midpoints[fs, 0]]),
            np.concatenate([P.points[:, 1], np.zeros(len(wl) + len(fs))]))
        self._phasors = PointPhasors(
            np.tile(self.incident_points[0], len(_INCIDENT_KEYS)),
            np.tile(self.incident_points[1], len(_INCIDENT_KEYS)),
            {"all": {k: np.repeat(np.eye(len(_INCIDENT_KEYS))[j], n_points)
                     for j, k in enumerate(_INCIDENT_KEYS)}},
        )

    def _build_total_form(self) -> None:
        """Fold every term into one quadratic form: F_k = z^T A_k z, z = (fields y, X).

        ``_form`` stacks A_0 and A_1, (2 n_z, n_z), from the same weights that
        :meth:`components` applies term by term; each term is a sum of outer products
        a b^T of linear functionals of z, given as (indices, weights).
        """
        ny = self._state_rows.shape[0]
        nz, h2, f0 = ny + 2, 2 * self._n_hull, 2 * self._n_hull + 12
        rows, cols, vals = [], [], []

        def outer(k, a, b, c):
            (ia, va), (ib, vb) = a, b
            rows.append(k * nz + np.repeat(ia, len(ib)))
            cols.append(np.tile(ib, len(ia)))
            vals.append(c * np.outer(va, vb).ravel())

        def unit(i):
            return np.array([i]), np.array([1.0])

        X0, X1 = ny, ny + 1
        # zeta_r at waterline j: y[h2 + j] - wl_motion[j] . X.
        zr = [(np.array([h2 + j, X0, X1]), np.concatenate([[1.0], -self._wl_motion[j]]))
              for j in range(2)]
        extrapolation = self._setup_extrapolation
        for k in range(2):
            rows.append(k * nz + np.arange(h2))  # quadratic: sum of weighted squares
            cols.append(np.arange(h2))
            vals.append(self._quadratic_weights[:, k])
            rows.append(k * nz + f0 + self._fs_pairs[0])  # mean potential, free surface
            cols.append(f0 + self._fs_pairs[1])
            vals.append(self._fs_products[k])
            for j in range(2):
                outer(k, zr[j], zr[j], self._wl_weights[j, k])  # waterline
                outer(k, unit(h2 + 2 + 2 * k + j), unit(ny + j), 1.0)  # motion
                outer(k, unit(h2 + 6 + 2 * k + j), unit(ny + j), 1.0)  # mean potential, hull
                # ... and at the waterline: G = zeta phi_x of the wall + X1 E.
                outer(k, unit(h2 + j), unit(ny - 4 + j), self._wl_transport[k, j])
                outer(k, unit(X0), unit(ny - 2 + j), self._wl_transport[k, j])
                for m in range(2):  # steady and the mean potential's X X part
                    outer(k, unit(ny + j), unit(ny + m),
                          self._steady[k, j, m] + self._psi_steady[k, j, m])
                # Set-up strip: -(p_x^2 / 2 + p_z^2 / 2 + (zeta_r + X3) q + X1 r) w_jk.
                px, pz, q = ((f0 + self._setup_rows[4 * f + 2 * j : 4 * f + 2 * j + 2],
                              extrapolation[4 * f + 2 * j : 4 * f + 2 * j + 2])
                             for f in range(3))
                c = -self._setup_weights[j, k]
                outer(k, px, px, 0.5 * c)
                outer(k, pz, pz, 0.5 * c)
                outer(k, (np.append(zr[j][0], X1), np.append(zr[j][1], 1.0)), q, c)
                outer(k, unit(X0), unit(h2 + 10 + j), c)
            if k == 1:
                for j in range(2):
                    outer(k, zr[j], zr[j], self._setup_turn[j])  # the hull's turn
        self._form = canonical_csr(sp.coo_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
            shape=(2 * nz, nz)))

    def bound_to(self, model: TimeDomainModel) -> SecondOrderForce:
        """Return this force on another model of the same operators (a copy of the model).

        Everything assembled is shared; only the state read at each step is ``model``'s.
        """
        out = copy.copy(self)
        out.model = model
        out._buffers()
        return out

    def _buffers(self) -> None:
        """Allocate the scratch of :meth:`instantaneous`: z = (fields, X) and A z."""
        self._z = np.empty(self._form.shape[1])
        self._u = np.empty(self._form.shape[0])

    def incident_vectors(self, k: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Phasor vectors (n_fields, len(k)) of the fields' incident part (PointPhasors).

        For wave numbers k (rad/m) and encounter frequencies w (rad/s): the fields of a
        tone of coefficient c are Re(V c), as in :meth:`_fields`; the node's incident
        filter designs its kernels from them (:mod:`cylinder_hydro.incident_filter`).
        """
        return np.asarray(self._incident_rows @ self._phasors.vectors(k, w)["all"])

    def _fields(self, wave: IncidentWave | np.ndarray | None, t: float,
                gain: float, out: np.ndarray) -> np.ndarray:
        """Write the linear fields (class docstring) of the total potential at t (s) to ``out``.

        ``wave`` is an incident wave, its fields' values already evaluated (an array of
        the fields' length, gain applied: the node's incident filter), or None.
        Returns ``out``.
        """
        if isinstance(wave, np.ndarray):
            np.copyto(out, wave)
        else:
            out[:] = 0.0
        sparse_matvec_add(self._state_rows, self.model.stepper.state(), out)
        if isinstance(wave, IncidentWave):
            vectors, constants = self._phasors.bind(wave)
            if vectors is not self._vectors:  # a new frequency set
                self._field_vectors = self._incident_rows @ vectors["all"]
                self._vectors = vectors
            c = PointPhasors.coefficients(constants, t)
            out += PointPhasors.values(self._field_vectors, gain * c)
        return out

    def free_surface_elevation(self) -> np.ndarray:
        """Linear elevation -(phi_t + W phi_x) / g (m) of the model's potential alone.

        On all free-surface panels, in the order of ``model.fs_rows``, at the newest step.
        """
        st = self.model.stepper
        return self.elevation(st.phi[0], st.time_derivative(self.model.fs_rows))

    # -- the force ------------------------------------------------------------------------

    def components(
        self, wave: IncidentWave | None, t: float, X: np.ndarray, X_dot: np.ndarray,
        gain: float = 1.0,
    ) -> dict[str, np.ndarray]:
        """Return the terms of the instantaneous second-order force [Fx, Fz] (N/m), by name.

        'quadratic' -rho/2 |grad phi|^2, 'motion' X . grad p1, 'steady' 1/2 X X : grad grad
        p_s (zero at U = 0), 'waterline' the relative-elevation term, 'mean_potential' the
        integrand whose mean is the mean potential's force (zero at U = 0), 'setup' the
        strip up to the steady set-up at the waterline (zero at U = 0).  X_dot does not
        enter (no term needs it without rotation); it is accepted for the interface.
        ``gain`` scales the incident wave (its ramp), as in the model's forcing.
        """
        y = self._fields(wave, t, gain, np.empty(self._state_rows.shape[0]))
        return self._terms(y, np.asarray(X, float))

    def _terms(self, y: np.ndarray, X: np.ndarray) -> dict[str, np.ndarray]:
        """Return the terms of :meth:`components` (N/m) of the fields y and the motion X (m)."""
        h2 = 2 * self._n_hull
        grad = y[:h2]
        quadratic = (grad * grad) @ self._quadratic_weights
        zr = y[h2 : h2 + 2] - self._wl_motion @ X
        waterline = (zr * zr) @ self._wl_weights
        motion = y[h2 + 2 : h2 + 6].reshape(2, 2) @ X
        steady = (self._steady @ X) @ X
        # Mean potential: the integrand whose time mean is -rho int grad Phi . grad <phi2> n ds.
        fs = y[h2 + 12 :]
        mean_potential = (self._fs_products @ (fs[self._fs_pairs[0]] * fs[self._fs_pairs[1]])
                          + self._wl_transport @ (y[h2 : h2 + 2] * y[-4:-2] + X[0] * y[-2:])
                          + y[h2 + 6 : h2 + 10].reshape(2, 2) @ X + (self._psi_steady @ X) @ X)
        px, pz, q = (fs[self._setup_rows] * self._setup_extrapolation).reshape(3, 2, 2).sum(-1)
        r = y[h2 + 10 : h2 + 12]
        setup = (-(0.5 * (px * px + pz * pz) + (zr + X[1]) * q + X[0] * r)) @ self._setup_weights
        setup[1] += (zr * zr) @ self._setup_turn
        return {"quadratic": quadratic, "motion": motion, "steady": steady,
                "waterline": waterline, "mean_potential": mean_potential, "setup": setup}

    def amplitude_fields(self, state: np.ndarray, incident: dict) -> np.ndarray:
        """Complex amplitudes of the linear fields (class docstring) of a harmonic solution.

        ``state``: amplitudes [phi, phi_n, phi_t, phi_n,t] (m^2/s, m/s, m^2/s^2, m/s^2) on all
        panels (4 N); ``incident``: the incident wave's derivatives by key ('t', 'x', 'z',
        'xt', 'zt', 'xz', SI units) at :attr:`incident_points`.  The same field operators
        as the time-domain state's, with phi_t given instead of differenced.
        """
        if self._amplitude_rows is None:
            lay, hull_w = self._amplitude_inputs
            self._amplitude_rows = _fields_of(_amplitude_primitives(self.model, lay),
                                              self.model, lay, hull_w)
        values = np.concatenate([incident[k] for k in _INCIDENT_KEYS])
        return self._amplitude_rows @ state + self._incident_rows @ values

    def mean_components(self, fields: np.ndarray, X: np.ndarray) -> dict[str, np.ndarray]:
        """Time means of the terms of :meth:`components` (N/m) for harmonic fields and motion.

        ``fields`` (:meth:`amplitude_fields`) and ``X`` (m) are complex amplitudes of
        exp(i w t).  Every term is quadratic, a mean plus a 2 w harmonic, so its mean is that
        over three equally spaced phases: 1/2 Re(a conj(b)) for each product a b.
        """
        phases = np.exp(2j * np.pi * np.arange(3) / 3)
        terms = [self._terms((fields * p).real, (np.asarray(X, complex) * p).real)
                 for p in phases]
        return {k: np.mean([t[k] for t in terms], axis=0) for k in terms[0]}

    def elevation(self, phi: np.ndarray, phi_t: np.ndarray) -> np.ndarray:
        """Linear elevation -(phi_t + W phi_x) / g (m) on the free-surface panels.

        ``phi`` (m^2/s) on all panels, ``phi_t`` (m^2/s^2) on ``model.fs_rows``, real values
        or complex amplitudes.
        """
        return -(phi_t + self.fs_current * (self._dx @ phi)[self.model.fs_rows]) / self.g

    def instantaneous(
        self, wave: IncidentWave | None, t: float, X: np.ndarray, X_dot: np.ndarray,
        gain: float = 1.0,
    ) -> np.ndarray:
        """Instantaneous second-order force [Fx, Fz] (N/m) at the newest step.

        Parameters
        ----------
        wave : IncidentWave, np.ndarray or None
            The incident wave whose potential is added to the model's, or the values of
            its part of the fields (:meth:`incident_vectors`, ``gain`` already applied);
            None when the model's potential is the whole field (radiation only).
        t : float
            Time (s) of the model's newest step.
        X, X_dot : np.ndarray of shape (2,)
            First-order motion (m) and velocity (m/s), sway and heave.
        gain : float
            Factor on the incident wave (its ramp), 1 once ramped in.
        """
        z = self._z
        ny = len(z) - 2
        self._fields(wave, t, gain, z[:ny])
        z[ny:] = X
        return self._form_at(z)

    def with_incident(self, z: np.ndarray, X: np.ndarray) -> np.ndarray:
        """:meth:`instantaneous` on incident fields' values given in place in ``z``.

        ``z`` (n_fields + 2,) holds the values of the fields' incident part
        (:meth:`incident_vectors`, the ramp's gain applied) in its first n_fields entries;
        the model's part and the motion X (m) are written into it, so that the values
        are not copied. Returns [Fx, Fz] (N/m).
        """
        ny = len(z) - 2
        sparse_matvec_add(self._state_rows, self.model.stepper.state(), z[:ny])
        z[ny:] = X
        return self._form_at(z)

    def _form_at(self, z: np.ndarray) -> np.ndarray:
        """Return the total quadratic form [Fx, Fz] (N/m) at z = (fields, X)."""
        u = self._u
        u.fill(0.0)
        sparse_matvec_add(self._form, z, u)
        return np.dot(u.reshape(2, -1), z)
