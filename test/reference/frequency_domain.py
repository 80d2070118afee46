"""Frequency-domain reference for the half-immersed circular cylinder at U = 0.

An independent yardstick for the time-domain solver: Ursell's multipole
expansion (Ursell 1949 for heave; the antisymmetric sway problem likewise),
deep water, 2D, per metre of cylinder length. It imports nothing of
cylinder_hydro.

Geometry and conventions
------------------------
- x horizontal (the incident wave travels to +x), z up, still water z = 0,
  centre of the circle at the origin, radius R, draft R. Mode 1 is sway (x),
  mode 3 heave (z).
- Time factor e^{+i w t}: a complex amplitude X stands for Re[X e^{i w t}].
  The incident elevation is a cos(w t - k x) = Re[a e^{i(w t - k x)}] with
  k = w^2 / g, so its potential is Re[(i g a / w) e^{k z} e^{-i k x} e^{i w t}]
  (from g zeta = -phi_t on z = 0). Phases of forces and motions are relative
  to the incident elevation at x = 0.
- Pressure p = -rho phi_t = -i w rho phi. Force on the body
  F_j = -int p n_j ds with n the unit normal out of the body into the fluid,
  positive along +x (j = 1) and +z (j = 3).
- Radiation force F_j = -A_jj X_j'' - B_jj X_j'. The couplings A13, B13 vanish
  at U = 0 by symmetry and are not returned.
- Reflection and transmission: far upstream (x -> -inf) the elevation is
  Re[a (e^{i(w t - k x)} + R_c e^{i(w t + k x)})], far downstream
  (x -> +inf) it is Re[a T_c e^{i(w t - k x)}] (total field, incident
  included), both referred to x = 0 by the far-field form. For the free body
  the radiated waves of its motion are included.
- Mean drift force along +x (far field, Maruo / Longuet-Higgins):
  0.5 rho g a^2 |R_c|^2, reported per a^2.
- The free body has mass rho pi R^2 / 2 (the displaced water), heave
  stiffness 2 rho g R, no sway stiffness, and is restrained in roll.

Method (nondimensional, lengths in units of R, nu = K R = w^2 R / g)
---------------------------------------------------------------------
Polar angle theta from the downward vertical: x = r sin(theta),
z = -r cos(theta); the wetted hull is r = 1, |theta| < pi/2. Every basis
function below is harmonic in the fluid and satisfies nu phi - phi_z = 0 on
z = 0; only the first of each family carries waves.

- Wave source (symmetric), outgoing for e^{+i w t}:
  S = PV int_0^inf e^{k z} cos(k x) / (k - nu) dk - i pi e^{nu z} cos(nu x),
  -> -i pi e^{nu z} e^{-i nu |x|} as |x| -> inf. The principal-value part is
  Re F with F(zeta) = e^{-nu zeta} [E1(nu zeta) - 2 Shi(nu zeta)] and
  zeta = -z - i x (E1 exponential integral, Shi hyperbolic sine integral).
- Wave dipole (antisymmetric): D = -dS/dx,
  -> nu pi sgn(x) e^{nu z} e^{-i nu |x|}.
- Wave-free multipoles, m >= 1:
  symmetric   cos(2m theta) / r^2m     + nu / (2m - 1) cos((2m-1) theta) / r^(2m-1),
  antisymm.   sin((2m+1) theta) / r^(2m+1) + nu / (2m) sin(2m theta) / r^2m.

The body condition d(phi)/dr = g(theta) on r = 1 is imposed by a symmetric
(Ritz-Trefftz) Galerkin projection: for every basis function phi_i,
int phi_i (d(phi)/dr - g) d(theta) = 0. Because each basis function meets the
free-surface and radiation conditions exactly, the matrix
int phi_i d(phi_j)/dr d(theta) is symmetric by Green's theorem, and the force
integrals int phi g d(theta) are stationary (their error is quadratic in the
body-condition error). Far-field amplitudes are read from the source and
dipole coefficients; they are first order in that error and therefore the
honest measure of convergence in the energy checks. Multipoles have no
irregular frequencies.

The matched waterline corner (90 degrees, Neumann against Robin) limits the
expansion to algebraic convergence, which is why about 40 multipoles per
family are used; test_reference_frequency_domain.py demonstrates the
convergence and the energy, reciprocity and limit checks.

Derived relations used (per unit velocity, nondimensional potential phi_j,
far field phi_j -> A_j^{+-} e^{nu z} e^{-+ i nu x} as x -> +-inf):
- A_jj = -rho R^2 Re I_j, B_jj = rho w R^2 Im I_j, I_j = int phi_j n_j d(theta).
- Radiated energy: B_jj = rho w R^2 (|A_j^+|^2 + |A_j^-|^2) / 2, i.e.
  B_jj = rho g^2 |zeta_j / X_j|^2 / w^3 with the radiated wave amplitude
  |zeta_j / X_j| = nu |A_j^{+-}| per unit motion amplitude on each side.
- Haskind-Newman, far-field form: F_j / a = i rho g R A_j^- (the wave the
  mode radiates towards the oncoming wave). The hull-integral form of Haskind
  is algebraically identical to the direct force under a symmetric Galerkin
  scheme, so only the far-field form is an independent check.
- Direct: F_j / a = -rho g R int (psi_I + psi_D) n_j d(theta), where
  psi_I = e^{nu z} e^{-i nu x} and psi_D is the diffraction solution with
  d(psi_D)/dr = -d(psi_I)/dr on r = 1.
"""

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.special import exp1, shichi

