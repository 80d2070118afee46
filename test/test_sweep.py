"""Sweeps: serial and on a local dask cluster, failures, and the NetCDF table."""

from __future__ import annotations

import json
import os
import sys

import numpy as np
import pytest

from cylinder_hydro.cli import main
from cylinder_hydro.coefficients import Case, RunSettings, solve_case
from cylinder_hydro.geometry import GridSpec, Hull
from cylinder_hydro.sweep import Failure, batch_size, run_all

distributed = pytest.importorskip("distributed")
xarray = pytest.importorskip("xarray")
cloudpickle = pytest.importorskip("cloudpickle")

# The workers cannot import this test module: its functions travel by value.
cloudpickle.register_pickle_by_value(sys.modules[__name__])

#: Coarse and short, so that 20 cases take seconds; the results only need to be repeatable.
COARSE = {"grid": GridSpec().scaled(0.5), "run": RunSettings(steps_per_period=30, periods=8)}


def _cases(n: int = 20) -> list[Case]:
    fns, omegas = (0.0, 0.035, 0.07, 0.105), np.linspace(0.5, 1.3, n // 4)
    return [Case.nondimensional(w, fn, **COARSE) for fn in fns for w in omegas]


def _arrays(result) -> np.ndarray:
    return np.concatenate([result.added_mass.ravel(), result.damping.ravel(),
                           result.exciting.view(float)])


def _label(case: Case) -> str:
    return f"w0={case.omega0:.4f} U={case.current:.4f}"


def _solve_or_die_once(item):
    """solve_case, but the first call of the sweep kills its worker process."""
    case, marker = item
    try:
        os.close(os.open(marker, os.O_CREAT | os.O_EXCL))
    except FileExistsError:
        return solve_case(case)
    os._exit(1)  # a worker lost mid-sweep: the scheduler must run this case elsewhere


def _fail_on_current(case: Case):
    if case.current > 0.3:
        raise ValueError("refused on purpose")
    return solve_case(case)


@pytest.fixture(scope="module")
def serial():
    cases = _cases()
    return cases, run_all(solve_case, cases, progress=False)


def test_a_two_worker_cluster_gives_the_serial_results_to_the_last_bit(serial):
    cases, expected = serial
    results = run_all(solve_case, cases, workers=2, progress=False)
    assert len(results) == len(cases) == 20
    for want, got in zip(expected, results, strict=True):
        assert got.case == want.case
        np.testing.assert_array_equal(_arrays(got), _arrays(want))


def test_a_worker_killed_mid_sweep_loses_no_case(serial, tmp_path, capfd):
    cases, expected = serial
    marker = str(tmp_path / "killed")
    results = run_all(_solve_or_die_once, [(c, marker) for c in cases], workers=2,
                      label=lambda item: _label(item[0]))
    assert os.path.exists(marker)  # a worker did die
    assert not any(isinstance(r, Failure) for r in results)
    for want, got in zip(expected, results, strict=True):
        np.testing.assert_array_equal(_arrays(got), _arrays(want))
    assert capfd.readouterr().err.count("[") >= len(cases)  # one progress line per case


def _worker_settings(_):
    import dask

    return (os.environ.get("MALLOC_TRIM_THRESHOLD_"),
            dask.config.get("distributed.worker.profile.enabled"))


def test_local_workers_run_without_dasks_malloc_trim_and_profiler():
    assert run_all(_worker_settings, [0, 1], workers=2, progress=False) == [(None, False)] * 2


def test_batches_are_four_per_worker():
    assert [batch_size(n, w) for n, w in ((1000, 2), (20, 2), (3, 2), (5, 0))] == [125, 3, 1, 2]
    with pytest.raises(ValueError, match="batch"):
        run_all(abs, [1, 2], batch=0)


@pytest.mark.parametrize("workers", [1, 2])
def test_a_failed_case_is_reported_with_its_parameters_and_the_rest_completes(workers, capfd):
    cases = _cases(8)
    # On the cluster in batches of 4: a failure inside a batch is its case's alone.
    results = run_all(_fail_on_current, cases, workers=workers, label=_label,
                      batch=4 if workers > 1 else None)
    failed = [(c, r) for c, r in zip(cases, results, strict=True) if isinstance(r, Failure)]
    assert [c.current for c, _ in failed] == [c.current for c in cases if c.current > 0.3]
    assert all(r.label == _label(c) and "refused on purpose" in r.error for c, r in failed)
    done = [r for r in results if not isinstance(r, Failure)]
    assert len(done) == len(cases) - len(failed) > 0
    err = capfd.readouterr().err
    assert all(f"{_label(c)}" in err and "FAILED" in err for c, _ in failed)


def test_the_netcdf_table_has_capytaines_names_and_round_trips(tmp_path):
    from cylinder_hydro.dataset import coefficients_dataset, read_netcdf, write_netcdf

    cases = [Case.nondimensional(w, fn, hull=Hull(1.0, d), **COARSE)
             for d in (0.8, 1.0) for fn in (0.0, 0.07) for w in (0.6, 1.0, 1.4)]
    results = run_all(solve_case, cases, progress=False)
    ds = coefficients_dataset(results)
    assert ds.added_mass.dims == ("omega", "forward_speed", "draft", "radiating_dof",
                                  "influenced_dof")
    assert ds.radiation_damping.dims == ds.added_mass.dims
    assert ds.excitation_force.dims == ("omega", "forward_speed", "draft", "wave_direction",
                                        "influenced_dof")
    assert list(ds.radiating_dof.values) == list(ds.influenced_dof.values) == ["Sway", "Heave"]
    assert ds.sizes["omega"] == 3 and ds.sizes["forward_speed"] == 2 and ds.sizes["draft"] == 2
    for r in results:  # every case in its place, in Capytaine's conventions
        at = {"omega": r.case.omega0, "forward_speed": -r.case.current,
              "draft": r.case.hull.draft}
        point = ds.sel(at, method="nearest")
        np.testing.assert_array_equal(point.added_mass.values, r.added_mass.T)
        np.testing.assert_array_equal(point.radiation_damping.values, r.damping.T)
        np.testing.assert_array_equal(point.excitation_force.values[0], np.conj(r.exciting))
        assert float(point.encounter_omega) == r.case.omega_e
    path = tmp_path / "table.nc"
    write_netcdf(ds, path)
    with xarray.open_dataset(path) as raw:  # any reader: complex values as a 'complex' dim
        assert list(raw.complex.values) == ["re", "im"]
        assert "excitation_force" in raw and raw.attrs["rho"] == 1025.0
    back = read_netcdf(path)
    xarray.testing.assert_identical(back, ds)


def test_cli_sweeps_drafts_on_two_workers_and_writes_netcdf(tmp_path, capsys):
    path = tmp_path / "c.nc"
    argv = ["coefficients", "--fn", "0", "--omega", "0.8,1.2", "--draft-ratio", "0.7,1.0",
            "--panel-scale", "0.5", "--periods", "8", "--steps-per-period", "30", "--json"]
    assert main(argv) == 0
    serial = json.loads(capsys.readouterr().out)
    assert main([*argv, "--workers", "2", "--netcdf", str(path)]) == 0
    parallel = json.loads(capsys.readouterr().out)
    assert parallel == serial and serial["failures"] == [] and len(serial["records"]) == 4
    from cylinder_hydro.dataset import read_netcdf

    ds = read_netcdf(path)
    assert list(ds.draft.values) == [0.7, 1.0]
    heave = [r["A"][1][1] for r in serial["records"]]
    assert sorted(ds.added_mass.sel(radiating_dof="Heave", influenced_dof="Heave")
                  .values.ravel().tolist()) == sorted(heave)


def test_cli_reports_a_failed_case_and_exits_1(monkeypatch, capsys):
    monkeypatch.setattr("cylinder_hydro.cli.solve_case", _fail_on_current)
    argv = ["coefficients", "--fn", "0,0.105", "--omega", "0.8", "--panel-scale", "0.5",
            "--periods", "8", "--steps-per-period", "30", "--json"]
    assert main(argv) == 1
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    assert [r["fn"] for r in out["records"]] == [0.0]
    assert len(out["failures"]) == 1 and "refused on purpose" in out["failures"][0]["error"]
    assert "Fn=+0.105 w0*sqrt(R/g)=0.800" in out["failures"][0]["case"]
    assert "case failed: Fn=+0.105" in captured.err
