"""The command-line contracts that scripts outside the project rely on."""

import json
import subprocess
import sys

import numpy as np
import pytest

from cylinder_hydro.coefficients import OFFLINE_GRID, OFFLINE_RUN, Case, solve_case
from cylinder_hydro.frequency_domain import solve_frequency_domain


def _run(*args):
    proc = subprocess.run([sys.executable, "-m", "cylinder_hydro.cli", *args],
                          capture_output=True, text=True, timeout=300, check=False)
    return proc


def test_coefficients_json_layout_and_values():
    proc = _run("coefficients", "--fn", "0,0.07", "--omega", "0.8", "--json", "--path", "time",
                "--radius", "2.0", "--rho", "1000", "--g", "9.8")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert (out["R"], out["rho"], out["g"], out["path"]) == (2.0, 1000.0, 9.8, "time")
    assert [r["fn"] for r in out["records"]] == pytest.approx([0.0, 0.07])
    for rec in out["records"]:
        assert set(rec) == {"fn", "omega0", "omega_e", "A", "B", "exciting_force", "path",
                            "warnings"}
        assert rec["path"] == "time" and rec["warnings"] == []
        assert rec["omega0"] == pytest.approx(0.8)
        assert np.shape(rec["A"]) == (2, 2) and np.shape(rec["B"]) == (2, 2)
        assert set(rec["exciting_force"]) == {"sway", "heave"}
        assert all(len(v) == 2 for v in rec["exciting_force"].values())
    # SI values: the same case computed in-process, scaled radius, rho and g
    from cylinder_hydro.geometry import Hull

    case = Case.nondimensional(0.8, 0.07, radius=2.0, g=9.8, hull=Hull(2.0, 2.0), rho=1000.0,
                               grid=OFFLINE_GRID, run=OFFLINE_RUN)
    ref = solve_case(case)
    rec = out["records"][1]
    assert rec["omega_e"] == pytest.approx(case.omega_e)
    assert np.array(rec["A"]) == pytest.approx(ref.added_mass, rel=1e-9)
    assert np.array(rec["B"]) == pytest.approx(ref.damping, rel=1e-9)
    f = rec["exciting_force"]["heave"]
    assert complex(*f) == pytest.approx(ref.exciting[1], rel=1e-9)
    # progress on stderr for a sweep, nothing but JSON on stdout
    assert "[2/2]" in proc.stderr


@pytest.mark.parametrize(("options", "path"), [
    ((), "frequency"), (("--periods", "12"), "time"), (("--scheme", "backward1"), "time"),
    (("--steps-per-period", "40", "--path", "time"), "time"),
])
def test_coefficients_path_is_the_faster_unless_a_time_domain_option_is_given(options, path):
    from cylinder_hydro.cli import _solution_path, build_parser

    args = build_parser().parse_args(["coefficients", "--fn", "0", "--omega", "1", *options])
    assert _solution_path(args) == path


def test_frequency_path_refuses_time_domain_options():
    proc = _run("coefficients", "--fn", "0", "--omega", "1", "--path", "frequency",
                "--steps-per-period", "40")
    assert proc.returncode == 2
    assert "--steps-per-period applies to the time-domain path only" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_coefficients_frequency_path():
    proc = _run("coefficients", "--fn", "0.07", "--omega", "1.0", "--json", "--path", "frequency")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["path"] == "frequency"
    (rec,) = out["records"]
    assert set(rec) == {"fn", "omega0", "omega_e", "A", "B", "exciting_force", "path",
                        "warnings"}
    assert rec["path"] == "frequency" and rec["warnings"] == []
    ref = solve_frequency_domain(Case.nondimensional(1.0, 0.07, grid=OFFLINE_GRID))
    assert np.array(rec["A"]) == pytest.approx(ref.added_mass, rel=1e-9)
    assert np.array(rec["B"]) == pytest.approx(ref.damping, rel=1e-9)
    assert complex(*rec["exciting_force"]["sway"]) == pytest.approx(ref.exciting[0], rel=1e-9)


