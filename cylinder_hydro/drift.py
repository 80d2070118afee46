"""Mean second-order (drift) forces: near-field pressure integration and far field.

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
the hull over it in Fz.  Its time average is the mean drift force.

Far field: the scattered wave on the free surface is fitted by one outgoing wave on
each side, and its amplitude carried by wave action from the local double-body current
of the fit window to the uniform stream (:func:`action_amplitude`).  The mean
momentum flux through
a vertical plane, to second order and with the mean mass flux eliminated, is

    M = 1/2 rho g <zeta^2> + rho U <phi_x zeta>|_{z=0} + 1/2 rho int <phi_x^2 - phi_z^2> dz,

which for a wave of elevation amplitude b, wave number kappa (sign: direction
of its phase) and intrinsic frequency sigma = w - kappa U > 0 is
|b|^2 (rho g / 4 + sign(kappa) rho U sigma / 2).  The mean force on the body
is M(upstream) - M(downstream); at U = 0 it is 1/2 rho g a^2 |R|^2.

Runs (:func:`drift_case`): damping zones beyond the fit windows, and a length from the
group velocity of the slower outgoing wave (:func:`drift_periods`).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp
from scipy.optimize import minimize_scalar

from .coefficients import (
    Case,
    RunSettings,
    check_run_length,
    settling_periods,
    validity_warnings,
)
from .conditions import segment_derivative
from .differences import derivative_matrix, fornberg_weights
from .geometry import GridSpec
from .mean_potential import MeanPotential
from .model import TimeDomainModel
from .stepper import canonical_csr, sparse_matvec_add
from .waves import (
    IncidentWave,
    PointPhasors,
    outgoing_wavenumbers,
)

#: Run settings for drift but its length, which :func:`drift_periods` sets per case: a
#: 4-period ramp (small motion transients), the fit on the last 3 periods; 150 steps per
#: period: the travelling waves are not damped by the step between body and fit window
#: (the far field is read without a decay), and the free body's response near heave
#: resonance is in phase (docs/drift.md, sections 4 and 9).
DRIFT_RUN = RunSettings(steps_per_period=150, periods=16, ramp_periods=4.0, fit_periods=3)
#: Domain of 5 wavelengths each side, 60 free-surface panels per wavelength far out
#: (240 near the waterline), 160 hull panels: the waterline term converges with the
#: hull and near free-surface panels, |R|^2 + |T|^2 with the free-surface ones.
DRIFT_GRID = GridSpec(n_hull=160, n_fs_upstream=300, domain_wavelengths=5.0, n_bottom=20)
#: Damping zones over the outer 2.5 of the 5 wavelengths, from where the fit windows end:
#: what the absorbing conditions reflect with current (it moved the near field by up to
#: 10 % over 10 more periods at Fn = 0.14) is absorbed, the upstream corner, which grows
#: at tau = 0.196 without them, stays bounded, and what the zones themselves send back
#: is too small to move the settled drift (over 1.5 wavelengths it came back after
#: 15-28 periods and moved the near field by 0.67 % at U = 0; docs/drift.md, section 9).
DRIFT_ZONE = 2.5

#: Incident-wave derivatives the second-order force uses, in their stacked order.
_INCIDENT_KEYS = ("t", "x", "z", "xt", "zt", "xz")


def drift_case(omega: float, fn: float, periods: int | None = None, **kw) -> Case:
    """Case from w0 sqrt(R/g) and Fn with the drift settings.

    :data:`DRIFT_GRID`, :data:`DRIFT_ZONE` and :data:`DRIFT_RUN` unless given as
    ``grid``, ``damping_zone`` and ``run`` (further keywords go to
    :meth:`Case.nondimensional`); the run lasts ``periods``, by default
    :func:`drift_periods` of the case.
    """
    kw.setdefault("grid", DRIFT_GRID)
    kw.setdefault("damping_zone", DRIFT_ZONE)
    case = Case.nondimensional(omega, fn, run=kw.pop("run", DRIFT_RUN), **kw)
    return replace(case, run=replace(case.run, periods=periods or drift_periods(case)))


def drift_periods(case: Case) -> int:
    """Run length (periods of encounter) that lets the whole undamped free surface settle.

    :func:`~cylinder_hydro.coefficients.settling_periods` in whole periods, then the fit
    window: 12 periods at U = 0, 15 at tau = 0.196 (Fn = 0.14, w0 sqrt(R/g) = 1.2),
    unbounded as tau -> 1/4.  The wave fronts the ramp sends out carry the mean
    second-order potential's sinks; the fit waits until they are in the zones.
    """
    # Rounded first so that U = 0's exact 2 periods per wavelength are not one more.
    return math.ceil(round(settling_periods(case), 6)) + case.run.fit_periods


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


class SecondOrderForce:
    """Instantaneous second-order force on the hull from the model's newest step.

    Every term of the force is a quadratic form in first-order fields that are linear in
    the stepper's state and in the incident wave: on the hull panels grad phi, and the
    combinations of grad phi_t and the Hessian of phi that the motion term sums, at the
    waterline the elevation.  These fields are assembled once as two sparse operators,
    one on the state vector (:meth:`~cylinder_hydro.stepper.Stepper.state`), one on the
    incident-wave values at the hull, waterline and free-surface points, so that a step
    is one sparse product on the state, one complex product for the wave and a few sums.
    On a hull panel grad phi = phi_s t + phi_n n, phi_s by differences along the hull;
    the Hessian, symmetric and traceless, from H t = d(grad phi)/ds; phi_t by the
    scheme's backward difference.  The mean potential's term is a fixed linear form in
    its boundary data (one adjoint solve at construction), whose products of fields are
    formed each step: its instantaneous value is not a force, its time mean is.

    Parameters
    ----------
    model : TimeDomainModel
        The model whose stepper holds the scattered/radiated potential.
    """

    def __init__(self, model: TimeDomainModel):
        self.model = model
        spec, grid, P = model.spec, model.grid, model.pressure
        self.rho, self.g = spec.rho, spec.g
        n_hull, n, levels = len(P.points), grid.size, model.operators.levels
        self._n_hull = n_hull
        weights = P.normals * P.lengths[:, None]
        # Free-surface x-derivative (all panels), for the elevation: at the ends of each
        # segment it takes phi's corner value from the hull or the vertical boundary.
        self._dx = (segment_derivative(grid, "fs_up", 1)
                    + segment_derivative(grid, "fs_down", 1)).tocsr()
        # The x-derivative of what is known on the free-surface panels alone (phi_n, the mean
        # potential's G), one-sided at the segment ends: phi_n on the hull is not phi_z, and
        # G has no value beyond the free surface (a zero corner value there puts a spurious
        # source of the size of G at the waterline, which a swaying hull makes large).
        dx_fs = sp.block_diag(
            [derivative_matrix(grid.midpoints[grid.index(name), 0], 1)
             for name in ("fs_up", "fs_down")]).tocsr()
        hull = spec.hull
        c, zc, r = hull.half_beam, hull.centre_z, hull.radius
        up, down = grid.index("fs_up"), grid.index("fs_down")
        # Waterline points (upstream, downstream), the two free-surface panels next to each,
        # and the linear extrapolation weights onto the waterline.
        wl = np.concatenate([up[-2:], down[:2]])
        wl_w = [fornberg_weights(-c, grid.midpoints[up[-2:], 0], 0),
                fornberg_weights(c, grid.midpoints[down[:2], 0], 0)]
        # Exact hull at the waterline: normal into the body n = -(x, z - zc) / R; the strip
        # of height zeta_r has length zeta_r / |t_z| with |t_z| = c / R.
        n_wl = -np.array([[-c, -zc], [c, -zc]]) / r
        wl_factor = n_wl / (c / r)
        # Steady velocity and grad(|grad Phi|^2 / 2) at the waterline points, a vertex of
        # the double body where the closed form is singular: extrapolated linearly from
        # two points 1 % and 2 % of c off the vertex on z = 0.
        waterline = np.array([[-c, 0.0], [c, 0.0]])
        W, Q = [], []
        for delta in (0.01 * c, 0.02 * c):
            pts = waterline + np.array([[-delta, 0.0], [delta, 0.0]])
            v, H = model.flow.velocity(pts), model.flow.hessian(pts)
            W.append(v)
            Q.append(np.einsum("pi,pik->pk", v, H))
        wl_W = 2.0 * W[0] - W[1]
        # zeta_r = zeta - X3 - X . grad(|grad Phi|^2 / 2) / g = zeta - wl_motion @ X.
        self._wl_motion = np.array([0.0, 1.0]) + (2.0 * Q[0] - Q[1]) / self.g
        self._wl_weights = 0.5 * self.rho * self.g * wl_factor
        # -rho/2 |grad phi|^2 n ds as one product on the squares of (grad_x; grad_z).
        self._quadratic_weights = -0.5 * self.rho * np.vstack([weights, weights])
        # The steady term 1/2 X X : grad grad p_s summed over the hull, a quadratic form
        # X^T S_k X: p_s'' X X = -rho (|H X|^2 + V . (X . grad H) X).
        V, H = P.velocity, P.hessian
        dH = _hessian_gradient(model.flow, P.points, 1e-4 * hull.radius)
        quad = np.einsum("pij,pik->pjk", H, H) + np.einsum("pi,pjik->pjk", V, dH)
        self._steady = -0.5 * self.rho * np.einsum("pk,pjl->kjl", weights, quad)
        # The mean second-order potential's force, a fixed linear form in its boundary data
        # (mean_potential): on the free surface in G = zeta phi_x - W P2 / g through
        # psi_z = dG/dx, on the hull in psi_n = -n . H_phi X - 1/2 X X : n . grad H.
        fs = np.asarray(grid.free_surface)
        x_fs = grid.midpoints[fs, 0]
        fs_points = np.column_stack([x_fs, np.zeros(len(fs))])
        W_fs = model.flow.velocity(fs_points)[:, 0]
        self.fs_current = W_fs
        H_fs = model.flow.hessian(fs_points)
        Pzz_fs = H_fs[:, 1, 1]
        psi_weights = MeanPotential(grid, P, model.influence).force_weights()
        # The data conserve mass: what flows into the hull is the Stokes transport that the
        # surface layer carries at the waterline (an identity of harmonic phi), so over the
        # hull and the free surface out to a distance a the net flux is G(a) - G(-a).  The
        # discretisation does not quite conserve it at the corner, where a swaying
        # wall-sided hull makes phi's second derivatives log-singular; the imbalance q would
        # act as a line source, whose force in the stream is rho U q (all of the
        # forced-sway near/far gap, docs/drift.md section 9).  So it is taken off the data,
        # half on the free-surface panel at each waterline: F = w . d - c l(d), l the net
        # flux within half a wavelength of the waterlines less G's difference there (far
        # enough for G to be smooth, near enough to stay off damping zones and truncations).
        lengths = grid.lengths
        c_wl = 0.5 * (psi_weights[:, up[-1]] / lengths[up[-1]]
                      + psi_weights[:, down[0]] / lengths[down[0]])
        k_up, k_down = outgoing_wavenumbers(spec.omega_e, spec.current, spec.g)
        inside = (x_fs > -c - np.pi / k_up) & (x_fs < c + np.pi / k_down)
        edges = np.zeros(len(fs))
        edges[[np.flatnonzero(inside)[0], np.flatnonzero(inside)[-1]]] = -1.0, 1.0
        w_G = ((psi_weights[:, fs] - np.outer(c_wl, lengths[fs] * inside)) @ dx_fs.toarray()
               + np.outer(c_wl, edges))  # (2, n_fs), on G
        # On the products (zeta phi_x, phi_x^2, phi_z^2, zeta q) of the free-surface fields:
        # G = zeta phi_x - W (|grad phi|^2 / 2 + zeta q) / g.
        w_W = w_G * (W_fs / self.g)
        self._fs_products = np.hstack([w_G, -0.5 * w_W, -0.5 * w_W, -w_W])
        panel = np.tile(np.arange(len(fs)), 4)
        self._fs_pairs = tuple(np.repeat(f, len(fs)) * len(fs) + panel
                               for f in ([0, 1, 2, 0], [1, 1, 2, 3]))
        hull_w = psi_weights[:, model.hull_rows] - np.outer(c_wl, P.lengths)  # on psi_n
        # The steady set-up zeta0 = (U^2 - |grad Phi|^2) / (2 g) at the waterline: the strip
        # up to it adds zeta0 (<p2 + X . grad p1> + <zeta_r dp1/dz>) n / |t_z|, with
        # p2 = -rho |grad phi|^2 / 2, grad p1 = -rho (r, q), r = phi_xt + Phi_xx phi_x
        # + Phi_xz phi_z and q = dp1/dz / -rho there (grad Phi = 0), extrapolated from the
        # two panels next to the hull.
        zeta0 = (spec.current**2 - np.sum(wl_W**2, axis=1)) / (2.0 * self.g)
        self._setup_weights = (zeta0[:, None] * wl_factor) * self.rho  # (2 waterlines, 2)
        # The hull turns over the strip: n ds/dz = (-+1, -(z - zc)/|x|) changes by
        # (0, -R^2/c^3) per metre up, which on the strip of height zeta0 + zeta_r adds
        # 1/2 rho g zeta0 <zeta_r^2> (0, -R^2/c^3) per waterline (Fz only).
        self._setup_turn = -0.5 * self.rho * self.g * zeta0 * r**2 / c**3  # (2 waterlines,)
        # phi_x, phi_z, q on the two panels next to each waterline, as indices into the
        # free-surface block [zeta, phi_x, phi_z, q] and their extrapolation weights.
        at = np.array([np.flatnonzero(fs == i)[0] for i in wl])
        self._setup_rows = (np.arange(1, 4)[:, None] * len(fs) + at).ravel()
        self._setup_extrapolation = np.tile(np.concatenate(wl_w), 3)
        self._psi_steady = -0.5 * np.einsum("kp,pi,pjil->kjl", hull_w, P.normals, dH)

        # Primitive first-order fields, as operators on the state vector
        # [phi(i), phi_n(i), phi(i-1), phi_n(i-1), ...] (2 L N columns)...
        dt1 = np.asarray(model.operators.dt1, float)
        hull_cols = np.arange(n)[model.hull_rows]
        size = 2 * levels * n

        def level(m: int, which: int, cols) -> sp.csr_matrix:
            return _select(len(cols), size, 2 * m * n + which * n + np.asarray(cols))

        every = np.arange(n)
        phi0, phin0 = level(0, 0, every), level(0, 1, every)
        phi_t = sum(w * level(m, 0, every) for m, w in enumerate(dt1))
        phin_t = sum(w * level(m, 1, every) for m, w in enumerate(dt1))
        t, nrm = P.tangents, P.normals
        diag = sp.diags
        phi_s, ds_phi_t, phin = P.ds @ phi0, P.ds @ phi_t, phin0[hull_cols]
        state = {
            "grad": [diag(t[:, i]) @ phi_s + diag(nrm[:, i]) @ phin for i in range(2)],
            "grad_t": [diag(t[:, i]) @ ds_phi_t + diag(nrm[:, i]) @ phin_t[hull_cols]
                       for i in range(2)],
            "wl_t": phi_t[wl], "wl_x": self._dx[wl] @ phi0,
            "fs_t": phi_t[fs], "fs_x": self._dx[fs] @ phi0, "fs_z": phin0[fs],
            "fs_zt": phin_t[fs], "fs_xz": dx_fs @ phin0[fs], "fs_xt": self._dx[fs] @ phi_t,
        }
        # ... and on the incident values 't', 'x', 'z', 'xt', 'zt', 'xz' (stacked in that
        # order) at the hull points, the four waterline columns and the free-surface panels.
        n_points = n_hull + len(wl) + len(fs)
        width = len(_INCIDENT_KEYS) * n_points

        def key(name: str, part: slice) -> sp.csr_matrix:
            cols = _INCIDENT_KEYS.index(name) * n_points + np.arange(n_points)[part]
            return _select(len(cols), width, cols)

        h, w_part, f_part = (slice(0, n_hull), slice(n_hull, n_hull + len(wl)),
                             slice(n_hull + len(wl), None))
        incident = {"grad": [key("x", h), key("z", h)], "grad_t": [key("xt", h), key("zt", h)],
                    "wl_t": key("t", w_part), "wl_x": key("x", w_part),
                    "fs_t": key("t", f_part), "fs_x": key("x", f_part), "fs_z": key("z", f_part),
                    "fs_zt": key("zt", f_part), "fs_xz": key("xz", f_part),
                    "fs_xt": key("xt", f_part)}

        # The fields: grad phi (2 n_hull rows), the linear waterline elevation
        # -(phi_t + W phi_x) / g (2), sum_p n ds . grad p1 with
        # grad p1 = -rho (grad phi_t + H_s grad phi + H_phi V) (4, [k, j] of F_k = sum_j X_j),
        # the mean potential's hull data, weighted (4, the same [k, j]), r at the two
        # waterlines (2), and on the free surface zeta, phi_x, phi_z, q (4 n_fs).
        tt_nn = np.einsum("pi,pj->pij", t, t) - np.einsum("pi,pj->pij", nrm, nrm)
        tn = np.einsum("pi,pj->pij", t, nrm)
        tt_nn_v = np.einsum("pij,pj->pi", tt_nn, V)
        tn_nt_v = np.einsum("pij,pj->pi", tn + tn.transpose(0, 2, 1), V)
        d_ds = derivative_matrix(
            np.concatenate([[0.0], np.cumsum(0.5 * (P.lengths[1:] + P.lengths[:-1]))]), 1)

        def rows(f: dict) -> sp.csr_matrix:
            gx, gz = f["grad"]
            zeta = [-(sp.csr_matrix(w) @ (f["wl_t"][2 * j : 2 * j + 2]
                                          + wl_W[j, 0] * f["wl_x"][2 * j : 2 * j + 2])) / self.g
                    for j, w in enumerate(wl_w)]
            ht = [d_ds @ gx, d_ds @ gz]  # H t
            a = diag(t[:, 0]) @ ht[0] + diag(t[:, 1]) @ ht[1]
            b = diag(nrm[:, 0]) @ ht[0] + diag(nrm[:, 1]) @ ht[1]
            grad_p1 = [-self.rho * (f["grad_t"][i] + diag(H[:, i, 0]) @ gx
                                    + diag(H[:, i, 1]) @ gz + diag(tt_nn_v[:, i]) @ a
                                    + diag(tn_nt_v[:, i]) @ b) for i in range(2)]
            motion = [sp.csr_matrix(weights[:, k]) @ grad_p1[j]
                      for k in range(2) for j in range(2)]
            # On the free surface zeta, phi_x, phi_z and q = phi_zt + W phi_xz + Phi_zz phi_z,
            # so that P2 = |grad phi|^2 / 2 + zeta q.
            zeta_fs = -(f["fs_t"] + diag(W_fs) @ f["fs_x"]) / self.g
            q = f["fs_zt"] + diag(W_fs) @ f["fs_xz"] + diag(Pzz_fs) @ f["fs_z"]
            # The hull data psi_n = a (n . X) - b (t . X) weighted: [k, j] of F_k = sum_j X_j.
            psi_hull = [sp.csr_matrix(hull_w[k] * nrm[:, j]) @ a
                        - sp.csr_matrix(hull_w[k] * t[:, j]) @ b
                        for k in range(2) for j in range(2)]
            r_fs = f["fs_xt"] + diag(H_fs[:, 0, 0]) @ f["fs_x"] + diag(H_fs[:, 0, 1]) @ f["fs_z"]
            r_wl = [sp.csr_matrix(w) @ r_fs[at[2 * j : 2 * j + 2]] for j, w in enumerate(wl_w)]
            return canonical_csr(sp.vstack([gx, gz, *zeta, *motion, *psi_hull, *r_wl, zeta_fs,
                                            f["fs_x"], f["fs_z"], q]))

        self._state_rows = rows(state)
        self._incident_rows = rows(incident)
        self._phasors = PointPhasors(
            np.tile(np.concatenate([P.points[:, 0], grid.midpoints[wl, 0],
                                    grid.midpoints[fs, 0]]), len(_INCIDENT_KEYS)),
            np.tile(np.concatenate([P.points[:, 1], np.zeros(len(wl) + len(fs))]),
                    len(_INCIDENT_KEYS)),
            {"all": {k: np.repeat(np.eye(len(_INCIDENT_KEYS))[j], n_points)
                     for j, k in enumerate(_INCIDENT_KEYS)}},
        )
        self._vectors = None  # the last PointPhasors vectors, and the fields' V of them
        self._field_vectors = None

    def bound_to(self, model: TimeDomainModel) -> SecondOrderForce:
        """Return this force on another model of the same operators (a copy of the model).

        Everything assembled is shared; only the state read at each step is ``model``'s.
        """
        out = copy.copy(self)
        out.model = model
        return out

    def incident_vectors(self, k: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Phasor vectors (n_fields, len(k)) of the fields' incident part (PointPhasors).

        For wave numbers k (rad/m) and encounter frequencies w (rad/s): the fields of a
        tone of coefficient c are Re(V c), as in :meth:`_fields`; the node's incident
        filter designs its kernels from them (:mod:`cylinder_hydro.incident_filter`).
        """
        return np.asarray(self._incident_rows @ self._phasors.vectors(k, w)["all"])

    def _fields(self, wave: IncidentWave | np.ndarray | None, t: float,
                gain: float) -> np.ndarray:
        """Return the linear fields (class docstring) of the total potential at time t (s).

        ``wave`` is an incident wave, its fields' values already evaluated (an array of
        the fields' length, gain applied: the node's incident filter), or None.
        """
        y = np.zeros(self._state_rows.shape[0])
        sparse_matvec_add(self._state_rows, self.model.stepper.state(), y)
        if isinstance(wave, np.ndarray):
            y += wave
        elif wave is not None:
            vectors, constants = self._phasors.bind(wave)
            if vectors is not self._vectors:  # a new frequency set
                self._field_vectors = self._incident_rows @ vectors["all"]
                self._vectors = vectors
            c = PointPhasors.coefficients(constants, t)
            y += PointPhasors.values(self._field_vectors, gain * c)
        return y

    def free_surface_elevation(self) -> np.ndarray:
        """Linear elevation -(phi_t + W phi_x) / g (m) of the model's potential alone.

        On all free-surface panels, in the order of ``model.fs_rows``, at the newest step.
        """
        st, rows = self.model.stepper, self.model.fs_rows
        phi_x = (self._dx @ st.phi[0])[rows]
        return -(st.time_derivative(rows) + self.fs_current * phi_x) / self.g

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
        X = np.asarray(X, float)
        y = self._fields(wave, t, gain)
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
                          + y[h2 + 6 : h2 + 10].reshape(2, 2) @ X + (self._psi_steady @ X) @ X)
        px, pz, q = (fs[self._setup_rows] * self._setup_extrapolation).reshape(3, 2, 2).sum(-1)
        r = y[h2 + 10 : h2 + 12]
        setup = (-(0.5 * (px * px + pz * pz) + (zr + X[1]) * q + X[0] * r)) @ self._setup_weights
        setup[1] += (zr * zr) @ self._setup_turn
        return {"quadratic": quadratic, "motion": motion, "steady": steady,
                "waterline": waterline, "mean_potential": mean_potential, "setup": setup}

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
        c = self.components(wave, t, X, X_dot, gain)
        return ((((c["quadratic"] + c["motion"]) + c["steady"]) + c["waterline"]
                 + c["mean_potential"]) + c["setup"])


