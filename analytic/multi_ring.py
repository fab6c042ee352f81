"""The discrete-parameter model with N rigid slugs on rings at any axis and place
(docs/model.md §15), in the momentum form of :mod:`analytic.discrete_model`.

State vector y (8 + 2N entries, SI; for N = 1 the layout of discrete_model):

    y[0:3]          h        total angular momentum about the pivot, body axes, kg m^2/s
    y[3:3+N]        alpha_k  slug k's trailing-edge angle from its ring's u, rad
    y[3+N:3+2N]     p_k      slug k's momentum dT/d(alpha-dot_k), kg m^2/s
    y[3+2N]         e_diss   energy dissipated by the friction of every slug, J
    y[4+2N:8+2N]    q        attitude quaternion (w, x, y, z), body to inertial

Kinetic energy (bus pinned at the pivot O, rigid slugs; analytic/rings.py gives I_O,k,
g_k and Iz_k as functions of alpha_k):

    T = w.J(alpha) w / 2 + sum_k alpha-dot_k g_k.w + sum_k Iz_k alpha-dot_k^2 / 2,
    J = diag(B, C, A) + sum_k I_O,k

Momenta and rates:

    h - h_r e_z = J w + sum_k g_k alpha-dot_k,    p_k = g_k.w + Iz_k alpha-dot_k
    (J - sum_k g_k g_k^T / Iz_k) w = h - h_r e_z - sum_k g_k p_k / Iz_k,
    alpha-dot_k = (p_k - g_k.w) / Iz_k

Equations of motion (Euler about the pivot, Lagrange for each slug):

    dh/dt = h x w,   dp_k/dt = dT/dalpha_k + Q_k,
    dT/dalpha_k = s e2 (w_u^2 - w_v^2) - 2 s d2 w_u w_v + (c.F')|w|^2 - (c.w)(F'.w)
                  + alpha-dot_k (c x (n x F')).w
    with s = lambda R^3/4, d2 = sin 2(a+b) - sin 2a, e2 = cos 2a - cos 2(a+b),
    w_u = u.w, w_v = v.w, F = m rho_bar, F' = dF/dalpha = n x F (ring k's quantities);
    Q_k = the friction law of slug k (Blasius: -K_k sign(a')|a'|^(7/4)),
    de_diss/dt = sum_k P_k,   dq/dt = q (x) (0, w) / 2.

This is the ``full`` fidelity (products of inertia kept); the ``paper`` fidelity is
defined for the original geometry only and refused here. For one ring about z through
the pivot the equations are those of :mod:`analytic.discrete_model` (full);
tests/test_multi_ring.py checks the two right-hand sides agree to rounding, and the
configuration without a damper list keeps the original code path (bitwise unchanged).
"""

from __future__ import annotations

import functools
import math
import sys
from dataclasses import dataclass

import numpy as np

from analytic import diagnostics, slug
from analytic._jit import source_key, with_globals
from analytic.config import AmapsConfig, ConfigError
from analytic.quaternion import quat_313

N_HEADER = 5
P_A, P_B, P_C, P_HR, P_N = range(N_HEADER)
RING_STRIDE = 17
"""Per ring: u (3), v (3), n (3), c (3), R, lambda, beta, friction coefficient, the
friction law's crossover rate a_c (rad/s; 0 for Blasius, docs/model.md §3.1)."""


def n_state(n_rings: int) -> int:
    """8 + 2N state entries."""
    return 8 + 2 * n_rings


def check_fidelity(cfg: AmapsConfig, fidelity: str) -> None:
    """One line for a fidelity this model does not define."""
    if fidelity == "paper":
        raise ConfigError("the 'paper' fidelity (products of inertia neglected) is defined only "
                          "for the paper's one ring about body z through the pivot; this "
                          "configuration has a damper list: use the 'full' fidelity")
    if fidelity != "full":
        raise ConfigError(f"unknown model fidelity {fidelity!r}; choose one of paper, full")


def params_vector(cfg: AmapsConfig, fidelity: str = "full") -> np.ndarray:
    """Header (A, B, C, h_r, N) and one block of :data:`RING_STRIDE` per ring, SI."""
    check_fidelity(cfg, fidelity)
    rings = cfg.rings
    p = np.zeros(N_HEADER + RING_STRIDE * len(rings))
    p[:N_HEADER] = (cfg.A_kg_m2, cfg.B_kg_m2, cfg.C_kg_m2, cfg.rotor_momentum_kg_m2_s,
                    len(rings))
    for k, d in enumerate(rings):
        u, v, n = d.frame
        b = N_HEADER + RING_STRIDE * k
        p[b:b + 3], p[b + 3:b + 6], p[b + 6:b + 9] = u, v, n
        p[b + 9:b + 12] = d.centre_m
        p[b + 12:b + 17] = (d.ring_radius_m, d.line_density_kg_m, d.slug_angle_rad,
                            d.friction_coefficient(cfg.friction_law),
                            d.friction_crossover_rate_rad_s(cfg.friction_law))
    return p