def test_drift_json_layout_and_values():
    proc = _run("drift", "--fn", "0.07", "--omega", "1.2", "--body", "fixed", "--json",
                "--radius", "2.0", "--rho", "1000", "--g", "9.8", "--path", "time")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert (out["R"], out["rho"], out["g"], out["path"]) == (2.0, 1000.0, 9.8, "time")
    (rec,) = out["records"]
    assert set(rec) == {"fn", "omega0", "omega_e", "body", "mean_force",
                        "mean_force_far_field", "reflection", "transmission", "rao",
                        "warnings", "path"}
    assert rec["body"] == "fixed" and rec["rao"] == {"sway": [0.0, 0.0], "heave": [0.0, 0.0]}
    # SI, per a^2: the same case in-process (drift settings, run length of the case)
    from cylinder_hydro.drift import drift_case, drift_run
    from cylinder_hydro.geometry import Hull

    case = drift_case(1.2, 0.07, radius=2.0, g=9.8, hull=Hull(2.0, 2.0), rho=1000.0)
    ref = drift_run(case)
    assert rec["omega_e"] == pytest.approx(case.omega_e)
    # Same computation in another process: rounding (BLAS threads) differs by 1e-8 after
    # the run's 2250 steps.
    assert rec["mean_force"] == pytest.approx(list(ref.mean_force), rel=1e-6)
    assert rec["mean_force_far_field"] == pytest.approx(ref.far_field, rel=1e-6)
    assert rec["reflection"] == pytest.approx(abs(ref.fit.reflection), rel=1e-6)
    # dimensionally 1/2 rho g a^2 |R|^2-like: near the momentum flux (docs/drift.md)
    assert rec["mean_force"][0] == pytest.approx(rec["mean_force_far_field"], rel=0.05)


def test_drift_harmonic_path_by_default():
    proc = _run("drift", "--fn", "0.07", "--omega", "1.0", "--body", "free", "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    (rec,) = out["records"]
    assert out["path"] == rec["path"] == "frequency"
    from cylinder_hydro.drift import drift_case
    from cylinder_hydro.frequency_drift import harmonic_drift

    ref = harmonic_drift(drift_case(1.0, 0.07), free=True)
    assert rec["mean_force"] == pytest.approx(list(ref.mean_force), rel=1e-6)
    assert rec["mean_force_far_field"] == pytest.approx(ref.far_field, rel=1e-6)
    assert complex(*rec["rao"]["heave"]) == pytest.approx(ref.rao[1], rel=1e-6)
    # a time-domain option with the harmonic path asked for: refused with the reason
    proc = _run("drift", "--fn", "0.07", "--omega", "1.0", "--body", "free",
                "--path", "frequency", "--periods", "20")
    assert proc.returncode != 0 and "--path time" in proc.stderr


def test_coefficients_table_without_json():
    proc = _run("coefficients", "--fn", "0", "--omega", "1.0")
    assert proc.returncode == 0, proc.stderr
    assert "A11" in proc.stdout and "kg/m" in proc.stdout
    with pytest.raises(json.JSONDecodeError):
        json.loads(proc.stdout)


def test_number_lists_may_start_with_a_negative_number():
    from cylinder_hydro.cli import parse_args

    args = parse_args(["coefficients", "--fn", "-0.035,0,0.035", "--omega", "-1,0.8"])
    assert args.fn == [-0.035, 0.0, 0.035] and args.omega == [-1.0, 0.8]
    assert parse_args(["drift", "--fn=-0.07", "--omega", "1", "--body", "free"]).fn == [-0.07]
    assert parse_args(["demo", "--current-schedule", "-0.1,0,5,0.2"]).current_schedule \
        == [-0.1, 0.0, 5.0, 0.2]
    # An option after --fn is still an option, and a missing list is still refused.
    proc = _run("coefficients", "--fn", "--omega", "0.8")
    assert proc.returncode == 2 and "--fn: expected one argument" in proc.stderr