# -- far field ----------------------------------------------------------------------------


@dataclass(frozen=True)
class WaveFieldFit:
    """Reflection and transmission from the scattered wave field on the free surface.

    Attributes
    ----------
    reflection : complex
        Upstream wave (phase moving to -x) over the incident amplitude, referred to x = 0.
    transmission : complex
        1 + downstream scattered wave (phase moving to +x) over the incident amplitude,
        referred to x = 0: the total downstream wave.
    k_up, k_down : float
        Fitted (discrete) wave numbers (rad/m) of the scattered waves, kappa for
        exp(i (w t -+ kappa x)).
    residual : float
        RMS misfit of the two fits over the rms scattered amplitude, combined (-).
    """

    reflection: complex
    transmission: complex
    k_up: float
    k_down: float
    residual: float


def _outgoing_wave(x: np.ndarray, zeta_hat: np.ndarray, x_body: float):
    """Fit zeta_hat = b exp(-i kappa (x - x_body)) with complex b and real kappa.

    For a given kappa the least-squares b is mean(zeta_hat exp(i kappa xi)), xi = x -
    x_body (the basis has modulus 1), and the misfit mean |zeta_hat|^2 - |b|^2, so
    kappa maximises |b(kappa)|: searched (bounded Brent) within 5 % of the real part of a
    log-linear fit, which also gives the direction. b is the wave over the window,
    referred to the waterline by its phase alone; no decay is extrapolated, which
    asks for a step that does not damp the travelling wave (docs/drift.md, section 4).

    Returns (b, kappa (rad/m), rms misfit over the rms of zeta_hat).
    """
    xi, z = np.asarray(x, float) - x_body, np.asarray(zeta_hat, complex)
    order = np.argsort(np.abs(xi))
    A = np.column_stack([np.ones_like(xi), xi[order]])
    log_z = np.log(np.abs(z[order])) + 1j * np.unwrap(np.angle(z[order]))
    (_, slope), *_ = np.linalg.lstsq(A, log_z, rcond=None)
    kappa0 = -slope.imag  # zeta ~ exp(-i kappa xi): the phase falls by kappa per metre

    def power(k):
        return -abs(np.mean(z * np.exp(1j * k * xi))) ** 2

    lo, hi = sorted((0.95 * kappa0, 1.05 * kappa0))
    kappa = float(minimize_scalar(power, bounds=(lo, hi), method="bounded",
                                  options={"xatol": 1e-10 * abs(kappa0)}).x)
    b = np.mean(z * np.exp(1j * kappa * xi))
    mean_sq = np.mean(np.abs(z) ** 2)
    return b, kappa, float(np.sqrt(max(mean_sq - abs(b) ** 2, 0.0) / mean_sq))


