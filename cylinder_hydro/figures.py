"""The paper's figures, recomputed: added mass and damping for six Froude numbers.

Nondimensional as usual for a half-immersed circle: A / (rho pi R^2 / 2) and
B / (rho pi R^2 / 2 w) with w the encounter frequency, against w0 sqrt(R/g).
Points where tau = U w / g reaches 1/4 lie outside the theory and are left out.
Figs. 3-10 come from the harmonic solve (`cylinder_hydro.frequency_domain`, on
`coefficients.OFFLINE_GRID`), which agrees with the time-domain runs within 1 % for every Fn of
the paper over w0 sqrt(R/g) = 0.4-1.5 and is the faster; Figs. 11-12 from the harmonic mean
drift (`cylinder_hydro.frequency_drift`, on the drift panels of `drift.drift_case`), which
agrees with the time-domain drift runs within 1 % likewise (docs/drift.md, section 5).
"""

from __future__ import annotations

import sys
from dataclasses import replace
from functools import partial
from pathlib import Path

import numpy as np

from .coefficients import OFFLINE_GRID, Case, UnsettledRunError, solve_case
from .frequency_domain import solve_frequency_domain
from .sweep import Failure, run_all
from .waves import tau

PAPER_FN = (-0.035, 0.0, 0.035, 0.07, 0.105, 0.14)

#: (figure number, file stem, title, kind, i, j): kind 'A' or 'B', ij = 0 sway, 1 heave.
COEFFICIENT_FIGURES = (
    (3, "fig03_heave_added_mass", "Added mass in heave, A33", "A", 1, 1),
    (4, "fig04_heave_damping", "Damping in heave, B33", "B", 1, 1),
    (5, "fig05_sway_added_mass", "Added mass in sway, A11", "A", 0, 0),
    (6, "fig06_sway_damping", "Damping in sway, B11", "B", 0, 0),
    (7, "fig07_coupled_added_mass_heave", "Coupled added mass, heave force by sway, A31",
     "A", 1, 0),
    (8, "fig08_coupled_damping_heave", "Coupled damping, heave force by sway, B31", "B", 1, 0),
    (9, "fig09_coupled_added_mass_sway", "Coupled added mass, sway force by heave, A13",
     "A", 0, 1),
    (10, "fig10_coupled_damping_sway", "Coupled damping, sway force by heave, B13", "B", 0, 1),
)


def paper_cases(points: int = 25, w_min: float = 0.3, w_max: float = 1.5,
                make=Case.nondimensional) -> list[Case]:
    """Cases of the paper's sweep (six Fn, ``points`` frequencies), tau < 1/4 only.

    ``make(w0 sqrt(R/g), Fn)`` builds each case (:meth:`Case.nondimensional`, or
    :func:`cylinder_hydro.drift.drift_case` for the drift figures).
    """
    cases = []
    for fn in PAPER_FN:
        for w in np.linspace(w_min, w_max, points):
            c0 = Case.nondimensional(w, fn)
            if tau(c0.omega_e, c0.current, c0.g) < 0.25:
                cases.append(make(w, fn))
    return cases


def harmonic_case(w: float, fn: float) -> Case:
    """Return the case of w0 sqrt(R/g) = ``w``, Fn = ``fn`` on the harmonic solve's grid."""
    return Case.nondimensional(w, fn, grid=OFFLINE_GRID)


def paper_sweep(points: int = 25, workers: int = 0, scheduler: str | None = None,
                progress: bool = True) -> list:
    """Coefficients of the sweep behind Figs. 3-10 (harmonic solves, `paper_cases`)."""
    return _completed(run_all(solve_frequency_domain, paper_cases(points, make=harmonic_case),
                              workers=workers, scheduler=scheduler, label=_label,
                              progress=progress))


def _label(case: Case) -> str:
    r, g = case.hull.radius, case.g
    return f"Fn={case.current / np.sqrt(g * r):+.3f} w0={case.omega0 * np.sqrt(r / g):.3f}"


def _save(fig, ax, title: str, ylabel: str, path: Path,
          xlabel: str = r"$\omega_0\sqrt{R/g}$", legend: str = "best") -> Path:
    """Label a figure (against w0 sqrt(R/g) by default), write it as PNG and close it."""
    import matplotlib.pyplot as plt

    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc=legend)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _or_skip(func, item):
    """func(item), or None (said on stderr) for a case whose run does not settle.

    ``item`` is a Case or a tuple that starts with one; with ``functools.partial`` this
    is what the sweep's pool maps.
    """
    try:
        return func(item)
    except UnsettledRunError as exc:
        case = item[0] if isinstance(item, tuple) else item
        print(f"left out {_label(case)}: {exc}", file=sys.stderr)
        return None


