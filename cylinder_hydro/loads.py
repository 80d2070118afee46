"""Wave loads from a stream of elevation and current samples, one BEM step per sample.

`WaveLoadEstimator` is the numerical heart of the ROS node, with no ROS in it.
Each call of :meth:`WaveLoadEstimator.step` takes one elevation sample (m) at the
body, x = 0, and the latest current speed (m/s), and advances the time-domain
model by one step of ``time_step`` seconds:

1. the incident wave is identified from the elevation stream: a regular wave
   (amplitude, encounter frequency, phase) by
   :class:`~cylinder_hydro.wave_analysis.RegularWaveEstimator` when
   ``max_components`` is 1, a sum of tones by
   :func:`~cylinder_hydro.wave_analysis.decompose_window` otherwise; its peak
   frequency tunes the model (domain, absorbing conditions, damping zones);
2. the incident field the model is forced with is a linear filter of the elevation
   history (:mod:`cylinder_hydro.incident_filter`): kernels designed once per model,
   the samples not yet received (the kernels are not causal) filled in by a linear
   predictor refitted in a worker thread and cross-faded between fits, so that no
   refit or retuning puts a jump into the forcing;
3. the model steps with that diffraction forcing, smoothly ramped in when the model
   starts from rest, as :func:`cylinder_hydro.coefficients.diffraction_run` does, and
   the hull pressure is integrated to the first-order force.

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

Bad input never reaches the output (docs/robustness.md has the table): a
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

import copy
import functools
import math
import time
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from .body_motion import START_PERIODS, BodyMotion, DirectCoupling, start_weight
from .coefficients import ramp
from .current_filter import CurrentFilter
from .geometry import GridSpec, Hull
from .incident_filter import (
    PREDICTOR_SPREAD,
    PREDICTOR_WINDOW,
    ElevationWindow,
    band,
    design_kernels,
    fit_predictor,
    kernel_span,
    minimum_fit_samples,
)
from .model import ModelSpec, TimeDomainModel, check_damping_zone
from .model_pool import ModelPool, model_worker
from .parameters import ESTIMATOR
from .physics import Physics
from .second_order import SecondOrderForce
from .wave_analysis import (
    RegularWaveEstimator,
    SpectralComponent,
    SpectralFit,
    decompose_window,
)
from .waves import intrinsic_frequency

_MIN_STEPS_PER_PERIOD = 8  # as RunSettings: coarser steps do not resolve a period
_SETTLE_PERIODS = 3.0  # periods a new model runs after its ramp before it is blended in
_BLEND_PERIODS = 1.0  # periods over which the output passes from the old model to the new
_CACHE_SIZE = 8  # models kept; each holds a few dense N x N matrices (N ~ 200-400)
_COMPONENT_FLOOR = 0.01  # tones below this share of the largest are fitting noise
_POOR_FIT = 0.3  # rms residual / amplitude above which the regular fit is reported poor
# Input checks (docs/robustness.md).
_BREAKING_STEEPNESS = 1.0 / 7.0  # H / lambda at which a wave breaks: a <= lambda / 14
_JUMP_CONFIRM_S = 1.0  # s of samples a current jump must persist before it is taken
_GAP_STEPS = 20  # time steps between two arrivals beyond which a sample follows a gap
_BURST_SPEEDUP = 4.0  # arrivals this many times faster than 1 / time_step are a burst
_BURST_SPAN_S = 1.0  # s of nominal sample time (and >= 10 samples) a burst is judged on


_ZERO = np.zeros(2)  # the force and motion before any model; never written to
_ZERO.flags.writeable = False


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
        Time between elevation samples and BEM step (s).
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
        of the tuning (peak) frequency (0: none, the paper's absorbing conditions
        alone); beyond the paper, so that waves of other frequencies than the tuning
        one leave the domain (:class:`~cylinder_hydro.model.ModelSpec`,
        docs/free_surface.md).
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
        if w > 0 and 2 * math.pi / w < _MIN_STEPS_PER_PERIOD * self.time_step:
            raise ValueError(
                f"time_step = {self.time_step} s gives fewer than {_MIN_STEPS_PER_PERIOD} "
                f"steps per period of wave_frequency = {w} rad/s"
            )
        if self.identification_window < _MIN_STEPS_PER_PERIOD * self.time_step:
            raise ValueError(
                f"identification_window = {self.identification_window} s holds fewer than "
                f"{_MIN_STEPS_PER_PERIOD} samples of {self.time_step} s"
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


@dataclass(frozen=True)
class Motion:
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


@dataclass(frozen=True)
class Diagnostics:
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


@dataclass(frozen=True)
class StepOutput:
    """Result of one step.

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


