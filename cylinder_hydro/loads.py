"""Wave loads from a stream of elevation and current samples, one or more BEM steps each.

`WaveLoadEstimator` is the numerical heart of the ROS node, with no ROS in it.
Each call of :meth:`WaveLoadEstimator.step` takes one elevation sample (m) at the
body, x = 0, and the latest current speed (m/s), and advances the time-domain
model by ``time_step`` seconds, in as many BEM steps (sub-steps) as give the model at
least ``min_steps_per_period`` steps per period of its tuning frequency:

1. the incident wave is identified from the elevation stream: a regular wave
   (amplitude, encounter frequency, phase) by
   :class:`~cylinder_hydro.wave_analysis.RegularWaveEstimator` when
   ``max_components`` is 1, a sum of tones by
   :func:`~cylinder_hydro.wave_analysis.decompose_window` otherwise; its peak
   frequency tunes the model (domain, absorbing conditions, damping zones)
   (:class:`~cylinder_hydro.incident_wave.WaveIdentifier`);
2. the incident field the model is forced with is a linear filter of the elevation
   history (:mod:`cylinder_hydro.incident_filter`): kernels designed once per model,
   the samples not yet received (the kernels are not causal) filled in by a linear
   predictor refitted in a worker thread and cross-faded between fits, so that no
   refit or retuning puts a jump into the forcing
   (:class:`~cylinder_hydro.incident_wave.ElevationForecast`);
3. the model steps with that diffraction forcing, smoothly ramped in when the model
   starts from rest, as :func:`cylinder_hydro.coefficients.diffraction_run` does, and
   the hull pressure is integrated to the first-order force
   (:class:`~cylinder_hydro.model_slot.ModelSlot`).

:meth:`WaveLoadEstimator.step` sequences the owners of the per-sample path: the input
gate (:class:`~cylinder_hydro.input_gate.InputGate`: stream and value checks), the
incident wave (:mod:`cylinder_hydro.incident_wave`: identification, elevation window and
predictor), the model pool (:class:`~cylinder_hydro.model_pool.ModelPool`: cache,
builds, switch), the models' stepping, forces and blend
(:func:`~cylinder_hydro.model_slot.step_models`), the second-order force
(:mod:`cylinder_hydro.second_order`) and the motion (:mod:`cylinder_hydro.body_motion`)
inside each slot; this module holds the settings, the outputs (the drift's running
mean, the hold of a diverged force, the diagnostics) and that sequence.

Sample n is taken at t_n = n time_step (n = 0, 1, ...), the time axis of the
identified phases.  With ``latency`` L > 0 s the model steps round(L / time_step)
samples behind the stream and the output after sample n is the estimate for that
earlier sample, with its time: the kernels' future taps are then data rather than
prediction (exact at L >= the kernels' future span, docs/irregular.md).

A free body (``body="free"``) moves in sway and heave by M X'' + R X = F, F the
force of the model's own field, incident, diffracted and radiated by the motion,
coupled implicitly in each step (:mod:`cylinder_hydro.body_motion`): no added mass
or damping is fitted, so the motion is right at every frequency the model resolves,
as an irregular sea needs; the drift then includes the motion terms. The mean
second-order force is the running mean of
:meth:`cylinder_hydro.second_order.SecondOrderForce.instantaneous`.

Models. D1 depends on the current U, the step and the frequency the domain and
the absorbing conditions are tuned to (the given ``wave_frequency`` or the
identified peak). The measured current is low-pass filtered and rounded to
``current_resolution`` with hysteresis (:mod:`cylinder_hydro.current_filter`);
models are keyed by (that target current, tuning frequency), a tuning frequency
reused while the identified one stays within ``frequency_tolerance`` of it.
Assembling and factorising a model takes 0.2-1 s, many time steps, so a new model
is built in a worker process while the old one keeps stepping, one build at a time,
built models cached (:mod:`cylinder_hydro.model_pool`). The new model then starts
from rest, ramps the wave in, settles, and its force is blended into the output
over one period, after which it alone is stepped. The spectral decomposition (up
to 0.2 s for ten tones) also runs in a worker thread.

Reproducibility. A model or decomposition asked for at sample n is used from
sample n + round(``build_delay`` / ``time_step``) on, the step waiting for it
there if it is not done yet; it is never used earlier, even when done. The
outputs are therefore a function of the samples alone, not of the workers'
timing, so that a recorded run can be recomputed offline exactly
(``cylinder-hydro check``). ``build_delay`` = 0 (or ``block_on_build``) waits
at the sample of the request.

Bad input never reaches the output (docs/robustness.md has the table,
:mod:`cylinder_hydro.input_gate` the checks): a
non-finite elevation, or one beyond the breaking limit lambda / 14 of the
identified wave, is replaced by the last valid one; an identified amplitude
beyond breaking is clamped to it; a non-finite current, one giving
tau = U w / g >= 1/4 (or a wave that cannot reach the body against it), is
replaced by the last valid one, and a jump beyond ``max_current_jump`` is held
off until it persists; a model whose current is further than ``current_resolution``
from the filtered current is diagnosed; gaps and bursts in the arrival times are
diagnosed.
Each case adds a message to the step's diagnostics.
"""

