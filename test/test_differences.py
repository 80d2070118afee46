"""Finite differences in space and time."""

import numpy as np
import pytest

from cylinder_hydro.conditions import segment_derivative
from cylinder_hydro.differences import derivative_matrix, fornberg_weights, time_stencils
from cylinder_hydro.geometry import GridSpec, Hull, build_grid


def test_fornberg_weights_are_exact_for_polynomials():
    x = np.array([0.0, 0.3, 0.7, 1.6, 2.0])
    for order in range(3):
        w = fornberg_weights(0.5, x, order)
        for p in range(len(x)):
            exact = 0.0 if p < order else np.prod(range(p - order + 1, p + 1)) * 0.5 ** (p - order)
            assert np.dot(w, x**p) == pytest.approx(exact, abs=1e-10)


@pytest.mark.parametrize(("order", "upwind"), [(1, -1), (1, 0), (1, 1), (2, 0)])
def test_derivative_matrix_rows_are_fornbergs_weights_on_a_graded_grid(order, upwind):
    # Graded as the free surface: spacing from 0.01 to 1 m, so the rows' scales differ 100x.
    s = np.cumsum(np.geomspace(0.01, 1.0, 60))
    D = derivative_matrix(s, order, upwind).toarray()
    n = len(s)
    for i in range(n):
        width = 3 if (order == 1 or 0 < i < n - 1) else 4
        lo = int(np.clip(i - width // 2 - (upwind if order == 1 else 0), 0, n - width))
        expected = np.zeros(n)
        expected[lo:lo + width] = fornberg_weights(s[i], s[lo:lo + width], order)
        np.testing.assert_allclose(D[i], expected, rtol=1e-10, atol=1e-10 * np.abs(expected).max())


@pytest.mark.parametrize("upwind", [-1, 0, 1])
def test_derivative_matrices_converge_at_second_order(upwind):
    errs = []
    for n in (40, 80, 160):
        s = np.sort(np.random.default_rng(n).uniform(0, 1, n - 2))
        s = np.concatenate([[0.0], s * 0.0 + np.linspace(0, 1, n)[1:-1], [1.0]])
        f = np.sin(3 * s)
        e1 = np.abs(derivative_matrix(s, 1, upwind) @ f - 3 * np.cos(3 * s)).max()
        errs.append(e1)
    assert errs[0] / errs[2] > 3.5 ** 2 - 1


def test_upwind_first_derivative_damps_the_shortest_waves():
    """Symbol of the upwind stencil for exp(i k x): its real part has the flow's sign."""
    s = np.arange(64) * 0.1
    D = derivative_matrix(s, 1, upwind=1).toarray()
    k = np.pi / 0.2  # four points per wavelength
    row = 32
    symbol = D[row] @ np.exp(1j * k * (s - s[row]))
    assert symbol.real > 0.5 / 0.1
    central = derivative_matrix(s, 1, upwind=0).toarray()[row] @ np.exp(1j * k * (s - s[row]))
    assert abs(central.real) < 1e-10


def test_second_time_difference_is_the_square_of_the_first():
    for scheme in ("backward1", "backward2"):
        c1, c2 = time_stencils(scheme, 0.1)
        assert c2 == pytest.approx(np.convolve(c1, c1)[: len(c2)] * 1.0)
        t = 0.1 * np.arange(len(c2))[::-1]  # t(i+1) first
        for p in range(3 if scheme == "backward2" else 2):
            assert np.dot(c1, t**p) == pytest.approx(p * t[0] ** max(p - 1, 0), abs=1e-9)
    with pytest.raises(ValueError):
        time_stencils("forward", 0.1)


def test_segment_derivatives_use_the_crossing_boundary_at_corners():
    grid = build_grid(Hull(), GridSpec(), 2 * np.pi, 2 * np.pi)
    x, z = grid.midpoints.T
    phi = 0.3 * x + 0.2 * z + 0.05 * x * z  # harmonic, linear along each segment
    for name, expected in (("fs_up", 0.3 + 0.05 * z), ("fs_down", 0.3 + 0.05 * z)):
        d = segment_derivative(grid, name, 1) @ phi
        rows = grid.index(name)
        # exact but at the waterline, where the corner value comes from the curved hull
        near_hull = rows[-1] if name == "fs_up" else rows[0]
        inner = rows[rows != near_hull]
        assert d[inner] == pytest.approx(expected[inner], abs=1e-9)
        assert d[near_hull] == pytest.approx(expected[near_hull], abs=0.02)
        # the corner stencils reach into the neighbouring segments
        cols = segment_derivative(grid, name, 1)[rows].nonzero()[1]
        assert not set(cols) <= set(rows)
    d2 = segment_derivative(grid, "right", 2) @ (z**2 - x**2)
    rows = grid.index("right")
    # mirror node at the bottom enforces phi_z = 0, so only the rest is exact; at the
    # free-surface corner the value comes from a quadratic along z = 0: exact here.
    assert d2[rows][:-1] == pytest.approx(2.0, abs=1e-6)
