"""Dispersion in current, phase speeds of the absorbing conditions, the incident wave."""

import numpy as np
import pytest

from cylinder_hydro.conditions import FreeSurfaceCoefficients
from cylinder_hydro.steady_flow import UniformFlow
from cylinder_hydro.waves import (
    IncidentWave,
    absorbing_speeds,
    check_tau,
    encounter_frequency,
    outgoing_group_velocities,
    outgoing_wavenumbers,
)

G = 9.81


@pytest.mark.parametrize("U", [-0.3, 0.0, 0.2, 0.45])
def test_absorbing_speeds_are_the_outgoing_roots(U):
    w = 2.0
    if abs(U * w / G) >= 0.25:
        pytest.skip("outside the theory")
    up, down = absorbing_speeds(w, U, G, "second-order", upstream="paper")
    energy = dict(zip((-1.0, 1.0), absorbing_speeds(w, U, G, "second-order"), strict=True))
    upstream_sign = -1.0 if U > 0 else 1.0
    # (w - sign k U)^2 = g k for k = s^2 > 0: sign U s^2 +- sqrt(g) s - w = 0.
    for sign, spd in ((1.0, down), (-1.0, up)):
        s = np.concatenate([np.roots([sign * U, pm * np.sqrt(G), -w]) for pm in (1.0, -1.0)])
        s = s[(np.abs(s.imag) < 1e-12) & (s.real > 0)].real
        c = w / s**2
        if U == 0:
            assert c == pytest.approx([spd.sum])
            continue
        assert len(c) == 2
        assert c.sum() == pytest.approx(spd.sum, rel=1e-10)
        assert np.prod(c) == pytest.approx(spd.product, rel=1e-10)
        if sign == upstream_sign:  # the energy choice keeps the longer upstream wave only
            assert energy[sign].sum == pytest.approx(c.max()) and energy[sign].product == 0.0
        else:
            assert energy[sign] == spd


def test_outgoing_wavenumbers_solve_the_dispersion_relation():
    w, U = 2.5, 0.3
    k_up, k_down = outgoing_wavenumbers(w, U, G)
    assert (w - k_down * U) ** 2 == pytest.approx(G * k_down)
    assert (w + k_up * U) ** 2 == pytest.approx(G * k_up)
    assert k_down < w**2 / G < k_up  # longer waves downstream


@pytest.mark.parametrize("U", [-0.3, 0.0, 0.3, 0.58])
def test_outgoing_group_velocities_are_d_omega_d_k_of_the_outgoing_waves(U):
    # d omega_e / dk on the dispersion branch of each outgoing wave, by differences:
    # omega_e(k) = k U + sqrt(g |k|), k = -k_left < 0 and k_right > 0.
    w, h = 2.5, 1e-6
    left, right = outgoing_group_velocities(w, U, G)
    k_left, k_right = outgoing_wavenumbers(w, U, G)
    for k, cg in ((-k_left, left), (k_right, right)):
        omega = lambda k: k * U + np.sqrt(G * abs(k))  # noqa: E731
        assert omega(k) == pytest.approx(w, rel=1e-12)
        assert cg == pytest.approx((omega(k + h) - omega(k - h)) / (2 * h), rel=1e-6)
    assert left < 0 < right
    if U == 0:
        assert right == pytest.approx(G / (2 * w)) and left == pytest.approx(-right)
    if U > 0:  # upstream: -U q / (1 - q), q = sqrt(1 - 4 tau), zero at tau = 1/4
        q = np.sqrt(1 - 4 * U * w / G)
        assert left == pytest.approx(-U * q / (1 - q), rel=1e-12)


def test_tau_limit():
    check_tau(2.0, 0.3, G)
    with pytest.raises(ValueError, match="1/4"):
        check_tau(10.0, 0.3, G)
    with pytest.raises(ValueError):
        check_tau(2.0, float("nan"), G)


@pytest.mark.parametrize("U", [0.0, 0.35])
def test_incident_wave_obeys_the_dynamic_and_neumann_kelvin_conditions(U):
    wave = IncidentWave(np.array([0.5, 0.2]), np.array([2.0, 3.1]), np.array([0.3, -1.0]), U, G,
                        "nk")
    x = np.linspace(-10, 10, 41)
    t = 0.37
    d = wave.derivatives(x, np.zeros_like(x), t)
    assert G * wave.elevation(x, t) == pytest.approx(-(d["t"] + U * d["x"]), abs=1e-10)
    coef = FreeSurfaceCoefficients.build(UniformFlow(U), x, "nk", G, 2.0)
    assert np.abs(coef.apply(d)).max() < 1e-10
    # derivatives against finite differences
    h = 1e-5
    dp = wave.derivatives(x + h, np.zeros_like(x), t)
    dm = wave.derivatives(x - h, np.zeros_like(x), t)
    assert d["x"] == pytest.approx((dp["phi"] - dm["phi"]) / (2 * h), abs=1e-6)
    assert d["xt"] == pytest.approx((dp["t"] - dm["t"]) / (2 * h), abs=1e-6)


def test_linear_variant_keeps_its_own_far_field_dispersion():
    U, w0 = 0.3, 2.0
    wave = IncidentWave.regular(1.0, w0, U, G, "linear")
    k, w = wave.k[0], wave.omega_e[0]
    assert w**2 - 2 * U * k * w == pytest.approx(G * k)
    assert w == pytest.approx(encounter_frequency(w0, U, G, "linear"))
