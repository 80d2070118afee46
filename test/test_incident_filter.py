"""Incident filter: kernel design against the exact transfer, the window and its predictor."""

import numpy as np
import pytest

from cylinder_hydro.geometry import Hull
from cylinder_hydro.incident_filter import (
    ElevationWindow,
    band,
    design_kernels,
    fit_predictor,
    kernel_span,
    minimum_fit_samples,
    response,
    transfer,
)
from cylinder_hydro.model import ModelSpec, TimeDomainModel

G, DT, W_TUNE = 9.81, 0.05, 2.8


@pytest.fixture(scope="module")
def model():
    return TimeDomainModel(ModelSpec(hull=Hull(1.0, 1.0), omega_e=W_TUNE, dt=DT,
                                     damping_zone=2.5))


def test_kernels_reproduce_the_froude_krylov_force_in_the_band(model):
    span = kernel_span(W_TUNE, 0.0, 1.0, G, DT)
    K = design_kernels(model.incident_vectors, W_TUNE, 0.0, G, "second-order", DT, span, span)
    w = np.linspace(0.3, 1.8, 200) * W_TUNE  # where the seas of the tests have their energy
    exact = transfer(model.incident_vectors, w, 0.0, G, "second-order")
    n = model.grid.size
    fk, fk_kernel = (model.pressure.integrate(h[n:].T).T
                     for h in (exact, response(K, w, DT, span)))
    error = np.max(np.abs(fk_kernel - fk), axis=1) / np.max(np.abs(fk), axis=1)
    assert np.all(error < 0.005), error
    # At U = 0 the incident wave satisfies the free-surface condition: no forcing there.
    fs = np.zeros(K.shape[0], bool)
    fs[model.fs_rows] = True
    assert np.max(np.abs(exact[fs])) < 1e-9 * np.max(np.abs(exact))
    assert np.max(np.abs(K[fs])) < 1e-9 * np.max(np.abs(K))


def test_band_stays_below_the_tau_limit_in_current():
    hi, top = band(W_TUNE, 0.0, G)
    assert hi == pytest.approx(2.2 * W_TUNE) and top > hi
    U = 0.5
    hi, top = band(4.0, U, G)
    assert top <= 0.95 * G / (4 * U) and hi < top


def test_predictor_is_exact_for_a_regular_wave():
    horizon = 60
    t = DT * np.arange(minimum_fit_samples(horizon) + 200)
    eta = 0.1 * np.cos(2.5 * t + 0.3)
    P = fit_predictor(eta[:-horizon], horizon, DT, 0.1)
    taps = eta[:-horizon][::-1][: 2 * P.shape[1] : 2]
    np.testing.assert_allclose(P @ taps, eta[-horizon:], atol=1e-6 * 0.1)
    with pytest.raises(ValueError, match="too few"):
        fit_predictor(eta[:50], horizon, DT, 0.1)


def test_window_is_the_data_at_a_latency_beyond_the_future_span():
    window = ElevationWindow(latency=12, capacity=400, fade=20)
    eta = np.sin(0.3 * np.arange(1000))
    for value in eta[:50]:
        window.push(value)
    assert window.window(past=10, future=10) is not None
    for n, value in enumerate(eta[50:], start=50):
        window.push(value)
        m = n - 12
        np.testing.assert_array_equal(window.window(past=10, future=10), eta[m - 10:m + 11])


def test_new_predictor_is_cross_faded_in():
    # A constant record keeps the predictor's taps fixed: what changes is the predictor.
    window = ElevationWindow(latency=0, capacity=400, fade=20)
    for _ in range(300):
        window.push(1.0)
    assert window.window(past=5, future=5) is None  # future needed, no predictor yet
    taps = 60
    window.set_predictor(np.zeros((5, taps)))
    for _ in range(20):
        window.push(1.0)
    window.set_predictor(np.ones((5, taps)))  # predicts 60 from 60 taps of 1
    futures = []
    for _ in range(25):
        window.push(1.0)
        futures.append(window.window(past=5, future=5)[6:])
    futures = np.array(futures)
    np.testing.assert_allclose(np.diff(futures, axis=0)[:19], 60.0 / 20, rtol=1e-12)
    np.testing.assert_allclose(futures[-1], 60.0, rtol=1e-12)