def fit_wave_field(
    x: np.ndarray, scattered_hat: np.ndarray, windows, amplitude: float, half_beam: float,
    k_in: float, k_refl: float,
) -> WaveFieldFit:
    """Fit one outgoing wave to the scattered elevation on each side of the body.

    Each side is fitted as b exp(-i kappa (x -+ c)) with the discrete wave number
    kappa (real, fitted), referred to the waterline x = -+c by that phase and then
    to x = 0 with the exact phase of a wave leaving the waterline.  Reading the wave with its own
    discrete wave number matters: the transmitted wave is the sum of the exact
    incident wave and the scattered one, whose phase drifts by the discrete
    dispersion error over the wavelengths between body and window.

    Parameters
    ----------
    x : np.ndarray
        Abscissae (m) of the free-surface points.
    scattered_hat : np.ndarray, complex
        Complex amplitudes (m), exp(+i w t), of the scattered (non-incident) elevation.
    windows : ((float, float), (float, float))
        x ranges (m) of the upstream and the downstream fit.
    amplitude : float
        Incident amplitude a (m).
    half_beam : float
        c (m), half the waterline width.
    k_in, k_refl : float
        Exact wave numbers (rad/m) of the +x (incident) and -x (reflected) waves.
    """
    out = []
    for (lo, hi), x_body in zip(windows, (-half_beam, half_beam), strict=True):
        sel = (x >= lo) & (x <= hi)
        if np.count_nonzero(sel) < 4:
            raise ValueError(f"too few free-surface points in the fit window [{lo}, {hi}]")
        out.append(_outgoing_wave(x[sel], scattered_hat[sel], x_body))
    (b_up, k_up, m_up), (b_down, k_down, m_down) = out
    # At x = -c the reflected wave R e^{i k_r x} is b_up; at x = c the total downstream
    # wave T e^{-i k x} is e^{-i k c} + b_down.
    reflection = b_up / amplitude * np.exp(1j * k_refl * half_beam)
    transmission = 1.0 + b_down / amplitude * np.exp(1j * k_in * half_beam)
    return WaveFieldFit(
        complex(reflection), complex(transmission), -k_up, k_down, float(np.hypot(m_up, m_down)),
    )