def _completed(results: list) -> list:
    """Return the sweep's results, or raise a RuntimeError naming every failed case.

    A run that does not settle is left out by `_or_skip`; any other failure is a fault
    that a figure must not hide.
    """
    failed = [r for r in results if isinstance(r, Failure)]
    if failed:
        raise RuntimeError("cases failed: " + "; ".join(f"{r.label}: {r.error}" for r in failed))
    return results


def coefficient_figures(out: str | Path, points: int = 25, workers: int = 0,
                        scheduler: str | None = None) -> list[Path]:
    """Compute the sweep and write Figs. 3-10 as PNG files into ``out``; return the paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    results = paper_sweep(points, workers, scheduler)
    paths = []
    for number, stem, title, kind, i, j in COEFFICIENT_FIGURES:
        fig, ax = plt.subplots(figsize=(6, 4.2))
        for fn in PAPER_FN:
            rows = [r for r in results
                    if np.isclose(r.case.current / np.sqrt(r.case.g * r.case.hull.radius), fn)]
            w = [r.case.omega0 * np.sqrt(r.case.hull.radius / r.case.g) for r in rows]
            mass = [r.case.rho * np.pi * r.case.hull.radius**2 / 2 for r in rows]
            if kind == "A":
                y = [r.added_mass[i, j] / m for r, m in zip(rows, mass, strict=True)]
            else:
                y = [r.damping[i, j] / (m * r.case.omega_e)
                     for r, m in zip(rows, mass, strict=True)]
            ax.plot(w, y, label=f"Fn = {fn:g}")
        ylabel = r"$A/(\rho\pi R^2/2)$" if kind == "A" else r"$B/(\rho\pi R^2\omega/2)$"
        paths.append(_save(fig, ax, f"Fig. {number}: {title}", ylabel, out / f"{stem}.png"))
    return paths


def drift_figures(
    out: str | Path, points: int = 25, workers: int = 0, scheduler: str | None = None,
    free: bool = True,
) -> list[Path]:
    """Compute the drift sweep and write Figs. 11 and 12 as PNG files into ``out``.

    Fig. 11 is the mean horizontal (drift) force, Fig. 12 the mean vertical force,
    both near field (eq. (13)) and plotted as F / (rho g a^2) (dimensionless) against
    w0 sqrt(R/g) for the Froude numbers of :data:`PAPER_FN`; the body floats freely in
    sway and heave by default.  The far-field (momentum-flux) drift is drawn dashed
    in Fig. 11.  Harmonic solves (:func:`~cylinder_hydro.frequency_drift.harmonic_drift`).
    Returns the paths.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .drift import drift_case
    from .frequency_drift import harmonic_drift_item

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cases = paper_cases(points, w_min=0.4, make=drift_case)
    results = _completed(run_all(harmonic_drift_item, [(c, free) for c in cases],
                                 workers=workers, scheduler=scheduler,
                                 label=lambda item: _label(item[0])))
    pairs = list(zip(cases, results, strict=True))
    body = "free" if free else "restrained"
    specs = (
        (11, "fig11_drift_force", f"Mean drift force, {body} body", 0),
        (12, "fig12_vertical_mean_force", f"Mean vertical force, {body} body", 1),
    )
    paths = []
    for number, stem, title, comp in specs:
        fig, ax = plt.subplots(figsize=(6, 4.2))
        for fn in PAPER_FN:
            sel = [(c, r) for c, r in pairs if np.isclose(r["fn"], fn)]
            w = [r["omega0"] for _, r in sel]
            y = [r["mean_force"][comp] / (c.rho * c.g) for c, r in sel]
            (line,) = ax.plot(w, y, label=f"Fn = {fn:g}")
            if comp == 0:
                ax.plot(w, [r["mean_force_far_field"] / (c.rho * c.g) for c, r in sel], "--",
                        color=line.get_color(), lw=0.8)
        ylabel = r"$\bar F_x/(\rho g a^2)$" if comp == 0 else r"$\bar F_z/(\rho g a^2)$"
        title = f"Fig. {number}: {title}" + (" (dashed: far field)" if comp == 0 else "")
        paths.append(_save(fig, ax, title, ylabel, out / f"{stem}.png"))
    return paths


#: Frequencies w0 sqrt(R/g) of the near/far figure.
NEAR_FAR_OMEGA = (0.8, 1.0, 1.2)


