"""The discrete-parameter model in 3-1-3 Euler angles, derived symbolically (sympy).

Nothing here is typed from the paper's equations of motion: the equations are
*derived* from the kinetic energy by Lagrange's equations, and the paper's printed
equations are transcribed separately (:func:`paper_printed_equations`) only to be
compared with the derivation (:func:`compare_with_paper`), which shows exactly
which printed terms are wrong.

Generalized coordinates (SI: rad, rad/s, rad/s^2)

    q = (phi, theta, psi, alpha)
        phi    precession about inertial Z
        theta  nutation (angle between body z and inertial Z)
        psi    spin about body z
        alpha  slug trailing-edge angle from body x (relative to the ring)

Body rates of the 3-1-3 sequence R = Rz(phi) Rx(theta) Rz(psi) (body to inertial):

    wx = phi' sin(theta) sin(psi) + theta' cos(psi)
    wy = phi' sin(theta) cos(psi) - theta' sin(psi)
    wz = psi' + phi' cos(theta)

Kinetic energy (J), docs/model.md §4.2 and §4.6, f = 0 (``paper``) or 1 (``full``):

    T = (B + Ix) wx^2/2 + (C + Iy) wy^2/2 + A wz^2/2 + Iz (wz + alpha')^2/2 - f Pxy wx wy

with the slug's thin-ring moments Ix(alpha), Iy(alpha), Pxy(alpha) and constant Iz
(kg m^2). Momenta: h = dT/dw (body axes, kg m^2/s), p_alpha = dT/dalpha' =
Iz (wz + alpha'). Lagrange's equations, one per coordinate:

    d/dt(dT/dq_k') - dT/dq_k = Q_k,   Q_alpha = -K sign(alpha') |alpha'|^(7/4),
    Q_phi = Q_theta = Q_psi = 0        (K in N m s^(7/4), Blasius friction).

For the rotation coordinates these are the body Euler equations projected on the
Euler-angle directions, E_q = M^T (dh/dt + w x h) with M = dw/dq' (3 x 3); the
paper prints the unprojected form dh/dt + w x h = 0 written in Euler angles, so
the comparison uses M^-T E.

**Singularity.** det M = -sin(theta): at theta = 0 (or pi) phi and psi turn about
the same axis, the mass matrix of the Euler-angle equations is singular and the
rates phi', psi' are undefined. That is exactly where the AMAPS motion ends, so
this form is for display and cross-checks away from theta = 0; integrate
:mod:`analytic.discrete_model` (body momenta, singularity-free) instead.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import sympy as sp

from analytic import discrete_model as dm
from analytic import slug

FIDELITIES = dm.FIDELITIES

# ------------------------------------------------------------------ symbols
PHI, THETA, PSI, ALPHA = sp.symbols("phi theta psi alpha", real=True)
Q_SYMS = (PHI, THETA, PSI, ALPHA)
QD_SYMS = sp.symbols("phidot thetadot psidot alphadot", real=True)
QDD_SYMS = sp.symbols("phiddot thetaddot psiddot alphaddot", real=True)
COORD_NAMES = ("phi", "theta", "psi", "alpha")

A, B, C = sp.symbols("A B C", positive=True)
"""Rigid-assembly principal moments (z major, x intermediate, y minor), kg m^2."""
IZ = sp.Symbol("I_z", positive=True)
"""Slug moment about body z, rho S beta R^3, kg m^2 (independent of alpha)."""
K = sp.Symbol("K", positive=True)
"""Blasius coefficient of Q_alpha = -K sign(a')|a'|^(7/4), N m s^(7/4)."""
IX_F, IY_F, PXY_F = sp.Function("I_x"), sp.Function("I_y"), sp.Function("P_xy")
"""The slug's alpha-dependent moments, kept generic for display and comparison."""
SCALE, BETA = sp.symbols("s beta", positive=True)
"""Thin-ring factor s = rho S R^3 / 4 (kg m^2) and slug span beta (rad)."""
WX, WY, WZ = sp.symbols("omega_x omega_y omega_z", real=True)

# Symbols of the Blasius friction law and of the paper's printed coefficient.
RHO, NU, RING_R, TUBE_D, WET_P = sp.symbols("rho nu R D P", positive=True)


def _ddt(expr):
    """Total time derivative of an expression in (q, q') by the chain rule (q'' symbols)."""
    return (sum(sp.diff(expr, a) * b for a, b in zip(Q_SYMS, QD_SYMS, strict=True))
            + sum(sp.diff(expr, a) * b for a, b in zip(QD_SYMS, QDD_SYMS, strict=True)))


def _flag(fidelity: str) -> int:
    if fidelity not in FIDELITIES:
        raise ValueError(f"unknown fidelity {fidelity!r}; choose one of {', '.join(FIDELITIES)}")
    return 1 if fidelity == "full" else 0


def angular_velocity():
    """(wx, wy, wz) of the 3-1-3 angles, rad/s, as sympy expressions in (q, q')."""
    phid, thetad, psid, _ = QD_SYMS
    wx = phid * sp.sin(THETA) * sp.sin(PSI) + thetad * sp.cos(PSI)
    wy = phid * sp.sin(THETA) * sp.cos(PSI) - thetad * sp.sin(PSI)
    wz = psid + phid * sp.cos(THETA)
    return wx, wy, wz


def rate_matrix() -> sp.Matrix:
    """M = d(wx, wy, wz)/d(phi', theta', psi'); w = M (phi', theta', psi'); det M = -sin(theta)."""
    w = angular_velocity()
    return sp.Matrix(3, 3, lambda i, j: sp.diff(w[i], QD_SYMS[j]))


def kinetic_energy_in_rates(fidelity: str = "paper"):
    """T(w, alpha', alpha) in J with generic Ix, Iy, Pxy (module docstring)."""
    f = _flag(fidelity)
    ad = QD_SYMS[3]
    return ((B + IX_F(ALPHA)) * WX**2 / 2 + (C + IY_F(ALPHA)) * WY**2 / 2 + A * WZ**2 / 2
            + IZ * (WZ + ad) ** 2 / 2 - f * PXY_F(ALPHA) * WX * WY)


def _to_angles(expr):
    wx, wy, wz = angular_velocity()
    return expr.subs({WX: wx, WY: wy, WZ: wz}, simultaneous=True)


def kinetic_energy(fidelity: str = "paper"):
    """T(q, q') in J: :func:`kinetic_energy_in_rates` with w written in Euler angles."""
    return _to_angles(kinetic_energy_in_rates(fidelity))


def momenta(fidelity: str = "paper"):
    """(hx, hy, hz, p_alpha): h = dT/dw (kg m^2/s, body axes), p_alpha = dT/dalpha', in (q, q').

    For ``paper``: hx = (B + Ix) wx, hy = (C + Iy) wy, hz = A wz + Iz (wz + alpha');
    ``full`` adds -Pxy wy to hx and -Pxy wx to hy.
    """
    t_w = kinetic_energy_in_rates(fidelity)
    out = [sp.diff(t_w, w) for w in (WX, WY, WZ)] + [sp.diff(t_w, QD_SYMS[3])]
    return tuple(_to_angles(e) for e in out)


def friction_torque(alphadot=None):
    """Q_alpha = -K sign(alpha') |alpha'|^(7/4), N m (the corrected Blasius torque)."""
    ad = QD_SYMS[3] if alphadot is None else alphadot
    return -K * sp.sign(ad) * sp.Abs(ad) ** sp.Rational(7, 4)


@functools.cache
def lagrange_equations(fidelity: str = "paper"):
    """The four Lagrange equations as left sides E_k (= 0), generic Ix, Iy, Pxy.

    E_k = d/dt(dT/dq_k') - dT/dq_k - Q_k for q = (phi, theta, psi, alpha), in N m,
    with Q = (0, 0, 0, -K sign(a')|a'|^(7/4)). Returns a tuple of 4 sympy expressions,
    linear in the accelerations QDD_SYMS.
    """
    T = kinetic_energy(fidelity)
    Q = (0, 0, 0, friction_torque())
    return tuple(_ddt(sp.diff(T, QD_SYMS[k])) - sp.diff(T, Q_SYMS[k]) - Q[k] for k in range(4))


@functools.cache
def derived_paper_form(fidelity: str = "paper"):
    """The derived equations in the paper's arrangement (left sides, = 0), N m, in angles.

    The first three are M^-T (E_phi, E_theta, E_psi): the body Euler equations
    dh/dt + w x h (x, y, z components) written in Euler angles, singular at
    sin(theta) = 0 (M^-T carries 1/sin(theta)); the fourth is E_alpha, the slug
    equation. Not simplified (see :func:`to_body_rates` for a readable form).
    """
    E = lagrange_equations(fidelity)
    body = rate_matrix().T.inv() * sp.Matrix(E[:3])
    return (*tuple(body), E[3])


WDOT_SYMS = sp.symbols("omegadot_x omegadot_y omegadot_z", real=True)


@functools.lru_cache(maxsize=1)
def _rate_substitutions():
    """q', q'' of (phi, theta, psi) in terms of w, w' and the angles (sin(theta) != 0).

    (phi', theta', psi') = M^-1 w;  (phi'', theta'', psi'') = M^-1 (w' - G),
    G = sum_k d(M q')/dq_k q_k' (the part of w' not from the accelerations).
    """
    m = rate_matrix()
    minv = m.inv()
    qd = sp.Matrix(QD_SYMS[:3])
    w_expr = m * qd
    g = sp.Matrix([sum(sp.diff(w_expr[i], Q_SYMS[k]) * QD_SYMS[k] for k in range(3))
                   for i in range(3)])
    qd_w = minv * sp.Matrix([WX, WY, WZ])
    sub_qd = dict(zip(QD_SYMS[:3], qd_w, strict=True))
    qdd_w = minv * (sp.Matrix(WDOT_SYMS) - g.subs(sub_qd, simultaneous=True))
    sub_qdd = dict(zip(QDD_SYMS[:3], qdd_w, strict=True))
    return sub_qd, sub_qdd


def to_body_rates(expr):
    """Rewrite an expression in (q, q', q'') with body rates w = (omega_x, ...) and w'.

    The readable form of the derived equations: e.g. the x equation becomes
    (B + Ix) omegadot_x + omega_x Ix' alphadot + omega_y hz - omega_z hy. Uses
    ``sympy.simplify`` (a few seconds per equation).
    """
    sub_qd, sub_qdd = _rate_substitutions()
    e = expr.subs(sub_qdd, simultaneous=True).subs(sub_qd, simultaneous=True)
    return sp.simplify(sp.cancel(sp.expand(e)))


def equations(fidelity: str = "paper", form: str = "body"):
    """Sympy ``Eq`` objects of the derived equations, for display (``sympy.pprint``).

    ``form="body"``: the paper's arrangement rewritten in body rates (omega, omegadot)
    and alpha, alphadot, alphaddot: the Euler equations dh/dt + w x h = 0 and the slug
    equation (slow: ~10 s, cached). ``form="paper"``: the same in Euler angles, as the
    paper writes them (:func:`derived_paper_form`, unsimplified). ``form="lagrange"``:
    the raw Lagrange equations E_phi, E_theta, E_psi, E_alpha. Generic Ix(alpha),
    Iy(alpha), Pxy(alpha); K is the Blasius coefficient.
    """
    if form == "body":
        lhs = _body_form(fidelity)
    elif form == "paper":
        lhs = derived_paper_form(fidelity)
    elif form == "lagrange":
        lhs = lagrange_equations(fidelity)
    else:
        raise ValueError(f"unknown form {form!r}; choose 'body', 'paper' or 'lagrange'")
    return tuple(sp.Eq(e, 0) for e in lhs)


@functools.cache
def _body_form(fidelity: str):
    return tuple(to_body_rates(e) for e in derived_paper_form(fidelity))


def _canonical(expr):
    """Cheap canonical form for differences: expand, cancel, trigsimp, factor."""
    return sp.factor(sp.trigsimp(sp.cancel(sp.expand(expr))))


# -------------------------------------------------------- the paper as printed
def paper_blasius_coefficient():
    """The fourth equation's printed coefficient 0.316 rho P beta R^(15/4) / (8 (D/nu)^(1/4))."""
    return (sp.Rational(316, 1000) * RHO * WET_P * BETA * RING_R ** sp.Rational(15, 4)
            / (8 * (TUBE_D / NU) ** sp.Rational(1, 4)))


def paper_printed_equations():
    """The paper's four printed equations of motion, transcribed term by term (left sides).

    Transcribed as printed, including the misprints; wx, wy, wz are the 3-1-3 rate
    expressions, İx = (dIx/dalpha) alpha', Iz constant, and the friction coefficient
    is the printed [0.316 rho P beta R^(15/4) / 8 (D/nu)^(1/4)] (:func:`paper_blasius_coefficient`).
    """
    phid, thetad, psid, ad = QD_SYMS
    phidd, thetadd, psidd, add = QDD_SYMS
    s, c = sp.sin, sp.cos
    th, ps = THETA, PSI
    wx, wy, wz = angular_velocity()
    ix, iy = IX_F(ALPHA), IY_F(ALPHA)
    ixdot = sp.diff(ix, ALPHA) * ad
    iydot = sp.diff(iy, ALPHA) * ad
    e1 = ((B + ix) * (phidd * s(th) * s(ps) + phid * thetad * c(th) * s(ps)
                      + phid * psid * s(th) * c(ps) + thetadd * c(ps) - thetad * psid * s(ps))
          + wx * ixdot + wy * wz * A + wy * IZ * (wz + ad) - wz * wy * (C + iy))
    e2 = ((C + iy) * (phidd * s(th) * c(ps) + phid * thetad * c(th) * c(ps)
                      - thetad * psid * s(th) * s(ps) - thetadd * s(ps) - thetad * psid * c(ps))
          + wy * iydot + wz * wx * (B + ix) - wx * wz * A - wx * IZ * (wz + ad))
    e3 = (A * (psidd + phidd * c(th) - phid * thetad * s(th))
          + IZ * (psidd + phidd * c(th) - phid * thetad * s(th) + add)
          + wx * wy * (C + iy) - wy * wx * (B + ix))
    e4 = (IZ * (psidd + add + phidd * c(th) - phid * thetad * s(th))
          - (wx**2 / 2) * sp.diff(ix, ALPHA) - (wy**2 / 2) * sp.diff(iy, ALPHA)
          + paper_blasius_coefficient() * ad ** sp.Rational(7, 4))
    return e1, e2, e3, e4


def blasius_torque_magnitude(printed: bool = False):
    """|N_z| = tau0 R^2 P beta with tau0 = (f/4) rho v^2/2, v = R alpha', alpha' > 0.

    ``printed=False``: f = 0.316 Rn^(-1/4) (Blasius), giving K alpha'^(7/4) with K the
    printed coefficient. ``printed=True``: the paper's typeset f = 0.316 / Rn^(-1/4)
    (= 0.316 Rn^(1/4)), which would give an alpha'^(9/4) law. Rn = R D alpha' / nu.
    """
    ad = sp.Symbol("alphadot", positive=True)
    rn = RING_R * TUBE_D * ad / NU
    f = sp.Rational(316, 1000) / rn ** sp.Rational(-1, 4) if printed else \
        sp.Rational(316, 1000) * rn ** sp.Rational(-1, 4)
    tau0 = f / 4 * RHO * (RING_R * ad) ** 2 / 2
    return sp.powsimp(sp.simplify(tau0 * RING_R**2 * WET_P * BETA), force=True), ad


@dataclass(frozen=True)
class EquationComparison:
    """One printed equation against the derivation.

    ``difference`` is printed - derived, simplified and factored (N m); it is 0 for a
    correctly printed equation. ``misprinted`` is False only when it is identically 0.
    """

    name: str
    printed: sp.Expr
    derived: sp.Expr
    difference: sp.Expr
    misprinted: bool
    explanation: str


_EXPLANATIONS = {
    "x (body Euler x)": "the first printed equation (dh_x/dt + w_y h_z - w_z h_y = 0)",
    "y (body Euler y)": ("printed '-theta' psi' sin(theta) sin(psi)' in the bracket d(wy)/dt "
                         "must be '-phi' psi' sin(theta) sin(psi)'"),
    "z (body Euler z)": "the third printed equation (dh_z/dt + w_x h_y - w_y h_x = 0)",
    "alpha (slug)": ("printed friction '+K alpha'^(7/4)' must be '+K sign(alpha')|alpha'|^(7/4)' "
                     "(the torque must oppose alpha'; the printed term is complex for alpha' < 0)"),
    "Blasius f": ("printed f = 0.316/Rn^(-1/4) (= 0.316 Rn^(+1/4)) must be f = 0.316 Rn^(-1/4); "
                  "the printed f would give an alpha'^(9/4) torque, not the paper's own 7/4 law"),
}


@functools.cache
def compare_with_paper(fidelity: str = "paper") -> tuple[EquationComparison, ...]:
    """Per printed equation: printed, derived, and the simplified difference printed - derived.

    ``fidelity="paper"`` isolates the misprints (the paper neglects Pxy);
    ``fidelity="full"`` also shows the Pxy terms the paper leaves out (not misprints, a
    modelling choice). The derived friction coefficient K is identified with the printed
    one, which :func:`blasius_torque_magnitude` confirms from the Blasius law. A fifth
    entry checks the printed friction factor f against the Blasius law.
    """
    printed = paper_printed_equations()
    derived = derived_paper_form(fidelity)
    derived = tuple(e.subs(K, paper_blasius_coefficient()) for e in derived)
    names = ("x (body Euler x)", "y (body Euler y)", "z (body Euler z)", "alpha (slug)")
    out = []
    for name, pr, de in zip(names, printed, derived, strict=True):
        diff = _canonical(pr - de)
        why = _EXPLANATIONS[name] if diff != 0 else "as printed"
        if fidelity == "full" and diff != 0:
            why += "; includes the Pxy terms the paper neglects (a model choice, not a misprint)"
        out.append(EquationComparison(name, pr, de, diff, diff != 0, why))
    good, ad = blasius_torque_magnitude(printed=False)
    bad, _ = blasius_torque_magnitude(printed=True)
    diff = _canonical(bad - good)
    out.append(EquationComparison("Blasius f", bad, good, diff, diff != 0,
                                  _EXPLANATIONS["Blasius f"]))
    return tuple(out)


# ------------------------------------------------------------ numeric form
def _thin_ring_subs():
    """Replace the generic Ix, Iy, Pxy, Iz by the thin-ring formulas (docs/model.md).

    A second, symbolic statement of :func:`analytic.slug.ring_moments`, kept on purpose:
    this module derives the equations of motion independently of the numeric model,
    and tests/test_euler_symbolic.py checks the two forms agree."""
    a = sp.Dummy("a")
    return {
        IX_F: sp.Lambda(a, SCALE * (2 * BETA - sp.sin(2 * (a + BETA)) + sp.sin(2 * a))),
        IY_F: sp.Lambda(a, SCALE * (2 * BETA + sp.sin(2 * (a + BETA)) - sp.sin(2 * a))),
        PXY_F: sp.Lambda(a, SCALE * (sp.cos(2 * a) - sp.cos(2 * (a + BETA)))),
        IZ: 4 * SCALE * BETA,
    }


def _concrete(expr):
    return expr.subs(_thin_ring_subs()).doit()


@dataclass(frozen=True)
class _Compiled:
    mass_forcing: object
    momenta: object
    momenta_rate: object


@functools.cache
def _compiled(fidelity: str) -> _Compiled:
    """Lambdified mass matrix / forcing, momenta and momentum rates for one fidelity."""
    E = [_concrete(e) for e in lagrange_equations(fidelity)]
    E = [e.subs(K, 0) for e in E]  # friction added numerically (Q vector below)
    mass = sp.Matrix(4, 4, lambda i, j: sp.diff(E[i], QDD_SYMS[j]))
    forcing = sp.Matrix([e.subs(dict.fromkeys(QDD_SYMS, 0)) for e in E])
    par = (A, B, C, SCALE, BETA)
    args = (*Q_SYMS, *QD_SYMS, *par)
    mf = sp.lambdify(args, [mass, forcing], modules="numpy", cse=True)
    mom = [_concrete(e) for e in momenta(fidelity)]
    mom_fn = sp.lambdify(args, mom, modules="numpy", cse=True)
    rates = [_ddt(e) for e in mom]
    rate_fn = sp.lambdify((*args, *QDD_SYMS), rates, modules="numpy", cse=True)
    return _Compiled(mf, mom_fn, rate_fn)


def _fidelity_of(p: np.ndarray) -> str:
    return "full" if p[dm.P_FULL] != 0.0 else "paper"


def _par(p: np.ndarray):
    return p[dm.P_A], p[dm.P_B], p[dm.P_C], p[dm.P_SCALE], p[dm.P_BETA]


def mass_matrix_and_forcing(x: np.ndarray, p: np.ndarray):
    """(M (4, 4), F (4,)) of the Lagrange equations M q'' + F = Q at x, SI.

    x = (phi, theta, psi, alpha, phi', theta', psi', alpha'); p from
    :func:`analytic.discrete_model.params_vector` (its full flag selects the fidelity).
    M is singular at sin(theta) = 0 (cond(M) grows like 1/sin(theta)^2).
    """
    c = _compiled(_fidelity_of(p))
    m, f = c.mass_forcing(*x, *_par(p))
    return np.array(m, dtype=float), np.array(f, dtype=float).reshape(4)


def rhs(t: float, x: np.ndarray, p: np.ndarray) -> np.ndarray:
    """dx/dt of the Euler-angle form, x = (q, q'), SI; q'' from M q'' = Q - F (numeric solve).

    Q = (0, 0, 0, -K sign(alpha')|alpha'|^(7/4)) with K = p[P_K]. Not valid at
    sin(theta) = 0 (singular M).
    """
    m, f = mass_matrix_and_forcing(x, p)
    ad = x[7]
    q = np.zeros(4)
    q[3] = slug.blasius_law(ad, p[dm.P_K])[0]
    qdd = np.linalg.solve(m, q - f)
    return np.concatenate([x[4:8], qdd])


# ------------------------------------------------------------ converters
def _rotation_from_quat(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def angles_from_quat(q: np.ndarray):
    """3-1-3 angles (phi, theta, psi), rad, of a body-to-inertial quaternion (w, x, y, z).

    From R = Rz(phi) Rx(theta) Rz(psi): third column (s(phi) s(theta), -c(phi) s(theta),
    c(theta)), third row (s(theta) s(psi), s(theta) c(psi), c(theta)). phi and psi are
    undefined at sin(theta) = 0.
    """
    r = _rotation_from_quat(np.asarray(q, dtype=float))
    theta = math.atan2(math.hypot(r[0, 2], r[1, 2]), r[2, 2])
    phi = math.atan2(r[0, 2], -r[1, 2])
    psi = math.atan2(r[2, 0], r[2, 1])
    return phi, theta, psi


def euler_state_from_body(y: np.ndarray, p: np.ndarray) -> np.ndarray:
    """x = (phi, theta, psi, alpha, phi', theta', psi', alpha') from the body-momentum state y.

    Rates from :func:`analytic.discrete_model.body_rates` (w = J^-1 h, alpha' = p/Iz - wz),
    then theta' = wx cos(psi) - wy sin(psi), phi' = (wx sin(psi) + wy cos(psi))/sin(theta),
    psi' = wz - phi' cos(theta). Raises ValueError at sin(theta) = 0.
    """
    phi, theta, psi = angles_from_quat(y[dm.IDX_Q])
    st = math.sin(theta)
    if abs(st) < 1e-12:
        raise ValueError("3-1-3 Euler angles are singular at theta = 0 or pi")
    w, adot = dm.body_rates(y, p)
    thetad = w[0] * math.cos(psi) - w[1] * math.sin(psi)
    phid = (w[0] * math.sin(psi) + w[1] * math.cos(psi)) / st
    psid = w[2] - phid * math.cos(theta)
    return np.array([phi, theta, psi, y[dm.IDX_ALPHA], phid, thetad, psid, adot])


def body_state_from_euler(x: np.ndarray, p: np.ndarray, e_diss: float = 0.0) -> np.ndarray:
    """The 10-entry body-momentum state of :mod:`analytic.discrete_model` from x.

    h = dT/dw and p_alpha = Iz (wz + alpha') from the symbolic :func:`momenta`;
    quaternion from :func:`analytic.discrete_model.quat_from_313`.
    """
    c = _compiled(_fidelity_of(p))
    hx, hy, hz, pa = c.momenta(*x, *_par(p))
    y = np.zeros(dm.N_STATE)
    y[dm.IDX_H] = hx, hy, hz
    y[dm.IDX_ALPHA] = x[3]
    y[dm.IDX_P] = pa
    y[dm.IDX_E] = e_diss
    y[dm.IDX_Q] = dm.quat_from_313(x[0], x[1], x[2])
    return y


def body_derivative_from_euler(x: np.ndarray, xdot: np.ndarray, p: np.ndarray) -> np.ndarray:
    """(dhx/dt, dhy/dt, dhz/dt, dalpha/dt, dp_alpha/dt) implied by an Euler-form state x, x'.

    The time derivative of the symbolic momenta (chain rule through q, q', q''), in
    N m and rad/s: what :func:`analytic.discrete_model.derivative_numpy` returns in
    entries 0..4 when the two forms agree.
    """
    c = _compiled(_fidelity_of(p))
    dh = c.momenta_rate(*x, *_par(p), *xdot[4:8])
    return np.array([dh[0], dh[1], dh[2], x[7], dh[3]], dtype=float)