def action_amplitude(W: np.ndarray, omega_e: float, current: float, g: float,
                     side: int) -> np.ndarray:
    """Amplitude of an outgoing wave in the local current W over its amplitude in U.

    Wave action is conserved along a slowly varying current (WKB): |b|^2 (c_g + s W) /
    sigma is the same at every x, sigma = w - s k W the intrinsic frequency, k the
    longer root of the local dispersion relation, s = ``side`` (-1 the upstream wave,
    moving to -x; +1 the downstream one).  Near the body the double-body speed W(x)
    on z = 0 is below U, and the fit windows lie where it is still 1-12 % below it
    at the higher tau (docs/drift.md, section 3).

    Parameters
    ----------
    W : np.ndarray
        Local current (m/s) at the points.
    omega_e, current, g : float
        Encounter frequency (rad/s), U (m/s), gravity (m/s^2).
    side : int
        -1 or +1.
    """
    pick = 0 if side < 0 else 1

    def flux(w):
        k = np.array([outgoing_wavenumbers(omega_e, float(v), g)[pick] for v in np.atleast_1d(w)])
        sigma = omega_e - side * k * w
        return (g / (2.0 * sigma) + side * w) / sigma

    return np.sqrt(flux(current) / flux(np.asarray(W, float)))


def window_action(model: TimeDomainModel, fs_current: np.ndarray, windows) -> list[float]:
    """Window means of :func:`action_amplitude`, upstream and downstream.

    What the waves fitted in ``windows`` (:func:`fit_windows`) are divided by to give
    them as they are in the uniform stream (the fit is a window mean, so is the ratio).
    ``fs_current``: the double-body speed W (m/s) on the free-surface panels
    (:attr:`SecondOrderForce.fs_current`).
    """
    spec, x = model.spec, model.grid.midpoints[model.fs_rows, 0]
    return [float(np.mean(action_amplitude(fs_current[(x >= lo) & (x <= hi)], spec.omega_e,
                                           spec.current, spec.g, side)))
            for (lo, hi), side in zip(windows, (-1, 1), strict=True)]