class _IncidentParts:
    """A model's incident kernels and second-order force, built with it in the worker.

    The incident terms of the model (forcing on all panels, pressure at the hull points)
    and of the second-order force (its incident fields) are one stacked kernel matrix on
    the elevation window (:mod:`cylinder_hydro.incident_filter`), ``span`` samples on each
    side of the sample stepped; ``band_top`` (rad/s) is the top of its pass band.
    Designing them takes a good part of a second, so they are never made on the stepping
    path.
    """

    def __init__(self, model: TimeDomainModel):
        spec = model.spec
        w_tune = spec.omega_e
        self.second_order = SecondOrderForce(model)
        self.span = kernel_span(w_tune, spec.current, spec.hull.radius, spec.g, spec.dt)
        self.band_top = band(w_tune, spec.current, spec.g)[0]
        n, n_hull = model.grid.size, len(model.pressure.points)
        self.parts = (n, n + n_hull)
        second_order = self.second_order

        def vectors(k, w):
            return np.vstack([model.incident_vectors(k, w), second_order.incident_vectors(k, w)])

        self.kernels = np.ascontiguousarray(design_kernels(
            vectors, w_tune, spec.current, spec.g, spec.fs_condition, spec.dt,
            self.span, self.span))


@dataclass(frozen=True)
class _Built:
    """What the worker builds for a model key; never stepped itself (slots copy its state).

    Attributes
    ----------
    model : TimeDomainModel
        Assembled and factorised.
    coupling : DirectCoupling or None
        The free body's coupling to ``model`` (free body), else None.
    incident : _IncidentParts
        Its incident kernels and second-order force, built on ``model``.
    seconds : float
        Wall time of the build in the worker (s).
    """

    model: TimeDomainModel
    coupling: DirectCoupling | None
    incident: _IncidentParts
    seconds: float


def _spec(config: EstimatorConfig, key: tuple[float, float]) -> ModelSpec:
    return ModelSpec(
        **config.physics.fields(), current=key[0], omega_e=key[1], dt=config.time_step,
        fs_condition=config.fs_condition, grid=config.grid, damping_zone=config.damping_zone,
    )


def build_model(config: EstimatorConfig, key: tuple[float, float]) -> _Built:
    """Assemble the model of ``key`` (U m/s, w rad/s), its incident parts, a free body's coupling.

    Run in the model worker process (:func:`~cylinder_hydro.model_pool.model_worker`):
    all of it takes a good part of a second.
    """
    start = time.perf_counter()
    model = TimeDomainModel(_spec(config, key))
    coupling = DirectCoupling(model) if config.body == "free" else None
    incident = _IncidentParts(model)
    return _Built(model, coupling, incident, time.perf_counter() - start)


def _own_state(model: TimeDomainModel) -> TimeDomainModel:
    """Return a copy of ``model`` sharing its matrices and D1 factors, with its own state."""
    mine = copy.copy(model)
    mine.stepper = copy.copy(model.stepper)
    mine.stepper.reset()  # new state arrays, shared factors
    return mine


