"""Offline results that do not depend on the run length once it has settled.

The default runs have damping zones (coefficients.DAMPING_ZONE, drift.DRIFT_ZONE): what
the absorbing conditions reflect is absorbed, so N and 3N periods give the same A, B,
F_exc and drift.  Run lengths that cannot settle are refused, and settings outside the
validated range carry a warning.  Figures: docs/validation.md, docs/drift.md.
"""

import json
from dataclasses import replace

import numpy as np
import pytest
from test_frequency_domain import differences as changes

from cylinder_hydro.cli import main
from cylinder_hydro.coefficients import (
    DAMPING_ZONE,
    VALIDATED_OMEGA,
    Case,
    RunSettings,
    check_run_length,
    exciting_force,
    return_periods,
    settling_periods,
    solve_case,
    validity_warnings,
)
from cylinder_hydro.drift import drift_case, drift_history, drift_record
from cylinder_hydro.waves import tau

PAPER_FN = (-0.035, 0.0, 0.035, 0.07, 0.105, 0.14)
SETTLED = 0.003  # largest change between N and 3N periods


def _n_and_3n(omega, fn):
    case = Case.nondimensional(omega, fn)
    n = case.run.periods
    long = replace(case, run=replace(case.run, periods=3 * n))
    return solve_case(case), solve_case(long)


def test_the_default_run_has_the_damping_zones():
    case = Case.nondimensional(1.0, 0.07)
    assert case.damping_zone == DAMPING_ZONE == 2.5
    assert case.model_spec().damping_zone == DAMPING_ZONE


@pytest.mark.parametrize("fn", PAPER_FN)
def test_coefficients_do_not_change_from_n_to_3n_periods(fn):
    """Every Fn of the paper at w0 sqrt(R/g) = 1.0: 10 against 30 periods."""
    d = changes(*_n_and_3n(1.0, fn))
    assert max(d.values()) < SETTLED, d


@pytest.mark.slow
@pytest.mark.parametrize("omega", [0.4, 0.7, 1.4, 1.5])
@pytest.mark.parametrize("fn", PAPER_FN)
def test_coefficients_do_not_change_from_n_to_3n_periods_over_the_range(fn, omega):
    c = Case.nondimensional(omega, fn)
    if tau(c.omega_e, c.current, c.g) >= 0.25:
        pytest.skip("tau >= 1/4")
    d = changes(*_n_and_3n(omega, fn))
    assert max(d.values()) < SETTLED, d


@pytest.mark.slow
@pytest.mark.parametrize("fn", PAPER_FN)
def test_drift_does_not_change_from_n_to_3n_periods(fn):
    """Restrained body at w0 sqrt(R/g) = 1.0: drift_periods against three times as many.

    One run of 3N periods; its window ending at N is the N-period run's
    (test_drift.py::test_drift_history_ends_with_the_drift_run).
    """
    n = drift_case(1.0, fn).run.periods
    history = dict(drift_history(drift_case(1.0, fn, 3 * n)))
    a, b = history[n], history[3 * n]
    assert abs(a.mean_force[0] / b.mean_force[0] - 1) < SETTLED, (a.mean_force, b.mean_force)
    # Fz relative to the larger component: it nearly vanishes at Fn = 0.14 (-0.06 of
    # rho g a^2 / 2 against 1.9 in Fx), where it moves by 3 % of itself.
    change = np.abs(a.mean_force - b.mean_force).max() / np.abs(b.mean_force).max()
    assert change < SETTLED, (a.mean_force, b.mean_force)
    assert abs(a.far_field / b.far_field - 1) < SETTLED, (a.far_field, b.far_field)


def test_settling_and_return_times_at_zero_current():
    """At U = 0 the group velocity is half the phase speed: 2 periods per wavelength."""
    case = Case.nondimensional(1.0, 0.0)
    assert settling_periods(case) == pytest.approx(2.0 + 2 * (3.0 - DAMPING_ZONE))
    assert return_periods(case) == pytest.approx(2 * 2 * 3.0)


def test_settling_takes_longer_towards_tau_a_quarter():
    """The upstream wave's group velocity vanishes as tau -> 1/4."""
    times = [settling_periods(Case.nondimensional(w, 0.14)) for w in (1.0, 1.3, 1.4)]
    assert times[0] < times[1] < times[2]