def fit_windows(model: TimeDomainModel, near: float = 0.75, far: float = 2.5):
    """Fit windows (m) from ``near`` to ``far`` wavelengths off the waterline on each side.

    Raises ValueError if they reach into the damping zones.
    """
    spec = model.spec
    if far > spec.grid.domain_wavelengths - spec.damping_zone:
        raise ValueError(f"fit windows reach {far} wavelengths, into the damping zones "
                         f"({spec.damping_zone} of {spec.grid.domain_wavelengths})")
    k_up, k_down = outgoing_wavenumbers(spec.omega_e, spec.current, spec.g)
    c = spec.hull.half_beam
    lu, ld = 2 * np.pi / k_up, 2 * np.pi / k_down
    return ((-c - far * lu, -c - near * lu), (c + near * ld, c + far * ld))


def wave_momentum_flux(b2: float, kappa: float, omega_e: float, current: float,
                       rho: float, g: float) -> float:
    """Mean momentum flux (N/m) of one wave of squared amplitude ``b2`` (m^2) in the stream.

    |b|^2 (rho g / 4 + sign(kappa) rho U sigma / 2), kappa (rad/m) the wave number of
    exp(i (w t - kappa x)), sigma = |w - kappa U| the intrinsic frequency, the mean
    mass flux eliminated (module docstring; docs/drift.md, section 3).
    """
    sigma = abs(omega_e - kappa * current)
    return b2 * (0.25 * rho * g + 0.5 * np.sign(kappa) * rho * current * sigma)


