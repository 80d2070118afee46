"""The fast paths of a step agree with the plain formulas they replace.

Folded D1^-1 E against the LU solve, the ring buffer against shifted arrays, the
pressure operator on the state against HullPressure.pressure, the incident-wave
phasors, forcing and pressure against IncidentWave.derivatives, and the sparse field
operators of the second-order force against the textbook formulas of eq. (13).
No timing here: see bench.
"""

import numpy as np
import pytest
import scipy.linalg as la

from cylinder_hydro.coefficients import Case, ramp
from cylinder_hydro.conditions import segment_derivative
from cylinder_hydro.differences import fornberg_weights
from cylinder_hydro.mean_potential import MeanPotential
from cylinder_hydro.model import TimeDomainModel
from cylinder_hydro.second_order import SecondOrderForce
from cylinder_hydro.waves import IncidentWave, PointPhasors


@pytest.fixture(scope="module")
def case():
    return Case.nondimensional(1.0, 0.07)


@pytest.fixture(scope="module")
def models(case):
    spec = case.model_spec()
    return TimeDomainModel(spec), TimeDomainModel(spec, step_path="lu")


def _reference_steps(model, forcings):
    """phi, phi_n and pressure of each step by the textbook eq. (18) with np.roll."""
    st, ops = model.stepper, model.operators
    n, levels = model.grid.size, ops.levels
    phi, phin = np.zeros((levels, n)), np.zeros((levels, n))
    out = []
    for f in forcings:
        r = ops.scale * f
        for m in range(1, levels):
            r = r + ops.P[m] @ phi[m - 1] + ops.Q[m] @ phin[m - 1]
        new = la.lu_solve(st.lu, st.E @ r)
        phi, phin = np.roll(phi, 1, axis=0), np.roll(phin, 1, axis=0)
        phi[0], phin[0] = new, ops.P[0] @ new + r
        rows = model.pressure.rows
        phi_t = np.tensordot(ops.dt1, phi[: len(ops.dt1), rows], axes=1)
        p = model.pressure.pressure(phi_t, phi[0], phin[0, rows])
        out.append((phi.copy(), phin.copy(), p))
    return out


def test_folded_and_lu_paths_match_the_textbook_step_past_ring_wraps(case, models):
    rng = np.random.default_rng(3)
    n_steps = 150  # several wraps of the ring buffer
    forcings = []
    t = case.dt * np.arange(1, n_steps + 1)
    r, dr = ramp(t, 20 * case.dt)
    for i in range(n_steps):
        f = np.zeros(models[0].grid.size)
        models[0].body_forcing(np.array([0.0, r[i]]), np.array([0.0, dr[i]]), f)
        f += 1e-3 * rng.standard_normal(f.size)
        forcings.append(f)
    ref = _reference_steps(models[0], forcings)
    scale = [max(np.abs(level[k]).max() for level in ref) for k in range(3)]
    force_ref = np.array([models[0].pressure.integrate(level[2]) for level in ref])
    for model in models:
        model.stepper.reset()
        err = [0.0, 0.0, 0.0]
        force = []
        for f, level in zip(forcings, ref, strict=True):
            got = model.step(f)
            force.append(model.pressure.integrate(got))
            st = model.stepper
            for k, val in enumerate((st.phi, st.phin, got)):
                err[k] = max(err[k], np.abs(val - level[k]).max() / scale[k])
        assert st.phi.shape == (model.operators.levels, model.grid.size)
        # phi and the force to 1e-10 of their largest value over the run.  phi_n and the
        # panel pressure carry time differences (1/dt^2, 1/dt) of phi, which magnify the
        # rounding of any order of summation; both paths sit equally far from the
        # textbook order there (about 5e-10 and 2e-10 of their largest values).
        assert err[0] <= 1e-10
        assert err[1] <= 1e-8 and err[2] <= 1e-8
        assert np.abs(np.array(force) - force_ref).max() <= 1e-10 * np.abs(force_ref).max()