DEFAULT_MULTIPOLES = 40


def _f_and_derivatives(x, z, nu):
    """Return F, F', F'' of zeta = -z - i x (nondimensional, nu = K R > 0).

    F(zeta) = e^{-nu zeta} [E1(nu zeta) - 2 Shi(nu zeta)] is the analytic
    completion of PV int_0^inf e^{-k zeta} / (k - nu) dk; with F' = -nu F -
    1/zeta (E1' and Shi' combine to e^{+nu zeta} / zeta).
    """
    zeta = -np.asarray(z, dtype=float) - 1j * np.asarray(x, dtype=float)
    w = nu * zeta
    shi, _ = shichi(w)
    f = np.exp(-w) * (exp1(w) - 2.0 * shi)
    f1 = -nu * f - 1.0 / zeta
    f2 = -nu * f1 + 1.0 / zeta**2
    return f, f1, f2


def wave_source(x, z, nu):
    """Outgoing 2D deep-water wave source at the origin (nondimensional).

    Parameters
    ----------
    x, z : array_like
        Field point in units of R, z <= 0 and (x, z) != (0, 0).
    nu : float
        K R = w^2 R / g, > 0.

    Returns
    -------
    (phi, phi_x, phi_z) : complex ndarrays
        S = PV int_0^inf e^{kz} cos(kx) / (k - nu) dk - i pi e^{nu z} cos(nu x)
        and its gradient. Near the origin S ~ -ln r; far away
        S -> -i pi e^{nu z} e^{-i nu |x|} (outgoing for e^{+i w t}).
    """
    x = np.asarray(x, dtype=float)
    z = np.asarray(z, dtype=float)
    f, f1, _ = _f_and_derivatives(x, z, nu)
    ez = np.exp(nu * z)
    phi = f.real - 1j * np.pi * ez * np.cos(nu * x)
    # d/dx of G(zeta) is -i G', d/dz is -G'.
    phi_x = f1.imag + 1j * np.pi * nu * ez * np.sin(nu * x)
    phi_z = -f1.real - 1j * np.pi * nu * ez * np.cos(nu * x)
    return phi, phi_x, phi_z


def wave_dipole(x, z, nu):
    """Outgoing horizontal wave dipole D = -dS/dx (nondimensional).

    Same arguments as wave_source. Near the origin D ~ x / r^2; far away
    D -> nu pi sgn(x) e^{nu z} e^{-i nu |x|}. Returns (phi, phi_x, phi_z).
    """
    x = np.asarray(x, dtype=float)
    z = np.asarray(z, dtype=float)
    _, f1, f2 = _f_and_derivatives(x, z, nu)
    ez = np.exp(nu * z)
    phi = -f1.imag - 1j * np.pi * nu * ez * np.sin(nu * x)
    phi_x = f2.real - 1j * np.pi * nu**2 * ez * np.cos(nu * x)
    phi_z = f2.imag - 1j * np.pi * nu**2 * ez * np.sin(nu * x)
    return phi, phi_x, phi_z