def far_field_drift(
    fit: WaveFieldFit, k_in: float, k_refl: float, omega_e: float, current: float,
    rho: float, g: float,
) -> float:
    """Mean horizontal force per a^2 (N/m per m^2) from the momentum flux of the fitted waves.

    F = M(upstream) - M(downstream) (:func:`wave_momentum_flux`), upstream the incident
    (|b| = 1) and the reflected wave, downstream the transmitted one.
    """

    def flux(b2, kappa):
        return wave_momentum_flux(b2, kappa, omega_e, current, rho, g)

    up = flux(1.0, k_in) + flux(abs(fit.reflection) ** 2, -k_refl)
    down = flux(abs(fit.transmission) ** 2, k_in)
    return float(up - down)


@dataclass(frozen=True)
class DriftResult:
    """Mean second-order results of one run, per a^2 where forces are concerned.

    Attributes
    ----------
    mean_force : np.ndarray of shape (2,)
        Near-field mean force [Fx, Fz] / a^2 (N/m per m^2).
    components : dict[str, np.ndarray]
        Its terms, same units.
    far_field : float
        Far-field (momentum-flux) Fx / a^2 (N/m per m^2).
    fit : WaveFieldFit
        Reflection and transmission.
    rao : np.ndarray of shape (2,), complex
        Frequency-domain motion per unit amplitude, eq. (12) (m/m); zero when restrained.
    motion : np.ndarray of shape (2,), complex
        Harmonic fit of the time-domain (Crank-Nicolson) motion on the fit window (m/m).
    """

    mean_force: np.ndarray
    components: dict
    far_field: float
    fit: WaveFieldFit
    rao: np.ndarray
    motion: np.ndarray


