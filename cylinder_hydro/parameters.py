"""The parameters of ``wave_load_node``, its estimator and ``wave_source``, ROS-free.

Each parameter is stated once, as a `ParameterSpec`: type, default, range, unit and
description. From these tables come the nodes' declarations and ``--help``
(:mod:`cylinder_hydro.ros.interface`), `cylinder_hydro.loads.EstimatorConfig`'s defaults
and range checks, the defaults ``cylinder-hydro check`` fills in for parameters a
recording lacks, and the shipped config/*.yaml files are tested against them. Ranges are
closed intervals, SI units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from .waves import FS_CONDITIONS


@dataclass(frozen=True)
class ParameterSpec:
    """One parameter.

    Attributes
    ----------
    name : str
        The parameter's name (and `EstimatorConfig`'s field name).
    kind : type
        float, int, str, or tuple for an array of floats.
    default : float, int, str or None
        The default; None only for an array, which is then unset by default.
    description : str
        One line, without the unit.
    unit : str
        SI unit, '' for a number without one or a string.
    low, high : float or int, optional
        Closed range of a float or int.
    choices : tuple of str
        The values a string may take (any when empty).
    declared : bool
        Whether the node declares it (False: a setting of the estimator only).
    read_only : bool
        Whether it cannot change after the node has started.
    """

    name: str
    kind: type
    default: Any
    description: str
    unit: str = ""
    low: float | int | None = None
    high: float | int | None = None
    choices: tuple[str, ...] = ()
    declared: bool = True
    read_only: bool = False

    def __post_init__(self):
        if self.kind not in (float, int, str, tuple):
            raise TypeError(f"{self.name}: kind must be float, int, str or tuple")
        if self.default is not None or self.kind is not tuple:
            self.check(self.default)

    @property
    def text(self) -> str:
        """The description with the unit, as the node declares it."""
        return f"{self.description} ({self.unit})" if self.unit else self.description

    def check(self, value: Any) -> Any:
        """Return ``value`` as this parameter's type.

        An int is taken for a float, a list of numbers for an array (a tuple of floats).

        Raises
        ------
        ValueError
            For a value of the wrong type, not finite, outside the range or not one of
            the choices.
        """
        if self.kind is tuple:
            if not (isinstance(value, list | tuple)
                    and all(isinstance(v, int | float) and not isinstance(v, bool)
                            and math.isfinite(v) for v in value)):
                raise ValueError(f"{self.name} must be a list of finite numbers, got {value!r}")
            return tuple(float(v) for v in value)
        if self.kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if not isinstance(value, self.kind) or isinstance(value, bool):
            raise ValueError(f"{self.name} must be a {self.kind.__name__}, got {value!r}")
        if self.kind in (float, int):
            if not math.isfinite(value) or not self.low <= value <= self.high:
                unit = f" {self.unit}" if self.unit else ""
                raise ValueError(f"{self.name} must lie in [{self.low}, {self.high}]{unit}, "
                                 f"got {value!r}")
        if self.choices and value not in self.choices:
            raise ValueError(f"{self.name} must be one of {self.choices}, got {value!r}")
        return value


def _table(*specs: ParameterSpec) -> dict[str, ParameterSpec]:
    return {s.name: s for s in specs}


def _float(name, default, low, high, unit, description, **kw) -> ParameterSpec:
    return ParameterSpec(name, float, default, description, unit, low, high, **kw)


def _int(name, default, low, high, description, **kw) -> ParameterSpec:
    return ParameterSpec(name, int, default, description, "", low, high, **kw)


def _str(name, default, description, choices=(), **kw) -> ParameterSpec:
    return ParameterSpec(name, str, default, description, choices=choices, **kw)


BODIES = ("fixed", "free")

ESTIMATOR = _table(
    _float("radius", 1.0, 1e-3, 100.0, "m", "cylinder radius R"),
    _float("draft", 1.0, 1e-3, 200.0, "m", "draft D, below 2 R"),
    _float("density", 1025.0, 1.0, 1e5, "kg/m^3", "water density"),
    _float("gravity", 9.81, 0.1, 100.0, "m/s^2", "gravitational acceleration"),
    _float("length", 1.0, 1e-3, 1e4, "m", "cylinder length: forces per metre times this"),
    _float("time_step", 0.05, 1e-4, 10.0, "s",
           "time between elevation samples: one or more BEM steps (min_steps_per_period)"),
    _float("min_steps_per_period", 40.0, 8.0, 1000.0, "",
           "BEM steps per period of a model's tuning frequency, at least: a model takes"
           " this many BEM steps per sample as are needed"),
    _float("wave_frequency", 0.0, 0.0, 100.0, "rad/s",
           "encounter wave frequency; 0 = identify from the stream"),
    _str("body", "fixed", "'fixed' (restrained) or 'free' (sway and heave, motion/* topics)",
         BODIES),
    _float("drift_window", 60.0, 0.1, 1e5, "s", "averaging window of the drift force"),
    _str("fs_condition", "second-order", "free-surface condition: nk, linear or second-order",
         FS_CONDITIONS),
    _float("current_resolution", 0.01, 1e-6, 1.0, "m/s",
           "models are built for multiples of this current; WARN while the model's current"
           " is further than this from the filtered current"),
    _float("current_time_constant", 2.0, 0.0, 600.0, "s",
           "time constant of the low-pass filter of the measured current that models"
           " follow; 0 = unfiltered"),
    _float("current_hysteresis", 0.75, 0.5, 0.99, "",
           "the model current changes when the filtered current is more than this times"
           " current_resolution from it (0.5 = plain rounding)"),
    _float("identification_window", 20.0, 0.1, 1e4, "s",
           "sliding window of the wave identification"),
    _int("max_components", 1, 1, 50, "1: regular wave; more: tones of an irregular sea"),
    _float("frequency_tolerance", 0.05, 1e-4, 0.5, "",
           "relative change of the peak frequency that retunes the model"),
    _float("ramp_periods", 2.0, 0.1, 100.0, "",
           "periods of the tuning frequency over which a model starting from rest ramps"
           " the wave in", declared=False),
    _float("max_current_jump", 0.5, 1e-3, 100.0, "m/s",
           "a current change beyond this is taken once it lasts 1 s"),
    _float("build_delay", 1.0, 0.0, 60.0, "s",
           "sample time a new model gets in the background before it is used (waited for"
           " then): outputs independent of thread timing; 0 = wait at once"),
    _float("identification_interval", 1.0, 1e-4, 1e4, "s",
           "time between two refits of the regular-wave identification, at most the window"),
    _float("damping_zone", 2.5, 0.0, 3.0, "",
           "damping zones at both ends of the free surface, in wavelengths of the wave at"
           " 0.6 of the tuning frequency, beyond 3 - damping_zone tuning wavelengths"
           " (0 = none)"),
    _float("latency", 0.0, 0.0, 30.0, "s",
           "lag of the outputs: the wrench after sample n is the estimate for sample"
           " n - round(latency / time_step), stamped with its time; 0 = forecast"),
)
"""`EstimatorConfig`'s plain parameters, in its field order."""

