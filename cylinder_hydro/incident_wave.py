"""The incident wave of the per-sample path: its identification and the forecast elevation.

Two owners, each with its worker thread (a :class:`DelayedJob`):

- :class:`WaveIdentifier` identifies the wave from the elevation stream: a regular wave
  (amplitude, encounter frequency, phase) by
  :class:`~cylinder_hydro.wave_analysis.RegularWaveEstimator` when ``max_components`` is 1,
  a sum of tones by :func:`~cylinder_hydro.wave_analysis.decompose_window` otherwise (in
  the worker); its peak frequency tunes the models.
- :class:`ElevationForecast` holds the elevation window the models' incident kernels read
  (:class:`~cylinder_hydro.incident_filter.ElevationWindow`) and refits its predictor of
  the samples not yet received in the worker, every identification interval.

A worker's result asked for at sample n is used from sample n + ``delay_steps`` on, waited
for there if it is not done (:mod:`cylinder_hydro.loads`, Reproducibility).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor

import numpy as np

from .incident_filter import (
    PREDICTOR_SPREAD,
    PREDICTOR_WINDOW,
    ROBUST_FLOOR,
    SHARP_FLOOR,
    ElevationWindow,
    band,
    fit_predictors,
    kernel_span,
    minimum_fit_samples,
    window_operator,
)
from .wave_analysis import RegularWaveEstimator, SpectralComponent, SpectralFit, decompose_window

_COMPONENT_FLOOR = 0.01  # tones below this share of the largest are fitting noise
_POOR_FIT = 0.3  # rms residual / amplitude above which the regular fit is reported poor


class DelayedJob:
    """One worker job at a time, used from a fixed number of samples after it is asked for.

    Parameters
    ----------
    name : str
        Prefix of the worker thread's name.
    delay_steps : int
        Samples a job waits before use.
    """

    def __init__(self, name: str, delay_steps: int):
        self._worker = ThreadPoolExecutor(1, thread_name_prefix=name)
        self._delay_steps = delay_steps
        self._job: Future | None = None
        self._ready_at = 0

    @property
    def running(self) -> bool:
        """Whether a job is asked for and not yet taken."""
        return self._job is not None

    def submit(self, n: int, fn, *args) -> None:
        """Ask at sample n for ``fn(*args)`` in the worker, to be taken at n + delay_steps."""
        self._job = self._worker.submit(fn, *args)
        self._ready_at = n + self._delay_steps

    def due(self, n: int) -> Future | None:
        """Return the job to be taken at sample n, if any."""
        job = self._job
        return job if job is not None and n >= self._ready_at else None

    def take(self, n: int, what: str, warnings: list[str]):
        """Return the result due at sample n (waited for if not done), else None.

        A job that fails with a ValueError gives None and the warning
        ``"<what> failed: <error>"``.
        """
        job = self.due(n)
        if job is None:
            return None
        self._job = None
        try:
            return job.result()
        except ValueError as error:
            warnings.append(f"{what} failed: {error}")
            return None

    def close(self) -> None:
        """Stop the worker thread; a pending job is dropped."""
        self._worker.shutdown(wait=False, cancel_futures=True)


class WaveIdentifier:
    """The tones of the incident wave, identified from the elevation stream.

    Parameters
    ----------
    config : EstimatorConfig
        The estimator's settings (time step, wave frequency, identification window and
        interval, ``max_components``).
    delay_steps : int
        Samples a spectral decomposition waits before use.
    """

    def __init__(self, config, delay_steps: int):
        self.config = config
        dt = config.time_step
        w = config.wave_frequency
        self._decomposition = DelayedJob("wave-load-fit", delay_steps)
        if config.max_components == 1:
            self._regular = RegularWaveEstimator(
                dt, config.identification_window, frequency=w if w > 0 else None,
                update_every=max(1, round(config.identification_interval / dt)),
            )
        else:
            self._regular = None
            self._samples: deque[float] = deque(maxlen=round(config.identification_window / dt))
            self._fit_every = max(1, self._samples.maxlen // 4)
            self._spectral: SpectralFit | None = None
        self._tones: tuple[SpectralComponent, ...] = ()
        self._tones_fit = None
        self._peak_of: tuple[SpectralComponent, ...] | None = None  # tones of _peak
        self._peak = 0.0

    def identify(self, eta: float, n: int, warnings: list[str]) -> tuple[SpectralComponent, ...]:
        """Push sample n, elevation eta (m); return the tones of the latest fit (or none)."""
        if self._regular is not None:
            self._regular.push(eta)
            fit = self._regular.fit
            if fit is None or not self._regular.ready:
                return ()
            if fit.quality > _POOR_FIT:
                warnings.append(
                    f"regular-wave fit is poor (rms residual / amplitude = {fit.quality:.2f})"
                )
            if fit is not self._tones_fit:
                self._tones_fit = fit
                self._tones = (SpectralComponent(fit.frequency, fit.amplitude, fit.phase),)
            return self._tones
        samples = self._samples
        samples.append(eta)
        received = n + 1  # samples received, this one included
        if len(samples) == samples.maxlen and (received - samples.maxlen) % self._fit_every == 0:
            if not self._decomposition.running:
                t_first = (received - samples.maxlen) * self.config.time_step
                self._decomposition.submit(
                    n, decompose_window, np.array(samples), self.config.time_step, t_first,
                    self.config.max_components,
                )
            else:
                warnings.append("spectral decomposition still running: update skipped")
        taken = self._decomposition.take(n, "spectral decomposition", warnings)
        if taken is not None:  # a failed decomposition leaves the last fit in use
            self._spectral = taken
        fit = self._spectral
        if fit is None:
            return ()
        if fit is not self._tones_fit:
            self._tones_fit = fit
            largest = max((c.amplitude for c in fit.components), default=0.0)
            self._tones = tuple(
                c
                for c in fit.components
                if c.amplitude >= _COMPONENT_FLOOR * largest and c.amplitude > 0
                and c.frequency > 0
            )
        return self._tones

    def peak_frequency(self, tones: tuple[SpectralComponent, ...]) -> float | None:
        """Return the tuning frequency (rad/s): the given one, else the largest tone's."""
        if self.config.wave_frequency > 0:
            return float(self.config.wave_frequency)
        if not tones:
            return None
        if tones is not self._peak_of:  # the same tones at most samples: found once
            self._peak_of = tones
            self._peak = max(tones, key=lambda c: c.amplitude).frequency
        return self._peak

    def due(self, n: int) -> Future | None:
        """Return the decomposition to be taken at sample n, if any."""
        return self._decomposition.due(n)

    def close(self) -> None:
        """Stop the worker thread; a pending decomposition is dropped."""
        self._decomposition.close()