from __future__ import annotations

import functools
import math
import time
from collections import deque
from dataclasses import asdict, dataclass, field
from typing import Any, NamedTuple

import numpy as np

from .geometry import GridSpec, Hull
from .incident_wave import ElevationForecast, WaveIdentifier
from .input_gate import MIN_STEPS_PER_PERIOD, InputGate
from .model import check_damping_zone
from .model_pool import ModelPool, model_worker
from .model_slot import ZERO, ModelsStep, build_model, make_slot, model_kernels, step_models
from .parameters import ESTIMATOR
from .physics import Physics
from .time_error import time_step_note
from .wave_analysis import SpectralComponent

_SETTLE_PERIODS = 3.0  # periods a new model runs after its ramp before it is blended in
_BLEND_PERIODS = 1.0  # periods over which the output passes from the old model to the new
_CACHE_SIZE = 8  # models kept; each holds a few dense N x N matrices (N ~ 200-400)


def finite_pair(v) -> bool:
    """Whether both entries of a 2-vector are finite (np.isfinite costs more for two)."""
    return math.isfinite(v[0]) and math.isfinite(v[1])


@dataclass(frozen=True)
class EstimatorConfig:
    """Settings of a `WaveLoadEstimator`, SI units.

    The plain fields' defaults, ranges (checked here) and units are those of
    :data:`cylinder_hydro.parameters.ESTIMATOR`; below are what they do and the
    constraints between them.

    Attributes
    ----------
    radius : float
        Cylinder radius R (m).
    draft : float
        Draft D (m), 0 < D < 2R.
    density : float
        Water density (kg/m^3).
    gravity : float
        Gravitational acceleration (m/s^2).
    length : float
        Length of the cylinder (m): forces per metre are multiplied by it.
    time_step : float
        Time between elevation samples (s).
    min_steps_per_period : float
        BEM steps per period of a model's tuning frequency, at least: a model takes
        k = ceil(min_steps_per_period / (its steps per period at ``time_step``)) BEM
        steps of time_step / k per sample, k = 1 where one sample is enough
        (:func:`~cylinder_hydro.model_slot.substeps`). At the default 40 the time
        step's share of the restrained exciting force at the tuning frequency is at
        most about 1 % (docs/validation.md, "The node's time step").
    wave_frequency : float
        Encounter frequency (rad/s) of the waves, or 0 to identify it from the
        stream. A given frequency needs at least 8 steps per period.
    body : str
        "fixed" (restrained) or "free" (sway and heave coupled to the model's field,
        :mod:`cylinder_hydro.body_motion`).
    drift_window : float
        Averaging window of the mean second-order force (s).
    fs_condition : str
        Free-surface condition, one of "nk", "linear", "second-order".
    current_resolution : float
        Models are built for multiples of this current (m/s): the target current
        is the filtered current rounded to it (:mod:`cylinder_hydro.current_filter`).
    current_time_constant : float
        Time constant (s) of the first-order low-pass filter of the measured
        current that models are chosen by; 0 takes every sample unfiltered.
    current_hysteresis : float
        The target current changes when the filtered current is more than this times
        ``current_resolution`` away from it (0.5: plain rounding).
    identification_window : float
        Sliding window of the wave identification (s); at least 8 samples, and
        2 periods of a given ``wave_frequency``.
    max_components : int
        1: the wave is regular. More: it is decomposed into up to this many
        tones (an irregular or multichromatic sea).
    frequency_tolerance : float
        Relative change of the identified peak frequency that makes
        the domain and absorbing conditions be retuned (a new model).
    ramp_periods : float
        Periods of the tuning frequency over which a model starting from rest
        ramps the wave in (not a node parameter).
    max_current_jump : float
        A current differing from the one in use by more than this (m/s) is held off
        until it has persisted for 1 s of samples (a glitch is
        ignored, a real step is taken late); see docs/robustness.md.
    build_delay : float
        Sample time (s) that a new model or spectral decomposition is
        given in a worker: asked for at sample n, it is used from sample
        n + round(build_delay / time_step), waited for there if not done. It
        makes the outputs independent of thread timing; 0 waits at once.
    identification_interval : float
        Time (s) between two refits of the regular-wave identification
        (``max_components`` 1), rounded to whole samples (at least one). The fit, and
        with it the incident wave and the evaluators cached for it, is kept in between:
        a change of the wave is seen up to this much later, small beside the
        ``identification_window`` the fit averages over (docs/benchmarks.md, "node").
    damping_zone : float
        Length of the damping zones at both ends of the free surface, in wavelengths
        of the wave at 0.6 of the tuning (peak) frequency, beyond the undamped 3 -
        ``damping_zone`` tuning wavelengths (0: none, the paper's absorbing conditions
        alone); beyond the paper, so that waves of other frequencies than the tuning
        one leave the domain (:class:`~cylinder_hydro.model.ModelSpec`,
        ``model_slot.ZONE_FREQUENCY``, docs/free_surface.md).
    latency : float
        Time (s) the output lags the stream: the output after sample n is the
        estimate for sample n - round(latency / time_step), with that sample's time.
        The force depends on the wave that reaches x = 0 during the next second or
        two; what has not arrived yet is predicted at 0, and is data at a latency of
        the kernels' future span (docs/irregular.md has the error against latency).
    grid : GridSpec
        Panel resolution (not a node parameter).
    """

    radius: float = ESTIMATOR["radius"].default
    draft: float = ESTIMATOR["draft"].default
    density: float = ESTIMATOR["density"].default
    gravity: float = ESTIMATOR["gravity"].default
    length: float = ESTIMATOR["length"].default
    time_step: float = ESTIMATOR["time_step"].default
    min_steps_per_period: float = ESTIMATOR["min_steps_per_period"].default
    wave_frequency: float = ESTIMATOR["wave_frequency"].default
    body: str = ESTIMATOR["body"].default
    drift_window: float = ESTIMATOR["drift_window"].default
    fs_condition: str = ESTIMATOR["fs_condition"].default
    current_resolution: float = ESTIMATOR["current_resolution"].default
    current_time_constant: float = ESTIMATOR["current_time_constant"].default
    current_hysteresis: float = ESTIMATOR["current_hysteresis"].default
    identification_window: float = ESTIMATOR["identification_window"].default
    max_components: int = ESTIMATOR["max_components"].default
    frequency_tolerance: float = ESTIMATOR["frequency_tolerance"].default
    ramp_periods: float = ESTIMATOR["ramp_periods"].default
    max_current_jump: float = ESTIMATOR["max_current_jump"].default
    build_delay: float = ESTIMATOR["build_delay"].default
    identification_interval: float = ESTIMATOR["identification_interval"].default
    damping_zone: float = ESTIMATOR["damping_zone"].default
    latency: float = ESTIMATOR["latency"].default
    grid: GridSpec = field(default_factory=GridSpec)

    def __post_init__(self):
        for name, spec in ESTIMATOR.items():  # type and range; an int taken for a float
            object.__setattr__(self, name, spec.check(getattr(self, name)))
        Hull(self.radius, self.draft)  # raises for a draft outside (0, 2R)
        w = self.wave_frequency
        if w > 0 and 2 * math.pi / w < MIN_STEPS_PER_PERIOD * self.time_step:
            raise ValueError(
                f"time_step = {self.time_step} s gives fewer than {MIN_STEPS_PER_PERIOD} "
                f"steps per period of wave_frequency = {w} rad/s"
            )
        if self.identification_window < MIN_STEPS_PER_PERIOD * self.time_step:
            raise ValueError(
                f"identification_window = {self.identification_window} s holds fewer than "
                f"{MIN_STEPS_PER_PERIOD} samples of {self.time_step} s"
            )
        check_damping_zone(self.damping_zone, self.grid)
        if self.identification_interval > self.identification_window:
            raise ValueError(
                f"identification_interval = {self.identification_interval} s exceeds "
                f"identification_window = {self.identification_window} s"
            )
        if w > 0 and self.identification_window < 2 * (2 * math.pi / w):
            raise ValueError(
                f"identification_window = {self.identification_window} s is shorter than two "
                f"periods of wave_frequency = {w} rad/s"
            )

    @classmethod
    def parameter_names(cls) -> tuple[str, ...]:
        """Names of the fields that are plain parameters (all but ``grid``)."""
        return tuple(ESTIMATOR)

    @classmethod
    def from_parameters(cls, parameters: dict[str, Any], grid: GridSpec | None = None):
        """Build a config from a parameter dict, e.g. a ROS node's parameters.

        Parameters
        ----------
        parameters : dict
            Parameter name to value; names are those of `parameter_names`, any
            subset (the rest take their defaults). Integers are accepted for
            floats.
        grid : GridSpec, optional
            Panel resolution; the default one when omitted.

        Raises
        ------
        ValueError
            For an unknown name, a value of the wrong type or an invalid value.
        """
        unknown = sorted(set(parameters) - set(ESTIMATOR))
        if unknown:
            raise ValueError(f"unknown estimator parameters: {', '.join(unknown)}")
        return cls(**parameters, grid=grid if grid is not None else GridSpec())

    def to_parameters(self) -> dict[str, Any]:
        """Return the plain parameters as a dict (no ``grid``), inverse of `from_parameters`."""
        data = asdict(self)
        data.pop("grid")
        return data

    @property
    def hull(self) -> Hull:
        """The body."""
        return Hull(self.radius, self.draft)

    @property
    def physics(self) -> Physics:
        """Density, gravity and hull, as `Case` and `ModelSpec` take them."""
        return Physics(self.density, self.gravity, self.hull)