def drift_run(case, free: bool = False, model: TimeDomainModel | None = None,
              coefficients=None, mass: float | None = None) -> DriftResult:
    """Run one case (restrained or free body) and return its mean second-order results.

    Parameters
    ----------
    case : cylinder_hydro.coefficients.Case
        The case; the results are those of its last ``run.fit_periods``.
    free : bool
        Free body (motions from eq. (12)) or restrained.
    model : TimeDomainModel, optional
        Reused when given.
    coefficients : Coefficients, optional
        Fitted A, B and F_exc of the case; computed when needed and not given.
    mass : float, optional
        Body mass (kg/m), default the displaced water.
    """
    run = case.run
    n_steps = run.periods * run.steps_per_period
    record = _RunRecord.of(case, free, model, coefficients, mass,
                           n_steps - run.fit_periods * run.steps_per_period)
    return record.result(n_steps)


def drift_history(case, free: bool = False, model: TimeDomainModel | None = None,
                  coefficients=None, mass: float | None = None):
    """Results of every fit window of one run: how they settle, and whether they stay.

    Same parameters as :func:`drift_run`.  Returns (period, result) for the windows of
    ``run.fit_periods`` ending at each whole period from the end of the ramp plus one
    window to ``run.periods``; the result is None where the window is not periodic
    (not settled yet, or diverging).  The last is :func:`drift_run`'s result.
    """
    from .coefficients import UnsettledRunError

    run = case.run
    spp = run.steps_per_period
    record = _RunRecord.of(case, free, model, coefficients, mass,
                           int(round(run.ramp_periods * spp)))
    out = []
    for period in range(math.ceil(run.ramp_periods) + run.fit_periods, run.periods + 1):
        try:
            out.append((period, record.result(period * spp)))
        except UnsettledRunError:
            out.append((period, None))
    return out