def _near_far_point(case: Case):
    """(Fn, w0, near, eq. (13) alone, far) over rho g a^2 of a restrained run."""
    from .drift import drift_run

    res = drift_run(case)
    r, g, scale = case.hull.radius, case.g, case.rho * case.g
    near = res.mean_force[0] / scale
    beyond = res.components["mean_potential"][0] + res.components["setup"][0]
    return (case.current / np.sqrt(g * r), case.omega0 * np.sqrt(r / g), near,
            near - beyond / scale, res.far_field / scale)


def near_far_figure(out: str | Path, workers: int = 0, scheduler: str | None = None) -> Path:
    """Write the restrained drift against Fn: near field, eq. (13) alone, momentum flux.

    For the frequencies of :data:`NEAR_FAR_OMEGA` and the Fn of :data:`PAPER_FN`
    (docs/drift.md, sections 2, 2a and 9): the gap between eq. (13) and the flux, and
    the two O(U^2) terms (mean potential, set-up strip) that close it.  Returns the path.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .drift import drift_case

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cases = [drift_case(w, fn) for w in NEAR_FAR_OMEGA for fn in PAPER_FN]
    points = [p for p in _completed(run_all(partial(_or_skip, _near_far_point), cases,
                                            workers=workers, scheduler=scheduler,
                                            label=_label))
              if p is not None]
    fig, ax = plt.subplots(figsize=(6, 4.2))
    for i, w in enumerate(NEAR_FAR_OMEGA):
        sel = sorted(p for p in points if np.isclose(p[1], w))
        fn = [p[0] for p in sel]
        (line,) = ax.plot(fn, [p[2] for p in sel], "o-",
                          label=rf"$\omega_0\sqrt{{R/g}}$ = {w:g}: near field")
        ax.plot(fn, [p[3] for p in sel], ":", color=line.get_color(),
                label="eq. (13) alone" if i == 0 else None)
        ax.plot(fn, [p[4] for p in sel], "--", color=line.get_color(), lw=0.9,
                label="momentum flux" if i == 0 else None)
    return _save(fig, ax, "Drift force, restrained body: near and far field",
                 r"$\bar F_x/(\rho g a^2)$", out / "drift_near_far_current.png", xlabel="Fn")


#: (w0 sqrt(R/g), free) of the run-length figure, at Fn = 0.14.
RUN_LENGTH_CASES = ((1.2, False), (1.0, False), (1.0, True), (0.8, True))
#: Lengths (periods) of its runs without and with the damping zones.
RUN_LENGTH_PERIODS = (26, 30)


def _history(item: tuple[Case, bool]) -> list[tuple[int, float]]:
    """(period, near / momentum flux) of every fit window of one run, nan where unsettled."""
    from .drift import DRIFT_ZONE, drift_history

    case, free = item
    # The free body's A, B and F_exc from a settled run: a run this long without zones
    # is refused, and the figure shows what the zones change in the drift run alone.
    coefficients = solve_case(replace(case, damping_zone=DRIFT_ZONE)) if free else None
    return [(p, np.nan if r is None else r.mean_force[0] / r.far_field)
            for p, r in drift_history(case, free=free, coefficients=coefficients)]


def run_length_figure(out: str | Path, workers: int = 0, scheduler: str | None = None) -> Path:
    """Write near field over momentum flux against the window's last period, Fn = 0.14.

    For the cases of :data:`RUN_LENGTH_CASES`, without damping zones and with
    :data:`cylinder_hydro.drift.DRIFT_ZONE` (docs/drift.md, sections 4 and 9): without
    them the comparison moves with the run length and tau = 0.196 diverges; the
    markers are the length :func:`cylinder_hydro.drift.drift_periods` sets.  Returns
    the path.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .drift import DRIFT_ZONE, drift_case

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    items = [(drift_case(w, 0.14, periods, damping_zone=zone), free)
             for w, free in RUN_LENGTH_CASES
             for zone, periods in zip((0.0, DRIFT_ZONE), RUN_LENGTH_PERIODS, strict=True)]
    histories = _completed(run_all(
        _history, items, workers=workers, scheduler=scheduler,
        label=lambda item: f"{_label(item[0])} zone={item[0].damping_zone}"))
    fig, ax = plt.subplots(figsize=(7, 4.4))
    for i, (w, free) in enumerate(RUN_LENGTH_CASES):
        color = f"C{i}"
        name = rf"$\omega_0\sqrt{{R/g}}$ = {w:g}, {'free' if free else 'restrained'}"
        for (case, _), history, style in zip(items[2 * i: 2 * i + 2], histories[2 * i: 2 * i + 2],
                                             ("--", "-"), strict=True):
            p, ratio = np.array(history).T
            zoned = case.damping_zone > 0
            ax.plot(p, ratio, style, color=color, lw=1.6 if zoned else 1.0,
                    label=name if zoned else None)
            if zoned:
                default = drift_case(w, 0.14).run.periods
                ax.plot(default, ratio[p == default], "o", color=color)
    ax.axhspan(0.95, 1.05, color="0.9", zorder=0)
    ax.set_ylim(0.75, 1.15)
    ax.plot([], [], "k--", lw=1.0, label="without damping zones")
    ax.plot([], [], "ko", label="run length of drift_periods")
    return _save(fig, ax, "Near field / momentum flux at Fn = 0.14, by fit window",
                 "near / far", out / "drift_run_length.png",
                 xlabel="last period of the 3-period fit window", legend="lower left")