class Motion(NamedTuple):
    """Body motion at a step (free body).

    Attributes
    ----------
    position : np.ndarray of shape (2,)
        Sway and heave displacement [x, z] (m).
    velocity : np.ndarray of shape (2,)
        Their rates (m/s).
    """

    position: np.ndarray
    velocity: np.ndarray


class Diagnostics(NamedTuple):
    """How one step went.

    Attributes
    ----------
    latency : float
        Wall time of the step (s).
    current : float
        Measured current (m/s) of this step after validation (held, when refused).
    filtered_current : float
        The validated current low-pass filtered (m/s), ``current_time_constant``.
    target_current : float
        Current (m/s) a model is wanted for: the filtered one rounded to
        ``current_resolution``, with ``current_hysteresis``.
    tau : float
        U w / g of the target current and the tuning frequency (0 without one).
    wave : tuple of SpectralComponent
        The incident wave the model was forced with (empty before identification).
    tuning_frequency : float
        Encounter frequency (rad/s) the stepped model is tuned to (0 without model).
    model_current : float
        Current (m/s) of the model whose force is output (nan without one); a warning
        says so while it differs from ``filtered_current`` by more than
        ``current_resolution``.
    switching : bool
        A new model is being built, warmed up or blended in.
    builds : int
        Models submitted to the build worker since the start.
    cache_hits : int
        Changes of the target to a model already built or being built (no build).
    ready : bool
        The output force comes from a model forced by an identified wave past its ramp.
    wave_age : float
        Time (s) the model whose force is output has been forced by the wave
        (its ramp started then); 0 without one.
    warnings : tuple of str
        What went wrong with the inputs or the models at this step, each message
        naming its case (docs/robustness.md); the errors included.
    errors : tuple of str
        The warnings that are errors: an input was replaced, clamped or refused,
        or no model could be built, so the output does not follow the input as given.
    """

    latency: float
    current: float
    filtered_current: float
    target_current: float
    tau: float
    wave: tuple[SpectralComponent, ...]
    tuning_frequency: float
    model_current: float
    switching: bool
    builds: int
    cache_hits: int
    ready: bool
    wave_age: float
    warnings: tuple[str, ...]
    errors: tuple[str, ...] = ()


