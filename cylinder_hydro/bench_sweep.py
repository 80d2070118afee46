"""Sweep benchmarks: a coefficient table whole-process, and the throughput of a long sweep.

- The six-frequency set at U = 0 (nu R = w^2 R / g = 0.25 to 2.0): the wall time of a
  whole ``cylinder-hydro coefficients`` process (interpreter start and imports included,
  as a user pays them, with the package's bytecode compiled as an install compiles it)
  and its worst error against the multipole reference of the source tree's test suite
  (``test/reference``), where that tree is present. A peer (Capytaine) is timed on the
  same set when a Python with it installed is named: it is never a dependency of this
  package.
- A long sweep's throughput: cases per second serially and on a local dask cluster, the
  bytes each case sends and returns, and what follows for a cluster of more machines.
"""

from __future__ import annotations

import compileall
import importlib.util
import json
import os
import pickle
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from .coefficients import MODES, OFFLINE_GRID, Case
from .frequency_domain import solve_frequency_domain
from .sweep import batch_size, run_all

#: nu R of the six-frequency set; w0 sqrt(R/g) = sqrt(nu R).
SIX_NU = (0.25, 0.5, 0.75, 1.0, 1.5, 2.0)

#: The command-line options of the six-frequency runs: the time-domain runs at the default
#: resolution, the harmonic solve at the default and at twice the panels (within 1 %).
SIX_VARIANTS = (("--path", "time"), ("--path", "frequency"),
                ("--path", "frequency", "--panel-scale", "2"))


