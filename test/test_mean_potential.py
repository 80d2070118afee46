"""The mean second-order potential's boundary-value problem and its force.

The mixed solve against a harmonic function known in closed form; the adjoint
force weights against the solve; the horizontal force against a momentum identity
that needs no solve (docs/drift.md, section 2): for harmonic Phi and psi with
Phi_n = 0 on the hull and Phi_z = 0 on z = 0, the tensor
grad Phi grad psi + grad psi grad Phi - (grad Phi . grad psi) I is divergence-free,
which with mass conservation gives

    -rho int_hull (grad Phi . grad psi) n_x ds
        = -rho int_fs (W - U) psi_z dx - rho int_hull (V_x - U) psi_n ds,

exact when Phi_x = U on the truncation planes (here to O(R^2 / L^2)).
"""

import numpy as np
import pytest

from cylinder_hydro.coefficients import Case
from cylinder_hydro.geometry import GridSpec
from cylinder_hydro.mean_potential import MeanPotential
from cylinder_hydro.model import TimeDomainModel


@pytest.fixture(scope="module")
def model():
    return TimeDomainModel(Case.nondimensional(1.0, 0.14).model_spec())


@pytest.fixture(scope="module")
def problem(model):
    return MeanPotential(model.grid, model.pressure, model.influence)


def _harmonic(points, r):
    """Value and gradient of psi = R ln(|x - s| / R) + R^2 (x - s)_x / |x - s|^2, s in the body."""
    dx, dz = points[:, 0] - 0.2 * r, points[:, 1] + 0.4 * r
    r2 = dx * dx + dz * dz
    value = 0.5 * r * np.log(r2 / r**2) + r * r * dx / r2
    grad = np.column_stack([r * dx / r2 + r * r * (dz * dz - dx * dx) / r2**2,
                            r * dz / r2 - 2 * r * r * dx * dz / r2**2])
    return value, grad


def test_mixed_solve_reproduces_a_harmonic_function(model, problem):
    grid, P, r = model.grid, model.pressure, model.spec.hull.radius
    value, grad = _harmonic(grid.midpoints, r)
    flux = np.sum(grad * grid.normals, axis=1)
    psi, _ = problem.solve(flux[problem.neumann], value[problem.dirichlet])
    # On the hull up to a constant (the coarse truncation panels shift the level, which
    # no force sees): measured 0.2 % of the largest value at 80 hull panels.
    err = psi[P.rows] - value[P.rows]
    assert np.abs(err - err.mean()).max() < 5e-3 * np.abs(value[P.rows]).max()
    # The force -rho int V_t psi_s n ds against the function's own gradient: measured
    # 2.6e-4-2.9e-4 of the larger component for 80-320 hull panels.
    exact = -P.rho * np.sum(P.normals * (P.lengths * P.v_t * np.sum(grad[P.rows] * P.tangents,
                                                                      axis=1))[:, None], axis=0)
    got = problem.force(psi)
    assert np.abs(got - exact).max() < 1e-3 * np.abs(exact).max(), (got, exact)


def test_force_weights_equal_the_solve(model, problem):
    rng = np.random.default_rng(4)
    flux = rng.standard_normal(len(problem.neumann))
    W = problem.force_weights()
    want = problem.force(problem.solve(flux)[0])
    np.testing.assert_allclose(W[:, problem.neumann] @ flux, want, rtol=1e-10)
    assert np.all(W[:, problem.dirichlet] == 0.0)


def _test_flux_force(wavelengths, depth):
    """Force of a drift-like free-surface and hull flux, with net inflow, on one domain."""
    grid_spec = GridSpec(domain_wavelengths=wavelengths, n_fs_upstream=int(40 * wavelengths),
                         min_depth=depth)
    model = TimeDomainModel(Case.nondimensional(1.0, 0.14, grid=grid_spec).model_spec())
    problem = MeanPotential(model.grid, model.pressure, model.influence)
    grid, P, r = model.grid, model.pressure, model.spec.hull.radius
    fs = grid.free_surface
    x = grid.midpoints[fs, 0]
    flux = np.zeros(grid.size)
    flux[fs] = np.exp(-(((np.abs(x) - r) / (2 * r)) ** 2)) * (1.0 + np.sin(2 * x / r))
    theta = np.arctan2(P.points[:, 1], P.points[:, 0])
    flux[P.rows] = 0.3 * np.cos(theta) + 0.2 * np.sin(2 * theta)
    return problem.force(problem.solve(flux[problem.neumann])[0]), model, problem, flux


def test_vertical_force_converges_with_the_domain():
    # The net inflow leaves as a line source in deep water: with that far field Fz is
    # within 1.1 % between 6 wavelengths / 40 R and 12 / 80 R (-76.5, -75.7 N/m); with
    # psi = 0 on the truncations and psi_n = 0 on the bottom it was 22 % (-120.9, -98.6).
    near, far = _test_flux_force(6.0, 40.0)[0][1], _test_flux_force(12.0, 80.0)[0][1]
    assert abs(near - far) < 0.02 * abs(far), (near, far)


def test_horizontal_force_equals_the_momentum_identity():
    # The identity assumes the deep-water far field, the net flux leaving as a line
    # source: with it the solve meets the identity within 0.12 % at 3 wavelengths and
    # 10 R depth (0.04 % at 40 R, 0.00 % at 6 wavelengths and 40 R). With psi = 0 on the
    # truncations and psi_n = 0 on the bottom instead it was 2.5 % apart here (0.85 %,
    # 0.28 %): the far field that the identity tells apart.
    force, model, problem, flux = _test_flux_force(3.0, 10.0)
    grid, P, rho = model.grid, model.pressure, model.spec.rho
    U = model.spec.current
    fs = grid.free_surface
    x = grid.midpoints[fs, 0]
    fx = force[0]
    W = model.flow.velocity(np.column_stack([x, 0 * x]))[:, 0]
    identity = -rho * (np.sum((W - U) * flux[fs] * grid.lengths[fs])
                       + np.sum((P.velocity[:, 0] - U) * flux[P.rows] * P.lengths))
    assert abs(fx - identity) < 5e-3 * abs(identity), (fx, identity)