class StepOutput(NamedTuple):
    """Result of one step (the outputs are immutable tuples: quick to make every sample).

    Attributes
    ----------
    time : float
        t_m = m time_step (s) of the sample m the outputs are for: m = n -
        round(latency / time_step) after sample n (m < 0 before the latency has
        passed, with zero outputs).
    first_order : np.ndarray of shape (2,)
        First-order wave force [Fx, Fz] (N) on the whole length, x along the
        current and the waves, z up: the linear force of the unsteady potential,
        for a fixed body the exciting force, for a free one the exciting force plus
        the radiation force of its motion (hydrostatics and the -C X steady term
        left out, as in :class:`cylinder_hydro.motions.MotionRun`).
    drift : np.ndarray of shape (2,) or None
        Mean second-order force [Fx, Fz] (N) over the last ``drift_window``
        seconds; None until the window is full or when the second-order force
        is not available (:mod:`cylinder_hydro.drift` missing).
    motion : Motion or None
        Body motion for a free body, None for a fixed one.
    diagnostics : Diagnostics
        Latency, current, identified wave, warnings.
    """

    time: float
    first_order: np.ndarray
    drift: np.ndarray | None
    motion: Motion | None
    diagnostics: Diagnostics


class WaveLoadEstimator:
    """Turn elevation and current samples into wave loads, one or more BEM steps per sample.

    See the module docstring for the method; :meth:`step` sequences the owners of the
    per-sample path.

    Parameters
    ----------
    config : EstimatorConfig
        Settings.
    block_on_build : bool
        Wait for a new model (and a spectral decomposition) at the sample that
        asks for it, as ``build_delay`` = 0 does, whatever ``config.build_delay``:
        steps of up to ~0.2 s then.

    """

    def __init__(self, config: EstimatorConfig, block_on_build: bool = False):
        self.config = config
        self.block_on_build = block_on_build
        dt = config.time_step
        # Samples a worker's result waits before use (module docstring, Reproducibility).
        delay = 0 if block_on_build else round(config.build_delay / dt)
        self._n = 0
        self._gate = InputGate(config)
        self._wave = WaveIdentifier(config, delay)
        self._forecast = ElevationForecast(config, delay, self._gate.w_longest)
        model_worker()  # started now: its start-up is not charged to the first build
        self._pool = ModelPool(functools.partial(build_model, config),
                               functools.partial(make_slot, config.ramp_periods),
                               delay, _CACHE_SIZE, _SETTLE_PERIODS, _BLEND_PERIODS,
                               model_worker)
        self._kernels = functools.partial(model_kernels, self._pool)  # the slots' at a refit
        self._drift_values: deque[tuple[float, float]] = deque(maxlen=max(1, round(
            config.drift_window / dt)))
        self._drift_sum = (0.0, 0.0)  # of the values held (N/m)
        self._last_force = np.zeros(2)
        self._time_step_note: tuple[object, tuple[str, ...]] = (None, ())  # (slot, note)

    def step(self, elevation: float, current: float,
             received: float | None = None) -> StepOutput:
        """Take one elevation sample and the latest current; advance one step.

        Bad input is handled as docs/robustness.md lists: held, clamped or refused, with
        a message in the diagnostics; nothing raises for any float input.

        Parameters
        ----------
        elevation : float
            Incident-wave elevation at the body (m), sample n at t_n = n time_step.
        current : float
            Latest current speed along +x (m/s).
        received : float, optional
            Arrival time of the sample on the receiver's clock (s), to diagnose gaps and
            bursts in the stream; the model's time is the sample count all the same.

        Returns
        -------
        StepOutput
            Forces (N), drift, motion and diagnostics at t_n; always finite.
        """
        start = time.perf_counter()
        cfg, n, gate, pool = self.config, self._n, self._gate, self._pool
        warnings: list[str] = []
        errors: list[str] = []
        gate.arrival(None if received is None else float(received), warnings)
        eta = gate.elevation(float(elevation), errors)
        self._forecast.window.push(eta)
        tones = gate.within_band(self._wave.identify(eta, n, warnings), errors)
        w_peak = self._wave.peak_frequency(tones)
        self._forecast.update(n, w_peak, gate.current or 0.0, self._kernels, warnings)
        U = gate.target_current(float(current), tones, w_peak, errors, warnings)
        tones = gate.within_breaking(tones, U, errors)
        if w_peak is not None:
            pool.update(pool.key_for(U, w_peak, cfg.frequency_tolerance), n, warnings,
                        gate.current_settled())
        models = step_models(pool, self._forecast.window)
        if models.band_top is not None:
            gate.above_band(tones, models.band_top, warnings)
        drift = self._drift(models, warnings)
        force, X, X_dot = self._published(models, errors)
        gate.limit_elevation(w_peak, U)
        self._n += 1
        self._check_model_current(models.key[0], n, warnings)
        self._check_time_step(warnings)
        diagnostics = self._diagnostics(start, U, tones, models, errors, warnings)
        motion = Motion(np.array(X, float), np.array(X_dot, float)) if cfg.body == "free" \
            else None
        t = (n - self._forecast.latency_steps) * cfg.time_step
        return StepOutput(t, force * cfg.length, drift, motion, diagnostics)

    # -- outputs ----------------------------------------------------------------------

    def _drift(self, models: ModelsStep, warnings: list[str]) -> np.ndarray | None:
        """Return the running mean (N) of the second-order force over the drift window.

        Only a model forced past its ramp adds to it; a second-order force that is not
        finite restarts it.
        """
        second = models.second
        if second is None:
            return None
        # Python floats: the same sums as numpy's on 2-vectors, without its per-call cost.
        fx, fz = second.tolist()
        if not (math.isfinite(fx) and math.isfinite(fz)):
            warnings.append("second-order force is not finite: drift withheld")
            self._drift_values.clear()
            self._drift_sum = (0.0, 0.0)
            return None
        if not models.ready:
            return None
        values, (sx, sz) = self._drift_values, self._drift_sum
        if len(values) == values.maxlen:
            ox, oz = values[0]
            sx, sz = sx - ox, sz - oz
        values.append((fx, fz))
        self._drift_sum = sx, sz = sx + fx, sz + fz
        n = len(values)
        if n < values.maxlen:
            return None
        length = self.config.length
        return np.array((sx / n * length, sz / n * length))

    def _published(self, models: ModelsStep,
                   errors: list[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return the force (N/m) and motion (m, m/s) to output: a diverged model's never."""
        force, X, X_dot = models.force, models.X, models.X_dot
        if finite_pair(force) and finite_pair(X) and finite_pair(X_dot):
            self._last_force = force
            return force, X, X_dot
        errors.append("force not finite (model diverged): holding the last finite force")
        return self._last_force, ZERO, ZERO

    def _check_time_step(self, warnings: list[str]) -> None:
        """Warn while the model in use loses more than 1 % of its force to the time step."""
        active = self._pool.active
        if self._time_step_note[0] is not active:  # worked out once per model taken into use
            self._time_step_note = (active, () if active is None else
                                    time_step_note(active.time_step, self.config.time_step,
                                                   active.substeps))
        warnings.extend(self._time_step_note[1])

    def _check_model_current(self, model_current: float, n: int, warnings: list[str]) -> None:
        """Warn while the output's model current (m/s) is off the filtered current."""
        cfg, pool = self.config, self._pool
        filtered = self._gate.filter.value
        if abs(model_current - filtered) > cfg.current_resolution * (1 + 1e-9):
            warnings.append(
                f"model current {model_current:.6g} m/s differs from the filtered current "
                f"{filtered:.6g} m/s by more than current_resolution = "
                f"{cfg.current_resolution} m/s"
                + (f": {pool.switch_note(n, cfg.time_step)}" if pool.switching else ""))

    def _diagnostics(self, start: float, U: float, tones: tuple[SpectralComponent, ...],
                     models: ModelsStep, errors: list[str],
                     warnings: list[str]) -> Diagnostics:
        """Return the step's diagnostics; ``start`` is its perf_counter start (s)."""
        gate, pool = self._gate, self._pool
        model_current, tuning = models.key
        current = gate.current
        # Positional, in the fields' order: a named tuple made a little quicker.
        return Diagnostics(
            time.perf_counter() - start, current if current is not None else 0.0,
            gate.filter.value, U, U * tuning / self.config.gravity, tones, tuning,
            model_current, pool.switching, pool.builds, pool.cache_hits, bool(models.ready),
            models.age, tuple(errors + warnings) if errors or warnings else (),
            tuple(errors) if errors else (),
        )

    def wait_for_workers(self) -> float:
        """Wait for the worker results the next step will take; return the wait (s).

        For benchmarks and offline runs that step faster than real time: a result due
        at the next sample (a model or a spectral decomposition asked for
        ``build_delay`` earlier) is waited for here instead of inside :meth:`step`, as a
        stream arriving in real time gives the worker that time. The outputs do not
        change (module docstring, Reproducibility).
        """
        start = time.perf_counter()
        n = self._n
        for fut in (self._pool.due(n), self._wave.due(n), self._forecast.due(n)):
            if fut is not None:
                fut.exception()  # waits; the step reports a failure
        return time.perf_counter() - start

    def close(self) -> None:
        """Stop the worker threads; pending builds and fits are dropped."""
        self._pool.close()
        self._wave.close()
        self._forecast.close()

    def __enter__(self) -> WaveLoadEstimator:
        """Return the estimator itself."""
        return self

    def __exit__(self, *exc_info: object) -> None:
        """Stop the worker threads."""
        self.close()
