"""The measured current, filtered, and the current a model is wanted for, with hysteresis.

A current from a simulator or a current meter ramps, steps and is noisy. Building a model
for every value a noisy meter reports would keep the model worker busy and the output on
an old model; :class:`CurrentFilter` therefore smooths the measured current with a
first-order low-pass of time constant T (s),

    U_f(n) = U_f(n - 1) + alpha (U(n) - U_f(n - 1)),  alpha = 1 - exp(-dt / T),

(exact for a current held over each step; T = 0 takes every sample as it is), and gives
the *target* current of the models: U_f rounded to the resolution r, changed only when U_f
has moved more than h r away from it (hysteresis h in [0.5, 1): 0.5 is plain rounding).
The target is therefore never further than h r < r from the filtered current; a current
that settles on a multiple of r gets that multiple as its target (h < 1), and noise of
standard deviation s about a steady current changes the target only when the filtered
noise, of standard deviation s sqrt(alpha / (2 - alpha)), reaches (h - 1/2) r to h r.
"""

from __future__ import annotations

import math

# Rounding 0.1 / 0.01 etc. leaves ~1e-16 relative; a boundary case must not flip with it.
_EPS = 1e-9


class CurrentFilter:
    """Low-pass filter of the measured current and the models' target current with hysteresis.

    Parameters
    ----------
    dt : float
        Time between samples (s), > 0.
    time_constant : float
        Time constant T of the low-pass (s), >= 0; 0 takes each sample unfiltered.
    resolution : float
        Targets are multiples of this (m/s), > 0.
    hysteresis : float
        The target changes when the filtered current is more than ``hysteresis`` x
        ``resolution`` from it; in [0.5, 1).
    """

    def __init__(self, dt: float, time_constant: float, resolution: float, hysteresis: float):
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be finite and > 0 s, got {dt!r}")
        check_filter(time_constant, hysteresis)
        if not (math.isfinite(resolution) and resolution > 0):
            raise ValueError(f"resolution must be finite and > 0 m/s, got {resolution!r}")
        self.alpha = 1.0 if time_constant == 0 else -math.expm1(-dt / time_constant)
        self.resolution = resolution
        self.band = hysteresis * resolution * (1 + _EPS)
        self.value: float | None = None  # filtered current (m/s), None before a sample
        self.target: float | None = None  # target current (m/s), a multiple of resolution

    def rounded(self, u: float) -> float:
        """Return u (m/s) rounded to a multiple of the resolution."""
        return round(u / self.resolution) * self.resolution

    def reset(self, u: float) -> None:
        """Restart from current u (m/s): filtered value u, target u rounded."""
        self.value = float(u)
        self.target = self.rounded(u)

    def truncate(self) -> None:
        """Set the target to the filtered current rounded towards zero."""
        self.target = math.trunc(self.value / self.resolution) * self.resolution

    def update(self, u: float) -> float:
        """Take the measured current u (m/s) of the next sample; return the target (m/s).

        The first sample starts the filter at its value (no transient from zero).
        """
        if self.value is None:
            self.reset(u)
            return self.target
        self.value += self.alpha * (u - self.value)
        if abs(self.value - self.target) > self.band:
            self.target = self.rounded(self.value)
        return self.target


def check_filter(time_constant, hysteresis) -> None:
    """Raise ValueError unless time_constant >= 0 s is finite and hysteresis lies in [0.5, 1)."""
    if not (isinstance(time_constant, int | float) and math.isfinite(time_constant)
            and time_constant >= 0):
        raise ValueError(f"current_time_constant must be finite and >= 0 s, "
                         f"got {time_constant!r}")
    if not (isinstance(hysteresis, int | float) and 0.5 <= hysteresis < 1.0):
        raise ValueError(f"current_hysteresis must lie in [0.5, 1), got {hysteresis!r}")