class _Slot:
    """One model being stepped: its kernels, ramp, forcing buffer, second-order force, motion.

    Made from a `_Built` on the stepping thread at the sample a model is taken into use:
    the slot copies only state (a few arrays of the panel count), so this costs well below
    a sample period (`cylinder-hydro bench`, node switch).

    A free body moves with the model's field (:class:`~cylinder_hydro.body_motion.BodyMotion`):
    each step the motion is solved with the force and the state corrected by its
    radiation, so the one model's potential is incident + diffracted + radiated.
    The incident field comes from the model's :class:`_IncidentParts`.
    """

    def __init__(self, key, built: _Built, ramp_s: float):
        self.key = key
        self.model = model = _own_state(built.model)
        self.ramp_s = ramp_s
        self.steps = 0
        self.forced_steps = 0  # steps with the incident wave, the ramp's clock
        self.forcing = np.zeros(model.grid.size)
        self.body = None if built.coupling is None else BodyMotion(built.coupling)
        incident = built.incident
        self.second_order = incident.second_order.bound_to(model)
        self.X, self.X_dot = np.zeros(2), np.zeros(2)
        # The start centring's clock (s from the first model's ramp end) and fade (s):
        # a body following another takes both, so a hand-over never cuts it short.
        self.start_clock = -ramp_s
        self.start_fade = START_PERIODS * 2 * math.pi / model.spec.omega_e
        self.span, self.band_top = incident.span, incident.band_top
        self.kernels, self._parts = incident.kernels, incident.parts

    def step(self, window: np.ndarray | None, leader: _Slot | None = None):
        """Advance one step; return (F1 (2,) N/m, F2 (2,) N/m or None).

        ``window`` holds the elevation (m) ``span`` samples on each side of the sample
        stepped, or is None before there is one (the model then steps unforced). F1 is
        the linear force of the unsteady potential on the body: the exciting force of
        the restrained body, and for a free body the force of the coupled field
        (exciting plus radiation by the motion). A free body given a ``leader`` slot
        (already stepped to this sample) follows its motion, ramped in with the wave.
        """
        model = self.model
        self.forcing[:] = 0.0
        self.steps += 1
        if window is None:
            model.step(self.forcing)  # from rest, unforced: the body stays at rest
            return np.zeros(2), None
        # As in diffraction_run, the k-th forced step has the ramp at k dt.
        self.forced_steps += 1
        age = self.age
        gain = 1.0 if age >= self.ramp_s else float(ramp(age, self.ramp_s)[0])
        values = self.kernels @ window
        if gain != 1.0:
            values *= gain
        n, m = self._parts
        self.forcing += values[:n]
        incident_p = values[n:m]
        p = model.step(self.forcing) + incident_p
        force = model.pressure.integrate(p)
        if self.body is not None:
            follow = None if leader is None or leader.body is None else leader.body
            if follow is None:
                self.start_clock += model.spec.dt
            else:
                self.start_clock, self.start_fade = leader.start_clock, leader.start_fade
            start = start_weight(self.start_clock / self.start_fade)
            # Past its ramp a following body moves freely, tied to the leader's.
            force = self.body.step(model, force, follow, gain, start,
                                   follow is not None and gain == 1.0)
            self.X, self.X_dot = self.body.position, self.body.velocity
        second = self.second_order.instantaneous(values[m:], 0.0, self.X, self.X_dot)
        return force, second

    @property
    def age(self) -> float:
        """Time (s) this model has been forced by the wave: forced steps x dt."""
        return self.forced_steps * self.model.spec.dt

    @property
    def ramped(self) -> bool:
        """Whether the ramp is over."""
        return self.age >= self.ramp_s


