"""The implicit time stepper: owns D1 and its LU factorisation.

With phi_n(i+1) = sum_m P_m phi(i+1-m) + sum_m Q_m phi_n(i+1-m) + s f(i+1)
(:mod:`cylinder_hydro.conditions`) substituted into D phi(i+1) = E phi_n(i+1):

    D1 phi(i+1) = sum_{m>=1} D_{m+1} phi(i+1-m) + E (sum_{m>=1} Q_m phi_n(i+1-m) + s f(i+1)),

    D1 = D - E P_0,   D_{m+1} = E P_m,

the paper's eq. (18) (three levels for the first-order scheme, four for the
second-order one).  D1 depends on (U, dt, w) only, so it is factorised once.
With r = s f(i+1) + sum_{m>=1} (P_m phi(i+1-m) + Q_m phi_n(i+1-m)) a step is

    phi(i+1) = D1^-1 E r,   phi_n(i+1) = P_0 phi(i+1) + r.

The default ("folded") path precomputes the dense operator G = D1^-1 E once
(one more N x N solve at assembly), so that a step is one dense product with G
and a few sparse ones; the "lu" path does the product with E and one LU solve
per step, as eq. (18) reads.  Both agree to rounding (docs/benchmarks.md).
The fluid starts from rest: phi = 0 and phi_t = 0.

State layout: the levels live in a ring of rows ``(phi(j), phi_n(j))``, newest
first, so that the newest L levels are one contiguous block (:meth:`Stepper.state`)
and a step neither allocates nor shifts arrays except once every few steps.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as la
import scipy.sparse as sp

from .conditions import BoundaryOperators

try:  # y += A x without allocation or dispatch; scipy's own kernel behind A @ x.
    from scipy.sparse._sparsetools import csr_matvec as _csr_matvec
except ImportError:  # pragma: no cover - private scipy module moved
    _csr_matvec = None

#: Ways to solve a step, see the module docstring.
STEP_PATHS = ("folded", "lu")

#: Spare levels in the ring buffer: the live window is copied back once per this many steps.
_SPARE_LEVELS = 32


def sparse_matvec_add(A: sp.csr_matrix, x: np.ndarray, y: np.ndarray) -> None:
    """Add A @ x to y in place, for a CSR matrix A of float64 (units those of A x)."""
    if _csr_matvec is not None:
        _csr_matvec(A.shape[0], A.shape[1], A.indptr, A.indices, A.data, x, y)
    else:  # pragma: no cover
        y += A @ x


def canonical_csr(A) -> sp.csr_matrix:
    """Return A as canonical CSR with float64 data and sorted indices."""
    A = sp.csr_matrix(A, dtype=float)
    A.sum_duplicates()
    A.sort_indices()
    return A


class Stepper:
    """Advance phi on all panels by one step of D1 phi(i+1) = ... + f(i+1).

    Parameters
    ----------
    D, E : np.ndarray of shape (N, N)
        Influence matrices, see :func:`cylinder_hydro.influence.influence_matrices`.
    operators : BoundaryOperators
        The boundary conditions for the chosen (U, dt, w).
    path : str
        "folded" (default: one dense product with D1^-1 E per step) or "lu"
        (product with E and an LU solve per step).

    Attributes
    ----------
    lu : tuple
        The LU factors of D1 from :func:`scipy.linalg.lu_factor`, kept on both paths.
    phi, phin : np.ndarray of shape (L, N)
        Views of phi (m^2/s) and phi_n (m/s) at the newest L levels, newest first.
    index : int
        Steps taken since rest.
    """

    def __init__(self, D: np.ndarray, E: np.ndarray, operators: BoundaryOperators,
                 path: str = "folded"):
        if path not in STEP_PATHS:
            raise ValueError(f"path must be one of {STEP_PATHS}, not {path!r}")
        self.E = E
        self.ops = operators
        self.path = path
        self.lu = la.lu_factor(D - E @ operators.P[0].toarray(), check_finite=True)
        self.folded = la.lu_solve(self.lu, E, check_finite=False) if path == "folded" else None
        # All history terms as one sparse product over the state rows
        # [phi(i), phi_n(i), phi(i-1), phi_n(i-1), ...] (see :meth:`state`).
        levels = operators.levels
        blocks = []
        for m in range(1, levels):
            blocks += [operators.P[m], operators.Q[m]]
        self._history = canonical_csr(sp.hstack(blocks))
        self._p0 = canonical_csr(operators.P[0])
        self._scale = np.ascontiguousarray(operators.scale, dtype=float)
        self._levels = levels
        self.reset()

    @property
    def size(self) -> int:
        """Number of panels N."""
        return self.E.shape[0]

    def reset(self) -> None:
        """Return to rest: phi = phi_n = 0 at every stored level, time index 0.

        Allocates fresh state and scratch arrays, so a shallow copy of a stepper
        followed by reset() steps independently of the original (shared factors).
        """
        n, levels = self.size, self._levels
        self._ring = np.zeros((levels + _SPARE_LEVELS, 2, n))
        self._pos = _SPARE_LEVELS  # row of the newest level
        self._r = np.empty(n)
        self._rhs = np.empty(n)
        self._view()
        self.index = 0

    def _view(self) -> None:
        window = self._ring[self._pos : self._pos + self._levels]
        self.phi = window[:, 0]  # phi[0] is the newest level
        self.phin = window[:, 1]
        self._state = window.reshape(-1)

    def state(self) -> np.ndarray:
        """Return the newest L levels as one contiguous vector (a view), shape (2 L N,).

        Layout [phi(i), phi_n(i), phi(i-1), phi_n(i-1), ...], i the newest level;
        phi in m^2/s, phi_n in m/s.  Valid until the next step.
        """
        return self._state

    def advance(self, forcing: np.ndarray) -> np.ndarray:
        """Advance one step with forcing f(i+1) of shape (N,); return a view of phi(i+1).

        The view is overwritten by later steps; :meth:`step` returns a copy.
        """
        levels = self._levels
        if self._pos == 0:  # move the live levels (all but the oldest) to the far end
            keep = self._ring[: levels - 1].copy()
            self._pos = self._ring.shape[0] - levels + 1
            self._ring[self._pos :] = keep
        hist = self._ring[self._pos : self._pos + levels - 1].reshape(-1)
        r = self._r
        np.multiply(self._scale, forcing, out=r)
        sparse_matvec_add(self._history, hist, r)
        self._pos -= 1
        new = self._ring[self._pos]
        if self.folded is not None:
            np.dot(self.folded, r, out=new[0])
        else:
            np.dot(self.E, r, out=self._rhs)
            # LAPACK's getrs, as lu_solve calls it, without its checks (several us a step).
            new[0] = la.lapack.dgetrs(self.lu[0], self.lu[1], self._rhs, overwrite_b=True)[0]
        new[1] = r
        sparse_matvec_add(self._p0, new[0], new[1])
        self._view()
        self.index += 1
        return new[0]

    def step(self, forcing: np.ndarray) -> np.ndarray:
        """Advance one step with forcing f(i+1) of shape (N,); return phi(i+1) (m^2/s), a copy."""
        return self.advance(forcing).copy()

    def time_derivative(self, rows: np.ndarray | slice = slice(None)) -> np.ndarray:
        """phi_t (m^2/s^2) at the newest level on ``rows``, by the scheme's backward difference."""
        w = self.ops.dt1
        return np.tensordot(w, self.phi[: len(w), rows], axes=1)