@pytest.mark.parametrize("run", [solve_case, exciting_force])
def test_a_run_too_short_to_settle_is_refused(run):
    case = Case.nondimensional(1.4, 0.14, run=RunSettings(periods=7))  # needs 7.5
    with pytest.raises(ValueError, match="cannot settle.*at least 8 periods"):
        run(case)


@pytest.mark.parametrize("run", [solve_case, exciting_force])
def test_a_zone_less_run_reaching_the_reflections_is_refused(run):
    case = Case.nondimensional(0.6, 0.0, damping_zone=0.0, run=RunSettings(periods=24))
    with pytest.raises(ValueError, match="reflected.*12.0 periods"):
        run(case)


def test_the_paper_s_zone_less_run_is_still_accepted():
    check_run_length(Case.nondimensional(0.6, 0.0, damping_zone=0.0))  # 10 of 12 periods
    check_run_length(Case.nondimensional(0.6, 0.0, damping_zone=0.0,
                                         run=RunSettings(periods=12)))


def test_a_drift_run_too_short_to_settle_is_refused():
    case = drift_case(1.0, 0.0, periods=10)  # drift_periods: 14
    with pytest.raises(ValueError, match="cannot settle"):
        drift_record(case, free=False)


@pytest.mark.parametrize(("argv", "match"), [
    (["--periods", "30", "--damping-zone", "0"], "reflected"),
    (["--fn", "0.14", "--omega", "1.4", "--periods", "7"], "cannot settle"),
    (["--damping-zone", "-1"], "damping_zone"),
])
def test_the_command_line_refuses_runs_that_cannot_settle(capsys, argv, match):
    base = {"--fn": "0", "--omega": "1.0"}
    for key in ("--fn", "--omega"):
        if key not in argv:
            argv = [key, base[key], *argv]
    assert main(["coefficients", *argv]) == 2
    err = capsys.readouterr().err
    assert "error" in err and match in err, err


def test_damping_zone_is_a_time_domain_option(capsys):
    assert main(["coefficients", "--fn", "0", "--omega", "1", "--path", "frequency",
                 "--damping-zone", "0"]) == 2
    assert "--damping-zone applies to the time-domain path" in capsys.readouterr().err


@pytest.mark.parametrize("omega", [VALIDATED_OMEGA[0], 1.0, VALIDATED_OMEGA[1]])
def test_no_warning_inside_the_validated_range(omega):
    assert validity_warnings(Case.nondimensional(omega, 0.07)) == []


@pytest.mark.parametrize("omega", [0.1, 0.19, 1.61, 2.0])
def test_a_warning_outside_the_validated_range(omega):
    (text,) = validity_warnings(Case.nondimensional(omega, 0.0))
    assert "outside the validated range 0.2-1.6" in text and f"{omega:.3g}" in text


def test_coefficients_warn_on_stderr_and_in_the_record(capsys):
    assert main(["coefficients", "--fn", "0", "--omega", "0.15,1.0", "--path", "frequency",
                 "--json"]) == 0
    out = capsys.readouterr()
    records = json.loads(out.out)["records"]
    assert [len(r["warnings"]) for r in records] == [1, 0]
    assert "validated range" in records[0]["warnings"][0]
    lines = [line for line in out.err.splitlines() if "warning" in line]
    assert len(lines) == 1 and "w0*sqrt(R/g)=0.150" in lines[0], out.err


def test_the_table_warns_on_stderr_too(capsys):
    assert main(["coefficients", "--fn", "0", "--omega", "1.7", "--path", "frequency"]) == 0
    err = capsys.readouterr().err
    assert "warning" in err and "1.7 lies outside the validated range" in err, err


def test_drift_records_carry_the_warning():
    case = drift_case(1.7, 0.0, periods=14, grid=drift_case(1.7, 0.0).grid.scaled(0.25),
                      run=replace(drift_case(1.7, 0.0).run, steps_per_period=40))
    rec = drift_record(case, free=False)
    assert len(rec["warnings"]) == 1 and "validated range" in rec["warnings"][0]
    assert np.isfinite(rec["mean_force"]).all()