@dataclass(frozen=True)
class _RunRecord:
    """The second-order force terms and the elevation of one run, every step from one on."""

    case: Case
    model: TimeDomainModel
    force: SecondOrderForce
    wave: IncidentWave
    rao: np.ndarray
    motion_run: object  # motions.MotionRun
    names: list
    steps: np.ndarray  # stepper index of each recorded step
    times: np.ndarray
    comps: np.ndarray  # (n, n_terms, 2), terms in the order of names
    zetas: np.ndarray  # (n, n_fs), the model potential's elevation
    windows: tuple  # fit_windows of the model
    action: list  # window mean of action_amplitude, upstream and downstream

    @classmethod
    def of(cls, case, free, model, coefficients, mass, first_step: int) -> _RunRecord:
        """Run the case (unit amplitude), recording the steps after ``first_step``."""
        from .coefficients import solve_case
        from .motions import EquationsOfMotion, coupled_run

        model = model or TimeDomainModel(case.model_spec())
        eom = None
        rao = np.zeros(2, complex)
        if free:
            coefficients = coefficients or solve_case(case, model)
            eom = EquationsOfMotion.from_coefficients(coefficients, model, mass)
            rao = eom.rao()
        wave = case.incident_wave(1.0)
        force = SecondOrderForce(model)
        names = sorted(force.components(wave, 0.0, np.zeros(2), np.zeros(2)))
        steps, comps, zetas, times = [], [], [], []

        def record(t, X, X_dot):
            if model.stepper.index > first_step:
                c = force.components(wave, t, X, X_dot)
                comps.append(np.array([c[k] for k in names]))
                zetas.append(force.free_surface_elevation())
                steps.append(model.stepper.index)
                times.append(t)

        with np.errstate(all="ignore"):  # a diverging run is reported by settled_fit
            motion_run = coupled_run(model, case, wave, eom, free=free, callback=record)
        windows = fit_windows(model)
        action = window_action(model, force.fs_current, windows)
        return cls(case, model, force, wave, rao, motion_run, names, np.array(steps),
                   np.array(times), np.array(comps), np.array(zetas), windows, action)

    def result(self, end: int) -> DriftResult:
        """Results of the fit window ending at step ``end`` (``run.fit_periods`` long)."""
        from .coefficients import harmonic_fit, settled_fit

        case, model, wave = self.case, self.model, self.wave
        n_fit = case.run.fit_periods * case.run.steps_per_period
        sel = (self.steps > end - n_fit) & (self.steps <= end)
        comps, zetas, times = self.comps[sel], self.zetas[sel], self.times[sel]
        win = slice(end - n_fit, end)
        _, motion = harmonic_fit(self.motion_run.t[win], self.motion_run.X[win], case.omega_e)
        mean_comps = np.mean(comps, axis=0)
        components = {k: mean_comps[i] for i, k in enumerate(self.names)}
        # Periodic next to the body once settled; far out the front of the waves may still
        # be passing at low frequency, so only the two waterline panels are checked.
        n_up = len(model.grid.index("fs_up"))
        settled_fit(times, zetas[:, n_up - 1 : n_up + 1], case.omega_e,
                    "drift run (elevation at the waterline)")
        # The force is quadratic in fields periodic at w_e: a mean and a 2 w_e harmonic (and
        # a w_e one from a constant sway offset of the free body), once settled everywhere
        # it looks (the mean potential's term sees the whole free surface).
        settled_fit(times, np.sum(comps, axis=1), case.omega_e,
                    "drift run (second-order force)", harmonics=2)
        _, zeta_hat = harmonic_fit(times, zetas, case.omega_e)
        x = model.grid.midpoints[model.fs_rows, 0]
        spec = model.spec
        k_up, _ = outgoing_wavenumbers(spec.omega_e, spec.current, spec.g)
        k_in = float(wave.k[0])
        fit = fit_wave_field(x, zeta_hat, self.windows, 1.0, spec.hull.half_beam, k_in, k_up)
        fit = replace(fit, reflection=fit.reflection / self.action[0],
                      transmission=fit.transmission / self.action[1])
        far = far_field_drift(fit, k_in, k_up, case.omega_e, case.current, case.rho, case.g)
        return DriftResult(mean_comps.sum(axis=0), components, far, fit, self.rao, motion)


def drift_record(case: Case, free: bool) -> dict:
    """One JSON record of the ``drift`` command: forces per a^2 (N/m per m^2), RAO in m/m.

    Raises ValueError for a run length that cannot settle
    (:func:`~cylinder_hydro.coefficients.check_run_length`).
    """
    check_run_length(case)
    res = drift_run(case, free=free)
    r, g = case.hull.radius, case.g
    return {
        "fn": case.current / np.sqrt(g * r),
        "omega0": case.omega0 * np.sqrt(r / g),
        "omega_e": case.omega_e,
        "body": "free" if free else "fixed",
        "mean_force": [float(v) for v in res.mean_force],
        "mean_force_far_field": float(res.far_field),
        "reflection": float(abs(res.fit.reflection)),
        "transmission": float(abs(res.fit.transmission)),
        "rao": {
            name: [float(v.real), float(v.imag)]
            for name, v in zip(("sway", "heave"), res.rao, strict=True)
        },
        "warnings": validity_warnings(case),
    }


def drift_item(item: tuple[Case, bool]) -> dict:
    """:func:`drift_record` of a (case, free) pair, for process pools."""
    return drift_record(*item)
