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

A model taken into use while another steps (a retuning) starts from rest; its body
follows the stepping model's motion (prescribed, ramped in with the wave) until it is
blended in, and moves freely from that state on, so that a switch never restarts the
motion. The free sway has no restoring force and, at zero frequency, no damping: any
impulse (the ramp at the start of the first model, the small mismatch of a new model's
radiation memory at a hand-over) would set it drifting without bound, and the
second-order force, linearised in X, would take the drifted position for a motion. A
soft spring M (SWAY_CENTRING w_tune)^2 keeps that rigid-body mode a bounded oscillation
at 1/20 of the tuning frequency, far below the sea; it changes the sway response at
wave frequency w by (SWAY_CENTRING w_tune / w)^2, 0.25 % at the tuning frequency
(docs/irregular.md).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as la

from .model import TimeDomainModel
from .motions import mass_matrix, restoring_matrix

#: Natural frequency of the soft sway spring over the tuning frequency (see the module
#: docstring): the free sway's rigid-body mode stays bounded, at a cost of
#: (SWAY_CENTRING w_tune / w)^2 in the sway response at wave frequency w.
SWAY_CENTRING = 0.05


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
        M (kg/m) and R (N/m^2).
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
        self.restoring[0, 0] += self.mass[0, 0] * (SWAY_CENTRING * spec.omega_e) ** 2
        self.dt = spec.dt
        dt, Kv = self.dt, self.force[:, 2:]
        self._stiffness = self.restoring - self.force[:, :2]  # R - K_x
        self._damping = Kv
        self._solve = np.linalg.inv(self.mass + self._stiffness * dt * dt / 4 - Kv * dt / 2)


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
        self._y = np.zeros(4)

    @property
    def position(self) -> np.ndarray:
        """X (m), shape (2,) (a copy)."""
        return self._state[0].copy()

    @property
    def velocity(self) -> np.ndarray:
        """X' (m/s), shape (2,) (a copy)."""
        return self._state[1].copy()

    def step(self, model: TimeDomainModel, force0: np.ndarray,
             leader: BodyMotion | None = None, gain: float = 1.0) -> np.ndarray:
        """Take the motion at the model's newest level; return the coupled force (N/m).

        ``model`` has just stepped with the incident forcing alone and ``force0`` (N/m)
        is the force of that level. Free (``leader`` None): the motion solving
        M X'' + R X = F there. Following: ``gain`` times the ``leader``'s motion
        (already stepped to this level). The stepper's newest level is corrected by the
        motion's radiation, and the coupled force F0 + K_x X + K_v X' returned.
        """
        c, s = self.coupling, self._state
        if leader is None:
            dt = c.dt
            X = s[0] + dt * s[1] + dt * dt / 4 * s[2]
            V = s[1] + dt / 2 * s[2]
            s[2] = c._solve @ (force0 - c._stiffness @ X + c._damping @ V)
            s[1] = V + dt / 2 * s[2]
            s[0] = X + dt * dt / 4 * s[2]
        else:
            s[:] = gain * leader._state
        y = self._y
        y[:2], y[2:] = s[0], s[1]
        st = model.stepper
        st.phi[0] += c.response_phi @ y
        st.phin[0] += c.response_phin @ y
        return force0 + c.force @ y