def _reference():
    """Return the test suite's multipole solver, or None outside a source tree."""
    path = Path(__file__).resolve().parents[1] / "test" / "reference" / "frequency_domain.py"
    if not path.exists():
        return None
    spec = importlib.util.spec_from_file_location("multipole_reference", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.solve


def worst_error(records: list[dict]) -> float | None:
    """Largest relative error of A11, A33, B11, B33, |F1|, |F3| against the reference."""
    solve = _reference()
    if solve is None:
        return None
    worst = 0.0
    for rec in records:
        ref = solve(rec["omega0"])
        pairs = [
            (rec["A"][0][0], ref.added_mass_sway), (rec["A"][1][1], ref.added_mass_heave),
            (rec["B"][0][0], ref.damping_sway), (rec["B"][1][1], ref.damping_heave),
            (abs(complex(*rec["exciting_force"][MODES[0]])), abs(ref.exciting_force_sway)),
            (abs(complex(*rec["exciting_force"][MODES[1]])), abs(ref.exciting_force_heave)),
        ]
        worst = max(worst, *(abs(v / r - 1.0) for v, r in pairs))
    return worst


def six_frequency_set(extra_args: tuple[str, ...] = (), repeats: int = 3) -> dict:
    """Time the six-frequency U = 0 table as whole processes; its worst error (-)."""
    # An install (pip, colcon) compiles the bytecode; an editable source tree under
    # PYTHONDONTWRITEBYTECODE would recompile every module in every process instead.
    compileall.compile_dir(Path(__file__).parent, quiet=1)
    omegas = ",".join(f"{np.sqrt(nu):.6f}" for nu in SIX_NU)
    argv = [sys.executable, "-m", "cylinder_hydro.cli", "coefficients", "--fn", "0",
            "--omega", omegas, "--json", *extra_args]
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        done = subprocess.run(argv, capture_output=True, text=True, check=True)
        times.append(time.perf_counter() - t0)
        out = json.loads(done.stdout)
    return {"args": list(extra_args), "seconds": float(np.median(times)),
            "seconds_all": times, "worst_error": worst_error(out["records"]),
            "load": os.getloadavg()[0]}


#: The peer's case, run by the Python given to `peer_six_frequency_set`: a horizontal
#: circular cylinder of length L = 20 R, half immersed, its axis along Capytaine's x and
#: the waves along its y, so that the section's sway is Capytaine's "Sway"; its forces
#: over L are taken as the 2D section's per metre (their error is the body's ends).
_PEER_SCRIPT = r"""
import json, sys, time
import numpy as np
t0 = time.perf_counter()
import capytaine as cpt
rho, g, R, L = 1025.0, 9.81, 1.0, 20.0
mesh = cpt.mesh_horizontal_cylinder(length=L, radius=R, center=(0, 0, 0),
                                    resolution=tuple(int(v) for v in sys.argv[1:4]))
body = cpt.FloatingBody(mesh=mesh.immersed_part(), dofs=cpt.rigid_body_dofs())
body = body.with_only_dofs(["Sway", "Heave"])
solver = cpt.BEMSolver()
out = []
for nu in json.loads(sys.argv[4]):
    w = np.sqrt(nu * g / R)
    problems = [cpt.RadiationProblem(body=body, radiating_dof=d, omega=w, rho=rho, g=g)
                for d in ("Sway", "Heave")]
    problems.append(cpt.DiffractionProblem(body=body, wave_direction=np.pi / 2, omega=w, rho=rho,
                                             g=g))
    res = solver.solve_all(problems, progress_bar=False)
    ds = cpt.assemble_dataset(res)
    A = ds.added_mass.sel(omega=w).values / L
    B = ds.radiation_damping.sel(omega=w).values / L
    F = (ds.diffraction_force + ds.Froude_Krylov_force).sel(omega=w).values[0] / L
    out.append({"omega0": float(w * np.sqrt(R / g)),
                "A": [[A[0, 0], 0.0], [0.0, A[1, 1]]], "B": [[B[0, 0], 0.0], [0.0, B[1, 1]]],
                "exciting_force": {"sway": [F[0].real, F[0].imag],
                                   "heave": [F[1].real, F[1].imag]},
                "panels": int(body.mesh.nb_faces)})
print(json.dumps({"records": out, "seconds": time.perf_counter() - t0}))
"""


def peer_six_frequency_set(python: str, resolution: tuple[int, int, int] = (5, 56, 64)) -> dict:
    """Time the peer (Capytaine under ``python``) on the six-frequency set, whole process.

    ``resolution`` is Capytaine's (radial, around, along) panel counts of the whole
    cylinder; the default gives 2,072 panels below the waterline.
    """
    argv = [python, "-c", _PEER_SCRIPT, *map(str, resolution), json.dumps(list(SIX_NU))]
    t0 = time.perf_counter()
    done = subprocess.run(argv, capture_output=True, text=True, check=True)
    seconds = time.perf_counter() - t0
    out = json.loads(done.stdout.strip().splitlines()[-1])
    records = out["records"]
    return {"seconds": seconds, "panels": records[0]["panels"],
            "worst_error": worst_error(records), "load": os.getloadavg()[0]}


def sweep_cases(n: int) -> list[Case]:
    """Return n distinct cases over the paper's Fn, w0 sqrt(R/g) in 0.4-1.5 and D/R in 0.8-1.2.

    On the panels of `coefficients` (OFFLINE_GRID).
    """
    from .geometry import Hull

    fns = (-0.035, 0.0, 0.035, 0.07)
    drafts = (0.8, 1.0, 1.2)
    per = int(np.ceil(n / (len(fns) * len(drafts))))
    cases = [Case.nondimensional(w, fn, hull=Hull(1.0, d), grid=OFFLINE_GRID)
             for d in drafts for fn in fns for w in np.linspace(0.4, 1.5, per)]
    return cases[:n]


def _half_sweep(cases: list[Case]) -> list:
    """Return the serial sweep of ``cases`` (a plain worker process of `sweep_throughput`)."""
    return run_all(solve_frequency_domain, cases, progress=False)


def sweep_throughput(n: int, workers: int) -> dict:
    """Cases per second of an n-case sweep serially and on ``workers``; bytes per case.

    On the frequency-domain path, the one ``coefficients`` takes by default: serially;
    on ``workers`` plain processes, one share of the cases each (what the machine gives
    that many processes, without dask; their start included); and on a local dask
    cluster with the default batches and with one case per task (the difference is
    dask's cost per task).  The cluster's figures include its start and stop, which a
    sweep pays once.
    """
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    cases = sweep_cases(n)
    out = {"cases": n, "workers": workers, "batch": batch_size(n, workers)}
    t0 = time.perf_counter()
    results = run_all(solve_frequency_domain, cases, progress=False)
    out["serial_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        list(pool.map(_half_sweep, [cases[k::workers] for k in range(workers)]))
    out["processes_s"] = time.perf_counter() - t0
    for key, batch in (("cluster", None), ("cluster_unbatched", 1)):
        t0 = time.perf_counter()
        run_all(solve_frequency_domain, cases, workers=workers, progress=False, batch=batch)
        out[f"{key}_s"] = time.perf_counter() - t0
    for key in ("serial", "processes", "cluster", "cluster_unbatched"):
        out[f"{key}_cases_per_s"] = n / out[f"{key}_s"]
    # The cluster's start and stop, paid once per sweep: what a short sweep cannot hide.
    t0 = time.perf_counter()
    run_all(abs, [0, 1], workers=workers, progress=False)
    out["cluster_start_s"] = time.perf_counter() - t0
    # dask's own cost per task: what one case per task adds over the batches, per worker.
    tasks = n - -(-n // out["batch"])
    out["task_overhead_s"] = (out["cluster_unbatched_s"] - out["cluster_s"]) * workers / tasks
    out["send_bytes"] = len(pickle.dumps(cases[0]))
    out["return_bytes"] = len(pickle.dumps(results[0]))
    out["case_s"] = out["serial_s"] / n
    out["load"] = os.getloadavg()
    return out


def scaling_on_paper(fig: dict, machines: int, cores: int = 2,
                     link_mb_per_s: float = 100.0, scheduler_s: float = 1e-3) -> dict:
    """Return the expected wall time (s) of the sweep on ``machines`` x ``cores`` workers.

    Each case is independent (no shared state) and the cases travel in
    :func:`~cylinder_hydro.sweep.batch_size` batches, T tasks for W workers: the time is
    the cluster's start (measured here; more machines start in parallel) + n c / W for the
    per-case cost c + (T / W) times the measured cost of a task on a worker + T times the
    scheduler's own time per task (``scheduler_s``, about 1 ms, dask's figure; the
    scheduler is one process) + the transfer of every case and its result over a link
    of ``link_mb_per_s``.
    """
    n, c = fig["cases"], fig["case_s"]
    workers = machines * cores
    tasks = -(-n // batch_size(n, workers))
    transfer = n * (fig["send_bytes"] + fig["return_bytes"]) / (link_mb_per_s * 1e6)
    seconds = (fig["cluster_start_s"] + n * c / workers
               + tasks / workers * max(fig["task_overhead_s"], 0.0) + tasks * scheduler_s
               + transfer)
    return {"machines": machines, "workers": workers, "seconds": seconds,
            "speedup": n * c / seconds}


def run(n_cases: int = 0, workers: int = 2, peer_python: str | None = None) -> dict:
    """Measure the six-frequency table (and the peer, and an n-case sweep, when asked)."""
    res = {"six_frequency": [six_frequency_set(v) for v in SIX_VARIANTS]}
    print("  six-frequency tables measured", file=sys.stderr)
    if peer_python:
        res["peer"] = peer_six_frequency_set(peer_python)
        print("  peer measured", file=sys.stderr)
    if n_cases:
        fig = sweep_throughput(n_cases, workers)
        fig["on_paper"] = [scaling_on_paper(fig, m, cores=os.cpu_count() or 1)
                           for m in (1, 4, 16, 64)]
        res["sweep"] = fig
        print(f"  {n_cases}-case sweep measured", file=sys.stderr)
    return res


def report(res: dict) -> None:
    """Print the figures of `run`."""
    peer = res.get("peer")
    if peer is not None:
        print(f"six-frequency U = 0 table, peer (Capytaine, L = 20 R, {peer['panels']} panels),"
              f" whole process: {peer['seconds']:.2f} s, worst error"
              f" {100 * peer['worst_error']:.1f} % (load {peer['load']:.1f})")
    for six in res["six_frequency"]:
        err = "n/a" if six["worst_error"] is None else f"{100 * six['worst_error']:.2f} %"
        ratio = "" if peer is None else f"; peer / this {peer['seconds'] / six['seconds']:.1f}"
        print(f"six-frequency U = 0 table, coefficients {' '.join(six['args'])}, whole process:"
              f" {six['seconds']:.2f} s, worst error {err}{ratio} (load {six['load']:.1f})")
    if "sweep" in res:
        fig = res["sweep"]
        ser = fig["serial_cases_per_s"]
        print(f"{fig['cases']}-case sweep (load {fig['load'][0]:.1f}): serial {ser:.2f} cases/s;"
              f" {fig['workers']} dask workers {fig['cluster_cases_per_s']:.2f} cases/s"
              f" (x{fig['cluster_cases_per_s'] / ser:.2f}, {fig['batch']} cases per task),"
              f" {fig['cluster_unbatched_cases_per_s']:.2f} cases/s one case per task"
              f" (x{fig['cluster_unbatched_cases_per_s'] / ser:.2f}); {fig['workers']} plain"
              f" processes {fig['processes_cases_per_s']:.2f} cases/s"
              f" (x{fig['processes_cases_per_s'] / ser:.2f})")
        print(f"  per case {1e3 * fig['case_s']:.1f} ms; dask's cost per task"
              f" {1e3 * fig['task_overhead_s']:.1f} ms; {fig['send_bytes']} B sent and"
              f" {fig['return_bytes']} B returned per case; cluster start and stop"
              f" {fig['cluster_start_s']:.1f} s")
        for s in fig["on_paper"]:
            print(f"  on paper, {s['machines']} machines, {s['workers']} workers:"
                  f" {s['seconds']:.1f} s (speed-up {s['speedup']:.0f})")