# ------------------------------------------------------------------ scalar kernels
def ring_inertia(p, k, alpha):
    """Ring k's slug at alpha: (I_O xx, yy, zz, xy, xz, yz, g x, y, z, Iz), kg m^2
    (:mod:`analytic.rings`; a kernel: scalar code for numba, or alpha an array)."""
    b = N_HEADER + RING_STRIDE * k
    ux, uy, uz = p[b], p[b + 1], p[b + 2]
    vx, vy, vz = p[b + 3], p[b + 4], p[b + 5]
    nx, ny, nz = p[b + 6], p[b + 7], p[b + 8]
    cx, cy, cz = p[b + 9], p[b + 10], p[b + 11]
    r, lam, beta = p[b + 12], p[b + 13], p[b + 14]
    lr2 = lam * r * r
    s = lr2 * r / 4.0
    ab = alpha + beta
    f1 = lr2 * (np.sin(ab) - np.sin(alpha))
    f2 = lr2 * (np.cos(alpha) - np.cos(ab))
    fx, fy, fz = f1 * ux + f2 * vx, f1 * uy + f2 * vy, f1 * uz + f2 * vz
    d2 = np.sin(2.0 * ab) - np.sin(2.0 * alpha)
    e2 = np.cos(2.0 * alpha) - np.cos(2.0 * ab)
    auu, avv, auv = s * (2.0 * beta + d2), s * (2.0 * beta - d2), s * e2
    m2xx = auu * ux * ux + avv * vx * vx + 2.0 * auv * ux * vx
    m2yy = auu * uy * uy + avv * vy * vy + 2.0 * auv * uy * vy
    m2zz = auu * uz * uz + avv * vz * vz + 2.0 * auv * uz * vz
    m2xy = auu * ux * uy + avv * vx * vy + auv * (ux * vy + vx * uy)
    m2xz = auu * ux * uz + avv * vx * vz + auv * (ux * vz + vx * uz)
    m2yz = auu * uy * uz + avv * vy * vz + auv * (uy * vz + vy * uz)
    iz = 4.0 * s * beta
    m = lam * r * beta
    diag = iz + m * (cx * cx + cy * cy + cz * cz) + 2.0 * (cx * fx + cy * fy + cz * fz)
    ixx = diag - m2xx - m * cx * cx - 2.0 * cx * fx
    iyy = diag - m2yy - m * cy * cy - 2.0 * cy * fy
    izz = diag - m2zz - m * cz * cz - 2.0 * cz * fz
    ixy = -m2xy - m * cx * cy - (cx * fy + fx * cy)
    ixz = -m2xz - m * cx * cz - (cx * fz + fx * cz)
    iyz = -m2yz - m * cy * cz - (cy * fz + fy * cz)
    # g = c x (n x F) + Iz n = n (c.F) - F (c.n) + Iz n
    cf = cx * fx + cy * fy + cz * fz
    cn = cx * nx + cy * ny + cz * nz
    gx = nx * (cf + iz) - fx * cn
    gy = ny * (cf + iz) - fy * cn
    gz = nz * (cf + iz) - fz * cn
    return ixx, iyy, izz, ixy, ixz, iyz, gx, gy, gz, iz


