"""Mass balance of the mean second-order potential's data at the waterline corner.

The data conserve mass: what flows into a swaying hull, -<X1 [phi_z]> between the two
waterlines (Cauchy-Riemann for phi_x), is the Stokes transport G = <zeta phi_x> that the
surface layer carries at the wall, where phi_x is the wall's velocity and the free
surface's kinematic condition makes zeta_t = phi_z (docs/drift.md, section 2a).  Read
from the discrete fields, both sides of that identity are checked here on harmonic
fields of the model's own panels (the frequency-domain solve of the same problem, whose
states the time-domain operators read), for forced sway on the drift grid: against the
multipole solution at U = 0, and against each other in current, where a net flux left at
the corner would act as a line source of force rho U q in the stream.
"""

from dataclasses import replace

import numpy as np
import pytest
from reference.frequency_domain import sway_hull_potential

from cylinder_hydro.drift import DRIFT_GRID, drift_case
from cylinder_hydro.frequency_domain import FrequencyDomainModel
from cylinder_hydro.model import TimeDomainModel
from cylinder_hydro.second_order import _fields_of, _Layout, _state_primitives


def _mean(a, b):
    """Time mean of the product of two harmonics of complex amplitudes a, b."""
    return 0.5 * np.real(a * np.conj(b))


def _corner_budget(omega: float, fn: float, **grid) -> tuple[float, float, float]:
    """Hull inflow, G's jump between the waterlines and X1 E's share of it (m^2/s per m^2).

    Forced sway of 1 m at the encounter frequency, harmonic; the fields as
    SecondOrderForce builds them, its hull weights replaced by the panel lengths so that
    the mean potential's hull rows are the inflow.
    """
    case = drift_case(omega, fn, grid=replace(DRIFT_GRID, **grid))
    fd = FrequencyDomainModel(case)
    phi, phin = fd.solve(fd.radiation_data()[:, 0])
    model = TimeDomainModel(case.model_spec())
    lay = _Layout.of(model)
    w, dt = case.omega_e, case.dt
    state = np.concatenate([np.concatenate([phi, phin]) * np.exp(-1j * w * m * dt)
                            for m in range(model.operators.levels)])
    P = model.pressure
    lengths = np.vstack([P.lengths, P.lengths])
    y = _fields_of(_state_primitives(model, lay), model, lay, lengths) @ state
    h2 = 2 * len(P.lengths)
    # Rows: the hull data of [k = 0, j = 0] (sway), ..., the wall's phi_x, then X1 E, at the
    # two waterlines (upstream first) last.
    steady = -0.25 * P.lengths @ np.einsum("pi,pi->p", P.normals, lay.dH[:, 0, :, 0])
    inflow = _mean(y[h2 + 6], 1.0) + steady
    transport = [_mean(y[h2 + j], y[len(y) - 4 + j]) for j in range(2)]
    rest = [_mean(1.0, y[len(y) - 2 + j]) for j in range(2)]
    return inflow, transport[1] + rest[1] - transport[0] - rest[0], rest[1] - rest[0]


def test_corner_transport_at_zero_current_matches_the_multipoles():
    # Exact: G's jump = w^3 R Im(phi_1) / g at the waterline (zeta = w^2 phi_1 R / g, wall
    # velocity i w), 1.88750 at w0 sqrt(R/g) = 0.8.  Measured 1.88667 (inflow) and 1.88668
    # (G): -0.04 %.  Read from the free-surface panels' own phi_x next to the corner
    # instead, G misses it by 2.3-2.8 % at 160-640 hull panels, not converging
    # (docs/drift.md, section 2a).
    omega = 0.8
    w = omega * np.sqrt(9.81)
    exact = w**3 * np.imag(sway_hull_potential(omega, [0.5 * np.pi])[0]) / 9.81
    inflow, jump, rest = _corner_budget(omega, 0.0)
    assert rest == 0.0
    assert inflow == pytest.approx(exact, rel=2e-3)
    assert jump == pytest.approx(exact, rel=2e-3)


@pytest.mark.parametrize("fn", [0.07, 0.14])
def test_corner_data_conserve_mass_in_current(fn):
    # Measured net flux +0.045 % / +0.039 % of the inflow at Fn 0.07 / 0.14, nearly all the
    # time step's (BDF2 at 150 steps a period; 300 steps leave +0.001 % / -0.004 %).  The
    # rest of the second-order free-surface condition at the corner (its set-up terms, E)
    # carries 0.96 % / 3.1 % of the inflow here: without it in G at the waterline the
    # imbalance would be about that (docs/drift.md, section 2a).
    inflow, jump, rest = _corner_budget(0.8, fn)
    assert abs(rest) > 0.005 * inflow
    assert jump == pytest.approx(inflow, rel=2e-3)


@pytest.mark.slow
@pytest.mark.parametrize("fn", [0.0, 0.07, 0.14])
def test_corner_balance_holds_on_refined_hulls(fn):
    # 320 and 640 hull panels (the waterline panels of the free surface follow them):
    # measured +0.088 % / +0.074 % (U = 0), +0.056 % / +0.061 % (0.07), +0.058 % / +0.063 %
    # (0.14) of the inflow (docs/drift.md, section 2a).
    for n_hull in (320, 640):
        inflow, jump, _ = _corner_budget(0.8, fn, n_hull=n_hull)
        assert jump == pytest.approx(inflow, rel=2e-3)
