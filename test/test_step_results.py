"""The per-sample path's outputs against a stored run: any change of the numbers is caught.

``fixtures/step_results.npz`` holds the first-order force, drift and motion of the cases
below, every other step, as the estimator computed them when the fixture was written.
The fast paths of a step (fused products, preallocated buffers) must reproduce them to
1e-9 of each output's largest value; a change of the method must rewrite the fixture
on purpose, with the code it comes from:

    PYTHONPATH=<source tree> python test/test_step_results.py --write

run from the tree whose numbers are wanted (``PYTHONPATH`` names the package's tree when
another than the installed one).
"""

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from cylinder_hydro.geometry import GridSpec
from cylinder_hydro.loads import EstimatorConfig, WaveLoadEstimator
from cylinder_hydro.wave_signals import bichromatic, elevation, jonswap, regular

FIXTURE = Path(__file__).parent / "fixtures" / "step_results.npz"
TOLERANCE = 1e-9  # of each output's largest value
STEPS = 700
EVERY = 2  # steps stored
U = 0.2
CURRENT_STEP_AT = 400  # sample of the current step 0 -> U of the "step" cases

_TP = 2.0
_WP = 2 * math.pi / _TP
#: name -> (EstimatorConfig overrides, wave components, current step)
CASES = {
    "regular fixed": ({}, regular(0.1, 3.13), False),
    "regular free": ({"body": "free"}, regular(0.1, 3.13), False),
    "bichromatic fixed": ({"max_components": 2}, bichromatic(0.08, 2.9, 0.04, 3.6), False),
    "50 tones fixed": ({"max_components": 50},
                       jonswap(0.2, _TP, n_components=200, w_min=0.45 * _WP,
                               w_max=1.75 * _WP, seed=1), False),
    "50 tones fixed, latency Tp": ({"max_components": 50, "latency": _TP},
                                   jonswap(0.2, _TP, n_components=200, w_min=0.45 * _WP,
                                           w_max=1.75 * _WP, seed=1), False),
    "regular fixed, latency Tp": ({"latency": _TP}, regular(0.1, 3.13), False),
    "regular free, current step": ({"body": "free"}, regular(0.1, 3.13), True),
}
#: Cases left to ``-m slow``: the 50-tone decompositions take most of a minute on a loaded
#: machine.
SLOW = ("50 tones fixed, latency Tp",)
#: A coarse grid: the per-sample path is the same at any panel count, and quick here.
_COMMON = {"identification_window": 10.0, "drift_window": 5.0,
           "grid": GridSpec().scaled(0.5)}


def run_case(name: str) -> dict[str, np.ndarray]:
    """Step the estimator of case ``name``; return its outputs every ``EVERY`` steps."""
    overrides, components, step = CASES[name]
    config = EstimatorConfig(**_COMMON, **overrides)
    t = np.arange(STEPS) * config.time_step
    currents = np.where(np.arange(STEPS) >= CURRENT_STEP_AT, U, 0.0) if step \
        else np.full(STEPS, U)
    eta = elevation(components, t, 0.0 if step else U)
    rows = {"first_order": [], "drift": [], "position": [], "velocity": []}
    # One BLAS thread, as the node runs it: the worker jobs of the 50-tone sea are
    # several times slower with two on a loaded machine.
    with threadpool_limits(1), WaveLoadEstimator(config) as est:
        for e, u in zip(eta, currents, strict=True):
            est.wait_for_workers()  # the outputs do not depend on it, the run's time does
            out = est.step(e, u)
            rows["first_order"].append(out.first_order)
            rows["drift"].append(np.full(2, np.nan) if out.drift is None else out.drift)
            motion = out.motion
            rows["position"].append(np.zeros(2) if motion is None else motion.position)
            rows["velocity"].append(np.zeros(2) if motion is None else motion.velocity)
    return {key: np.array(value)[::EVERY] for key, value in rows.items()}


def _stored() -> dict[str, np.ndarray]:
    with np.load(FIXTURE) as data:
        return dict(data)


def _mismatches(name: str, got: dict, stored: dict) -> list[str]:
    """Return what of case ``name``'s outputs ``got`` differs from ``stored`` beyond TOLERANCE."""
    out = []
    for key, value in got.items():
        ref = stored[f"{name}/{key}"]
        if value.shape != ref.shape:
            out.append(f"{key}: shape {value.shape}, stored {ref.shape}")
            continue
        if not np.array_equal(np.isnan(value), np.isnan(ref)):
            out.append(f"{key}: withheld at other steps")
            continue
        scale = np.nanmax(np.abs(ref), initial=0.0)
        error = np.nanmax(np.abs(value - ref), initial=0.0)
        if error > TOLERANCE * scale:
            out.append(f"{key}: differs by {error:.3e} of a largest {scale:.3e}")
    return out


@pytest.mark.parametrize("name", [pytest.param(name, marks=pytest.mark.slow) if name in SLOW
                                  else name for name in CASES])
def test_outputs_equal_the_stored_run(name):
    stored = _stored()
    got = run_case(name)
    assert not _mismatches(name, got, stored)
    # What the outputs hold: a force, a drift once its window is full, a free body's motion.
    assert np.abs(got["first_order"]).max() > 0.0
    assert np.isfinite(got["drift"][-1]).all()
    assert (np.abs(got["position"]).max() > 0.0) == ("free" in name)


def test_a_changed_output_is_caught():
    """The comparison reports a change of 1e-8 of the force's largest value at one step."""
    stored = _stored()
    name = "regular fixed"
    got = {key: stored[f"{name}/{key}"].copy()
           for key in ("first_order", "drift", "position", "velocity")}
    assert not _mismatches(name, got, stored)
    got["first_order"][-1, 0] += 1e-8 * np.abs(got["first_order"]).max()
    assert _mismatches(name, got, stored)


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python test/test_step_results.py --write")
    FIXTURE.parent.mkdir(exist_ok=True)
    np.savez_compressed(FIXTURE, **{f"{name}/{key}": value for name in CASES
                                    for key, value in run_case(name).items()})
    print(f"wrote {FIXTURE}")
