"""The ``cylinder-hydro`` command line.

Subcommands: ``coefficients`` (added mass, damping, exciting forces),
``figures`` (the paper's figures as PNG files), ``demo`` (wave_source and
wave_load_node in one process, recorded to MCAP), ``soak`` (a long estimator
run, RSS and step time at intervals), ``replay`` (a recording's inputs onto their
topics), ``check`` (a node recording recomputed offline) and ``recover`` (a cut
recording rewritten as a complete file).  Invalid arguments give a
one-line error and exit status 2.
"""

from __future__ import annotations

import argparse
import importlib
import json
import re
import sys
from dataclasses import replace

import numpy as np

from .coefficients import (
    DAMPING_ZONE,
    MODES,
    OFFLINE_GRID,
    OFFLINE_RUN,
    Case,
    Coefficients,
    RunSettings,
    UnsettledRunError,
    check_run_length,
    solve_case,
)
from .frequency_domain import solve_frequency_domain
from .geometry import GridSpec, Hull
from .physics import WATER
from .sweep import Failure, run_all
from .waves import FS_CONDITIONS

DEMO_KINDS = ("regular", "bichromatic", "jonswap")
DEMO_OUT = "out/demo"  # the demo's output folder without --out; git ignores out/


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line on stderr and exit status 2."""

    def error(self, message):  # noqa: D102 - argparse's hook
        self.exit(2, f"{self.prog}: error: {message}\n")


def _floats(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        msg = f"expected comma-separated numbers, got {text!r}"
        raise argparse.ArgumentTypeError(msg) from None
    if not all(np.isfinite(values)):
        raise argparse.ArgumentTypeError(f"values must be finite, got {text!r}")
    return values


_LIST_OPTIONS = ("--fn", "--omega", "--current-schedule")
_NEGATIVE_LIST = re.compile(r"-\.?\d[^,]*(,[^,]+)*")


def _join_negative_lists(argv: list[str]) -> list[str]:
    """Return argv with ``--fn -0.035,0`` as ``--fn=-0.035,0``.

    argparse takes an argument that starts with '-' for an option unless it is one
    negative number, so a list of numbers whose first is negative would be refused.
    """
    out: list[str] = []
    for arg in argv:
        if out and out[-1] in _LIST_OPTIONS and _NEGATIVE_LIST.fullmatch(arg):
            out[-1] = f"{out[-1]}={arg}"
        else:
            out.append(arg)
    return out


def _positive(kind, zero: bool = False):
    def parse(text):
        try:
            val = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not (np.isfinite(val) and (val >= 0 if zero else val > 0)):
            raise argparse.ArgumentTypeError(
                f"must be {'zero or positive' if zero else 'positive'}, got {text!r}")
        return val

    return parse


def _int_range(low: int, high: int | None = None):
    def parse(text):
        try:
            val = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if val < low or (high is not None and val > high):
            bounds = f"at least {low}" if high is None else f"in [{low}, {high}]"
            raise argparse.ArgumentTypeError(f"must be {bounds}, got {text!r}")
        return val

    return parse


def _add_physics(p: argparse.ArgumentParser) -> None:
    p.add_argument("--radius", type=_positive(float), default=WATER.hull.radius,
                   help=f"R in m ({WATER.hull.radius:g})")
    p.add_argument("--rho", type=_positive(float), default=WATER.rho,
                   help=f"kg/m^3 ({WATER.rho:g})")
    p.add_argument("--g", type=_positive(float), default=WATER.g, help=f"m/s^2 ({WATER.g:g})")
    p.add_argument("--draft-ratio", type=_floats, default=[1.0],
                   help="D/R in (0, 2), comma-separated for a sweep (1)")
    p.add_argument("--fs-condition", choices=FS_CONDITIONS, default="second-order")


def _add_resolution(p: argparse.ArgumentParser, steps: str, periods: str) -> None:
    """Add the panel and time options; ``steps`` and ``periods`` name their defaults."""
    # None when not given: a time-domain option given chooses the time-domain path.
    p.add_argument("--scheme", choices=("backward1", "backward2"), default=None,
                   help="time differences: the paper's first-order or second-order (default)")
    p.add_argument("--steps-per-period", type=_positive(int), default=None,
                   help=f"time steps per period ({steps})")
    p.add_argument("--periods", type=_positive(int), default=None,
                   help=f"run length in periods ({periods})")
    p.add_argument("--panel-scale", type=_positive(float), default=1.0,
                   help="multiply every panel count (1 = the paper's 40 hull, 60 upstream)")
    p.add_argument("--fs-refinement", type=_positive(float), default=GridSpec.fs_refinement,
                   help="far over near-hull free-surface panel size (1 = equidistant)")
    _add_cluster(p, workers=1)


def _add_cluster(p: argparse.ArgumentParser, workers: int) -> None:
    p.add_argument("--workers", type=_int_range(0), default=workers,
                   help=f"1: serial; N: a local dask cluster of N processes; 0: one per core"
                        f" ({workers})")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run the cases on the dask cluster at ADDRESS (overrides --workers)")


def _physics(args, draft_ratio: float) -> dict:
    """Return the keywords of Case.nondimensional that the physics and scheme options set."""
    return {"radius": args.radius, "g": args.g, "rho": args.rho,
            "hull": Hull(args.radius, draft_ratio * args.radius),
            "fs_condition": args.fs_condition, "scheme": args.scheme or "backward2"}


def _sweep(args, func, items, label) -> list:
    """Run the sweep; say every failed case on stderr (the rest are returned as results)."""
    return run_all(func, items, workers=args.workers, scheduler=args.scheduler, label=label)


def _failures(results: list) -> list[dict]:
    """Return the failed cases as JSON items, saying each on stderr."""
    failed = [r for r in results if isinstance(r, Failure)]
    for f in failed:
        print(f"cylinder-hydro: case failed: {f.label}: {f.error}", file=sys.stderr)
    return [{"case": f.label, "error": f.error} for f in failed]


def _case(args, fn: float, omega: float, draft_ratio: float, grid: GridSpec) -> Case:
    zone = DAMPING_ZONE if args.damping_zone is None else args.damping_zone
    return Case.nondimensional(
        omega,
        fn,
        grid=replace(grid, fs_refinement=args.fs_refinement).scaled(args.panel_scale),
        run=RunSettings(steps_per_period=args.steps_per_period or OFFLINE_RUN.steps_per_period,
                        periods=args.periods or OFFLINE_RUN.periods),
        damping_zone=zone,
        **_physics(args, draft_ratio),
    )


def _label(case: Case) -> str:
    r, g = case.hull.radius, case.g
    fn, w = case.current / np.sqrt(g * r), case.omega0 * np.sqrt(r / g)
    return f"Fn={fn:+.3f} w0*sqrt(R/g)={w:.3f} D/R={case.hull.draft / r:.3f}"


def _cases(args, path: str) -> list[Case]:
    cases = [_case(args, fn, w, d, OFFLINE_GRID) for d in args.draft_ratio for fn in args.fn
             for w in args.omega]
    for c in cases:
        c.model_spec()  # validates tau < 1/4 and the rest before any work starts
        if path == "time":
            check_run_length(c)
    return cases


def _warn(records: list[dict]) -> None:
    """Say each record's warnings (settings outside the validated range) on stderr."""
    for rec in records:
        for text in rec["warnings"]:
            print(f"cylinder-hydro: warning: Fn={rec['fn']:+.3f} "
                  f"w0*sqrt(R/g)={rec['omega0']:.3f}: {text}", file=sys.stderr)