def ring_force(p, k, alpha, wx, wy, wz, adot):
    """dT/dalpha_k (N m) of the module docstring at body rates w and slug rate adot."""
    b = N_HEADER + RING_STRIDE * k
    ux, uy, uz = p[b], p[b + 1], p[b + 2]
    vx, vy, vz = p[b + 3], p[b + 4], p[b + 5]
    nx, ny, nz = p[b + 6], p[b + 7], p[b + 8]
    cx, cy, cz = p[b + 9], p[b + 10], p[b + 11]
    r, lam, beta = p[b + 12], p[b + 13], p[b + 14]
    lr2 = lam * r * r
    s = lr2 * r / 4.0
    ab = alpha + beta
    # F' = dF/dalpha = lambda R^2 [(cos(a+b) - cos a) u + (sin(a+b) - sin a) v]
    g1 = lr2 * (np.cos(ab) - np.cos(alpha))
    g2 = lr2 * (np.sin(ab) - np.sin(alpha))
    fx, fy, fz = g1 * ux + g2 * vx, g1 * uy + g2 * vy, g1 * uz + g2 * vz
    d2 = np.sin(2.0 * ab) - np.sin(2.0 * alpha)
    e2 = np.cos(2.0 * alpha) - np.cos(2.0 * ab)
    wu = ux * wx + uy * wy + uz * wz
    wv = vx * wx + vy * wy + vz * wz
    cw = cx * wx + cy * wy + cz * wz
    cfp = cx * fx + cy * fy + cz * fz
    fw = fx * wx + fy * wy + fz * wz
    ww = wx * wx + wy * wy + wz * wz
    # (c x (n x F')).w = (c.F')(n.w) - (c.n)(F'.w)
    nw = nx * wx + ny * wy + nz * wz
    cn = cx * nx + cy * ny + cz * nz
    return (s * e2 * (wu * wu - wv * wv) - 2.0 * s * d2 * wu * wv + cfp * ww - cw * fw
            + adot * (cfp * nw - cn * fw))


def rates_into(w, adot, y, p):
    """Body rates w (3,) and slug rates adot (N,) from the state (module docstring)."""
    n = int(p[P_N])
    jxx, jyy, jzz, jxy, jxz, jyz = p[P_B], p[P_C], p[P_A], 0.0, 0.0, 0.0
    bx, by, bz = y[0], y[1], y[2] - p[P_HR]
    for k in range(n):
        ixx, iyy, izz, ixy, ixz, iyz, gx, gy, gz, iz = ring_inertia(p, k, y[3 + k])
        pk = y[3 + n + k]
        jxx += ixx - gx * gx / iz
        jyy += iyy - gy * gy / iz
        jzz += izz - gz * gz / iz
        jxy += ixy - gx * gy / iz
        jxz += ixz - gx * gz / iz
        jyz += iyz - gy * gz / iz
        bx -= gx * pk / iz
        by -= gy * pk / iz
        bz -= gz * pk / iz
    # symmetric 3 x 3 solve by cofactors
    c00 = jyy * jzz - jyz * jyz
    c01 = jxz * jyz - jxy * jzz
    c02 = jxy * jyz - jxz * jyy
    c11 = jxx * jzz - jxz * jxz
    c12 = jxy * jxz - jxx * jyz
    c22 = jxx * jyy - jxy * jxy
    det = jxx * c00 + jxy * c01 + jxz * c02
    w[0] = (c00 * bx + c01 * by + c02 * bz) / det
    w[1] = (c01 * bx + c11 * by + c12 * bz) / det
    w[2] = (c02 * bx + c12 * by + c22 * bz) / det
    for k in range(n):
        _, _, _, _, _, _, gx, gy, gz, iz = ring_inertia(p, k, y[3 + k])
        adot[k] = (y[3 + n + k] - gx * w[0] - gy * w[1] - gz * w[2]) / iz


def derivative_into(dy, t, y, p):
    """Write dy/dt (module docstring) into ``dy``; w and alpha-dot go through dy as
    scratch (dy[3:3+N] holds alpha-dot_k, which is its final value)."""
    n = int(p[P_N])
    w = dy[n + 3 + n:n + 3 + n + 3]  # scratch: overwritten below
    rates_into(w, dy[3:3 + n], y, p)
    wx, wy, wz = w[0], w[1], w[2]
    power = 0.0
    for k in range(n):
        adot = dy[3 + k]
        q_friction, pk = _friction(adot, p[N_HEADER + RING_STRIDE * k + 15],
                                   p[N_HEADER + RING_STRIDE * k + 16])
        dy[3 + n + k] = ring_force(p, k, y[3 + k], wx, wy, wz, adot) + q_friction
        power += pk
    hx, hy, hz = y[0], y[1], y[2]
    dy[0] = hy * wz - hz * wy
    dy[1] = hz * wx - hx * wz
    dy[2] = hx * wy - hy * wx
    dy[3 + 2 * n] = power
    o = 4 + 2 * n
    qw, qx, qy, qz = y[o], y[o + 1], y[o + 2], y[o + 3]
    dy[o] = 0.5 * (-qx * wx - qy * wy - qz * wz)
    dy[o + 1] = 0.5 * (qw * wx + qy * wz - qz * wy)
    dy[o + 2] = 0.5 * (qw * wy + qz * wx - qx * wz)
    dy[o + 3] = 0.5 * (qw * wz + qx * wy - qy * wx)