def multipole(order, x, z, nu):
    """Wave-free multipole of the given order >= 2 (nondimensional, real).

    Even order 2m (symmetric in x):
    cos(2m t) / r^2m + nu / (2m - 1) cos((2m - 1) t) / r^(2m-1);
    odd order 2m + 1 (antisymmetric):
    sin((2m+1) t) / r^(2m+1) + nu / (2m) sin(2m t) / r^2m;
    t the angle from the downward vertical. Each satisfies
    nu phi - phi_z = 0 on z = 0 and decays without waves.
    """
    if order < 2:
        raise ValueError("multipole order must be >= 2")
    x = np.asarray(x, dtype=float)
    z = np.asarray(z, dtype=float)
    r = np.hypot(x, z)
    t = np.arctan2(x, -z)
    if order % 2 == 0:
        return np.cos(order * t) / r**order + nu / (order - 1) * np.cos(
            (order - 1) * t) / r ** (order - 1)
    return np.sin(order * t) / r**order + nu / (order - 1) * np.sin(
        (order - 1) * t) / r ** (order - 1)


def body_basis(nu, theta, n_multipoles):
    """Basis potentials and their radial derivatives on the hull r = 1.

    Parameters
    ----------
    nu : float
        K R = w^2 R / g, > 0.
    theta : ndarray of shape (n,)
        Angles from the downward vertical, |theta| <= pi / 2.
    n_multipoles : int
        Wave-free multipoles per family.

    Returns
    -------
    (sym, sym_r, anti, anti_r) : complex ndarrays of shape (n, n_multipoles + 1)
        Column 0 is the wave source (sym) or dipole (anti), columns 1.. the
        multipoles of order 2m (sym) or 2m + 1 (anti), m = 1..n_multipoles;
        *_r is d/dr, r measured out of the body into the fluid.
    """
    theta = np.asarray(theta, dtype=float)
    x, z = np.sin(theta), -np.cos(theta)
    s, s_x, s_z = wave_source(x, z, nu)
    d, d_x, d_z = wave_dipole(x, z, nu)
    m = np.arange(1, n_multipoles + 1)
    t = theta[:, None]
    # On r = 1 the radial derivative of r^-n f(n t) is -n f(n t).
    sym = np.cos(2 * m * t) + nu / (2 * m - 1) * np.cos((2 * m - 1) * t)
    sym_r = -2 * m * np.cos(2 * m * t) - nu * np.cos((2 * m - 1) * t)
    anti = np.sin((2 * m + 1) * t) + nu / (2 * m) * np.sin(2 * m * t)
    anti_r = -(2 * m + 1) * np.sin((2 * m + 1) * t) - nu * np.sin(2 * m * t)
    return (np.column_stack([s, sym]), np.column_stack([x * s_x + z * s_z, sym_r]),
            np.column_stack([d, anti]), np.column_stack([x * d_x + z * d_z, anti_r]))


@lru_cache(maxsize=8)
def _quarter_rule(n):
    """Gauss-Legendre nodes and weights on 0 < theta < pi/2 (rad)."""
    t, w = np.polynomial.legendre.leggauss(n)
    return 0.25 * np.pi * (t + 1.0), 0.25 * np.pi * w


def sway_hull_potential(nondim_omega, theta, n_multipoles=DEFAULT_MULTIPOLES):
    """Sway radiation potential per unit velocity on the hull, nondimensional (complex).

    phi_1 / (R X1'), X1' the sway velocity amplitude, at angles ``theta`` from the
    downward vertical (|theta| <= pi / 2; pi / 2 is the downstream waterline); the same
    Galerkin solution as :func:`solve`.
    """
    nu = float(nondim_omega) ** 2
    nodes, weight = _quarter_rule(4 * n_multipoles + 80)
    _, _, anti, anti_r = body_basis(nu, nodes, n_multipoles)
    matrix = np.einsum("qi,q,qj->ij", anti, 2.0 * weight, anti_r, optimize=False)
    rhs = np.einsum("qi,q,q->i", anti, 2.0 * weight, np.sin(nodes), optimize=False)
    _, _, at, _ = body_basis(nu, np.asarray(theta, dtype=float), n_multipoles)
    return at @ np.linalg.solve(matrix, rhs)