def _print_table(results: list[Coefficients]) -> None:
    head = (f"{'Fn':>7} {'w0√(R/g)':>8} {'w_e':>7} {'A11':>9} {'A13':>9} {'A31':>9} {'A33':>9}"
            f" {'B11':>9} {'B13':>9} {'B31':>9} {'B33':>9} {'|F1|':>9} {'|F3|':>9}")
    print(head)
    for res in results:
        rec = res.record()
        A, B = np.array(rec["A"]), np.array(rec["B"])
        f = [abs(complex(*rec["exciting_force"][m])) for m in MODES]
        vals = [*A.ravel(), *B.ravel(), *f]
        print(f"{rec['fn']:7.3f} {rec['omega0']:8.3f} {rec['omega_e']:7.3f} "
              + " ".join(f"{v:9.4g}" for v in vals))
    print("A in kg/m, B in kg/(m s), |F| in N/m per m of wave amplitude")


def _solution_path(args) -> str:
    """Return "time" or "frequency": the one asked for, or for "auto" the faster one.

    The frequency-domain solve agrees with the time-domain runs within 1 % (with the
    same damping zones, the runs at 100 steps per period) for every Fn of the paper and
    w0 sqrt(R/g) = 0.4-1.5, and is the more accurate at the default resolution (it has no
    time-step error); so does the harmonic mean drift with the drift runs (docs/drift.md,
    section 5a).  "auto" takes it unless a time-domain option is given.
    """
    timed = [name for name in ("scheme", "steps_per_period", "periods", "damping_zone")
             if getattr(args, name, None) is not None]
    if args.path == "frequency" and timed:
        raise ValueError(f"--{timed[0].replace('_', '-')} applies to the time-domain path"
                         " only (--path time)")
    if args.path == "auto":
        return "time" if timed else "frequency"
    return args.path


