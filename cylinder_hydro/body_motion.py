"""Free-body motion coupled directly to the time-domain model, valid at every frequency.

The body, per metre, sway (index 0) and heave (index 1), obeys

    M X'' + R X = F(t),

with M the body mass, R = R_hs + C the restoring matrix of
:func:`cylinder_hydro.motions.restoring_matrix` plus a soft sway spring (below) and F
the linear force of the total
unsteady potential: incident, diffracted and radiated by X. No added mass or damping
is fitted: the radiation force, with its memory, is the model's own field, right at
every frequency the model resolves (an irregular sea), where eq. (12) of
:mod:`cylinder_hydro.motions` holds the added mass and damping of one frequency.

The stepper's new level is linear in the forcing (:mod:`cylinder_hydro.stepper`): with
the body condition b = X' . n - X . m of the new motion added,

    phi(i+1) = phi0(i+1) + W_phi y,   phi_n(i+1) = phi_n0(i+1) + W_n y,   y = (X, X')(i+1),

phi0 the level stepped with the incident forcing alone and W = D1^-1 E s [b(unit X),
b(unit X')] four columns computed once per model. The force is then
F = F0 + K_x X + K_v X' with constant 2 x 2 matrices. X' and X'' follow from X by the
trapezoidal (Newmark average-acceleration) relations, so each step is one 2 x 2 solve
for X'':

    (M + (R - K_x) dt^2/4 - K_v dt/2) X'' = F0 - (R - K_x) X* + K_v V*,

X* = X + dt X' + dt^2/4 X'', V* = X' + dt/2 X'' of the last level. The added mass is in
K_v (through phi_t of the radiation potential), so the step is implicit in it: a light
body is no harder than a heavy one. The trapezoidal relations put the motion's own
frequency error at (w dt)^2 / 12 (the backward difference of the potential's phi_t
would put it at (w dt)^2 / 3). The stepper's newest level is then corrected by W y, so
that the state, and everything read from it (the second-order force), is the coupled
field's.

The free sway has no restoring force and, at zero frequency, no damping: any impulse
would set it drifting without bound, and the second-order force, linearised in X, would
take the drifted position for a motion. Two centrings act on the sway.

The start. The ramp that starts the first model from rest leaves the free sway a mean
velocity (-6.1 mm/s for a 0.1 m wave at w sqrt(R/g) = 1, 4.5 % of the sway velocity
amplitude). While the ramp and START_PERIODS periods after it last, a stiff centring
takes it out: a spring M (START_SPRING w_tune^2) and a damper on X' low-passed at
START_CUTOFF w_tune, of stiffness M (START_DAMPING w_tune^2) at high frequency; both are
faded out over those periods, slowly enough (weight 1 - r of the ramp r) that the wave
response they modify (up to 7 % more sway amplitude) hands the free mode no impulse.
The published sway is off by that much during the start; the mean velocity left is
0.05 mm/s, the offset 1 mm (docs/irregular.md).

The steady centring, always on: a soft spring k and a damper c on the slow part z of the
sway velocity, z a first-order low-pass of X' at w_f,

    force on the sway = - k X - c z,   z' = w_f (X' - z),

scaled by the centring frequency W = SWAY_CENTRING w_tune, W^2 M the added stiffness at
high frequency, k + c w_f = M W^2. At low frequency the sway carries its added mass as
well: a slow sway's inertia is M_e = mu M, mu = SWAY_INERTIA (2.0 for the half-immersed
circle, fitted to a free decay of the coupled model, 2.2 at 0.4 m/s). The mode of M_e on
this spring and low-passed damper, M_e s^3 + M_e w_f s^2 + M W^2 s + k w_f = 0, has a
triple root at -a, a = W / sqrt(3 mu), with k = M W^2 / 9, w_f = 3 a = sqrt(3 / mu) W,
c w_f = 8/9 M W^2: the rigid-body mode is critically damped, far below the sea, and the
low-pass in the feedback keeps it stable for any c > 0 (Routh), whatever mu is. Of all
spring, damper and low-pass with the same stiffness M W^2 at high frequency, the triple
root decays fastest. At a wave frequency w the centring adds a dynamic stiffness
k + c i w w_f / (w_f + i w): M W^2 (1 - 8/9 w_f^2 / (w_f^2 + w^2)) in phase with X,
1.4 % of M w^2 at the tuning frequency (6.5 % at 0.45 of it), and
8/9 M W^2 w_f w / (w_f^2 + w^2) in quadrature, 0.18 % (1.9 %). W is a compromise: the
slow mode's decay time falls as 1 / W and its excursion for a given impulse as 1 / W,
the cost in the wave band grows as W^2 (docs/irregular.md has the figures).

A model taken into use while another steps (a retuning) starts from rest; its body
follows the stepping model's motion (prescribed, ramped in with the wave), its slow
velocities and the start centring's fade included, so that a switch never restarts
the motion. Past the ramp it moves freely, tied to the leader at a weight ``tie``: a
spring and a damper on the low-passed difference z_t of the sway velocities,

    force on the sway = - tie (k_t (X - X_l) + c_t z_t),   z_t' = w_t (X' - X_l' - z_t),

k_t = M (TIE_SPRING w_tune^2), w_t = TIE_CUTOFF w_tune, c_t w_t = M (TIE_DAMPING
w_tune^2). The weight is 1 until TIE_FADE_PERIODS periods before the end of the blend
and falls smoothly to 0 there, when the old model is dropped. The ramp leaves the new
model a radiation memory of the ramped motion, not of the leader's: released at once,
the difference would reach the free sway as an impulse, its slow mode then decaying by
the steady centring alone. Tied, the difference's slow mode is well damped, at about
0.2 w_tune. The tie also holds the new body's wave response to the leader's, which the
models, tuned apart, give differently (tie forces of 0.3-2.6 N/m rms in the sea of
docs/irregular.md): cut at once, that force, though of wave frequency, hands the slow
mode an impulse; faded out over several periods it hands it little.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import scipy.linalg as la

from .coefficients import ramp
from .model import TimeDomainModel
from .motions import mass_matrix, restoring_matrix

#: Centring frequency W of the free sway over the tuning frequency (see the module
#: docstring): the rigid-body mode is critically damped, its roots at
#: -W / sqrt(3 SWAY_INERTIA), at a cost of a stiffness of at most M W^2 at wave frequency.
SWAY_CENTRING = 0.12
#: The free sway's inertia at low frequency over the body mass M: M + A(0) (the
#: added mass of a slow sway) over M, measured by free decay (module docstring).
SWAY_INERTIA = 2.0
#: The start centring (module docstring), over the tuning frequency w_tune: the spring
#: M (START_SPRING w_tune^2), the damper's low-pass START_CUTOFF w_tune and its
#: high-frequency stiffness M (START_DAMPING w_tune^2), faded out over START_PERIODS
#: periods after the ramp.
START_SPRING, START_CUTOFF, START_DAMPING, START_PERIODS = 0.02, 0.25, 0.1, 8.0
#: The tie of a new model's body to the stepping model's (module docstring), over w_tune:
#: the spring M (TIE_SPRING w_tune^2) on the sway less the leader's, the damper's low-pass
#: TIE_CUTOFF w_tune and its high-frequency stiffness M (TIE_DAMPING w_tune^2).
TIE_SPRING, TIE_CUTOFF, TIE_DAMPING = 0.08, 0.5, 0.4
#: Tuning periods before the end of the blend over which the tie fades out (module
#: docstring).
TIE_FADE_PERIODS = 3.0


def start_weight(faded: float) -> float:
    """Weight (1 to 0) of the start centring, ``faded`` the fraction of its fade gone by.

    Negative during the ramp (weight 1), at least 1 once faded out (weight 0).
    """
    if faded <= 0.0:
        return 1.0
    return float(1.0 - ramp(faded, 1.0)[0])


class DirectCoupling:
    """What couples the motion of a free body to one model: built once, shared by copies.

    Parameters
    ----------
    model : TimeDomainModel
        Assembled and factorised (only its matrices are used, never its state).
    mass : float, optional
        Body mass (kg/m); the displaced water by default.

    Attributes
    ----------
    response_phi, response_phin : np.ndarray of shape (N, 4)
        Change of phi (m^2/s) and phi_n (m/s) at the newest level per unit
        (X_sway, X_heave, X'_sway, X'_heave) (m, m/s).
    force : np.ndarray of shape (2, 4)
        The force (N/m) of that change, [K_x, K_v] (N/m^2, N s/m^2).
    mass, restoring : np.ndarray of shape (2, 2)
        M (kg/m) and R (N/m^2), the sway centring spring k included.
    slow_damping : float
        c (N s/m^2), the steady centring's damper on the slow velocity z.
    slow_cutoff : float
        w_f (rad/s), the low-pass that makes z of X'_sway.
    start_spring, start_damping : float
        The start centring's spring (N/m^2) and damper (N s/m^2) at full weight.
    start_cutoff : float
        Its low-pass (rad/s).
    tie_spring, tie_damping : float
        The tie to a leader's motion: k_t (N/m^2) and c_t (N s/m^2).
    tie_cutoff : float
        Its low-pass w_t (rad/s).
    dt : float
        Time step (s).
    """

    def __init__(self, model: TimeDomainModel, mass: float | None = None):
        spec, st = model.spec, model.stepper
        unit, zero = np.eye(2), np.zeros(2)
        forcing = np.zeros((model.grid.size, 4))
        for j in range(2):
            model.body_forcing(unit[j], zero, forcing[:, j])
            model.body_forcing(zero, unit[j], forcing[:, 2 + j])
        r = st.ops.scale[:, None] * forcing
        self.response_phi = np.ascontiguousarray(la.lu_solve(st.lu, st.E @ r))
        self.response_phin = np.ascontiguousarray(st.ops.P[0] @ self.response_phi + r)
        pressure, rows, d0 = model.pressure, model.pressure.rows, st.ops.dt1[0]
        self.force = np.column_stack([
            pressure.integrate(pressure.pressure(d0 * phi[rows], phi, phin[rows]))
            for phi, phin in zip(self.response_phi.T, self.response_phin.T, strict=True)])
        self.mass = mass_matrix(spec.hull, spec.rho, mass)
        self.restoring = restoring_matrix(model)
        M, w_tune = self.mass[0, 0], spec.omega_e
        centring = M * (SWAY_CENTRING * w_tune) ** 2  # M W^2
        self.restoring[0, 0] += centring / 9
        self.slow_cutoff = math.sqrt(3.0 / SWAY_INERTIA) * SWAY_CENTRING * w_tune
        self.slow_damping = 8 / 9 * centring / self.slow_cutoff
        self.start_spring = START_SPRING * M * w_tune ** 2
        self.start_cutoff = START_CUTOFF * w_tune
        self.start_damping = START_DAMPING * M * w_tune ** 2 / self.start_cutoff
        self.tie_spring = TIE_SPRING * M * w_tune ** 2
        self.tie_cutoff = TIE_CUTOFF * w_tune
        self.tie_damping = TIE_DAMPING * M * w_tune ** 2 / self.tie_cutoff
        self.dt = spec.dt
        dt, Kv = self.dt, self.force[:, 2:]
        self._stiffness = self.restoring - self.force[:, :2]  # R - K_x
        self._damping = Kv
        # A low-pass z by the trapezoidal rule: z(i+1) = p z + q (X' + X'(i+1)),
        # p = (1 - a) / (1 + a), q = a / (1 + a), a = cutoff dt / 2; X'(i+1) = V* + dt/2 X''
        # makes its damping force implicit in X'' as the rest.
        self._slow, self._start, self._tie = (
            ((1 - a) / (1 + a), a / (1 + a)) for a in (
                self.slow_cutoff * dt / 2, self.start_cutoff * dt / 2,
                self.tie_cutoff * dt / 2))
        self._implicit = self.mass + self._stiffness * dt * dt / 4 - Kv * dt / 2
        self._implicit[0, 0] += self.slow_damping * self._slow[1] * dt / 2
        self._solve = np.linalg.inv(self._implicit)


class BodyMotion:
    """The motion of one free body moving with one model's stepper.

    Parameters
    ----------
    coupling : DirectCoupling
        Built for the model this body moves with.
    """

    def __init__(self, coupling: DirectCoupling):
        self.coupling = coupling
        self._state = np.zeros((3, 2))  # X (m), X' (m/s), X'' (m/s^2)
        self.slow_velocity = 0.0  # z (m/s), the steady centring's low-passed X'_sway
        self.start_velocity = 0.0  # (m/s) the start centring's
        self.tie_velocity = 0.0  # (m/s) the tie's low-passed X'_sway less the leader's
        self._relative = 0.0  # (m/s) X'_sway less the leader's, at the last level
        self._y = np.zeros(4)
        self._marked = (np.zeros((3, 2)), 0.0, 0.0)  # mark(): state, slow, start velocity

    @property
    def position(self) -> np.ndarray:
        """X (m), shape (2,) (a copy)."""
        return self._state[0].copy()

    @property
    def velocity(self) -> np.ndarray:
        """X' (m/s), shape (2,) (a copy)."""
        return self._state[1].copy()

    def step(self, model: TimeDomainModel, force0: np.ndarray,
             leader: BodyMotion | None = None, gain: float = 1.0,
             start: float = 0.0, tie: float = 0.0) -> np.ndarray:
        """Take the motion at the model's newest level; return the coupled force (N/m).

        ``model`` has just stepped with the incident forcing alone and ``force0`` (N/m)
        is the force of that level. Free (no ``leader``, or ``tied`` to one): the motion
        solving M X'' + R X = F - (c z + start (k_s X + c_s z_s)
        + k_t (X - X_l) + c_t z_t) e_sway there (the centrings of the module
        docstring, the start's at weight ``start``, the tie to the ``leader``'s motion
        X_l if ``tied``, z_t the low-passed X'_sway less the leader's). Following
        (a ``leader``, not ``tied``): ``gain`` times the ``leader``'s motion and slow
        velocities. The ``leader`` is already stepped to this level. The stepper's
        newest level is corrected by the motion's radiation, and the coupled force
        F0 + K_x X + K_v X' returned.
        """
        c, s = self.coupling, self._state
        if leader is None or tie:
            dt = c.dt
            X = s[0] + dt * s[1] + dt * dt / 4 * s[2]
            V = s[1] + dt / 2 * s[2]
            (p, q), (p_s, q_s), (p_t, q_t) = c._slow, c._start, c._tie
            z = p * self.slow_velocity + q * (s[1, 0] + V[0])  # without X''
            z_s = p_s * self.start_velocity + q_s * (s[1, 0] + V[0])
            rhs = force0 - c._stiffness @ X + c._damping @ V
            rhs[0] -= c.slow_damping * z
            if start or tie:
                k_s, c_s = start * c.start_spring, start * c.start_damping
                rhs[0] -= k_s * X[0] + c_s * z_s
                implicit = c._implicit.copy()
                implicit[0, 0] += k_s * dt * dt / 4 + c_s * q_s * dt / 2
                if tie:
                    k_t, c_t = tie * c.tie_spring, tie * c.tie_damping
                    lead = leader._state[1, 0]
                    z_t = p_t * self.tie_velocity + q_t * (self._relative + V[0] - lead)
                    rhs[0] -= k_t * (X[0] - leader._state[0, 0]) + c_t * z_t
                    implicit[0, 0] += k_t * dt * dt / 4 + c_t * q_t * dt / 2
                s[2] = np.linalg.solve(implicit, rhs)
            else:
                s[2] = c._solve @ rhs
            s[1] = V + dt / 2 * s[2]
            s[0] = X + dt * dt / 4 * s[2]
            self.slow_velocity = z + q * dt / 2 * s[2, 0]
            self.start_velocity = z_s + q_s * dt / 2 * s[2, 0]
            if tie:
                self.tie_velocity = z_t + q_t * dt / 2 * s[2, 0]
                self._relative = s[1, 0] - lead
        else:
            s[:] = gain * leader._state
            self.slow_velocity = gain * leader.slow_velocity
            self.start_velocity = gain * leader.start_velocity
            self.tie_velocity = self._relative = 0.0
        y = self._y
        y[:2], y[2:] = s[0], s[1]
        st = model.stepper
        st.phi[0] += c.response_phi @ y
        st.phin[0] += c.response_phin @ y
        return force0 + c.force @ y

    # A model of several BEM steps per sample (sub-steps) that follows a leader needs the
    # leader's motion between two samples: mark() keeps it at a sample, at() interpolates.

    def mark(self) -> None:
        """Keep the motion now (at a sample) as the start of the next interval (:meth:`at`)."""
        state, _, _ = self._marked
        np.copyto(state, self._state)
        self._marked = (state, self.slow_velocity, self.start_velocity)

    def at(self, fraction: float, interval: float) -> BodyMotion:
        """Return a copy of the motion ``fraction`` (0 to 1) of ``interval`` (s) after the mark.

        To be followed (the ``leader`` of :meth:`step`) at a time between the last
        :meth:`mark` and now, ``interval`` seconds apart: X and X' from the cubic
        through X and X' at both ends (error O(interval^4) in X), X'' and the slow
        velocities linear in time.
        """
        (s0, slow0, start0), s1, f, h = self._marked, self._state, fraction, interval
        out = copy.copy(self)
        out._state = state = np.empty((3, 2))
        # Cubic Hermite basis on [0, 1] and its derivative (per unit of f).
        h00, h10, h01, h11 = (2 * f**3 - 3 * f**2 + 1, f**3 - 2 * f**2 + f,
                              -2 * f**3 + 3 * f**2, f**3 - f**2)
        d00, d10 = 6 * f**2 - 6 * f, 3 * f**2 - 4 * f + 1
        d01, d11 = -d00, 3 * f**2 - 2 * f
        state[0] = h00 * s0[0] + h10 * h * s0[1] + h01 * s1[0] + h11 * h * s1[1]
        state[1] = (d00 * s0[0] + d01 * s1[0]) / h + d10 * s0[1] + d11 * s1[1]
        state[2] = (1 - f) * s0[2] + f * s1[2]
        out.slow_velocity = (1 - f) * slow0 + f * self.slow_velocity
        out.start_velocity = (1 - f) * start0 + f * self.start_velocity
        return out