@dataclass(frozen=True)
class FrequencyDomainResult:
    """Reference quantities at one frequency, SI, per metre of length.

    Complex amplitudes follow Re[X e^{+i w t}], phases relative to the
    incident elevation a cos(w t - k x) at x = 0 (see the module docstring).
    """

    nondim_omega: float  #: w sqrt(R / g) (-)
    omega: float  #: w (rad/s)
    wavenumber: float  #: k = w^2 / g (1/m)
    radius: float  #: R (m)
    rho: float  #: density (kg/m^3)
    g: float  #: gravity (m/s^2)
    n_multipoles: int  #: wave-free multipoles per family (-)
    added_mass_sway: float  #: A11 (kg/m)
    added_mass_heave: float  #: A33 (kg/m)
    damping_sway: float  #: B11 from the pressure (kg/(m s))
    damping_heave: float  #: B33 from the pressure (kg/(m s))
    damping_sway_far_field: float  #: B11 from the radiated waves (kg/(m s))
    damping_heave_far_field: float  #: B33 from the radiated waves (kg/(m s))
    radiated_wave_sway: tuple  #: (x->-inf, x->+inf) elevation per sway amplitude (m/m)
    radiated_wave_heave: tuple  #: (x->-inf, x->+inf) elevation per heave amplitude (m/m)
    exciting_force_sway: complex  #: F1 / a, diffraction pressure (N/m per m)
    exciting_force_heave: complex  #: F3 / a, diffraction pressure (N/m per m)
    exciting_force_sway_haskind: complex  #: F1 / a, Haskind far field (N/m per m)
    exciting_force_heave_haskind: complex  #: F3 / a, Haskind far field (N/m per m)
    reflection_fixed: complex  #: R_c of the restrained body (-)
    transmission_fixed: complex  #: T_c of the restrained body (-)
    reflection_free: complex  #: R_c of the freely floating body (-)
    transmission_free: complex  #: T_c of the freely floating body (-)
    rao_sway: complex  #: X1 / a of the free body (m/m)
    rao_heave: complex  #: X3 / a of the free body (m/m)
    drift_force_fixed: float  #: mean drift force / a^2, restrained (N/m per m^2)
    drift_force_free: float  #: mean drift force / a^2, free (N/m per m^2)
    mass: float  #: body mass rho pi R^2 / 2 (kg/m)
    heave_stiffness: float  #: 2 rho g R (N/m per m)

    @property
    def added_mass_coefficient_sway(self):
        """A11 / (rho pi R^2 / 2) (-)."""
        return self.added_mass_sway / self.mass

    @property
    def added_mass_coefficient_heave(self):
        """A33 / (rho pi R^2 / 2) (-)."""
        return self.added_mass_heave / self.mass

    @property
    def damping_coefficient_sway(self):
        """B11 / (rho pi R^2 / 2 * w) (-)."""
        return self.damping_sway / (self.mass * self.omega)

    @property
    def damping_coefficient_heave(self):
        """B33 / (rho pi R^2 / 2 * w) (-)."""
        return self.damping_heave / (self.mass * self.omega)