_friction = slug.friction_law("blasius").law


def derivative_numpy(t: float, y: np.ndarray, p: np.ndarray,
                     friction_law: str = "blasius") -> np.ndarray:
    """dy/dt as a new array (plain Python; the same code numba compiles)."""
    fn = derivative_into if friction_law == "blasius" else with_globals(
        derivative_into, {"_friction": slug.friction_law(friction_law).law})
    dy = np.empty(n_state(int(p[P_N])))
    fn(dy, t, np.asarray(y, float), p)
    return dy


def body_rates(y: np.ndarray, p: np.ndarray):
    """(w (3,) rad/s, alpha-dot (N,) rad/s) for one state."""
    w = np.empty(3)
    adot = np.empty(int(p[P_N]))
    rates_into(w, adot, np.asarray(y, float), p)
    return w, adot


def kinetic_energy(y: np.ndarray, p: np.ndarray) -> float:
    """T = ((h - h_r e_z).w + sum_k p_k alpha-dot_k) / 2, J."""
    n = int(p[P_N])
    w, adot = body_rates(y, p)
    h = np.array(y[0:3], float) - np.array([0.0, 0.0, p[P_HR]])
    return 0.5 * float(h @ w) + 0.5 * float(np.dot(y[3 + n:3 + 2 * n], adot))


def locked_inertia(alpha, p: np.ndarray):
    """(J (3, 3) with every slug locked, G (3, N) of the g_k, Iz (N,)) at angles alpha."""
    n = int(p[P_N])
    j = np.diag([p[P_B], p[P_C], p[P_A]]).astype(float)
    g = np.zeros((3, n))
    iz = np.zeros(n)
    for k in range(n):
        ixx, iyy, izz, ixy, ixz, iyz, gx, gy, gz, izk = ring_inertia(p, k, float(alpha[k]))
        j += np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        g[:, k] = gx, gy, gz
        iz[k] = izk
    return j, g, iz


FINAL_STARTS = 8
"""Starting slug angles of the search for T_final: every slug at k 2 pi / 8, k = 0..7."""


@functools.lru_cache(maxsize=64)
def final_energy_J(cfg: AmapsConfig, sense: int = +1) -> float:
    """T_final of N rings, J: the least kinetic energy at the conserved |h| with every
    slug at rest in its ring (the state the dissipation ends in: spin about the major
    axis of the locked assembly, each slug where that makes the energy least),

        T_final = min over alpha, u of  b.J(alpha)^-1 b / 2,   b = |h| u - h_r e_z,

    u a unit vector on the ``sense`` side (+1 or -1) of body z (J of
    :func:`locked_inertia`). Without a rotor u is the major axis of J and the sense
    does not matter: T_final = |h|^2 / (2 max_alpha lambda_max(J(alpha))). Searched by
    Nelder-Mead from :data:`FINAL_STARTS` slug angles (converged to 1e-13 in the
    energy); for one ring about z through the pivot it is the closed form
    (|h| - sense h_r)^2 / (2 (A + Iz)) of ``AmapsConfig.energy_final_sense_J``."""
    from scipy.optimize import minimize

    p = params_vector(cfg)
    n = int(p[P_N])
    h_mag, h_r = cfg.h_mag, cfg.rotor_momentum_kg_m2_s

    if h_r == 0.0:
        def energy(x):
            return 0.5 * h_mag**2 / np.linalg.eigvalsh(locked_inertia(x, p)[0])[-1]
    else:
        def energy(x):
            u = np.array([x[n], x[n + 1], float(sense)])
            b = h_mag * u / np.linalg.norm(u) - np.array([0.0, 0.0, h_r])
            return 0.5 * float(b @ np.linalg.solve(locked_inertia(x[:n], p)[0], b))

    extra = 0 if h_r == 0.0 else 2
    best = math.inf
    for a0 in 2.0 * math.pi * np.arange(FINAL_STARTS) / FINAL_STARTS:
        x0 = np.concatenate([np.full(n, a0), np.zeros(extra)])
        res = minimize(energy, x0, method="Nelder-Mead",
                       options={"xatol": 1e-9, "fatol": 1e-13 * h_mag**2 / cfg.A_kg_m2,
                                "maxiter": 4000 * (n + extra)})
        best = min(best, float(res.fun))
    return best


