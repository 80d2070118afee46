"""The models in use on the per-sample path: their build, their slots and the blend.

A model is built for a key (U m/s, w rad/s) in the model worker (:func:`build_model`,
:mod:`cylinder_hydro.model_pool`): the assembled and factorised
:class:`~cylinder_hydro.model.TimeDomainModel`, its incident kernels and second-order
force (:class:`IncidentParts`) and a free body's coupling; its BEM step is the sample
interval over its sub-steps (:func:`substeps`), so that short waves get enough steps per
period. A :class:`ModelSlot` is one model being stepped: its own state, the ramp of the
wave from rest, the forcing, the first- and second-order forces and a free body's
motion. :func:`step_models` steps the
pool's active and pending slots at a sample and blends the pending one's outputs in over
its blend (:meth:`~cylinder_hydro.model_pool.ModelPool.blend_weight`).
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .body_motion import START_PERIODS, TIE_FADE_PERIODS, BodyMotion, DirectCoupling, start_weight
from .coefficients import ramp
from .incident_filter import (
    ElevationWindow,
    KernelFactors,
    band,
    design_kernels,
    factor_kernels,
    kernel_span,
)
from .model import ModelSpec, TimeDomainModel
from .model_pool import ModelPool
from .second_order import SecondOrderForce
from .time_error import TimeStepError, time_step_error

ZERO = np.zeros(2)  # the force and motion before any model; never written to
ZERO.flags.writeable = False


class IncidentParts:
    """A model's incident kernels and second-order force, built with it in the worker.

    The incident terms of the model (forcing on all panels, pressure at the hull points)
    and of the second-order force (its incident fields) are one stacked kernel matrix on
    the elevation window (:mod:`cylinder_hydro.incident_filter`), ``span`` samples on each
    side of the sample stepped, held as its low-rank factors (``KernelFactors``);
    ``band_top`` (rad/s) is the top of its pass band. The hull pressure enters the force
    only through its integral, so its rows of the factors' basis are folded into the two
    rows of the incident force [Fx, Fz] (N/m per m of elevation): the basis' rows are the
    forcing on the N panels, that force, the second-order fields (``parts`` = (N, N + 2)).
    Designing them takes a good part of a second, so they are never made on the stepping
    path.

    A model of ``substeps`` k BEM steps per sample (its spec.dt = ``sample_dt`` / k) has
    one kernel block per sub-step: sub-step j (0 .. k - 1) of the interval ending at the
    sample is forced with the field (k - 1 - j) spec.dt before it (the last one at the
    sample); and k - 1 blocks more for the same times one sample later, the estimate
    each sample makes of the next sample's sub-steps (:class:`ModelSlot`). All blocks
    are on one basis (``kernels.taps`` stacked, (2 k - 1) x rank rows), so that one
    product with the window gives all their coefficients. The kernels are on the
    elevation samples: ``span`` is in samples of ``sample_dt``.
    """

    def __init__(self, model: TimeDomainModel, sample_dt: float, substeps: int = 1):
        spec = model.spec
        w_tune = spec.omega_e
        self.sample_dt, self.substeps = sample_dt, substeps
        self.second_order = SecondOrderForce(model)
        self.span = kernel_span(w_tune, spec.current, spec.hull.radius, spec.g, sample_dt)
        self.band_top = band(w_tune, spec.current, spec.g)[0]
        n, n_hull = model.grid.size, len(model.pressure.points)
        self.parts = (n, n + 2)
        second_order = self.second_order

        def vectors(k, w):
            return np.vstack([model.incident_vectors(k, w), second_order.incident_vectors(k, w)])

        delays = [(substeps - 1 - j) * spec.dt for j in range(substeps)]
        delays += [s - sample_dt for s in delays[:-1]]  # the next sample's sub-steps
        kernels = factor_kernels(design_kernels(
            vectors, w_tune, spec.current, spec.g, spec.fs_condition, sample_dt,
            self.span, self.span, tuple(delays)), blocks=len(delays))
        basis = kernels.basis
        self.kernels = KernelFactors(np.ascontiguousarray(np.vstack([
            basis[:n], model.pressure.force_rows(basis[n:n + n_hull]), basis[n + n_hull:]])),
            kernels.taps)


@dataclass(frozen=True)
class BuiltModel:
    """What the worker builds for a model key; never stepped itself (slots copy its state).

    Attributes
    ----------
    model : TimeDomainModel
        Assembled and factorised.
    coupling : DirectCoupling or None
        The free body's coupling to ``model`` (free body), else None.
    incident : IncidentParts
        Its incident kernels and second-order force, built on ``model``.
    time_step : TimeStepError or None
        The time step's share of its exciting force at the tuning frequency
        (:mod:`cylinder_hydro.time_error`); None for a model without damping zones.
    seconds : float
        Wall time of the build in the worker (s).
    """

    model: TimeDomainModel
    coupling: DirectCoupling | None
    incident: IncidentParts
    time_step: TimeStepError | None
    seconds: float


#: Frequency of the longest wave the node's damping zones are sized for, over the tuning
#: frequency (ModelSpec.zone_frequency): the identified peak the model is tuned to wanders
#: by up to 30 % above a sea's peak, and the sea's force reaches down to 0.7 of its peak,
#: so waves down to about 0.55 of the tuning frequency must leave (docs/free_surface.md).
ZONE_FREQUENCY = 0.6


def substeps(config, w_tune: float) -> int:
    """BEM steps per sample of a model tuned to ``w_tune`` (rad/s, encounter).

    The fewest k that give it ``config.min_steps_per_period`` steps per period:
    k = ceil(min_steps_per_period w_tune time_step / (2 pi)), at least 1.
    """
    per_sample = config.min_steps_per_period * w_tune * config.time_step / (2 * math.pi)
    return max(1, math.ceil(per_sample - 1e-9))


def _spec(config, key: tuple[float, float]) -> ModelSpec:
    return ModelSpec(
        **config.physics.fields(), current=key[0], omega_e=key[1],
        dt=config.time_step / substeps(config, key[1]),
        fs_condition=config.fs_condition, grid=config.grid, damping_zone=config.damping_zone,
        zone_frequency=ZONE_FREQUENCY,
    )


def build_model(config, key: tuple[float, float]) -> BuiltModel:
    """Assemble the model of ``key`` (U m/s, w rad/s), its incident parts, a free body's coupling.

    ``config`` is the estimator's :class:`~cylinder_hydro.loads.EstimatorConfig`. Run in
    the model worker process (:func:`~cylinder_hydro.model_pool.model_worker`): all of it
    takes a good part of a second.
    """
    start = time.perf_counter()
    model = TimeDomainModel(_spec(config, key))
    coupling = DirectCoupling(model) if config.body == "free" else None
    incident = IncidentParts(model, config.time_step, substeps(config, key[1]))
    time_step = time_step_error(model) if model.spec.damping_zone > 0 else None
    return BuiltModel(model, coupling, incident, time_step, time.perf_counter() - start)


def _own_state(model: TimeDomainModel) -> TimeDomainModel:
    """Return a copy of ``model`` sharing its matrices and D1 factors, with its own state."""
    mine = copy.copy(model)
    mine.stepper = copy.copy(model.stepper)
    mine.stepper.reset()  # new state arrays, shared factors
    return mine


class ModelSlot:
    """One model being stepped: its kernels, ramp, forcing buffer, second-order force, motion.

    Made from a `BuiltModel` on the stepping thread at the sample a model is taken into
    use: the slot copies only state (a few arrays of the panel count), so this costs well
    below a sample period (`cylinder-hydro bench`, node switch).

    A free body moves with the model's field (:class:`~cylinder_hydro.body_motion.BodyMotion`):
    each step the motion is solved with the force and the state corrected by its
    radiation, so the one model's potential is incident + diffracted + radiated.
    The incident field comes from the model's :class:`IncidentParts`.

    Parameters
    ----------
    key : tuple of float
        The model's (U m/s, w rad/s).
    built : BuiltModel
        The model built for ``key``.
    ramp_s : float
        Time (s) over which the wave is ramped in from rest.
    """

    def __init__(self, key, built: BuiltModel, ramp_s: float):
        self.key = key
        self.model = model = _own_state(built.model)
        self.ramp_s = ramp_s
        self.steps = 0
        self.forced_steps = 0  # steps with the incident wave, the ramp's clock
        self.age = 0.0  # time (s) forced by the wave: forced_steps x dt
        self._unforced = np.zeros(model.grid.size)
        self.body = None if built.coupling is None else BodyMotion(built.coupling)
        incident = built.incident
        self.second_order = incident.second_order.bound_to(model)
        self.X, self.X_dot = np.zeros(2), np.zeros(2)
        # The start centring's clock (s from the first model's ramp end) and fade (s):
        # a body following another takes both, so a hand-over never cuts it short.
        self.start_clock = -ramp_s
        self.start_fade = START_PERIODS * 2 * math.pi / model.spec.omega_e
        self.span, self.band_top = incident.span, incident.band_top
        self.time_step = built.time_step
        self.kernels = incident.kernels
        self.substeps = incident.substeps
        self._dt, self._sample_dt = model.spec.dt, incident.sample_dt
        # The kernels' values each step, written in place: the forcing on the panels (the
        # model steps with that view), the incident force, the second-order fields, and two
        # entries for the motion that the second-order force completes its input with.
        values = np.empty(self.kernels.basis.shape[0] + 2)
        n, m = incident.parts
        self._incident, self._forcing_values, self._force_values, self._second_values = (
            values[:-2], values[:n], values[n:m], values[m:])
        # The sub-steps before the sample's need no second-order fields: basis rows to m.
        self._first_order, self._first_basis = values[:m], self.kernels.basis[:m]
        self._forced, self._second = False, None  # of the last step
        self._ahead = None  # the last sample's coefficients of this one's sub-steps

    def step(self, coefficients: np.ndarray | None, leader: ModelSlot | None = None,
             tie: float = 0.0) -> np.ndarray:
        """Advance one sample (``substeps`` BEM steps); return F1 (2,) N/m at the sample.

        :meth:`second_order_force` gives F2 at the sample. ``coefficients`` is
        ``kernels.taps`` times the elevation window (m) ``span`` samples on each side of
        the sample stepped, one block of the kernels' rank per sub-step
        (:meth:`~cylinder_hydro.incident_filter.ElevationWindow.coefficients`), or None
        before there is one (the model then steps unforced). F1 is
        the linear force of the unsteady potential on the body: the exciting force of
        the restrained body, and for a free body the force of the coupled field
        (exciting plus radiation by the motion). A free body given a ``leader`` slot
        (already stepped to this sample) follows its motion, ramped in with the wave,
        and past the ramp moves freely, tied to it at weight ``tie`` (0 to 1), on its
        own once that is 0 (:mod:`cylinder_hydro.body_motion`); at a sub-step before the
        sample it follows the leader's motion interpolated to that time
        (:meth:`~cylinder_hydro.body_motion.BodyMotion.at`).
        """
        model = self.model
        self.steps += 1
        self._forced, self._second = coefficients is not None, None
        if coefficients is None:
            self._ahead = None
            for _ in range(self.substeps):
                model.stepper.advance(self._unforced)  # from rest: the body stays at rest
            return np.zeros(2)
        if self.body is not None:
            self.body.mark()  # the motion at the last sample, for a follower's sub-steps
        k, rank = self.substeps, self.kernels.basis.shape[1]
        ahead, self._ahead = self._ahead, coefficients[k * rank:]
        for j in range(k):
            last = j == k - 1
            block = coefficients[j * rank:(j + 1) * rank] if k > 1 else coefficients
            if not last and ahead is not None:
                # Before the sample, the last sample's estimate of this time fades into
                # this one's: at latency 0 each sample's forecast differs from the last
                # one's, and a jump between two sub-steps would reach the pressure's
                # phi_t k times larger than between two samples.
                new = (j + 1) / k
                block = new * block + (1.0 - new) * ahead[j * rank:(j + 1) * rank]
            # As in diffraction_run, the k-th forced step has the ramp at k dt.
            self.forced_steps += 1
            self.age = age = self.forced_steps * self._dt
            gain = 1.0 if age >= self.ramp_s else float(ramp(age, self.ramp_s)[0])
            if gain != 1.0:
                block = block * gain
            if last:
                np.dot(self.kernels.basis, block, out=self._incident)
            else:
                np.dot(self._first_basis, block, out=self._first_order)
            force = model.step_force(self._forcing_values)
            force += self._force_values
            if self.body is not None:
                force = self._move(force, leader, tie, gain, (j + 1) / k)
        return force

    def _move(self, force: np.ndarray, leader: ModelSlot | None, tie: float, gain: float,
              fraction: float) -> np.ndarray:
        """Take the free body's motion at a sub-step; return the coupled force (N/m).

        The sub-step ends ``fraction`` (0 to 1] of the sample interval after the last
        sample.
        """
        follow = None if leader is None or leader.body is None else leader.body
        if follow is None:
            self.start_clock += self._dt
        else:
            before = (1.0 - fraction) * self._sample_dt  # the leader is at the sample
            self.start_clock, self.start_fade = leader.start_clock - before, leader.start_fade
            if fraction < 1.0:
                follow = follow.at(fraction, self._sample_dt)
        start = start_weight(self.start_clock / self.start_fade)
        # Past its ramp a following body moves freely, tied to the leader's at weight
        # ``tie``, and once that is faded out, on its own.
        if gain == 1.0 and not tie:
            follow = None
        force = self.body.step(self.model, force, follow, gain, start,
                               tie if gain == 1.0 else 0.0)
        self.X, self.X_dot = self.body.position, self.body.velocity
        return force

    def second_order_force(self) -> np.ndarray | None:
        """Return F2 (2,) N/m at the step just taken, None after an unforced one.

        Evaluated at its first call after a step, so that a pending slot whose F2 is not
        blended in yet does not evaluate it (its state and motion stay those of the step).
        """
        if self._second is None and self._forced:
            self._second = self.second_order.with_incident(self._second_values, self.X)
        return self._second

    @property
    def ramped(self) -> bool:
        """Whether the ramp is over."""
        return self.age >= self.ramp_s


def make_slot(ramp_periods: float, key: tuple[float, float], built: BuiltModel) -> ModelSlot:
    """Take a built model into use, its wave ramped in over ``ramp_periods`` periods of key[1]."""
    return ModelSlot(key, built, ramp_periods * 2 * math.pi / key[1])


class ModelsStep(NamedTuple):
    """The models' outputs at one sample, the pending model blended in (N/m, m, m/s).

    ``force`` and ``second`` are the first- and second-order forces per metre (``second``
    None without one), ``X`` and ``X_dot`` the free body's motion (zero for a fixed one);
    ``key`` is the (U, w) of the model output (nan, 0 without one), ``ready`` whether the
    active model is forced past its ramp, ``age`` the forced time (s) of the model output;
    ``band_top`` (rad/s) is the pass band's top of the active model stepped, None without.
    """

    force: np.ndarray
    second: np.ndarray | None
    X: np.ndarray
    X_dot: np.ndarray
    key: tuple[float, float]
    ready: bool
    age: float
    band_top: float | None


_NO_MODEL = (math.nan, 0.0)  # the (U, w) without a model


def model_kernels(pool: ModelPool) -> list[tuple[int, np.ndarray]]:
    """Return the kernel span (samples) and factors' taps of the active and pending slots."""
    return [(s.span, s.kernels.taps) for s in (pool.active, pool.pending) if s is not None]


