"""The input gate of the per-sample path: stream and value checks (docs/robustness.md).

Bad input never reaches the models. :class:`InputGate` takes each sample's elevation,
arrival time and current and the identified tones, and returns what the models may use,
with a message for each case it handles in the step's errors or warnings:

- an elevation that is not finite, or beyond the breaking limit lambda / 14 of the
  identified wave (:meth:`InputGate.breaking_amplitude`), is replaced by the last valid one;
- gaps, bursts and a clock going back in the arrival times are diagnosed;
- tones no model resolves (less than one period in the identification window, fewer than
  8 steps per period) are left out, and amplitudes beyond breaking are clamped to it;
- a current that is not finite, or gives tau = U w / g >= 1/4 (or a wave that cannot reach
  the body against it), is replaced by the last valid one, and a jump beyond
  ``max_current_jump`` is held off until it persists 1 s; the valid current is filtered and
  rounded to the models' target (:class:`~cylinder_hydro.current_filter.CurrentFilter`).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import replace

import numpy as np

from .current_filter import CurrentFilter
from .wave_analysis import SpectralComponent
from .waves import intrinsic_frequency

MIN_STEPS_PER_PERIOD = 8  # as RunSettings: coarser steps do not resolve a period
_BREAKING_STEEPNESS = 1.0 / 7.0  # H / lambda at which a wave breaks: a <= lambda / 14
_JUMP_CONFIRM_S = 1.0  # s of samples a current jump must persist before it is taken
_GAP_STEPS = 20  # time steps between two arrivals beyond which a sample follows a gap
_BURST_SPEEDUP = 4.0  # arrivals this many times faster than 1 / time_step are a burst
_BURST_SPAN_S = 1.0  # s of nominal sample time (and >= 10 samples) a burst is judged on


class InputGate:
    """Checks of one estimator's input stream, with the state they hold between samples.

    Parameters
    ----------
    config : EstimatorConfig
        The estimator's settings (time step, gravity, free-surface condition, wave
        frequency, identification window, current filter and jump settings).

    Attributes
    ----------
    w_longest : float
        Encounter frequency (rad/s) of the longest wave any fit can report: one period in
        the identification window. Before a wave is known (none given), a sample is
        checked against its breaking limit, afterwards against the peak's.
    eta : float
        The last valid elevation (m).
    current : float or None
        The last valid measured current (m/s), None before one.
    filter : CurrentFilter
        The low-pass filter of the valid current and the models' target current.
    """

    def __init__(self, config):
        self.config = config
        dt = config.time_step
        self.w_longest = 2 * math.pi / config.identification_window
        self.eta = 0.0
        self.current: float | None = None
        self.filter = CurrentFilter(dt, config.current_time_constant,
                                    config.current_resolution, config.current_hysteresis)
        # Samples in a row with the filtered current close to the measured one, and how
        # many make it settled (current_settled).
        self._settled_steps = 0
        self._settle_steps = max(1, round(config.current_time_constant / dt))
        # Memos of pure functions of (frequency, current), evaluated at every step.
        self._breaking_memo: dict[tuple[float, float], float] = {}
        self._problem_memo: dict[float, str | None] = {}  # by current, for the frequencies
        self._problem_frequencies: list[float] | None = None
        w = config.wave_frequency
        self._eta_limit = self.breaking_amplitude(w if w > 0 else self.w_longest, 0.0)
        self._jump: float | None = None  # current jump waiting to be confirmed (m/s)
        self._jump_steps = 0
        self._confirm_steps = max(2, round(_JUMP_CONFIRM_S / dt))
        self._clamp_key: tuple | None = None
        self._band_source: tuple[SpectralComponent, ...] | None = None
        self._band: tuple[tuple[SpectralComponent, ...], tuple[str, ...]] = ((), ())
        self._clamped: tuple[tuple[SpectralComponent, ...], tuple[str, ...]] = ((), ())
        self._received: float | None = None  # arrival time of the last sample (s)
        self._arrivals: deque[float] = deque(maxlen=max(10, round(_BURST_SPAN_S / dt)))
        self._burst_steps = 0
        self._above_key: tuple | None = None
        self._above: tuple[str, ...] = ()
        self._frequencies_of: tuple = (None, None, [])  # (tones, w_tune, their frequencies)

    def breaking_amplitude(self, w_e: float, U: float) -> float:
        """Largest amplitude (m) of a wave of encounter frequency w_e (rad/s) in current U (m/s).

        A wave breaks at steepness H / lambda = 1/7, so a <= lambda / 14 with the wave
        length lambda = 2 pi g / w0^2 of its intrinsic frequency w0 (rad/s); w0 = w_e when
        no wave of that encounter frequency exists in U.
        """
        key = (w_e, U)
        memo = self._breaking_memo
        limit = memo.get(key)
        if limit is None:
            g = self.config.gravity
            try:
                w0 = float(intrinsic_frequency(np.array([w_e]), U, g,
                                                 self.config.fs_condition)[0])
            except ValueError:
                w0 = float(w_e)
            limit = 0.5 * _BREAKING_STEEPNESS * 2 * math.pi * g / w0**2
            if len(memo) > 256:
                memo.clear()
            memo[key] = limit
        return limit

    def limit_elevation(self, w_peak: float | None, U: float) -> None:
        """Check the next samples against breaking at the peak w_peak (rad/s) in U (m/s)."""
        self._eta_limit = self.breaking_amplitude(
            w_peak if w_peak is not None else self.w_longest, U)

    def elevation(self, elevation: float, errors: list[str]) -> float:
        """Return the elevation (m) to use: the sample if finite and unbroken, else the last."""
        if not math.isfinite(elevation):
            errors.append(f"elevation not finite ({elevation}): holding {self.eta:.6g} m")
        elif abs(elevation) > self._eta_limit:
            errors.append(
                f"elevation beyond breaking: |{elevation:.4g}| m > lambda/14 = "
                f"{self._eta_limit:.4g} m (H/lambda > 1/7): holding {self.eta:.6g} m"
            )
        else:
            self.eta = elevation
        return self.eta

    def arrival(self, received: float | None, warnings: list[str]) -> None:
        """Diagnose gaps, bursts and a clock going back from the arrival time (s)."""
        if received is None or not math.isfinite(received):
            return
        dt, last, arrivals = self.config.time_step, self._received, self._arrivals
        self._received = received
        if last is not None and received < last:
            warnings.append(
                f"elevation clock went back {last - received:.3g} s: arrival checks restarted"
            )
            arrivals.clear()
            self._burst_steps = 0
        elif last is not None and received - last > _GAP_STEPS * dt:
            warnings.append(
                f"elevation gap: {received - last:.3g} s since the previous sample "
                f"({(received - last) / dt:.0f} time steps): model time paused, "
                f"sample taken as the next"
            )
        arrivals.append(received)
        if len(arrivals) < arrivals.maxlen:
            return
        span, nominal = arrivals[-1] - arrivals[0], (len(arrivals) - 1) * dt
        if span >= nominal / _BURST_SPEEDUP:
            self._burst_steps = 0
            return
        if self._burst_steps % arrivals.maxlen == 0:  # at its start, then once a window
            warnings.append(
                f"elevation burst: {len(arrivals)} samples in {span:.3g} s "
                f"(nominal {nominal:.3g} s): each stepped in order"
            )
        self._burst_steps += 1

    def within_band(self, tones: tuple[SpectralComponent, ...],
                    errors: list[str]) -> tuple[SpectralComponent, ...]:
        """Leave out tones no model resolves: < 1 period per window or < 8 steps per period."""
        if tones is not self._band_source:
            w_low = self.w_longest
            w_high = 2 * math.pi / (MIN_STEPS_PER_PERIOD * self.config.time_step)
            out = [c.frequency for c in tones if not w_low <= c.frequency <= w_high]
            self._band_source = tones
            self._band = (tuple(c for c in tones if w_low <= c.frequency <= w_high),
                          () if not out else (
                              f"wave tones at w_e = {', '.join(f'{w:.4g}' for w in out)} rad/s "
                              f"outside the resolvable band [{w_low:.4g}, "
                              f"{w_high:.4g}] rad/s: left out",))
        errors.extend(self._band[1])
        return self._band[0]

    def within_breaking(self, tones: tuple[SpectralComponent, ...], U: float,
                        errors: list[str]) -> tuple[SpectralComponent, ...]:
        """Return the tones with amplitudes clamped to their breaking limit in current U."""
        key = (tones, U)
        if self._clamp_key is None or self._clamp_key[0] is not tones or self._clamp_key[1] != U:
            limited, notes = [], []
            for c in tones:
                limit = self.breaking_amplitude(c.frequency, U)
                if c.amplitude > limit:
                    notes.append(
                        f"wave beyond breaking: amplitude {c.amplitude:.4g} m > lambda/14 = "
                        f"{limit:.4g} m (H/lambda > 1/7) at w_e = {c.frequency:.4g} rad/s: "
                        f"clamped to {limit:.4g} m"
                    )
                    c = replace(c, amplitude=limit)
                limited.append(c)
            self._clamp_key = key
            self._clamped = (tuple(limited) if notes else tones, tuple(notes))
        errors.extend(self._clamped[1])
        return self._clamped[0]

    def above_band(self, tones: tuple[SpectralComponent, ...], top: float,
                   warnings: list[str]) -> None:
        """Report the tones above the model's pass band (top, rad/s), which the kernels cut."""
        key = (tones, top)
        if self._above_key is None or self._above_key[0] is not tones \
                or self._above_key[1] != top:
            out = [c.frequency for c in tones if c.frequency > top]
            self._above_key = key
            self._above = () if not out else (
                f"wave tones at w_e = {', '.join(f'{w:.4g}' for w in out)} rad/s above the "
                f"model's pass band (w_e <= {top:.4g} rad/s): filtered out",)
        warnings.extend(self._above)

    def _current_problem(self, U: float, frequencies: list[float]) -> str | None:
        """Why current U (m/s) cannot carry waves of these encounter frequencies, or None."""
        if frequencies is not self._problem_frequencies:  # a memo per list of frequencies
            self._problem_frequencies, self._problem_memo = frequencies, {}
        memo = self._problem_memo
        if U in memo:
            return memo[U]
        problem = None
        try:
            for w in frequencies:
                intrinsic_frequency(np.array([w]), U, self.config.gravity,
                                      self.config.fs_condition)
        except ValueError as error:
            problem = str(error)
        if len(memo) > 256:
            memo.clear()
        memo[U] = problem
        return problem

    def current_settled(self) -> bool:
        """Whether the filtered current has caught up with the measured one, and stays.

        Within (1 - ``current_hysteresis``) ``current_resolution`` of it, where the
        target is the measured current's multiple of the resolution, at every sample of
        the last ``current_time_constant``: after a step of the current, once the filter
        has caught up; never during a ramp or in a measurement noisier than that, which
        a single sample close by chance would not tell apart.
        """
        return self._settled_steps >= self._settle_steps

    def target_current(self, U: float, tones, w_tune, errors: list[str],
                       warnings: list[str]) -> float:
        """Return the target current of the models (m/s) for the measured current U (m/s).

        The measured current is validated (held when refused, :attr:`current`), filtered
        and rounded with hysteresis (:attr:`filter`). Checked against the identified or
        given frequencies (rad/s), or, before any, against the longest wave the
        identification can report; the target, too (rounding can carry it past
        tau = 1/4).
        """
        if tones is not self._frequencies_of[0] or w_tune != self._frequencies_of[1]:
            frequencies = [c.frequency for c in tones] + ([w_tune] if w_tune else [])
            self._frequencies_of = (tones, w_tune, frequencies or [self.w_longest])
        frequencies = self._frequencies_of[2]  # the same at most samples: made once
        measured = self._measured_current(U, frequencies, errors, warnings)
        filt = self.filter
        target = filt.update(measured)
        cfg = self.config
        close = abs(filt.value - measured) <= (1.0 - cfg.current_hysteresis) \
            * cfg.current_resolution
        self._settled_steps = self._settled_steps + 1 if close else 0
        if self._current_problem(target, frequencies) is not None:
            # Filtered over currents valid for other waves: restart at the valid measured
            # one, rounded towards zero if rounding carried it past the limit.
            filt.reset(measured)
            if self._current_problem(filt.target, frequencies) is not None:
                filt.truncate()
            target = filt.target
        return target

    def _measured_current(self, U: float, frequencies: list[float], errors: list[str],
                          warnings: list[str]) -> float:
        """Return the validated measured current (m/s), held when refused."""
        held = 0.0 if self.current is None else self.current
        if held != 0.0 and self._current_problem(held, frequencies) is not None:
            errors.append(f"current held {held} m/s is invalid for the identified wave: "
                          "using still water")
            held = self.current = 0.0
        if not math.isfinite(U):
            errors.append(f"current not finite ({U}): holding {held} m/s")
            return held
        problem = self._current_problem(U, frequencies)
        if problem is not None:
            errors.append(f"current {U:.6g} m/s rejected ({problem}): holding {held} m/s")
            return held
        jump = self.config.max_current_jump
        if self.current is not None and abs(U - held) > jump:
            if self._jump is None or abs(U - self._jump) > jump:
                self._jump, self._jump_steps = U, 0  # a new jump
            self._jump_steps += 1
            if self._jump_steps < self._confirm_steps:
                warnings.append(
                    f"current jump {held:.6g} -> {U:.6g} m/s (> max_current_jump = {jump} m/s):"
                    f" holding {held:.6g} m/s until it persists {_JUMP_CONFIRM_S} s "
                    f"({self._jump_steps}/{self._confirm_steps} samples)"
                )
                return held
            warnings.append(f"current jump to {U:.6g} m/s taken: persisted {_JUMP_CONFIRM_S} s")
        self._jump = None
        self.current = U
        return U