def initial_state(cfg: AmapsConfig, fidelity: str = "full") -> np.ndarray:
    """y(0) as in docs/model.md §6: h(0) = J w + sum_k g_k alpha-dot0 with every slug at
    its own alpha0 and the rate alpha_dot0_rad_s relative to its ring."""
    p = params_vector(cfg, fidelity)
    rings = cfg.rings
    n = len(rings)
    alpha = np.array([d.alpha0_rad for d in rings])
    adot = np.full(n, cfg.alpha_dot0_rad_s)
    h = cfg.h0_body()
    j, g, iz = locked_inertia(alpha, p)
    w = np.linalg.solve(j, h - np.array([0.0, 0.0, cfg.rotor_momentum_kg_m2_s]) - g @ adot)
    y = np.zeros(n_state(n))
    y[0:3] = h
    y[3:3 + n] = alpha
    y[3 + n:3 + 2 * n] = g.T @ w + iz * adot
    theta = math.acos(max(-1.0, min(1.0, h[2] / cfg.h_mag)))
    psi = math.atan2(h[0], h[1])
    y[4 + 2 * n:8 + 2 * n] = quat_313(0.0, theta, psi)
    return y


def rates_batch_into(w_out, adot_out, energy_out, ys, p):
    """Body rates (M, 3), slug rates (M, N) and T (M,) for each row of an (M, 8+2N) array."""
    n = int(p[P_N])
    for i in range(ys.shape[0]):
        y = ys[i]
        rates_into(w_out[i], adot_out[i], y, p)
        e = y[0] * w_out[i, 0] + y[1] * w_out[i, 1] + (y[2] - p[P_HR]) * w_out[i, 2]
        for k in range(n):
            e += y[3 + n + k] * adot_out[i, k]
        energy_out[i] = 0.5 * e


@dataclass(frozen=True)
class CompiledModel:
    """The right-hand side as a C callback (CyRK) and the batch evaluator."""

    address: int
    rates_batch_into: object
    rhs: object = None


_COMPILED: dict[str, CompiledModel] = {}
_KEEP_ALIVE: list = []


def compiled(friction_law: str = "blasius") -> CompiledModel:
    """Compile the right-hand side with the named friction law (once per process and law,
    cached on disk by numba under a hash of this module's and analytic.slug's source)."""
    if friction_law not in _COMPILED:
        import numba as nb

        law = slug.friction_law(friction_law)
        # numpy's error model: a division by zero gives inf or NaN (which the integrator
        # and the finite checks refuse) instead of raising; a cfunc cannot report an
        # exception to its C caller (numba prints it and returns with dy unwritten).
        jit = functools.partial(nb.njit, error_model="numpy")
        inertia = jit(ring_inertia)
        force = jit(ring_force)
        rates = jit(with_globals(rates_into, {"ring_inertia": inertia}))
        deriv = jit(with_globals(derivative_into, {"rates_into": rates, "ring_force": force,
                                                   "_friction": jit(law.law)}))
        batch_impl = jit(with_globals(rates_batch_into, {"rates_into": rates}))
        rhs_py, batch_py = _entry_points(source_key(friction_law, sys.modules[__name__], slug))
        sig = nb.types.void(nb.types.CPointer(nb.types.float64), nb.types.float64,
                            nb.types.CPointer(nb.types.float64),
                            nb.types.CPointer(nb.types.float64))
        rhs = nb.cfunc(sig, cache=True, error_model="numpy")(with_globals(
            rhs_py, {"carray": nb.carray, "derivative_into": deriv}))
        batch = jit(cache=True)(with_globals(batch_py, {"rates_batch_into": batch_impl}))
        _KEEP_ALIVE.append(rhs)
        _COMPILED[friction_law] = CompiledModel(rhs.address, batch, rhs)
    return _COMPILED[friction_law]


def _entry_points(key: int):
    def rhs(dy_ptr, t, y_ptr, p_ptr):  # pragma: no cover - runs in C
        if key < 0:  # never: ties the cache entry to the key
            return
        head = carray(p_ptr, (N_HEADER,))  # noqa: F821 - bound in compiled()
        n = int(head[P_N])
        p = carray(p_ptr, (N_HEADER + RING_STRIDE * n,))  # noqa: F821
        dy = carray(dy_ptr, (8 + 2 * n,))  # noqa: F821
        y = carray(y_ptr, (8 + 2 * n,))  # noqa: F821
        derivative_into(dy, t, y, p)

    def batch(w_out, adot_out, energy_out, ys, p):  # pragma: no cover - compiled
        if key < 0:
            return
        rates_batch_into(w_out, adot_out, energy_out, ys, p)

    return rhs, batch