class ElevationForecast:
    """The elevation window the incident kernels read and its predictor's refits.

    The predictor's horizon is the kernels' future span (of the models stepped, else of
    the peak) less the latency; none is needed when the latency covers it.

    Parameters
    ----------
    config : EstimatorConfig
        The estimator's settings (time step, radius, gravity, latency, identification
        interval).
    delay_steps : int
        Samples a predictor fit waits before use.
    w_longest : float
        Encounter frequency (rad/s) of the longest wave the identification can report.

    Attributes
    ----------
    window : ElevationWindow
        The elevation history (m), the latency's samples and the predicted ones.
    latency_steps : int
        Samples the output lags the stream, round(latency / time_step).
    """

    def __init__(self, config, delay_steps: int, w_longest: float):
        self.config = config
        dt = config.time_step
        self._w_longest = w_longest
        self.latency_steps = round(config.latency / dt)
        self._predict_every = max(1, round(config.identification_interval / dt))
        self._predict_history = round(PREDICTOR_WINDOW / dt)
        longest = kernel_span(w_longest, 0.0, config.radius, config.gravity, dt)
        self.window = ElevationWindow(
            self.latency_steps, self._predict_history + self.latency_steps + 2 * longest,
            self._predict_every)
        self._fit = DelayedJob("wave-load-predictor", delay_steps)

    def update(self, n: int, w_peak: float | None, current: float,
               kernels: Callable[[], list[tuple[int, np.ndarray]]],
               warnings: list[str]) -> None:
        """Refit the predictor every identification interval, at sample n, in the worker.

        ``kernels()`` returns the kernel span (samples) and factors' ``taps`` of each model
        stepped, whose products with the new predictor the worker forms too
        (:meth:`~cylinder_hydro.incident_filter.ElevationWindow.coefficients`); it is
        called at the samples of a refit only. ``w_peak`` is the peak frequency (rad/s) or
        None, ``current`` the valid measured current (m/s).
        """
        self._take(n, warnings)
        first = not self.window.predicting  # the first fit at once: forcing waits for it
        if first or (n + 1) % self._predict_every == 0:
            self._submit(n, w_peak, current, kernels(), first, warnings)
        self._take(n, warnings)

    def _submit(self, n: int, w_peak: float | None, current: float,
                kernels: list[tuple[int, np.ndarray]], first: bool,
                warnings: list[str]) -> None:
        """Submit the fit of sample n (:meth:`update`) once its record is long enough."""
        cfg = self.config
        spans = [span for span, _ in kernels]
        if not spans and w_peak is not None:
            spans = [kernel_span(w_peak, current, cfg.radius, cfg.gravity, cfg.time_step)]
        horizon = max(spans, default=0) - self.latency_steps
        w = w_peak or self._w_longest
        w_top = band(w, current, cfg.gravity)[1]  # the kernels' taper end
        if horizon > 0 and n + 1 >= minimum_fit_samples(horizon, cfg.time_step, w_top):
            if not self._fit.running:
                self._fit.submit(
                    n, _fit_and_fuse, self.window.history(self._predict_history), horizon,
                    cfg.time_step, PREDICTOR_SPREAD * w, w_top, self.latency_steps, kernels,
                    round(2.0 * math.pi / w / cfg.time_step))
            elif not first:
                warnings.append("elevation predictor fit still running: update skipped")

    def _take(self, n: int, warnings: list[str]) -> None:
        """Hand a predictor fit due at sample n to the elevation window."""
        fit = self._fit.take(n, "elevation predictor fit", warnings)
        if fit is not None:
            self.window.set_predictor(**fit)

    def due(self, n: int) -> Future | None:
        """Return the predictor fit to be taken at sample n, if any."""
        return self._fit.due(n)

    def close(self) -> None:
        """Stop the worker thread; a pending fit is dropped."""
        self._fit.close()