def offline_exciting_forces(omegas, current: float = 0.0) -> np.ndarray:
    """Exciting forces [F1, F3] / a (N/m per m) by offline diffraction runs, shape (2, n).

    One :func:`~cylinder_hydro.coefficients.diffraction_run` per encounter frequency
    (rad/s) in ``omegas``, its own model and step (1/50 of the period), fitted as
    :func:`~cylinder_hydro.coefficients.solve_case` fits it.
    """
    from .coefficients import _fit_window, diffraction_run, settled_fit
    from .model import TimeDomainModel
    from .waves import intrinsic_frequency

    out = []
    for w in omegas:
        w0 = float(intrinsic_frequency(np.array([w]), current, 9.81)[0])
        case = Case(omega0=w0, current=current)
        t, F = diffraction_run(TimeDomainModel(case.model_spec()), case, case.incident_wave(1.0))
        win = _fit_window(case, len(t))
        out.append(settled_fit(t[win], F[win], case.omega_e, "diffraction")[1])
    return np.array(out).T


def irregular_figure(out: str | Path, tp: float = 2.24, seed: int = 1) -> Path:
    """Write an irregular-sea run of the node's estimator: elevation, force, superposition.

    A JONSWAP sea (Hs 0.1 m, gamma 3.3, 200 random-phase tones in 0.45-1.75 of the
    peak frequency) at U = 0 on the fixed body, the estimator at latency 0 and at one
    peak period, against the superposition of offline exciting forces at the tones'
    frequencies (diffraction runs on 16 frequencies, interpolated).  Returns the path.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .loads import EstimatorConfig, WaveLoadEstimator
    from .wave_signals import elevation, jonswap

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    dt, duration, wp = 0.05, 90.0, 2 * np.pi / tp
    comps = jonswap(0.1, tp, 3.3, 200, 0.45 * wp, 1.75 * wp, seed=seed)
    t = dt * np.arange(round(duration / dt))
    eta = elevation(comps, t)
    w = np.array([c.w0 for c in comps])
    grid = np.linspace(w.min(), w.max(), 16)
    F = offline_exciting_forces(grid)
    H = np.array([np.interp(w, grid, f.real) + 1j * np.interp(w, grid, f.imag) for f in F])
    a = np.array([c.amplitude * np.exp(1j * c.phase) for c in comps])
    reference = np.einsum("jk,k,tk->tj", H, a, np.exp(1j * np.outer(t, w))).real
    runs = {}
    for latency in (0.0, tp):
        config = EstimatorConfig(time_step=dt, max_components=4, latency=latency)
        with WaveLoadEstimator(config) as est:
            outs = []
            for value in eta:
                est.wait_for_workers()
                outs.append(est.step(float(value), 0.0))
        runs[latency] = outs
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    shown = t >= duration - 30.0
    axes[0].plot(t[shown], eta[shown], "k", lw=0.8)
    axes[0].set_ylabel(r"$\eta(0, t)$ (m)")
    for j, (ax, name) in enumerate(zip(axes[1:], ("$F_x$ (N/m)", "$F_z$ (N/m)"), strict=True)):
        ax.plot(t[shown], reference[shown, j], "k", lw=2.0, alpha=0.35,
                label="superposition of offline exciting forces")
        for latency, style in zip(runs, ("-", "--"), strict=True):
            tt = np.array([o.time for o in runs[latency]])
            f = np.array([o.first_order[j] for o in runs[latency]])
            sel = tt >= duration - 30.0
            ax.plot(tt[sel], f[sel], style, lw=0.9,
                    label=f"node, latency {latency:.2f} s")
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    axes[1].legend(fontsize=8, loc="upper right")
    axes[-1].set_xlabel("t (s)")
    axes[0].set_title(f"Irregular sea at the fixed body: JONSWAP Tp = {tp} s, 200 tones, U = 0")
    fig.tight_layout()
    path = out / "irregular_run.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
