"""Linear stability of steady spin about each principal axis of the AMAPS model.

Models (``model`` argument):

``rigid``
    The slug locked at its equilibrium angle: a rigid body of inertia
    J(alpha) (:func:`analytic.discrete_model.inertia_matrix`), Euler's equations
    dh/dt = h x J^-1 h. Spin about principal axis k with moments I_i, I_j, I_k at
    |h| = I_k w gives the Landau-Lifshitz / Hughes pair

        lambda^2 = -w^2 (I_k - I_i)(I_k - I_j) / (I_i I_j)

    (nutation frequency Omega^2 = -lambda^2): major and minor axes marginal
    (lambda = +-i Omega), intermediate axis unstable (real lambda).
``frictionless``
    The slug free to slide in the ring, no friction (Q = 0).
``blasius``
    Q = -K sign(a')|a'|^(7/4). Its derivative -(7/4) K |a'|^(3/4) vanishes at
    a' = 0, so the linearization about a relative equilibrium carries **no
    damping** and equals the frictionless one: Blasius friction decides nothing
    at linear order (the energy-sink effect is nonlinear in the amplitude).
``laminar-turbulent``
    The Hagen-Poiseuille law below the crossover rate a_c (docs/model.md §3.1),
    Q = -K a_c^(3/4) a' for |a'| < a_c: its slope at a' = 0 is -K a_c^(3/4), a
    linear damper c = K a_c^(3/4) (K and a_c the configuration's, computed for this
    law), so the linearization carries the damping that Blasius friction lacks and
    shows the energy-sink signs of the ``viscous`` model at that c. Each law of
    :data:`analytic.slug.FRICTION_LAWS` is a model by its name, its linear damper
    -Q'(0) from the law's own slope kernel, whatever law the configuration names.
``viscous``
    An equivalent linear damper Q = -c a' (c in N m s, :func:`equivalent_viscous_coefficient`),
    which exposes the sign of the growth rates the energy-sink argument
    predicts (Kane-Levinson): with dissipation the minor axis becomes linearly
    unstable.

State and equations: the body-momentum form of :mod:`analytic.discrete_model`,
z = (hx, hy, hz, alpha, p_alpha) (kg m^2/s, rad, kg m^2/s; the attitude does not
feed back). The linearization is derived here symbolically from

    T(w, a', alpha) = (B+Ix) wx^2/2 + (C+Iy) wy^2/2 + A wz^2/2 + Iz (wz+a')^2/2 - f Pxy wx wy
    (h, p_alpha) = dT/d(w, a'),   dh/dt = h x w,   dalpha/dt = a',
    dp_alpha/dt = dT/dalpha|_(w, a') + Q(a')

(f = 0 ``paper``, 1 ``full``), independent of the numeric code it is tested against.

Relative equilibria (slug at rest in the ring, a' = 0, dT/dalpha = 0):

* spin about z (major, the ring axis): h = (0, 0, H), p_alpha = Iz H / (A + Iz),
  any alpha (dT/dalpha is quadratic in wx, wy, which vanish);
* spin about x or y: h = H e_x or H e_y, p_alpha = 0, and Pxy(alpha) = 0
  (dIy/dalpha = -2 Pxy = 0), i.e. 2 alpha + beta = n pi: the slug's arc centred on
  body x (n even) or on body y (n odd); alpha and alpha + pi give the same inertia.
  (For beta > pi the arc's midpoint is opposite the empty gap: "centred on body y"
  with beta = 5 rad has the gap on -y and the larger Iy.)

What the linearization shows (case K, either fidelity): the intermediate axis is
unstable in every model; the minor axis with the slug at the larger-Iy position is
marginal without friction and unstable with the viscous damper (Kane-Levinson).
The major axis is the ring's own axis, and there dT/dalpha and the z-moment on the
slug are quadratic in the transverse rates, so the slug does not couple to
nutation at linear order: the nutation pair stays pure imaginary under any
damper, only the slug-rate mode decays (at -c (1/Iz + 1/A)). The major axis is
linearly *marginal*, and its stability with dissipation is the nonlinear energy
argument (T is smallest there at fixed |h|), not an eigenvalue statement.

Neutral directions are removed, not hidden: |h| is conserved, so the row of h_k
in the 5 x 5 Jacobian is zero and one zero eigenvalue (the family of equilibria
with other |h|) is dropped by deleting h_k; for spin about z the alpha column is
zero too (the slug position is a neutral family) and alpha is dropped. Both are
listed in ``AxisStability.neutral``. The remaining eigenvalues are reported.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import sympy as sp

from analytic import discrete_model as dm
from analytic import euler_symbolic as es
from analytic import slug
from analytic.config import AmapsConfig

AXES = ("x", "y", "z")
AXIS_LABELS = {"x": "x (intermediate, B)", "y": "y (minor, C)", "z": "z (major, A)"}
MODELS = ("rigid", "frictionless", *slug.FRICTION_LAWS, "viscous")
"""The models of the module docstring (one per friction law by its name)."""
VERDICTS = ("linearly unstable", "marginally stable (pure imaginary)", "asymptotically stable")

REAL_PART_RTOL = 1e-9
"""Real parts with |Re| <= REAL_PART_RTOL * ||J|| count as zero. Reason: LAPACK's
eigenvalues are backward stable, error ~ eps ||J|| times the eigenvector condition
number (modest here: <= 1e3 for these 2..4-dimensional, well-separated spectra);
1e-9 leaves headroom above 2.2e-16 * 1e3 while lying far below any physical rate
(the viscous growth rates are >= 1e-6 ||J|| for c >= 1e-3 K)."""


# ------------------------------------------------------------ symbolic model
_Z = sp.symbols("h_x h_y h_z alpha p_alpha", real=True)
_AD = sp.Symbol("alphadot", real=True)
_F = sp.Symbol("f", real=True)


@functools.lru_cache(maxsize=1)
def _symbolic():
    """Lambdified conservative right-hand side, its Jacobian and grad(alpha'), in z."""
    hx, hy, hz, al, pa = _Z
    wx, wy, wz = sp.symbols("w_x w_y w_z", real=True)
    # The thin-ring moments in sympy form: a second derivation kept on purpose (the
    # symbolic linearization needs them as expressions); tests/test_euler_symbolic.py
    # holds it against the numeric kernel analytic.slug.ring_moments.
    subs = es._thin_ring_subs()
    ix = subs[es.IX_F](al)
    iy = subs[es.IY_F](al)
    pxy = subs[es.PXY_F](al)
    iz = subs[es.IZ]
    T = ((es.B + ix) * wx**2 / 2 + (es.C + iy) * wy**2 / 2 + es.A * wz**2 / 2
         + iz * (wz + _AD) ** 2 / 2 - _F * pxy * wx * wy)
    v = (wx, wy, wz, _AD)
    mom = sp.Matrix([sp.diff(T, s) for s in v])        # (h, p_alpha) = N v, linear in v
    n_mat = mom.jacobian(v)
    sol = n_mat.LUsolve(sp.Matrix([hx, hy, hz, pa]))   # Legendre: v(z)
    vsub = dict(zip(v, sol, strict=True))
    h = sp.Matrix([hx, hy, hz])
    w = sp.Matrix(sol[:3])
    rhs = sp.Matrix([*h.cross(w), sol[3], sp.diff(T, al).subs(vsub)])
    z = sp.Matrix(_Z)
    jac = rhs.jacobian(z)
    ad_grad = sp.Matrix([sol[3]]).jacobian(z)
    args = (*_Z, es.A, es.B, es.C, es.SCALE, es.BETA, _F)
    return (sp.lambdify(args, rhs, modules="numpy", cse=True),
            sp.lambdify(args, jac, modules="numpy", cse=True),
            sp.lambdify(args, [sol[3], ad_grad], modules="numpy", cse=True))


def _args(z, p):
    return (*z, p[dm.P_A], p[dm.P_B], p[dm.P_C], p[dm.P_SCALE], p[dm.P_BETA], p[dm.P_FULL])


def conservative_rhs(z: np.ndarray, p: np.ndarray) -> np.ndarray:
    """d z/dt with Q = 0 from the symbolic model, z = (h, alpha, p_alpha), SI."""
    return np.array(_symbolic()[0](*_args(z, p)), dtype=float).reshape(5)


def jacobian(z: np.ndarray, p: np.ndarray, damping: float = 0.0,
             blasius: bool = False) -> np.ndarray:
    """5 x 5 Jacobian d(dz/dt)/dz at any state z, 1/s (mixed units per entry).

    Conservative part symbolic; friction adds dQ/dz = Q'(a') grad(a') to the
    p_alpha row, Q'(a') = -damping - (7/4) K |a'|^(3/4) (K = p[P_K]) if ``blasius``.
    ``damping`` is the linear coefficient c of Q = -c a', N m s.
    """
    jac = np.array(_symbolic()[1](*_args(z, p)), dtype=float)
    ad, grad = _symbolic()[2](*_args(z, p))
    dq = -damping
    if blasius:
        dq += slug.blasius_law_slope(float(ad), p[dm.P_K])
    jac[4, :] += dq * np.asarray(grad, dtype=float).reshape(5)
    return jac


# ------------------------------------------------------------ equilibria
def equilibrium_alphas(beta: float) -> dict[str, float]:
    """Slug angles with Pxy = 0 (2 alpha + beta = n pi) in [0, pi), rad, by slug position.

    ``"centred on body x"`` (n even: centre alpha + beta/2 on the x axis) and
    ``"centred on body y"`` (n odd). alpha + pi is the same configuration.
    """
    out = {}
    for n, name in ((0, "centred on body x"), (1, "centred on body y")):
        out[name] = ((n * math.pi - beta) / 2.0) % math.pi
    return out


def equilibrium(cfg: AmapsConfig, axis: str, alpha: float, fidelity: str = "full") -> np.ndarray:
    """z = (h, alpha, p_alpha) of steady spin about ``axis`` with |h| = cfg.h_mag, a' = 0.

    For x and y, alpha must satisfy Pxy(alpha) = 0 (see :func:`equilibrium_alphas`).
    """
    p = dm.params_vector(cfg, fidelity)
    H = cfg.h_mag
    z = np.zeros(5)
    z[3] = alpha
    if axis == "z":
        iz = 4.0 * p[dm.P_SCALE] * p[dm.P_BETA]
        z[2] = H
        z[4] = iz * H / (p[dm.P_A] + iz)
    elif axis in ("x", "y"):
        z["xy".index(axis)] = H
    else:
        raise ValueError(f"unknown axis {axis!r}; choose x, y or z")
    return z


def full_state(z: np.ndarray) -> np.ndarray:
    """The 10-entry state of :mod:`analytic.discrete_model` for z (identity attitude, e = 0)."""
    y = np.zeros(dm.N_STATE)
    y[:5] = z
    y[dm.IDX_Q] = (1.0, 0.0, 0.0, 0.0)
    return y


def equivalent_viscous_coefficient(cfg: AmapsConfig, rate_ref: float | None = None) -> float:
    """c (N m s) of a linear damper Q = -c a' dissipating the Blasius power at a' = rate_ref.

    c rate_ref^2 = K rate_ref^(11/4)  =>  c = K rate_ref^(3/4). Default rate_ref = the
    spin rate w0 (rad/s), the scale of the slug's relative rate at large nutation; the
    sign of the growth rates does not depend on c, their size is proportional to c
    for small c.
    """
    r = cfg.spin_rate_rad_s if rate_ref is None else float(rate_ref)
    return float(cfg.friction.law(r, cfg.friction_coefficient,
                                  cfg.friction_crossover_rate_rad_s)[1]) / (r * r)


# ------------------------------------------------------------ verdicts
@dataclass(frozen=True)
class AxisStability:
    """Linear stability of steady spin about one body axis (one relative equilibrium)."""

    axis: str
    """Body axis name, ``x``, ``y`` or ``z`` (see ``label``)."""
    label: str
    """E.g. ``"y (minor, C)"``."""
    model: str
    """One of :data:`MODELS`: rigid, frictionless, a friction law's name, or viscous."""
    fidelity: str
    """paper or full (Pxy neglected / kept)."""
    alpha_rad: float
    """Slug angle at the equilibrium, rad."""
    slug_position: str
    """Where the slug sits ("centred on body x/y", or "any" for z)."""
    spin_rate_rad_s: float
    """|w| at the equilibrium, rad/s."""
    eigenvalues: np.ndarray
    """Eigenvalues of the reduced linearization (neutral directions removed), 1/s."""
    neutral: tuple[str, ...]
    """The removed zero eigenvalues and why."""
    max_real_part: float
    """max Re(eigenvalues), 1/s."""
    verdict: str
    """One of VERDICTS."""
    note: str = ""


def verdict_of(eigs: np.ndarray, scale: float) -> str:
    """Classify eigenvalues; |Re| <= REAL_PART_RTOL * scale counts as zero (see there)."""
    tol = REAL_PART_RTOL * scale
    re = np.real(eigs)
    if np.any(re > tol):
        return VERDICTS[0]
    if np.any(np.abs(re) <= tol):
        return VERDICTS[1]
    return VERDICTS[2]


def rigid_jacobian(inertia: np.ndarray, h: np.ndarray) -> np.ndarray:
    """d/dh of h x (J^-1 h) = [h]x J^-1 - [J^-1 h]x, 1/s (Euler's equations, rigid body)."""
    def cross(v):
        return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    w_mat = np.linalg.inv(inertia)
    return cross(h) @ w_mat - cross(w_mat @ h)


def rigid_closed_form(moments, k: int, h_mag: float) -> np.ndarray:
    """(+lambda, -lambda) of lambda^2 = -w^2 (I_k - I_i)(I_k - I_j)/(I_i I_j), w = |h|/I_k."""
    i, j = (m for m in range(3) if m != k)
    ii, ij, ik = moments[i], moments[j], moments[k]
    w = h_mag / ik
    lam = np.sqrt(complex(-w * w * (ik - ii) * (ik - ij) / (ii * ij)))
    return np.array([lam, -lam])


def rigid_stability(inertia: np.ndarray, h_mag: float, names=AXES, fidelity: str = "",
                    alpha: float = float("nan"), slug_position: str = "locked"
                    ) -> list[AxisStability]:
    """Spin about each principal axis of a rigid body of inertia ``inertia`` (kg m^2).

    Principal axes from the eigen-decomposition of J, each named after the body
    axis it is closest to. The 3 x 3 Jacobian of Euler's equations at h = |h| e_k
    (principal frame) has a zero row k (|h| conserved); the 2 x 2 remainder gives
    the pair of :func:`rigid_closed_form`.
    """
    moments, vecs = np.linalg.eigh(inertia)
    out = []
    for k in range(3):
        body = int(np.argmax(np.abs(vecs[:, k])))
        h = np.zeros(3)
        h[k] = h_mag
        jac = rigid_jacobian(np.diag(moments), h)
        keep = [m for m in range(3) if m != k]
        red = jac[np.ix_(keep, keep)]
        eigs = np.linalg.eigvals(red)
        scale = max(np.linalg.norm(red), h_mag / moments[k])
        out.append(AxisStability(
            axis=names[body], label=AXIS_LABELS.get(names[body], names[body]), model="rigid",
            fidelity=fidelity, alpha_rad=alpha, slug_position=slug_position,
            spin_rate_rad_s=h_mag / moments[k], eigenvalues=eigs,
            neutral=(f"h_{names[body]} (|h| conserved: family of equilibria)",),
            max_real_part=float(np.max(eigs.real)), verdict=verdict_of(eigs, scale)))
    order = {n: i for i, n in enumerate(names)}
    return sorted(out, key=lambda s: order[s.axis])


def _equilibrium_alpha(cfg: AmapsConfig, axis: str, alpha: float | None
                       ) -> tuple[float, str]:
    """(alpha, slug position) of a relative equilibrium about ``axis``: the given alpha
    (checked: Pxy(alpha) = 0 for x and y) or the default of :func:`spin_stability`."""
    roots = equilibrium_alphas(cfg.slug_angle_rad)
    if alpha is None:
        alpha = cfg.alpha0_rad if axis == "z" else roots["centred on body y"]
    if axis == "z":
        return alpha, "any (neutral for spin about the ring axis)"
    if abs(math.sin(2.0 * alpha + cfg.slug_angle_rad)) > 1e-9:
        raise ValueError(f"alpha = {alpha!r} rad is not a relative equilibrium for spin "
                         f"about {axis}: Pxy(alpha) != 0 (need 2 alpha + beta = n pi)")
    return alpha, min(roots, key=lambda n: abs(math.sin(roots[n] - alpha)))


@dataclass(frozen=True)
class LinearModes:
    """The reduced linearization about one relative equilibrium and its eigenmodes.

    ``coords`` names the kept coordinates of z = (hx, hy, hz, alpha, p_alpha) (the
    neutral ones removed, see the module docstring); ``jacobian`` is the reduced
    Jacobian, 1/s (mixed units per entry); ``eigenvalues[k]`` (1/s) has the right
    eigenvector ``eigenvectors[:, k]`` in those coordinates (numpy.linalg.eig's
    normalization). ``equilibrium`` is the full z there, ``params`` the model's
    parameter vector (:func:`analytic.discrete_model.params_vector`).
    """

    axis: str
    model: str
    fidelity: str
    alpha_rad: float
    slug_position: str
    equilibrium: np.ndarray
    params: np.ndarray
    coords: tuple[int, ...]
    jacobian: np.ndarray
    eigenvalues: np.ndarray
    eigenvectors: np.ndarray
    neutral: tuple[str, ...]
    note: str

    def growing_mode(self) -> tuple[complex, np.ndarray]:
        """(lambda, v) of the eigenvalue of largest real part, 1/s and its eigenvector."""
        k = int(np.argmax(self.eigenvalues.real))
        return complex(self.eigenvalues[k]), self.eigenvectors[:, k]

    def perturbed_state(self, v: np.ndarray) -> np.ndarray:
        """The full z of the equilibrium moved by ``v`` (real, in ``coords``), with the
        removed h component set so that |h| keeps its equilibrium value exactly."""
        z = self.equilibrium.copy()
        z[list(self.coords)] += np.asarray(v, float)
        k = AXES.index(self.axis)
        h_mag = float(np.linalg.norm(self.equilibrium[:3]))
        others = [m for m in range(3) if m != k]
        rest = h_mag * h_mag - float(np.sum(z[others] ** 2))
        if rest <= 0.0:
            raise ValueError("the perturbation is larger than |h|")
        z[k] = math.copysign(math.sqrt(rest), self.equilibrium[k])
        return z


def linear_modes(cfg: AmapsConfig, axis: str, model: str = "frictionless",
                 fidelity: str = "full", alpha: float | None = None,
                 damping: float | None = None) -> LinearModes:
    """The linearization of steady spin about body ``axis`` (|h| = cfg.h_mag), reduced by
    its neutral directions, with its eigenvalues and eigenvectors (:class:`LinearModes`).

    ``alpha``, ``damping`` and ``model`` as in :func:`spin_stability`, which reads its
    verdict from these modes.
    """
    if model not in MODELS:
        raise ValueError(f"unknown model {model!r}; choose one of {', '.join(MODELS)}")
    alpha, position = _equilibrium_alpha(cfg, axis, alpha)
    p = dm.params_vector(cfg, fidelity)
    c = 0.0
    note = ""
    if model == "viscous":
        c = equivalent_viscous_coefficient(cfg) if damping is None else float(damping)
        note = f"linear damper c = {c:.6g} N m s"
    elif model in slug.FRICTION_LAWS:
        law_cfg = cfg.replace(friction_law=model)
        # Blasius: Q'(0) = -(7/4) K |0|^(3/4) = 0 exactly at a relative equilibrium
        # (a' = 0); evaluating it at the rounded a' ~ 1e-17 would only add a spurious
        # ~1e-13 1/s, so the slope is taken at a' = 0 itself.
        c = -float(law_cfg.friction.slope(0.0, law_cfg.friction_coefficient,
                                          law_cfg.friction_crossover_rate_rad_s))
        if c == 0.0:
            note = (f"{model} torque has zero slope at a' = 0: no linear damping, "
                    "eigenvalues equal the frictionless ones")
        else:
            note = (f"{model} torque has slope -{c:.6g} N m s at a' = 0 (a_c = "
                    f"{law_cfg.friction_crossover_rate_rad_s:.6g} rad/s): a linear damper")
    z = equilibrium(cfg, axis, alpha, fidelity)
    jac = jacobian(z, p, damping=c)
    k = AXES.index(axis)
    keep = [m for m in range(5) if m != k]
    neutral = [f"h_{axis} (|h| conserved: family of equilibria with other |h|)"]
    if axis == "z":
        keep.remove(3)
        neutral.append("alpha (slug position: neutral family for spin about the ring axis)")
        note = (note + "; " if note else "") + (
            "the slug couples to nutation only quadratically (dT/dalpha ~ wx^2, wy^2, wx wy), "
            "so no damping of the nutation pair at linear order")
    red = jac[np.ix_(keep, keep)]
    eigs, vecs = np.linalg.eig(red)
    return LinearModes(axis=axis, model=model, fidelity=fidelity, alpha_rad=alpha,
                       slug_position=position, equilibrium=z, params=p, coords=tuple(keep),
                       jacobian=red, eigenvalues=eigs, eigenvectors=vecs,
                       neutral=tuple(neutral), note=note)


def minor_axis_characteristic_polynomial(cfg: AmapsConfig, damping: float) -> np.ndarray:
    """Coefficients (s^4, s^3, ..., s^0) of the characteristic polynomial of steady spin
    about body y (the minor axis), slug centred on body y, full fidelity, with a linear
    damper Q = -c a' (c = ``damping``, N m s): the closed form of docs/model.md §17.3,

        a4 = A Bx Iz,            a3 = c Bx (A + Iz),
        a2 = W^2 (A Bx Iz + A Bx P - A Cy Iz + A P^2 - Bx Cy Iz + Bx Iz P + Cy^2 Iz
                  - 2 Cy Iz P + Iz P^2),
        a1 = c W^2 (Bx - Cy)(A + Iz - Cy),
        a0 = P W^4 (A + Iz - Cy)(Bx - Cy + P),

    with Bx = B + Ix, Cy = C + Iy (slug moments at the equilibrium angle), P = dPxy/dalpha
    there (= -rho S R^3 sin(beta) for the thin-ring slug) and W = |h| / Cy. Derived by
    hand from the linearized momenta, independently of :func:`jacobian`'s symbolic model
    (the tests hold its roots against that Jacobian's eigenvalues)."""
    alpha = equilibrium_alphas(cfg.slug_angle_rad)["centred on body y"]
    ix, iy, iz, _ = cfg.slug_moments(alpha)
    scale = cfg.ring_inertia_scale_kg_m2
    p = -4.0 * scale * math.sin(cfg.slug_angle_rad)
    a, bx, cy = cfg.A_kg_m2, cfg.B_kg_m2 + ix, cfg.C_kg_m2 + iy
    w = cfg.h_mag / cy
    c = float(damping)
    a2 = w * w * (a * bx * iz + a * bx * p - a * cy * iz + a * p * p - bx * cy * iz
                  + bx * iz * p + cy * cy * iz - 2.0 * cy * iz * p + iz * p * p)
    return np.array([a * bx * iz, c * bx * (a + iz), a2,
                     c * w * w * (bx - cy) * (a + iz - cy),
                     p * w ** 4 * (a + iz - cy) * (bx - cy + p)])


def spin_stability(cfg: AmapsConfig, axis: str, model: str = "frictionless",
                   fidelity: str = "full", alpha: float | None = None,
                   damping: float | None = None) -> AxisStability:
    """Linear stability of steady spin about body ``axis`` with |h| = cfg.h_mag.

    ``alpha``: the slug angle of the equilibrium; default for x/y the "centred on
    body y" root of Pxy = 0, for z cfg.alpha0_rad. ``damping``: c of the viscous
    model (default :func:`equivalent_viscous_coefficient`). See the module docstring
    for the models and for which zero eigenvalues are removed.
    """
    if model not in MODELS:
        raise ValueError(f"unknown model {model!r}; choose one of {', '.join(MODELS)}")
    if model == "rigid":
        alpha, position = _equilibrium_alpha(cfg, axis, alpha)
        p = dm.params_vector(cfg, fidelity)
        res = rigid_stability(dm.inertia_matrix(alpha, p), cfg.h_mag, fidelity=fidelity,
                              alpha=alpha, slug_position=f"locked, {position}")
        return next(r for r in res if r.axis == axis)
    modes = linear_modes(cfg, axis, model, fidelity, alpha, damping)
    eigs = modes.eigenvalues
    w = dm.body_rates(full_state(modes.equilibrium), modes.params)[0]
    scale = max(np.linalg.norm(modes.jacobian), float(np.linalg.norm(w)))
    return AxisStability(
        axis=axis, label=AXIS_LABELS[axis], model=model, fidelity=fidelity,
        alpha_rad=modes.alpha_rad, slug_position=modes.slug_position,
        spin_rate_rad_s=float(np.linalg.norm(w)), eigenvalues=eigs,
        neutral=modes.neutral, max_real_part=float(np.max(eigs.real)),
        verdict=verdict_of(eigs, scale), note=modes.note)


def stability_report(cfg: AmapsConfig, model: str = "frictionless", fidelity: str = "full",
                     damping: float | None = None) -> dict[str, list[AxisStability]]:
    """Every relative equilibrium of every axis: x and y at both slug positions, z at alpha0."""
    out: dict[str, list[AxisStability]] = {}
    roots = equilibrium_alphas(cfg.slug_angle_rad)
    for axis in AXES:
        alphas = [cfg.alpha0_rad] if axis == "z" else list(roots.values())
        out[axis] = [spin_stability(cfg, axis, model, fidelity, a, damping) for a in alphas]
    return out