NODE_ONLY = _table(
    _str("frame_id", "base_link", "frame_id of the published wrenches"),
    _str("record_path", "", "MCAP file (*.mcap) or bag directory to record to; '' = none",
         read_only=True),
)
"""wave_load_node parameters that are not the estimator's (no effect on the numbers)."""

WAVE_LOAD_NODE = {**{n: s for n, s in ESTIMATOR.items() if s.declared}, **NODE_ONLY}
"""The parameters wave_load_node declares."""

WAVE_SOURCE = _table(
    _str("kind", "regular", "signal: regular, bichromatic or jonswap",
         ("regular", "bichromatic", "jonswap")),
    _float("amplitude", 0.1, 0.0, 100.0, "m", "regular/bichromatic: amplitude of wave 1"),
    _float("frequency", 2.0, 0.01, 100.0, "rad/s",
           "regular/bichromatic: intrinsic frequency 1"),
    _float("phase", 0.0, -10.0, 10.0, "rad", "phase of wave 1"),
    _float("amplitude2", 0.05, 0.0, 100.0, "m", "bichromatic: amplitude of wave 2"),
    _float("frequency2", 2.5, 0.01, 100.0, "rad/s", "bichromatic: intrinsic frequency 2"),
    _float("phase2", 0.0, -10.0, 10.0, "rad", "bichromatic: phase of wave 2"),
    _float("hs", 0.2, 1e-3, 100.0, "m", "jonswap: significant wave height"),
    _float("tp", 3.0, 0.1, 100.0, "s", "jonswap: peak period"),
    _float("gamma", 3.3, 1.0, 20.0, "", "jonswap: peak enhancement factor"),
    _int("n_components", 50, 1, 1000, "jonswap: number of components"),
    _int("seed", 0, 0, 2**31 - 1, "jonswap: seed of the random phases"),
    _float("rate", 20.0, 0.1, 1e4, "Hz", "publication rate = samples per second"),
    _float("current", 0.0, -10.0, 10.0, "m/s", "current speed along the waves"),
    _str("current_interpolation", "step",
         "current_schedule between its points: 'step' (piecewise constant) or 'linear'"
         " (ramps; a time given twice is a step)", ("step", "linear")),
    ParameterSpec("current_schedule", tuple, None,
                  "current [t0 (s), U0 (m/s), t1, U1, ...], steps or ramps by"
                  " current_interpolation, constant after the last point; unset for the"
                  " constant 'current'"),
)
"""The parameters wave_source declares."""


def defaults(table: dict[str, ParameterSpec]) -> dict[str, Any]:
    """Return name -> default of a table (arrays unset by default left out)."""
    return {n: s.default for n, s in table.items() if s.default is not None}