def _coefficients(args) -> int:
    path = _solution_path(args)
    cases = _cases(args, path)
    solve = solve_frequency_domain if path == "frequency" else solve_case
    results = _sweep(args, solve, cases, _label)
    failures = _failures(results)
    done = [r for r in results if not isinstance(r, Failure)]
    _warn([r.record() for r in done])
    if args.netcdf and done:
        from .dataset import coefficients_dataset, write_netcdf

        write_netcdf(coefficients_dataset(done, path=path), args.netcdf)
    if args.json:
        c0 = cases[0]
        out = {"R": c0.hull.radius, "rho": c0.rho, "g": c0.g, "path": path,
               "records": [{**r.record(), "path": path} for r in done], "failures": failures}
        json.dump(out, sys.stdout)
        print()
    else:
        _print_table(done)
    return 1 if failures else 0


def _drift(args) -> int:
    from .drift import DRIFT_GRID, DRIFT_RUN, drift_case, drift_item
    from .frequency_drift import harmonic_drift_item

    path = _solution_path(args)
    free = args.body == "free"
    grid = replace(DRIFT_GRID, fs_refinement=args.fs_refinement).scaled(args.panel_scale)
    run = replace(DRIFT_RUN, steps_per_period=args.steps_per_period or DRIFT_RUN.steps_per_period)
    cases = [drift_case(w, fn, args.periods, free, grid=grid, run=run, **_physics(args, d))
             for d in args.draft_ratio for fn in args.fn for w in args.omega]
    for c in cases:
        c.model_spec()  # validates the rest before any work starts, as _cases
        if path == "time":
            check_run_length(c)
    item = drift_item if path == "time" else harmonic_drift_item
    results = _sweep(args, item, [(c, free) for c in cases], lambda item: _label(item[0]))
    failures = _failures(results)
    records = [{**r, "path": path} for r in results if not isinstance(r, Failure)]
    _warn(records)
    if args.json:
        c0 = cases[0]
        json.dump({"R": c0.hull.radius, "rho": c0.rho, "g": c0.g, "path": path,
                   "records": records, "failures": failures}, sys.stdout)
        print()
        return 1 if failures else 0
    print(f"{'Fn':>7} {'w0√(R/g)':>8} {'w_e':>7} {'body':>5} {'Fx':>9} {'Fz':>9} {'Fx far':>9}"
          f" {'|R|':>7} {'|T|':>7} {'|X1|/a':>7} {'|X3|/a':>7}")
    for rec in records:
        x1, x3 = (abs(complex(*rec["rao"][m])) for m in MODES)
        print(f"{rec['fn']:7.3f} {rec['omega0']:8.3f} {rec['omega_e']:7.3f} {rec['body']:>5} "
              f"{rec['mean_force'][0]:9.4g} {rec['mean_force'][1]:9.4g} "
              f"{rec['mean_force_far_field']:9.4g} {rec['reflection']:7.4f} "
              f"{rec['transmission']:7.4f} {x1:7.4f} {x3:7.4f}")
    print("forces in N/m per m^2 of wave amplitude, RAOs in m/m")
    return 1 if failures else 0


def _figures(args) -> int:
    from .figures import (
        coefficient_figures,
        drift_figures,
        irregular_figure,
        near_far_figure,
        run_length_figure,
    )

    cluster = {"workers": args.workers, "scheduler": args.scheduler}
    for path in coefficient_figures(args.out, points=args.points, **cluster):
        print(path)
    for path in drift_figures(args.out, points=args.points, **cluster):
        print(path)
    print(near_far_figure(args.out, **cluster))
    print(run_length_figure(args.out, **cluster))
    print(irregular_figure(args.out))
    return 0