def test_step_returns_a_copy_and_reset_separates_shallow_copies(models):
    import copy

    model = models[0]
    st = model.stepper
    st.reset()
    f = np.ones(model.grid.size)
    first = st.step(f)
    kept = first.copy()
    for _ in range(100):
        st.step(f)
    np.testing.assert_array_equal(first, kept)
    twin = copy.copy(st)
    twin.reset()
    twin.step(f)
    assert twin.index == 1 and st.index == 101
    assert not np.shares_memory(twin.phi, st.phi)


def test_point_phasors_match_derivatives():
    wave = IncidentWave(np.array([0.3, 0.1]), np.array([2.0, 3.5]), np.array([0.2, -1.0]),
                        0.3, 9.81, "linear")
    x, z = np.linspace(-3, 4, 11), np.linspace(-1.0, 0.0, 11)
    keys = ("t", "tt", "x", "z", "xx", "xt", "zt")
    combos = {key: {key: 1.0} for key in keys} | {"mix": {"tt": 1.0, "x": -x, "z": 2.5}}
    phasors = PointPhasors(x, z, combos)
    for t in (0.0, 1.7, 250.3):
        want = wave.derivatives(x, z, t)
        got = phasors(wave, t)
        for key in keys:
            np.testing.assert_allclose(got[key], want[key], rtol=1e-10, atol=1e-10)
        expect = want["tt"] - x * want["x"] + 2.5 * want["z"]
        np.testing.assert_allclose(got["mix"], expect, rtol=1e-10, atol=1e-10)


def test_incident_forcing_and_pressure_match_the_plain_formulas(case, models):
    model = models[0]
    wave = IncidentWave(np.array([0.2, 0.05]), np.array([case.omega0, 1.3 * case.omega0]),
                        np.array([0.4, -2.0]), case.current, case.g, case.fs_condition)
    P, rows, fs = model.pressure, model.pressure.rows, model.grid.free_surface
    x_fs = model.grid.midpoints[fs, 0]
    for t in (0.3, 41.7):
        got = np.zeros(model.grid.size)
        model.incident_forcing(wave, t, 0.5, got)
        d = wave.derivatives(P.points[:, 0], P.points[:, 1], t)
        want = np.zeros(model.grid.size)
        want[rows] = -0.5 * (P.normals[:, 0] * d["x"] + P.normals[:, 1] * d["z"])
        want[fs] = -0.5 * model.operators.fs.apply(wave.derivatives(x_fs, 0 * x_fs, t))
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * np.abs(want).max())
        p = -case.rho * (d["t"] + P.velocity[:, 0] * d["x"] + P.velocity[:, 1] * d["z"])
        np.testing.assert_allclose(model.incident_pressure(wave, t), p, rtol=0,
                                   atol=1e-12 * np.abs(p).max())


