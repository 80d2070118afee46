"""The estimator's drift force against the offline `drift` computation of the same case.

The estimator publishes the running mean of the instantaneous second-order force over
`drift_window`; offline, `drift.drift_run` averages the same force over the last
`fit_periods` of its run.  Same grid, zones, step, ramp and averaging window: they must
agree.
"""

import math

import numpy as np
import pytest

from cylinder_hydro.drift import DRIFT_GRID, drift_case, drift_run
from cylinder_hydro.loads import EstimatorConfig, WaveLoadEstimator


# Fn = 0.14: the mean second-order potential is 15 % of the drift there, and it reads
# the whole free surface, damping zones included (same zones here: measured node/offline
# Fx 1.0000, 0.9998, 0.9990 at Fn = 0, 0.07, 0.14 restrained, 1.0066 free).
@pytest.mark.parametrize(("fn", "body"), [
    (0.0, "fixed"),
    pytest.param(0.07, "fixed", marks=pytest.mark.slow),
    pytest.param(0.14, "fixed", marks=pytest.mark.slow),
    (0.0, "free"),
])
def test_estimator_drift_matches_the_offline_drift(fn, body):
    case = drift_case(1.0, fn)
    reference = drift_run(case, free=body == "free").mean_force
    w, period = case.omega_e, 2 * math.pi / case.omega_e
    amplitude, length = 0.1, 2.0
    config = EstimatorConfig(
        time_step=case.dt, length=length, body=body, wave_frequency=w,
        current_resolution=1e-6, identification_window=4 * period,
        drift_window=case.run.fit_periods * period, ramp_periods=case.run.ramp_periods,
        grid=DRIFT_GRID, damping_zone=case.damping_zone, build_delay=0.0,
    )
    drift = None
    with WaveLoadEstimator(config, block_on_build=True) as est:
        for n in range(40000):
            out = est.step(amplitude * math.cos(w * n * case.dt), case.current)
            if out.diagnostics.wave_age >= case.run.periods * period - 1e-9:
                drift = out.drift
                break
    assert drift is not None and np.all(np.isfinite(drift))
    expected = reference * amplitude**2 * length
    assert abs(drift[0] - expected[0]) < 0.03 * abs(expected[0]), (drift, expected)
    assert abs(drift[1] - expected[1]) < 0.03 * np.abs(expected).max(), (drift, expected)