class WaveLoadEstimator:
    """Turn elevation and current samples into wave loads, one BEM step per sample.

    See the module docstring for the method.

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
        self._delay_steps = 0 if block_on_build else round(config.build_delay / dt)
        self._fit_ready_at = 0
        self._n = 0
        self._eta = 0.0
        self._current: float | None = None
        self._filter = CurrentFilter(dt, config.current_time_constant,
                                     config.current_resolution, config.current_hysteresis)
        self._fitter = ThreadPoolExecutor(1, thread_name_prefix="wave-load-fit")
        model_worker()  # started now: its start-up is not charged to the first build
        self._pool = ModelPool(functools.partial(build_model, config), self._make_slot,
                               self._delay_steps, _CACHE_SIZE, _SETTLE_PERIODS, _BLEND_PERIODS,
                               model_worker)
        w = config.wave_frequency
        self._fit_job: Future | None = None  # the spectral decomposition in its worker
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
        n_drift = max(1, round(config.drift_window / dt))
        self._drift_values: deque[np.ndarray] = deque(maxlen=n_drift)
        self._drift_sum = np.zeros(2)
        # Input checks (docs/robustness.md). The longest wave any fit can report has one
        # period in the identification window; before a wave is known (none given), a
        # sample is checked against its breaking limit, afterwards against the peak's.
        self._w_longest = 2 * math.pi / config.identification_window
        # Memos of pure functions of (frequency, current), evaluated at every step.
        self._breaking_memo: dict[tuple[float, float], float] = {}
        self._problem_memo: dict[tuple, str | None] = {}
        w_ref = w if w > 0 else self._w_longest
        self._eta_limit = self.breaking_amplitude(w_ref, 0.0)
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
        self._last_force = np.zeros(2)
        # The incident field's elevation window and its predictor (incident_filter).
        self._latency_steps = round(config.latency / dt)
        self._predict_every = max(1, round(config.identification_interval / dt))
        self._predict_history = round(PREDICTOR_WINDOW / dt)
        longest = kernel_span(self._w_longest, 0.0, config.radius, config.gravity, dt)
        self._window = ElevationWindow(
            self._latency_steps, self._predict_history + self._latency_steps + 2 * longest,
            self._predict_every)
        self._predictor = ThreadPoolExecutor(1, thread_name_prefix="wave-load-predictor")
        self._predictor_job: Future | None = None
        self._predictor_ready_at = 0
        self._above_key: tuple | None = None
        self._above: tuple[str, ...] = ()

    # -- incident field ---------------------------------------------------------------

    def _update_predictor(self, w_peak: float | None, warnings: list[str]) -> None:
        """Refit the elevation predictor every identification interval, in a worker thread.

        Its horizon is the kernels' future span (of the models stepped, else of the peak)
        less the latency; none is needed when the latency covers it. A fit asked for at
        sample n is used from n + round(build_delay / time_step) on, as a model is.
        """
        spans = [s.span for s in (self._pool.active, self._pool.pending) if s is not None]
        if not spans and w_peak is not None:
            cfg = self.config
            spans = [kernel_span(w_peak, self._current or 0.0, cfg.radius, cfg.gravity,
                                 cfg.time_step)]
        horizon = max(spans, default=0) - self._latency_steps
        self._take_predictor(warnings)
        received = self._n + 1
        first = not self._window.predicting  # the first fit at once: forcing waits for it
        cfg, w = self.config, w_peak or self._w_longest
        w_top = band(w, self._current or 0.0, cfg.gravity)[1]  # the kernels' taper end
        if horizon > 0 and (first or received % self._predict_every == 0) \
                and received >= minimum_fit_samples(horizon, cfg.time_step, w_top):
            if self._predictor_job is None:
                self._predictor_job = self._predictor.submit(
                    fit_predictor, self._window.history(self._predict_history), horizon,
                    cfg.time_step, PREDICTOR_SPREAD * w, w_top)
                self._predictor_ready_at = self._n + self._delay_steps
            elif not first:
                warnings.append("elevation predictor fit still running: update skipped")
        self._take_predictor(warnings)

    def _take_predictor(self, warnings: list[str]) -> None:
        """Hand a predictor fit due at this sample to the elevation window."""
        job = self._predictor_job
        if job is not None and self._n >= self._predictor_ready_at:
            self._predictor_job = None  # job.result() waits for it if it is not done
            try:
                self._window.set_predictor(job.result())
            except ValueError as error:
                warnings.append(f"elevation predictor fit failed: {error}")

    def _above_band(self, tones: tuple[SpectralComponent, ...], top: float,
                    warnings: list[str]) -> None:
        """Report the tones above the model's pass band, which the kernels filter out."""
        key = (tones, top)
        if self._above_key is None or self._above_key[0] is not tones \
                or self._above_key[1] != top:
            out = [c.frequency for c in tones if c.frequency > top]
            self._above_key = key
            self._above = () if not out else (
                f"wave tones at w_e = {', '.join(f'{w:.4g}' for w in out)} rad/s above the "
                f"model's pass band (w_e <= {top:.4g} rad/s): filtered out",)
        warnings.extend(self._above)

    # -- identification ---------------------------------------------------------------

    def _identify(self, eta: float, warnings: list[str]) -> tuple[SpectralComponent, ...]:
        """Push the sample into the identification; return the tones of the latest fit."""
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
        n = self._n + 1  # samples received, this one included
        if len(samples) == samples.maxlen and (n - samples.maxlen) % self._fit_every == 0:
            if self._fit_job is None:
                t_first = (n - samples.maxlen) * self.config.time_step
                self._fit_job = self._fitter.submit(
                    decompose_window, np.array(samples), self.config.time_step, t_first,
                    self.config.max_components,
                )
                self._fit_ready_at = self._n + self._delay_steps
            else:
                warnings.append("spectral decomposition still running: update skipped")
        job = self._fit_job
        if job is not None and self._n >= self._fit_ready_at:
            self._fit_job = None  # job.result() waits for it if it is not done
            try:
                self._spectral = job.result()
            except ValueError as error:
                warnings.append(f"spectral decomposition failed: {error}")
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

    def _peak_frequency(self, tones: tuple[SpectralComponent, ...]) -> float | None:
        if self.config.wave_frequency > 0:
            return float(self.config.wave_frequency)
        if not tones:
            return None
        return max(tones, key=lambda c: c.amplitude).frequency

    # -- input checks (docs/robustness.md) ----------------------------------------------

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

    def _check_elevation(self, elevation: float, errors: list[str]) -> None:
        """Take the sample as the held elevation if finite and below the breaking limit."""
        if not math.isfinite(elevation):
            errors.append(f"elevation not finite ({elevation}): holding {self._eta:.6g} m")
        elif abs(elevation) > self._eta_limit:
            errors.append(
                f"elevation beyond breaking: |{elevation:.4g}| m > lambda/14 = "
                f"{self._eta_limit:.4g} m (H/lambda > 1/7): holding {self._eta:.6g} m"
            )
        else:
            self._eta = elevation

    def _check_arrival(self, received: float | None, warnings: list[str]) -> None:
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

    def _within_band(self, tones: tuple[SpectralComponent, ...],
                     errors: list[str]) -> tuple[SpectralComponent, ...]:
        """Leave out tones no model resolves: < 1 period per window or < 8 steps per period."""
        if tones is not self._band_source:
            w_high = 2 * math.pi / (_MIN_STEPS_PER_PERIOD * self.config.time_step)
            out = [c.frequency for c in tones if not self._w_longest <= c.frequency <= w_high]
            self._band_source = tones
            self._band = (tuple(c for c in tones if self._w_longest <= c.frequency <= w_high),
                          () if not out else (
                              f"wave tones at w_e = {', '.join(f'{w:.4g}' for w in out)} rad/s "
                              f"outside the resolvable band [{self._w_longest:.4g}, "
                              f"{w_high:.4g}] rad/s: left out",))
        errors.extend(self._band[1])
        return self._band[0]

    def _within_breaking(self, tones: tuple[SpectralComponent, ...], U: float,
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

    def _current_problem(self, U: float, frequencies: list[float]) -> str | None:
        """Why current U (m/s) cannot carry waves of these encounter frequencies, or None."""
        key = (U, *frequencies)
        memo = self._problem_memo
        if key in memo:
            return memo[key]
        problem = None
        try:
            for w in frequencies:
                intrinsic_frequency(np.array([w]), U, self.config.gravity,
                                      self.config.fs_condition)
        except ValueError as error:
            problem = str(error)
        if len(memo) > 256:
            memo.clear()
        memo[key] = problem
        return problem

    def _valid_current(self, U: float, tones, w_tune, errors: list[str],
                       warnings: list[str]) -> float:
        """Return the target current of the models (m/s); see docs/robustness.md.

        The measured current is validated (held when refused, `_current`), filtered and
        rounded with hysteresis (:class:`~cylinder_hydro.current_filter.CurrentFilter`).
        Checked against the identified or given frequencies, or, before any, against the
        longest wave the identification can report; the target, too (rounding can
        carry it past tau = 1/4).
        """
        frequencies = [c.frequency for c in tones] + ([w_tune] if w_tune else [])
        frequencies = frequencies or [self._w_longest]
        measured = self._measured_current(U, frequencies, errors, warnings)
        filt = self._filter
        target = filt.update(measured)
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
        held = 0.0 if self._current is None else self._current
        if held != 0.0 and self._current_problem(held, frequencies) is not None:
            errors.append(f"current held {held} m/s is invalid for the identified wave: "
                          "using still water")
            held = self._current = 0.0
        if not math.isfinite(U):
            errors.append(f"current not finite ({U}): holding {held} m/s")
            return held
        key = U
        problem = self._current_problem(U, frequencies)
        if problem is not None:
            errors.append(f"current {U:.6g} m/s rejected ({problem}): holding {held} m/s")
            return held
        jump = self.config.max_current_jump
        if self._current is not None and abs(key - held) > jump:
            if self._jump is None or abs(key - self._jump) > jump:
                self._jump, self._jump_steps = key, 0  # a new jump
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
        self._current = key
        return key

    # -- models -----------------------------------------------------------------------

    def _make_slot(self, key: tuple[float, float], built: _Built) -> _Slot:
        """Take a built model into use: a slot of its own state (stepping thread, cheap)."""
        return _Slot(key, built, self.config.ramp_periods * 2 * math.pi / key[1])

    # -- stepping ---------------------------------------------------------------------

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
        cfg = self.config
        warnings: list[str] = []
        errors: list[str] = []
        t = (self._n - self._latency_steps) * cfg.time_step
        self._check_arrival(None if received is None else float(received), warnings)
        self._check_elevation(float(elevation), errors)
        self._window.push(self._eta)
        tones = self._within_band(self._identify(self._eta, warnings), errors)
        w_peak = self._peak_frequency(tones)
        self._update_predictor(w_peak, warnings)
        U = self._valid_current(float(current), tones, w_peak, errors, warnings)
        tones = self._within_breaking(tones, U, errors)
        pool = self._pool
        if w_peak is not None:
            pool.update(pool.key_for(U, w_peak, cfg.frequency_tolerance), self._n, warnings)

        force, second, model_current, tuning, ready = _ZERO, None, math.nan, 0.0, False
        age, X, X_dot = 0.0, _ZERO, _ZERO
        active, pending = pool.active, pool.pending
        span = max((s.span for s in (active, pending) if s is not None), default=0)
        window = self._window.window(span, span) if span else None
        if active is not None:
            own = None if window is None else window[span - active.span:span + active.span + 1]
            self._above_band(tones, active.band_top, warnings)
            force, second = active.step(own)
            model_current, tuning = active.key
            ready, age = own is not None and active.ramped, active.age
            X, X_dot = active.X, active.X_dot
        if pending is not None:
            own = None if window is None else window[span - pending.span:span + pending.span + 1]
            # A free body follows the output's motion until it is blended in.
            leader = active if active is not None and pool.blend_weight(pending) == 0.0 \
                else None
            f_new, s_new = pending.step(own, leader)
            weight = pool.blend_weight(pending)
            if weight > 0.0:
                force = (1.0 - weight) * force + weight * f_new
                X = (1.0 - weight) * X + weight * pending.X
                X_dot = (1.0 - weight) * X_dot + weight * pending.X_dot
                if second is not None and s_new is not None:
                    second = (1.0 - weight) * second + weight * s_new
            if weight >= 1.0:
                pool.promote()
                model_current, tuning = pending.key
                age = pending.age
        if second is not None and not finite_pair(second):
            warnings.append("second-order force is not finite: drift withheld")
            second = None
            self._drift_values.clear()
            self._drift_sum[:] = 0.0
        drift = self._drift(second if ready else None)
        if finite_pair(force) and finite_pair(X) and finite_pair(X_dot):
            self._last_force = force
        else:  # a diverged model: never published
            errors.append("force not finite (model diverged): holding the last finite force")
            force, X, X_dot = self._last_force, _ZERO, _ZERO
        self._eta_limit = self.breaking_amplitude(
            w_peak if w_peak is not None else self._w_longest, U
        )
        self._n += 1
        filtered = self._filter.value
        if abs(model_current - filtered) > cfg.current_resolution * (1 + 1e-9):
            warnings.append(
                f"model current {model_current:.6g} m/s differs from the filtered current "
                f"{filtered:.6g} m/s by more than current_resolution = "
                f"{cfg.current_resolution} m/s"
                + (f": {pool.switch_note(self._n - 1, cfg.time_step)}" if pool.switching else ""))
        tau = U * tuning / cfg.gravity
        diagnostics = Diagnostics(
            latency=time.perf_counter() - start,
            current=self._current if self._current is not None else 0.0,
            filtered_current=filtered,
            target_current=U,
            tau=tau,
            wave=tones,
            tuning_frequency=tuning,
            model_current=model_current,
            switching=pool.switching,
            builds=pool.builds,
            cache_hits=pool.cache_hits,
            ready=bool(ready),
            wave_age=age,
            warnings=tuple(errors + warnings),
            errors=tuple(errors),
        )
        motion = Motion(np.array(X, float), np.array(X_dot, float)) if cfg.body == "free" \
            else None
        return StepOutput(t, force * cfg.length, drift, motion, diagnostics)

    def _drift(self, second: np.ndarray | None) -> np.ndarray | None:
        """Return the running mean (N) of the second-order force over the drift window."""
        if second is None:
            return None
        values = self._drift_values
        if len(values) == values.maxlen:
            self._drift_sum -= values[0]
        values.append(second)
        self._drift_sum += second
        if len(values) < values.maxlen:
            return None
        return self._drift_sum / len(values) * self.config.length

    def wait_for_workers(self) -> float:
        """Wait for the worker results the next step will take; return the wait (s).

        For benchmarks and offline runs that step faster than real time: a result due
        at the next sample (a model or a spectral decomposition asked for
        ``build_delay`` earlier) is waited for here instead of inside :meth:`step`, as a
        stream arriving in real time gives the worker that time. The outputs do not
        change (module docstring, Reproducibility).
        """
        start = time.perf_counter()
        futures = []
        due = self._pool.due(self._n)
        if due is not None:
            futures.append(due)
        job = self._fit_job
        if job is not None and self._n >= self._fit_ready_at:
            futures.append(job)
        if self._predictor_job is not None and self._n >= self._predictor_ready_at:
            futures.append(self._predictor_job)
        for fut in futures:
            fut.exception()  # waits; the step reports a failure
        return time.perf_counter() - start

    def close(self) -> None:
        """Stop the worker threads; pending builds and fits are dropped."""
        self._pool.close()
        self._fitter.shutdown(wait=False, cancel_futures=True)
        self._predictor.shutdown(wait=False, cancel_futures=True)

    def __enter__(self) -> WaveLoadEstimator:
        """Return the estimator itself."""
        return self

    def __exit__(self, *exc_info: object) -> None:
        """Stop the worker threads."""
        self.close()
