"""Coefficient tables as an xarray Dataset with Capytaine's names, and NetCDF files of them.

The names are those of Capytaine's results (``capytaine.io.xarray``), so that tools
written for it read these tables: ``added_mass`` and ``radiation_damping`` over
(``omega``, ``forward_speed``, ``draft``, ``radiating_dof``, ``influenced_dof``),
``excitation_force`` over (``omega``, ``forward_speed``, ``draft``, ``wave_direction``,
``influenced_dof``), with ``encounter_omega`` beside them. Conventions, as Capytaine's:

- ``omega`` is the wave frequency in the frame of the water (rad/s), the intrinsic w0;
  ``encounter_omega`` = w0 + k U is the frequency the body sees.
- ``forward_speed`` is the body's speed along +x through the water (m/s): a current U
  along the waves past a restrained body is the body moving at -U, so forward_speed = -U.
- Complex amplitudes are for exp(-i w t): the conjugates of this package's exp(+i w t)
  amplitudes. Phases are relative to the incident elevation at x = 0.
- The dofs are "Sway" (x, along the waves) and "Heave" (z, up); values are per metre
  of cylinder (the section is two-dimensional), in SI units (kg/m, kg/(m s), N/m per m
  of wave amplitude).

NetCDF has no complex type: as Capytaine's ``separate_complex_values`` does, complex
variables are stored with a ``complex`` dimension of coordinates ("re", "im") and put
together again on reading.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .coefficients import Coefficients

DOFS = ("Sway", "Heave")


def _xarray():
    try:
        import xarray
    except ImportError:
        raise ValueError("NetCDF output needs xarray: pip install xarray") from None
    return xarray


def _axis(values) -> tuple[np.ndarray, dict[float, int]]:
    """Sorted distinct values (rounded to 12 digits, so a grid's values coincide) and index."""
    axis = np.unique(np.round(np.asarray(values, float), 12))
    return axis, {float(v): i for i, v in enumerate(axis)}


def coefficients_dataset(results: Sequence[Coefficients], path: str = "time"):
    """Return the results of a sweep as one xarray Dataset on its (w0, U, draft) grid.

    Parameters
    ----------
    results : sequence of Coefficients
        The cases; they share radius, rho, g and fs_condition. Grid points no result fills
        (a failed case, or a sweep that is not a full grid) are NaN.
    path : str
        Which solution path produced the results ("time" or "frequency", as the command
        line's --path), kept as an attribute.

    Raises
    ------
    ValueError
        For no results, or results of different radius, rho, g or free-surface condition.
    """
    xr = _xarray()
    if not results:
        raise ValueError("no results to write")
    c0 = results[0].case
    shared = {(r.case.hull.radius, r.case.rho, r.case.g, r.case.fs_condition) for r in results}
    if len(shared) > 1:
        raise ValueError("results of different radius, rho, g or fs_condition in one table")
    omega, io = _axis([r.case.omega0 for r in results])
    speed, iu = _axis([-r.case.current for r in results])
    draft, id_ = _axis([r.case.hull.draft for r in results])
    grid = (len(omega), len(speed), len(draft))
    A = np.full((*grid, 2, 2), np.nan)
    B = np.full((*grid, 2, 2), np.nan)
    F = np.full((*grid, 1, 2), np.nan + 0j)
    w_e = np.full(grid, np.nan)
    for r in results:
        c = r.case
        at = (io[round(c.omega0, 12)], iu[round(-c.current, 12)], id_[round(c.hull.draft, 12)])
        # A[i, j]: force in dof i of motion in dof j; Capytaine's order is (radiating, influenced).
        A[at] = r.added_mass.T
        B[at] = r.damping.T
        F[at] = np.conj(r.exciting)
        w_e[at] = c.omega_e
    grid_dims = ("omega", "forward_speed", "draft")
    radiation = (*grid_dims, "radiating_dof", "influenced_dof")
    return xr.Dataset(
        {
            "added_mass": (radiation, A, {"units": "kg/m"}),
            "radiation_damping": (radiation, B, {"units": "kg/(m s)"}),
            "excitation_force": ((*grid_dims, "wave_direction", "influenced_dof"), F,
                                 {"units": "N/m per m of wave amplitude",
                                  "convention": "exp(-i omega t)"}),
            "encounter_omega": (grid_dims, w_e, {"units": "rad/s"}),
        },
        coords={
            "omega": ("omega", omega, {"units": "rad/s", "long_name": "intrinsic frequency"}),
            "forward_speed": ("forward_speed", speed, {"units": "m/s"}),
            "draft": ("draft", draft, {"units": "m"}),
            "radiating_dof": list(DOFS),
            "influenced_dof": list(DOFS),
            "wave_direction": ("wave_direction", [0.0], {"units": "rad"}),
        },
        attrs={
            "rho": c0.rho, "g": c0.g, "water_depth": np.inf, "radius": c0.hull.radius,
            "fs_condition": c0.fs_condition, "per_unit_length": "m of cylinder",
            "solver": "cylinder_hydro", "path": path,
        },
    )


def write_netcdf(dataset, path: str | Path) -> None:
    """Write a Dataset of `coefficients_dataset` to a NetCDF file (complex values split)."""
    xr = _xarray()
    complex_vars = [n for n, v in dataset.data_vars.items() if np.iscomplexobj(v.values)]
    split = dataset.copy()
    for name in complex_vars:
        v = dataset[name]
        split[name] = xr.concat([v.real, v.imag], dim="complex").assign_attrs(v.attrs)
    if complex_vars:
        split = split.assign_coords(complex=["re", "im"])
    split.to_netcdf(path, engine="scipy")


def read_netcdf(path: str | Path):
    """Read a file of `write_netcdf` back into a Dataset with complex values."""
    xr = _xarray()
    with xr.open_dataset(path, engine="scipy") as ds:
        ds = ds.load()
    if "complex" not in ds.dims:
        return ds
    for name, v in list(ds.data_vars.items()):
        if "complex" in v.dims:
            ds[name] = (v.sel(complex="re") + 1j * v.sel(complex="im")).assign_attrs(v.attrs)
    return ds.drop_vars("complex")