def solve(nondim_omega, radius=1.0, rho=1025.0, g=9.81, n_multipoles=DEFAULT_MULTIPOLES,
          n_quadrature=None):
    """Solve radiation, diffraction and free motion at one frequency.

    Parameters
    ----------
    nondim_omega : float
        w sqrt(R / g) (-), > 0; about 0.2 to 2 is the intended range, the
        method itself works well beyond it.
    radius : float
        R (m).
    rho : float
        Water density (kg/m^3).
    g : float
        Gravity (m/s^2).
    n_multipoles : int
        Wave-free multipoles per symmetry family; 40 converges every output
        to better than 1e-5 relative for w sqrt(R/g) <= 2.
    n_quadrature : int or None
        Gauss-Legendre points on the quarter circle; default 4 n + 80, which
        resolves products of the highest multipoles.

    Returns
    -------
    FrequencyDomainResult
    """
    if not nondim_omega > 0.0:
        raise ValueError("nondim_omega must be positive")
    nu = float(nondim_omega) ** 2
    omega = nondim_omega * np.sqrt(g / radius)
    n_q = 4 * n_multipoles + 80 if n_quadrature is None else n_quadrature
    theta, weight = _quarter_rule(n_q)
    weight = 2.0 * weight  # both halves of the hull, by symmetry of every integrand
    sym, sym_r, anti, anti_r = body_basis(nu, theta, n_multipoles)

    x, z = np.sin(theta), -np.cos(theta)
    n_x, n_z = x, z  # unit normal out of the body = radial unit vector
    ez = np.exp(nu * z)
    # psi_I = e^{nu z} e^{-i nu x} split into its symmetric and antisymmetric parts.
    inc_s = ez * np.cos(nu * x)
    inc_a = -1j * ez * np.sin(nu * x)
    inc_s_r = nu * ez * (-x * np.sin(nu * x) + z * np.cos(nu * x))
    inc_a_r = -1j * nu * ez * (x * np.cos(nu * x) + z * np.sin(nu * x))

    # Products by einsum, not @: they are tiny, and threaded BLAS on a busy machine
    # made them 30 times slower.
    def galerkin(values, normal, data):
        # Symmetric Galerkin: int phi_i (d phi / dr - g) = 0 for every basis function.
        matrix = np.einsum("qi,q,qj->ij", values, weight, normal, optimize=False)
        rhs = np.einsum("qi,q,qk->ik", values, weight, data, optimize=False)
        return np.linalg.solve(matrix, rhs)

    c_s = galerkin(sym, sym_r, np.column_stack([n_z, -inc_s_r]))
    c_a = galerkin(anti, anti_r, np.column_stack([n_x, -inc_a_r]))
    phi3, phi_ds = np.einsum("qi,ik->kq", sym, c_s, optimize=False)
    phi1, phi_da = np.einsum("qi,ik->kq", anti, c_a, optimize=False)

    # Radiation: pressure integrals and far-field amplitudes per unit velocity.
    i33 = np.sum(weight * phi3 * n_z)
    i11 = np.sum(weight * phi1 * n_x)
    a_heave = -1j * np.pi * c_s[0, 0]  # same on both sides
    a_sway = nu * np.pi * c_a[0, 0]  # at x -> +inf; minus that at x -> -inf
    scale_a = rho * radius**2
    scale_b = rho * omega * radius**2

    # Diffraction: direct pressure integration, Haskind from A_j^-.
    scale_f = rho * g * radius
    f_heave = -scale_f * np.sum(weight * (inc_s + phi_ds) * n_z)
    f_sway = -scale_f * np.sum(weight * (inc_a + phi_da) * n_x)
    f_heave_h = 1j * scale_f * a_heave
    f_sway_h = 1j * scale_f * (-a_sway)
    ad_s = -1j * np.pi * c_s[0, 1]
    ad_a = nu * np.pi * c_a[0, 1]
    refl_fixed = ad_s - ad_a
    trans_fixed = 1.0 + ad_s + ad_a

    # Free body, restrained in roll: uncoupled sway and heave at U = 0.
    a11, a33 = -scale_a * i11.real, -scale_a * i33.real
    b11, b33 = scale_b * i11.imag, scale_b * i33.imag
    mass = 0.5 * rho * np.pi * radius**2
    c33 = 2.0 * rho * g * radius
    rao_heave = f_heave / (c33 - omega**2 * (mass + a33) + 1j * omega * b33)
    rao_sway = f_sway / (-omega**2 * (mass + a11) + 1j * omega * b11)
    # Radiated potential i w X R A_j over the incident amplitude i g a / w: nu (X/a) A_j.
    refl_free = refl_fixed + nu * (rao_heave * a_heave - rao_sway * a_sway)
    trans_free = trans_fixed + nu * (rao_heave * a_heave + rao_sway * a_sway)

    return FrequencyDomainResult(
        nondim_omega=float(nondim_omega), omega=float(omega), wavenumber=float(omega**2 / g),
        radius=float(radius), rho=float(rho), g=float(g), n_multipoles=int(n_multipoles),
        added_mass_sway=float(a11), added_mass_heave=float(a33),
        damping_sway=float(b11), damping_heave=float(b33),
        damping_sway_far_field=float(scale_b * abs(a_sway) ** 2),
        damping_heave_far_field=float(scale_b * abs(a_heave) ** 2),
        radiated_wave_sway=(complex(-nu * a_sway), complex(nu * a_sway)),
        radiated_wave_heave=(complex(nu * a_heave), complex(nu * a_heave)),
        exciting_force_sway=complex(f_sway), exciting_force_heave=complex(f_heave),
        exciting_force_sway_haskind=complex(f_sway_h),
        exciting_force_heave_haskind=complex(f_heave_h),
        reflection_fixed=complex(refl_fixed), transmission_fixed=complex(trans_fixed),
        reflection_free=complex(refl_free), transmission_free=complex(trans_free),
        rao_sway=complex(rao_sway), rao_heave=complex(rao_heave),
        drift_force_fixed=float(0.5 * rho * g * abs(refl_fixed) ** 2),
        drift_force_free=float(0.5 * rho * g * abs(refl_free) ** 2),
        mass=float(mass), heave_stiffness=float(c33),
    )


