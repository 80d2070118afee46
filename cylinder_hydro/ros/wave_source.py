"""``wave_source``: publishes a test incident-wave elevation and a current schedule.

At ``rate`` Hz, sample n (time t_n = n / rate s) is published as std_msgs/Float64 on
``current_speed`` (m/s) and then on ``wave_elevation`` (m), the elevation at the body,
x = 0, of :mod:`cylinder_hydro.wave_signals`: ``regular`` (amplitude, frequency, phase),
``bichromatic`` (plus amplitude2, frequency2, phase2) or ``jonswap`` (hs, tp, gamma,
n_components, seed). Frequencies are intrinsic (rad/s, as seen moving with the current);
the body sees them at the encounter frequency of the current at that time. The current is
``current`` or, when ``current_schedule`` = [t0, U0, t1, U1, ...] is set, from it:
piecewise constant (``current_interpolation`` 'step', steps at t1, t2, ...) or linear
between the points ('linear': ramps, a time given twice is a step there), constant after
the last point. When the current changes, each wave keeps its wavenumber and the elevation
stays phase-continuous: its phase w0 t + k X(t), X the integral of the current
(:func:`cylinder_hydro.wave_signals.schedule_elevation`). Set the load node's
``time_step`` to 1 / ``rate``.
"""

from __future__ import annotations

import argparse
import sys

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Float64

from cylinder_hydro import topics, wave_signals
from cylinder_hydro.parameters import WAVE_SOURCE
from cylinder_hydro.ros import spin
from cylinder_hydro.ros.interface import (
    CURRENT_QOS,
    ELEVATION_QOS,
    declare_parameters,
    parameter_help,
)

NODE_NAME = "wave_source"
KINDS = WAVE_SOURCE["kind"].choices
INTERPOLATIONS = WAVE_SOURCE["current_interpolation"].choices
SCHEDULE = "current_schedule"


def make_signal(values: dict):
    """Return (components, schedule) for parameter ``values``, checked at t = 0 and each U.

    Raises
    ------
    ValueError
        For an unknown kind, a bad schedule, or waves outside tau < 1/4 in a current.
    """
    kind = values["kind"]
    if kind == "regular":
        comps = wave_signals.regular(values["amplitude"], values["frequency"], values["phase"])
    elif kind == "bichromatic":
        comps = wave_signals.bichromatic(
            values["amplitude"], values["frequency"], values["amplitude2"],
            values["frequency2"], values["phase"], values["phase2"],
        )
    elif kind == "jonswap":
        comps = wave_signals.jonswap(values["hs"], values["tp"], values["gamma"],
                                     values["n_components"], seed=values["seed"])
    else:
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
    flat = list(values[SCHEDULE])
    interpolation = values["current_interpolation"]
    if interpolation not in INTERPOLATIONS:
        raise ValueError(f"current_interpolation must be one of {INTERPOLATIONS}, "
                         f"got {interpolation!r}")
    if flat:
        if len(flat) % 2:
            raise ValueError(f"{SCHEDULE} must hold pairs t0, U0, t1, U1, ...")
        schedule = wave_signals.CurrentSchedule(
            tuple(zip(flat[::2], flat[1::2], strict=True)), linear=interpolation == "linear")
    else:
        schedule = wave_signals.CurrentSchedule(((0.0, values["current"]),))
    for _, u in schedule.segments:
        wave_signals.elevation(comps, 0.0, u)  # raises for tau >= 1/4 or blocking
    return comps, schedule


class WaveSource(Node):
    """Publisher of the test signals; see the module docstring.

    Parameters
    ----------
    start_timer : bool
        Publish on a wall/ROS timer at ``rate``; False to call `publish_next` yourself
        (``cylinder-hydro demo`` does, to run faster than real time).
    **kwargs
        Passed to :class:`rclpy.node.Node`.
    """

    def __init__(self, start_timer: bool = True, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        declare_parameters(self, WAVE_SOURCE)  # current_schedule unset: constant 'current'
        self.components, self.schedule = make_signal(self._values())
        self.index = 0
        self._pub_eta = self.create_publisher(Float64, topics.ELEVATION, ELEVATION_QOS)
        self._pub_current = self.create_publisher(Float64, topics.CURRENT, CURRENT_QOS)
        self.add_on_set_parameters_callback(self._check)
        self.add_post_set_parameters_callback(self._apply)
        self._timer = None
        if start_timer:
            self._timer = self.create_timer(1.0 / self.get_parameter("rate").value,
                                            self.publish_next)

    def _values(self, overrides=()) -> dict:
        values = {
            n: self.get_parameter_or(n, Parameter(n, value=None)).value for n in WAVE_SOURCE
        }
        values.update({p.name: p.value for p in overrides})
        values[SCHEDULE] = [] if values[SCHEDULE] is None else list(values[SCHEDULE])
        return values

    def _check(self, parameters) -> SetParametersResult:
        try:
            make_signal(self._values(parameters))
        except ValueError as error:
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def _apply(self, parameters) -> None:
        self.components, self.schedule = make_signal(self._values())
        if self._timer is not None and any(p.name == "rate" for p in parameters):
            self._timer.cancel()
            self.destroy_timer(self._timer)
            self._timer = self.create_timer(1.0 / self.get_parameter("rate").value,
                                            self.publish_next)

    @property
    def dt(self) -> float:
        """Time between samples (s), 1 / rate."""
        return 1.0 / self.get_parameter("rate").value

    def sample(self, n: int) -> tuple[float, float]:
        """Return (elevation m, current m/s) of sample n at t_n = n / rate."""
        t = n * self.dt
        u = self.schedule.speed(t)
        return wave_signals.schedule_elevation(self.components, t, self.schedule), u

    def publish_next(self) -> None:
        """Publish the current, then the elevation, of the next sample."""
        eta, u = self.sample(self.index)
        self._pub_current.publish(Float64(data=float(u)))
        self._pub_eta.publish(Float64(data=float(eta)))
        self.index += 1


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of the executable (ROS arguments removed first)."""
    return argparse.ArgumentParser(
        prog=NODE_NAME,
        description="Publish a regular, bichromatic or JONSWAP elevation and a current.",
        epilog=parameter_help(WAVE_SOURCE),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )


def main(argv: list[str] | None = None) -> int:
    """Run the source until shutdown; ``--help`` exits without starting ROS.

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name (``sys.argv[1:]`` by default).

    Returns
    -------
    int
        0 after a clean shutdown, 1 if the parameters are invalid.
    """
    return spin.run(NODE_NAME, WaveSource, build_parser(), argv)


if __name__ == "__main__":
    sys.exit(main())