def pivot_momentum_energy(p: np.ndarray, w: np.ndarray, alpha: np.ndarray,
                          alpha_dot: np.ndarray):
    """(h (M, 3) kg m^2/s, T (M,) J) about the pivot from body rates w (M, 3), slug angles
    and rates (M, N): h = J w + sum_k g_k alpha-dot_k, T of the module docstring (rotor
    excluded; vectorized over the M samples)."""
    w = np.atleast_2d(np.asarray(w, float))
    alpha = np.atleast_2d(np.asarray(alpha, float))
    adot = np.atleast_2d(np.asarray(alpha_dot, float))
    wx, wy, wz = w[:, 0], w[:, 1], w[:, 2]
    hx, hy, hz = p[P_B] * wx, p[P_C] * wy, p[P_A] * wz
    t = 0.5 * (p[P_B] * wx * wx + p[P_C] * wy * wy + p[P_A] * wz * wz)
    for k in range(int(p[P_N])):
        ixx, iyy, izz, ixy, ixz, iyz, gx, gy, gz, iz = ring_inertia(p, k, alpha[:, k])
        a = adot[:, k]
        jx = ixx * wx + ixy * wy + ixz * wz
        jy = ixy * wx + iyy * wy + iyz * wz
        jz = ixz * wx + iyz * wy + izz * wz
        hx = hx + jx + gx * a
        hy = hy + jy + gy * a
        hz = hz + jz + gz * a
        t = t + 0.5 * (jx * wx + jy * wy + jz * wz) + a * (gx * wx + gy * wy + gz * wz) \
            + 0.5 * iz * a * a
    return np.stack([hx, hy, hz], axis=-1), t


# ------------------------------------------------------------------ integration helpers
def sample_rates(cfg: AmapsConfig, ys: np.ndarray, p: np.ndarray):
    """(w (M, 3), alpha-dot (M, N), T (M,)) of states (M, 8+2N)."""
    n = int(p[P_N])
    m = ys.shape[0]
    w = np.empty((m, 3))
    adot = np.empty((m, n))
    energy = np.empty(m)
    compiled(cfg.friction_law).rates_batch_into(w, adot, energy, np.ascontiguousarray(ys), p)
    return w, adot, energy


def sample_columns(cfg: AmapsConfig, t: np.ndarray, y: np.ndarray,
                   p: np.ndarray) -> dict[str, np.ndarray]:
    """The contract's columns (:data:`analytic.run.COLUMNS`); alpha, alpha-dot and the
    Reynolds number are those of the first damper (``Run.states`` holds every slug)."""
    n = int(p[P_N])
    w, adot, energy = sample_rates(cfg, y, p)
    h = y[:, 0:3]
    o = 4 + 2 * n
    return {
        "t_s": t,
        "theta_rad": diagnostics.nutation_angle(h),
        "T_J": energy,
        "e_diss_J": y[:, 3 + 2 * n].copy(),
        "alpha_rad": y[:, 3].copy(),
        "alpha_dot_rad_s": adot[:, 0].copy(),
        "wx_rad_s": w[:, 0].copy(), "wy_rad_s": w[:, 1].copy(), "wz_rad_s": w[:, 2].copy(),
        "hx_kg_m2_s": h[:, 0].copy(), "hy_kg_m2_s": h[:, 1].copy(),
        "hz_kg_m2_s": h[:, 2].copy(),
        "h_mag_kg_m2_s": np.linalg.norm(h, axis=1),
        "reynolds": cfg.rings[0].reynolds(adot[:, 0]),
        "qw": y[:, o].copy(), "qx": y[:, o + 1].copy(), "qy": y[:, o + 2].copy(),
        "qz": y[:, o + 3].copy(),
    }


def tolerances(cfg: AmapsConfig, y0: np.ndarray, p: np.ndarray, rtol: float):
    """(rtol per entry, atol per entry): rtol times |h|, 1 rad, Iz_k w0, T0, 1."""
    t0 = kinetic_energy(y0, p)
    rings = cfg.rings
    scale = np.concatenate([[cfg.h_mag] * 3, np.ones(len(rings)),
                            [d.slug_Iz_kg_m2 * cfg.spin_rate_rad_s for d in rings],
                            [t0], np.ones(4)])
    return np.full(scale.size, rtol), rtol * scale