def _plain_second_order_force(force, model, wave, t, X):
    """Return the terms of eq. (13) by the textbook formulas, one array operation each."""
    st, P, rho, g = model.stepper, model.pressure, model.spec.rho, model.spec.g
    rows, t_hat, n_hat = P.rows, P.tangents, P.normals
    dt1 = model.operators.dt1
    phi_t = np.tensordot(dt1, st.phi[: len(dt1)], axes=1)
    d = wave.derivatives(P.points[:, 0], P.points[:, 1], t)
    grad = ((P.ds @ st.phi[0])[:, None] * t_hat + st.phin[0, rows][:, None] * n_hat
            + np.column_stack([d["x"], d["z"]]))
    phin_t = np.tensordot(dt1, st.phin[: len(dt1), rows], axes=1)
    grad_t = ((P.ds @ phi_t)[:, None] * t_hat + phin_t[:, None] * n_hat
              + np.column_stack([d["xt"], d["zt"]]))
    s = np.concatenate([[0.0], np.cumsum(0.5 * (P.lengths[1:] + P.lengths[:-1]))])
    # H t, H symmetric and traceless, from grad phi with phi_s of the hull panels alone.
    grad_own = (np.gradient(st.phi[0, rows], s, edge_order=2)[:, None] * t_hat
                + st.phin[0, rows][:, None] * n_hat + np.column_stack([d["x"], d["z"]]))
    Ht = np.gradient(grad_own, s, axis=0, edge_order=2)
    a, b = np.sum(Ht * t_hat, axis=1), np.sum(Ht * n_hat, axis=1)
    tt = np.einsum("pi,pj->pij", t_hat, t_hat) - np.einsum("pi,pj->pij", n_hat, n_hat)
    tn = np.einsum("pi,pj->pij", t_hat, n_hat)
    hess = a[:, None, None] * tt + b[:, None, None] * (tn + tn.transpose(0, 2, 1))
    V, H = P.velocity, P.hessian
    grad_p1 = -rho * (grad_t + np.einsum("pij,pj->pi", H, grad)
                      + np.einsum("pij,pj->pi", hess, V))
    h = 1e-4 * model.spec.hull.radius
    size = np.hypot(*X)
    e = X / size
    dH = size * (model.flow.hessian(P.points + h * e) - model.flow.hessian(P.points - h * e)) / (
        2 * h)
    weights = n_hat * P.lengths[:, None]
    terms = {
        "quadratic": -0.5 * rho * np.sum(grad**2, axis=1) @ weights,
        "motion": (grad_p1 @ X) @ weights,
        "steady": -0.5 * rho * (np.sum((H @ X) ** 2, axis=1)
                                + np.einsum("pi,pik,k->p", V, dH, X)) @ weights,
    }
    c = model.spec.hull.half_beam
    fs = model.grid.free_surface
    x = model.grid.midpoints[fs, 0]
    up, down = model.grid.index("fs_up"), model.grid.index("fs_down")

    def d_dx(f):  # along each side alone, one-sided at its ends (f known on z = 0 only)
        return np.concatenate([np.gradient(f[:len(up)], x[:len(up)], edge_order=2),
                               np.gradient(f[len(up):], x[len(up):], edge_order=2)])

    phi_x, phi_xt = np.zeros(model.grid.size), np.zeros(model.grid.size)
    phi_x[fs], phi_xt[fs] = d_dx(st.phi[0, fs]), d_dx(phi_t[fs])
    zr, zeta_wl = [], []
    for side, sign in ((model.grid.index("fs_up")[-2:], -1.0),
                       (model.grid.index("fs_down")[:2], 1.0)):
        xs = model.grid.midpoints[side, 0]
        w = fornberg_weights(sign * c, xs, 0)
        dw = wave.derivatives(xs, 0 * xs, t)
        phi_x_side = phi_x[side] + dw["x"]
        W, Q = [], []
        for delta in (0.01 * c, 0.02 * c):
            pt = np.array([[sign * (c + delta), 0.0]])
            W.append(model.flow.velocity(pt)[0, 0])
            Q.append((model.flow.velocity(pt) @ model.flow.hessian(pt)[0])[0])
        zeta = -(w @ (phi_t[side] + dw["t"]) + (2 * W[0] - W[1]) * (w @ phi_x_side)) / g
        zeta_wl.append(zeta)
        zr.append(zeta - X[1] - X @ (2 * Q[0] - Q[1]) / g)
    n_wl = -np.array([[-c, -model.spec.hull.centre_z], [c, -model.spec.hull.centre_z]])
    terms["waterline"] = 0.5 * rho * g * np.array(zr) ** 2 @ (n_wl / c)
    phin_x = np.zeros(model.grid.size)
    phin_x[fs] = d_dx(st.phin[0, fs])
    # The set-up strip: zeta0 (p2 + X . grad p1 + zeta_r dp1/dz) at each waterline.
    setup, turn = [], []
    for (side, sign), z_r in zip(((model.grid.index("fs_up")[-2:], -1.0),
                                  (model.grid.index("fs_down")[:2], 1.0)), zr, strict=True):
        xs = model.grid.midpoints[side, 0]
        w = fornberg_weights(sign * c, xs, 0)
        dw = wave.derivatives(xs, 0 * xs, t)
        pts = np.column_stack([xs, 0 * xs])
        Wx, Hs = model.flow.velocity(pts)[:, 0], model.flow.hessian(pts)
        Pzz = Hs[:, 1, 1]
        px_side = phi_x[side] + dw["x"]
        pz_side = st.phin[0, side] + dw["z"]
        px, pz = w @ px_side, w @ pz_side
        # grad p1 = -rho (r, q) at the waterline (grad Phi = 0 there).
        r = w @ (phi_xt[side] + dw["xt"] + Hs[:, 0, 0] * px_side
                 + Hs[:, 0, 1] * pz_side)
        q = w @ (np.tensordot(dt1, st.phin[: len(dt1), side], axes=1) + dw["zt"]
                 + Wx * (phin_x[side] + dw["xz"]) + Pzz * (st.phin[0, side]
                                                                           + dw["z"]))
        V = []
        for delta in (0.01 * c, 0.02 * c):
            V.append(model.flow.velocity(np.array([[sign * (c + delta), 0.0]]))[0])
        zeta0 = (model.spec.current**2 - np.sum((2 * V[0] - V[1]) ** 2)) / (2 * g)
        setup.append(zeta0 * rho * -(0.5 * (px**2 + pz**2) + z_r * q + X[0] * r + X[1] * q))
        turn.append(-0.5 * rho * g * zeta0 * model.spec.hull.radius**2 / c**3 * z_r**2)
    terms["setup"] = np.array(setup) @ (n_wl / c)
    # ... and the turn of the hull over the strip: 1/2 rho g zeta0 <zeta_r^2> d(n ds/dz)/dz.
    terms["setup"][1] += sum(turn)
    # Mean potential: its boundary data from the fields, solved (no adjoint weights).
    df = wave.derivatives(x, 0 * x, t)
    pts = np.column_stack([x, 0 * x])
    W, Pzz = model.flow.velocity(pts)[:, 0], model.flow.hessian(pts)[:, 1, 1]
    px = phi_x[fs] + df["x"]
    pz = st.phin[0, fs] + df["z"]
    pzt = np.tensordot(dt1, st.phin[: len(dt1), fs], axes=1) + df["zt"]
    pxz = phin_x[fs] + df["xz"]
    zeta = -(phi_t[fs] + df["t"] + W * px) / g
    G = np.zeros(model.grid.size)
    G[fs] = zeta * px - W / g * (0.5 * (px**2 + pz**2) + zeta * (pzt + W * pxz + Pzz * pz))
    # The corner's gradient: phi_x the wall's (grad_own extrapolated along the hull), phi_z
    # the free surface's phi_n (extrapolated along it); and E, the model's free-surface
    # condition beyond a1 = 2W, a2 = W', g: (a3 phi_xx + a4 phi_x) / g + (g_e / g - 1) phi_z.
    lengths = model.grid.lengths
    s_ends = (-0.5 * P.lengths[0], s[-1] + 0.5 * P.lengths[-1])
    coef = model.operators.fs
    sign_u = int(np.sign(model.spec.current))
    d1 = sum(segment_derivative(model.grid, n, 1, sign_u) for n in ("fs_up", "fs_down"))
    d2 = sum(segment_derivative(model.grid, n, 2) for n in ("fs_up", "fs_down"))
    E = np.zeros(model.grid.size)
    E[fs] = ((coef.a3 * ((d2 @ st.phi[0])[fs] + df["xx"]) + coef.a4 * ((d1 @ st.phi[0])[fs]
                                                                     + df["x"])) / g
             + (coef.gravity / g - 1.0) * pz)
    corner = []
    for j, (ends, side, sign) in enumerate(((slice(0, 2), up[-2:], -1.0),
                                            (slice(-2, None), down[:2], 1.0))):
        w = fornberg_weights(sign * c, model.grid.midpoints[side, 0], 0)
        corner.append((np.polyval(np.polyfit(s[ends], grad_own[ends, 0], 1), s_ends[j]),
                       w @ (st.phin[0, side] + wave.derivatives(
                           model.grid.midpoints[side, 0], 0 * side, t)["z"]),
                       w @ E[side]))
    # psi_z = dG/dx in flux form: G's difference across each panel over its length, G at
    # the ends between panels interpolated, at the truncation extrapolated, and at the
    # waterline zeta phi_x of the wall + X1 E.
    flux = np.zeros(model.grid.size)
    for side, j in ((up, 0), (down, 1)):
        xs, Gs = model.grid.midpoints[side, 0], G[side]
        ends = np.append(model.grid.start[side, 0], model.grid.end[side[-1], 0])
        G_ends = np.interp(ends, xs, Gs)
        outer = 0 if j == 0 else -1
        pair = slice(0, 2) if j == 0 else slice(-2, None)
        G_ends[outer] = np.polyval(np.polyfit(xs[pair], Gs[pair], 1), ends[outer])
        G_ends[-1 - outer] = zeta_wl[j] * corner[j][0] + X[0] * corner[j][2]
        flux[side] = np.diff(G_ends) / lengths[side]
    # The hull data from H t in flux form: grad_own interpolated to the ends between panels,
    # the corner's gradient at the waterlines.
    s_all = np.concatenate([[s_ends[0]], s, [s_ends[1]]])
    s_mid_ends = np.concatenate([[s_ends[0]], s[:-1] + 0.5 * P.lengths[:-1], [s_ends[1]]])
    g_ends = np.column_stack([np.interp(s_mid_ends, s_all, np.concatenate(
        [[corner[0][i]], grad_own[:, i], [corner[1][i]]])) for i in range(2)])
    Ht_c = np.diff(g_ends, axis=0) / P.lengths[:, None]
    a_c, b_c = np.sum(Ht_c * t_hat, axis=1), np.sum(Ht_c * n_hat, axis=1)
    hess_c = a_c[:, None, None] * tt + b_c[:, None, None] * (tn + tn.transpose(0, 2, 1))
    flux[rows] = -(np.einsum("pi,pij,pj->p", n_hat, hess_c, np.tile(X, (len(rows), 1)))
                   + 0.5 * np.einsum("pi,pik,k->p", n_hat, dH, X))
    mp = MeanPotential(model.grid, P, model.influence)
    terms["mean_potential"] = mp.force(mp.solve(flux[mp.neumann])[0])
    return terms