def _fit_and_fuse(samples: np.ndarray, horizon: int, dt: float, spread: float, w_top: float,
                  latency: int, kernels: list[tuple[int, np.ndarray]], period: int) -> dict:
    """Fit the robust and the sharp predictor and fuse each with each model's kernel taps.

    The two predictors (:func:`fit_predictors`, ridge floors :data:`ROBUST_FLOOR` and
    :data:`SHARP_FLOOR`) share one fit.  The fused products are those
    :meth:`ElevationWindow.coefficients` forms at a predictor's first use, for each
    (span, taps) of ``kernels`` within the window of the longest span: formed here, in the
    worker, they stay off the stepping path.  Returns the keyword arguments of
    :meth:`ElevationWindow.set_predictor` (``period``: the peak period, samples).
    """
    robust, sharp = fit_predictors(samples, horizon, dt, spread, w_top,
                                   (ROBUST_FLOOR, SHARP_FLOOR))
    longest = max((span for span, _ in kernels), default=0)

    def fuse(P):
        return [(taps, longest, longest, longest - span,
                 window_operator(taps, P, latency, longest, longest, longest - span))
                for span, taps in kernels]

    return {"P": robust, "fused": fuse(robust), "sharp": sharp,
            "sharp_fused": [] if sharp is robust else fuse(sharp), "period": period}