def _entry(module: str):
    """Return a subcommand that imports ``cylinder_hydro.<module>`` only when it runs.

    The heavy subcommands (ROS, MCAP, the benchmark) keep their imports out of the
    others' start-up.
    """
    def run(args) -> int:
        return importlib.import_module(f"{__package__}.{module}").main(args)

    return run


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser of ``cylinder-hydro``."""
    parser = _Parser(prog="cylinder-hydro", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("coefficients", help="added mass, damping and exciting forces")
    p.add_argument("--fn", type=_floats, required=True, help="Froude numbers U/sqrt(gR)")
    p.add_argument("--omega", type=_floats, required=True, help="w0*sqrt(R/g), intrinsic")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--path", choices=("auto", "time", "frequency"), default="auto",
                   help="time-domain runs or the harmonic solve, both on the panels of"
                        " coefficients.OFFLINE_GRID (the harmonic one with damping zones of"
                        f" {DAMPING_ZONE} wavelengths, no time step, no run length); auto"
                        " (default): the harmonic solve unless --scheme, --steps-per-period,"
                        " --periods or --damping-zone is given")
    p.add_argument("--netcdf", default=None, metavar="FILE",
                   help="also write the table as NetCDF, in Capytaine's names (xarray)")
    p.add_argument("--damping-zone", type=float, default=None, metavar="WAVELENGTHS",
                   help=f"time-domain path: damping zones a side ({DAMPING_ZONE}; 0 = none,"
                        " the paper's method, then --periods must end before the reflected"
                        " waves return)")
    _add_physics(p)
    _add_resolution(p, str(OFFLINE_RUN.steps_per_period), str(OFFLINE_RUN.periods))
    p.set_defaults(run=_coefficients)

    p = sub.add_parser("drift", help="mean second-order forces, reflection, transmission")
    p.add_argument("--fn", type=_floats, required=True, help="Froude numbers U/sqrt(gR)")
    p.add_argument("--omega", type=_floats, required=True, help="w0*sqrt(R/g), intrinsic")
    p.add_argument("--body", choices=("fixed", "free"), required=True,
                   help="restrained, or free in sway and heave")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--path", choices=("auto", "time", "frequency"), default="auto",
                   help="time-domain runs or the harmonic solve, both on the panels and"
                        " damping zones of drift.drift_case (the harmonic one: no time step,"
                        " no run length, the motion from its own A, B, F); auto (default):"
                        " the harmonic solve unless --scheme, --steps-per-period or --periods"
                        " is given")
    _add_physics(p)
    _add_resolution(p, "those of drift.DRIFT_RUN", "per case, drift.drift_periods")
    # Drift needs the far field clean of the start-up transient and undamped by the step:
    # drift.DRIFT_RUN, as long as drift.drift_periods of each case unless --periods is
    # given; the panels are those of drift.DRIFT_GRID times --panel-scale.
    p.set_defaults(run=_drift, periods=None, steps_per_period=None)

    p = sub.add_parser("figures", help="the paper's figures as PNG files")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--points", type=_positive(int), default=25, help="frequencies per curve")
    _add_cluster(p, workers=0)
    p.set_defaults(run=_figures)

    p = sub.add_parser("demo", help="wave_source and wave_load_node in one process, to MCAP")
    p.add_argument("--out", default=DEMO_OUT,
                   help=f"output directory (MCAP and PNG) ({DEMO_OUT})")
    p.add_argument("--duration", type=_positive(float), default=60.0,
                   help="simulated time in s (60), run as fast as possible")
    p.add_argument("--rate", type=_positive(float), default=20.0,
                   help="samples per second = 1 / time step (20)")
    p.add_argument("--kind", choices=DEMO_KINDS, default="jonswap", help="wave signal (jonswap)")
    p.add_argument("--hs", type=_positive(float), default=0.2,
                   help="jonswap: significant wave height in m (0.2)")
    p.add_argument("--tp", type=_positive(float), default=2.5,
                   help="jonswap: peak period in s (2.5)")
    p.add_argument("--components", type=_int_range(1, 50), default=8,
                   help="jonswap: wave components (8)")
    p.add_argument("--amplitude", type=_positive(float), default=0.1,
                   help="regular, bichromatic: m (0.1)")
    p.add_argument("--frequency", type=_positive(float), default=3.0,
                   help="regular, bichromatic: intrinsic wave frequency in rad/s (3)")
    p.add_argument("--current-schedule", type=_floats, default=[0.0, 0.0, 20.0, 0.25],
                   help="current t0,U0,t1,U1,... in s and m/s, piecewise constant"
                        " (0,0,20,0.25)")
    p.add_argument("--drift-window", type=_positive(float), default=5.0,
                   help="averaging window of the drift in s (5)")
    p.add_argument("--latency", type=_positive(float, zero=True), default=None,
                   help="the load node's latency in s (default: one peak period, --tp, for"
                        " jonswap; 0 otherwise); 0 forecasts the wave")
    p.add_argument("--domain-id", type=_int_range(0, 232), default=None,
                   help="ROS domain ID (default: ROS_DOMAIN_ID)")
    p.set_defaults(run=_entry("demo"))

    p = sub.add_parser("bench", help="time per step, its floor, factorisation, sweep, memory")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--sample-rate", type=_positive(float), default=20.0,
                   help="elevation samples per second for the real-time factor (20)")
    p.add_argument("--sweep-points", type=_int_range(0), default=0,
                   help="frequencies per Fn for the Figs. 3-10 sweep timing (0 = skip; paper: 25)")
    p.add_argument("--sweep-cases", type=_int_range(0), default=0,
                   help="cases of the sweep throughput figure (0 = skip; e.g. 1000)")
    p.add_argument("--sweep-workers", type=_int_range(2), default=2,
                   help="local dask workers of the sweep throughput figure (2)")
    p.add_argument("--peer-python", default=None, metavar="PYTHON",
                   help="a Python with Capytaine installed, to time it on the same table")
    p.set_defaults(run=_entry("bench"))

    p = sub.add_parser("soak", help="long estimator run: RSS and step time at intervals")
    p.add_argument("--steps", type=_int_range(1), default=100_000,
                   help="elevation samples (100000)")
    p.add_argument("--reports", type=_int_range(1), default=20,
                   help="rows printed, evenly spaced (20); at most --steps")
    p.add_argument("--record", default=None, metavar="PATH",
                   help="step a recording wave_load_node instead, to this new *.mcap file"
                        " or bag directory, and count the recording afterwards")
    p.set_defaults(run=_entry("soak"))

    p = sub.add_parser("replay", help="publish a recording's inputs (or a bag's topics)")
    p.add_argument("file", help="MCAP file or rosbag2 bag directory")
    speed = p.add_mutually_exclusive_group()
    speed.add_argument("--rate", type=_positive(float), default=1.0,
                       help="speed-up of the recorded timing (1)")
    speed.add_argument("--as-fast-as-consumed", action="store_true",
                       help="send each elevation sample once the node's answer to the last"
                            " is heard")
    p.add_argument("--clock", action="store_true",
                   help="publish the log times on /clock before each message, for nodes"
                        " with use_sim_time")
    p.add_argument("--topic", action="append", default=None,
                   help="replay this topic (repeatable; default: a node recording's inputs,"
                        " or every replayable topic)")
    p.add_argument("--allow-truncated", action="store_true",
                   help="replay a cut recording as far as it is whole")
    p.add_argument("--wait", type=_positive(float), default=10.0,
                   help="s to wait for subscribers (10)")
    p.add_argument("--timeout", type=_positive(float), default=30.0,
                   help="s to wait for each wrench with --as-fast-as-consumed (30)")
    p.add_argument("--domain-id", type=_int_range(0, 232), default=None,
                   help="ROS domain ID (default: ROS_DOMAIN_ID)")
    p.set_defaults(run=_entry("recording.replay"))

    p = sub.add_parser("check", help="recompute a node recording offline and compare")
    p.add_argument("file", help="MCAP file or rosbag2 bag directory")
    p.add_argument("--tolerance", type=_positive(float), default=1e-9,
                   help="largest deviation accepted, relative to each output's largest"
                        " recorded value (1e-9)")
    p.add_argument("--plot", default=None, help="PNG of recorded vs recomputed forces")
    p.set_defaults(run=_entry("recording.check"))

    p = sub.add_parser("recover", help="rewrite a cut recording as a complete MCAP file")
    p.add_argument("source", help="the cut MCAP file or rosbag2 bag directory")
    p.add_argument("target", help="new *.mcap file, or bag directory (must not exist)")
    p.set_defaults(run=_entry("recording.recover"))
    return parser


def parse_args(argv: list[str]) -> argparse.Namespace:
    """Parse ``cylinder-hydro`` arguments (without the program name), negative lists included."""
    return build_parser().parse_args(_join_negative_lists(argv))


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        return args.run(args)
    except UnsettledRunError as exc:
        print(f"cylinder-hydro: {exc}", file=sys.stderr)
        return 1
    except (ValueError, OSError) as exc:  # e.g. an impossible case, an unwritable --out
        print(f"cylinder-hydro: error: {exc}", file=sys.stderr)
        return 2
    except Exception as exc:
        # A ROS parameter out of its declared range (demo): rclpy's ParameterException.
        if not type(exc).__module__.startswith("rclpy.exceptions"):
            raise
        print(f"cylinder-hydro: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