def test_second_order_force_matches_the_plain_formulas(case, models):
    model = models[0]
    model.stepper.reset()
    force = SecondOrderForce(model)
    wave = case.incident_wave(0.3)
    f = np.zeros(model.grid.size)
    for i in range(1, 40):
        t = i * case.dt
        X = np.array([0.02 * np.sin(t), 0.05 * np.cos(2 * t)])
        V = np.array([0.02 * np.cos(t), -0.1 * np.sin(2 * t)])
        f[:] = 0.0
        model.incident_forcing(wave, t, 1.0, f)
        model.body_forcing(X, V, f)
        model.step(f)
    got = force.components(wave, t, X, V)
    want = _plain_second_order_force(force, model, wave, t, X)
    assert set(got) == set(want)
    for key in want:
        # The steady term's derivative of the Hessian is taken along x and z, not along
        # X: the two central differences agree to O(h^2), h = 1e-4 R.
        rtol = 1e-6 if key in ("steady", "mean_potential") else 1e-10
        np.testing.assert_allclose(got[key], want[key], rtol=rtol,
                                   atol=rtol * np.abs(want[key]).max())
    assert np.abs(want["steady"]).max() > 0.0  # U != 0: the steady term is exercised
    assert np.abs(want["mean_potential"]).max() > 0.0


def test_model_rejects_unknown_step_path(case):
    with pytest.raises(ValueError, match="path"):
        TimeDomainModel(case.model_spec(), step_path="inverse")