def model_spans(pool: ModelPool) -> list[int]:
    """Return the kernel spans (samples on each side) of the pool's active and pending slots."""
    return [s.span for s in (pool.active, pool.pending) if s is not None]


def step_models(pool: ModelPool, elevation: ElevationWindow) -> ModelsStep:
    """Step the pool's active and pending slots by one sample; blend the pending one in.

    Each slot reads its own span of the elevation window of the longest span stepped,
    through its kernels' fused products
    (:meth:`~cylinder_hydro.incident_filter.ElevationWindow.coefficients`). A free body
    that is pending follows the active one's motion, then moves tied to it, the tie faded
    out over the last TIE_FADE_PERIODS periods of its blend; at the end of its blend the
    pending slot is promoted.
    """
    force, second, key, ready, age, band_top = ZERO, None, _NO_MODEL, False, 0.0, None
    X, X_dot = ZERO, ZERO
    active, pending = pool.active, pool.pending
    span = max(model_spans(pool), default=0)

    def own(slot: ModelSlot) -> np.ndarray | None:  # None while the window is not there
        return elevation.coefficients(slot.kernels.taps, span, span, span - slot.span)

    if active is not None:
        band_top = active.band_top
        coefficients = own(active)
        force = active.step(coefficients)
        second = active.second_order_force()
        key = active.key
        ready, age = coefficients is not None and active.ramped, active.age
        X, X_dot = active.X, active.X_dot
    if pending is not None:
        # A free body follows (then is tied to) the output's motion until it is blended in.
        fade = TIE_FADE_PERIODS * 2 * math.pi / pending.key[1]
        f_new = pending.step(own(pending), active,
                             float(ramp(pool.time_to_take_over(pending), fade)[0]))
        weight = pool.blend_weight(pending)
        if weight > 0.0:
            force = (1.0 - weight) * force + weight * f_new
            X = (1.0 - weight) * X + weight * pending.X
            X_dot = (1.0 - weight) * X_dot + weight * pending.X_dot
            s_new = pending.second_order_force()
            if second is not None and s_new is not None:
                second = (1.0 - weight) * second + weight * s_new
        if weight >= 1.0:
            pool.promote()
            key = pending.key
            age = pending.age
    return ModelsStep(force, second, X, X_dot, key, ready, age, band_top)