def table(nondim_omegas=None, **kwargs):
    """Return the reference table as text (nondimensional, R-independent).

    Columns: A/(rho pi R^2/2), B/(rho pi R^2/2 w), F/(rho g R a) as re/im,
    RAO re/im, R_c and T_c re/im, drift / (0.5 rho g a^2). kwargs go to solve.
    """
    if nondim_omegas is None:
        nondim_omegas = np.round(np.arange(0.4, 1.5001, 0.1), 10)
    rows = [solve(w, **kwargs) for w in nondim_omegas]

    def cplx(v):
        return f"{v.real:+.5f} {v.imag:+.5f}"

    out = ["w*sqrt(R/g)  A11/m    B11/(m w)  A33/m    B33/(m w)   (m = rho pi R^2 / 2)"]
    for r in rows:
        out.append(f"{r.nondim_omega:10.2f}  {r.added_mass_coefficient_sway:.5f}  "
                   f"{r.damping_coefficient_sway:.5f}    {r.added_mass_coefficient_heave:.5f}  "
                   f"{r.damping_coefficient_heave:.5f}")
    out.append("")
    out.append("w*sqrt(R/g)  F1/(rho g R a) re im  F3/(rho g R a) re im  "
               "X1/a re im          X3/a re im")
    for r in rows:
        s = r.rho * r.g * r.radius
        out.append(f"{r.nondim_omega:10.2f}  {cplx(r.exciting_force_sway / s)}  "
                   f"{cplx(r.exciting_force_heave / s)}  {cplx(r.rao_sway)}  "
                   f"{cplx(r.rao_heave)}")
    out.append("")
    out.append("w*sqrt(R/g)  R fixed re im        T fixed re im        R free re im         "
               "T free re im         drift/(0.5 rho g a^2) fixed free")
    for r in rows:
        d = 0.5 * r.rho * r.g
        out.append(f"{r.nondim_omega:10.2f}  {cplx(r.reflection_fixed)}  "
                   f"{cplx(r.transmission_fixed)}  {cplx(r.reflection_free)}  "
                   f"{cplx(r.transmission_free)}  {r.drift_force_fixed / d:.5f} "
                   f"{r.drift_force_free / d:.5f}")
    return "\n".join(out)


if __name__ == "__main__":
    print(table())


def relative_errors(result, nondim_omega: float) -> dict:
    """Relative errors of a solver's A11, A33, B11, B33, F1, F3 against this reference.

    ``result`` has ``added_mass`` and ``damping`` of shape (2, 2) (sway, heave) and a
    complex ``exciting`` of shape (2,), in SI units per metre and exp(+i w t), at
    w sqrt(R / g) = ``nondim_omega`` (R = 1 m, the defaults of `solve`).
    """
    ref = solve(nondim_omega)
    pairs = {
        "A11": (result.added_mass[0, 0], ref.added_mass_sway),
        "A33": (result.added_mass[1, 1], ref.added_mass_heave),
        "B11": (result.damping[0, 0], ref.damping_sway),
        "B33": (result.damping[1, 1], ref.damping_heave),
        "F1": (result.exciting[0], ref.exciting_force_sway),
        "F3": (result.exciting[1], ref.exciting_force_heave),
    }
    return {k: abs(a - b) / abs(b) for k, (a, b) in pairs.items()}
