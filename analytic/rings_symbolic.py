"""The N-ring discrete-parameter model derived symbolically (sympy) from the kinetic
energy, independently of the hand-written right-hand side of :mod:`analytic.multi_ring`
(docs/model.md §15).

One ring: centre c, in-plane unit vectors u, v and axis n (body axes, all symbols), mean
radius R, line density lambda = rho S, slug span beta, slug angle alpha and rate
alpha-dot. A point of the slug at arc angle s is r(s) = c + rho(s),
rho(s) = R (cos s u + sin s v); its velocity in the inertial frame, written in body axes,
is w x r + alpha-dot n x rho (the bus turns at w about the pivot O, the slug turns at
alpha-dot about the ring axis through c). The ring's kinetic energy is the integral

    T_k = (1/2) integral_{alpha}^{alpha+beta} |w x r(s) + alpha-dot n x rho(s)|^2 lambda R ds

done by sympy, and the whole system's T = w.diag(B, C, A) w / 2 + sum_k T_k. From it:

    h = dT/dw (about O, body axes), p_k = dT/d(alpha-dot_k), dT/dalpha_k,
    mass matrix M = d^2 T / d(w, alpha-dot)^2 (T is quadratic in the velocities),

and the equations of motion dh/dt = h x w (Euler, no torque about O) and
dp_k/dt = dT/dalpha_k + Q_k (Lagrange; alpha_k are true coordinates and T does not
depend on the attitude). :func:`derivative` evaluates them numerically by solving
M (w, alpha-dot) = (h - h_r e_z, p), for comparison with the compiled right-hand side.
"""

from __future__ import annotations

import functools

import numpy as np
import sympy as sp

from analytic import multi_ring as mr
from analytic import slug

WX, WY, WZ = sp.symbols("omega_x omega_y omega_z", real=True)
ALPHA, ADOT, S = sp.symbols("alpha alphadot s", real=True)
R, LAM, BETA = sp.symbols("R lambda beta", positive=True)
U = sp.Matrix(sp.symbols("u_x u_y u_z", real=True))
V = sp.Matrix(sp.symbols("v_x v_y v_z", real=True))
N = sp.Matrix(sp.symbols("n_x n_y n_z", real=True))
CEN = sp.Matrix(sp.symbols("c_x c_y c_z", real=True))
A, B, C = sp.symbols("A B C", positive=True)
RING_SYMBOLS = (*U, *V, *N, *CEN, R, LAM, BETA)
"""The parameters of one ring, in the order of :data:`analytic.multi_ring.RING_STRIDE`
(less the friction coefficient)."""


@functools.cache
def ring_kinetic_energy() -> sp.Expr:
    """T_k(w, alpha-dot, alpha) of one ring (module docstring), J."""
    w = sp.Matrix([WX, WY, WZ])
    rho = R * (sp.cos(S) * U + sp.sin(S) * V)
    vel = w.cross(CEN + rho) + ADOT * N.cross(rho)
    integrand = sp.expand(sp.Rational(1, 2) * (vel.T * vel)[0] * LAM * R)
    # The integrand is a polynomial of degree 2 in (cos s, sin s): integrate each of its
    # six monomials once (sympy's integrate on the whole expression is ~10x slower).
    cs, sn = sp.symbols("cs sn")
    poly = sp.Poly(integrand.subs({sp.cos(S): cs, sp.sin(S): sn}), cs, sn)
    total = sp.Integer(0)
    for (i, j), coeff in poly.terms():
        total += coeff * sp.integrate(sp.cos(S) ** i * sp.sin(S) ** j, (S, ALPHA, ALPHA + BETA))
    return total


@functools.cache
def ring_terms():
    """Lambdified (dT_k/dw (3), dT_k/d(alpha-dot), dT_k/dalpha, Hessian of T_k in
    (w, alpha-dot) (4 x 4)) of one ring, functions of (w, alpha-dot, alpha, ring symbols)."""
    t = ring_kinetic_energy()
    vel = (WX, WY, WZ, ADOT)
    grad = [sp.diff(t, x) for x in vel]
    hess = sp.Matrix(4, 4, lambda i, j: sp.diff(grad[i], vel[j]))
    force = sp.diff(t, ALPHA)
    args = (WX, WY, WZ, ADOT, ALPHA, *RING_SYMBOLS)
    return (sp.lambdify(args, grad, "numpy"),
            sp.lambdify(args, force, "numpy"),
            sp.lambdify(args, hess, "numpy"))


def _ring_args(p: np.ndarray, k: int):
    b = mr.N_HEADER + mr.RING_STRIDE * k
    return tuple(float(x) for x in p[b:b + 15])


def mass_matrix(alpha: np.ndarray, p: np.ndarray) -> np.ndarray:
    """M (3+N, 3+N) of the velocities (w, alpha-dot): h - h_r e_z = M[:3] (w, a'),
    p_k = M[3+k] (w, a'), from the symbolic T."""
    n = int(p[mr.P_N])
    m = np.zeros((3 + n, 3 + n))
    m[:3, :3] = np.diag([p[mr.P_B], p[mr.P_C], p[mr.P_A]])
    _, _, hess = ring_terms()
    for k in range(n):
        h = np.array(hess(0.0, 0.0, 0.0, 0.0, float(alpha[k]), *_ring_args(p, k)), float)
        idx = [0, 1, 2, 3 + k]
        m[np.ix_(idx, idx)] += h
    return m


def kinetic_energy_from_rates(w, adot, alpha, p: np.ndarray) -> float:
    """T (J) of body rates w, slug rates and angles, from the symbolic mass matrix."""
    x = np.concatenate([np.asarray(w, float), np.asarray(adot, float)])
    return 0.5 * float(x @ mass_matrix(alpha, p) @ x)


def derivative(y: np.ndarray, p: np.ndarray, friction_law: str = "blasius") -> np.ndarray:
    """dy/dt in the layout of :mod:`analytic.multi_ring`, from the symbolic equations."""
    n = int(p[mr.P_N])
    alpha = y[3:3 + n]
    m = mass_matrix(alpha, p)
    rhs = np.concatenate([y[0:3] - np.array([0.0, 0.0, p[mr.P_HR]]), y[3 + n:3 + 2 * n]])
    x = np.linalg.solve(m, rhs)
    w, adot = x[:3], x[3:]
    _, force, _ = ring_terms()
    law = slug.friction_law(friction_law).law
    dy = np.zeros(mr.n_state(n))
    dy[0:3] = np.cross(y[0:3], w)
    dy[3:3 + n] = adot
    power = 0.0
    for k in range(n):
        q, pw = law(adot[k], p[mr.N_HEADER + mr.RING_STRIDE * k + 15],
                    p[mr.N_HEADER + mr.RING_STRIDE * k + 16])
        dy[3 + n + k] = float(force(*w, adot[k], alpha[k], *_ring_args(p, k))) + q
        power += pw
    dy[3 + 2 * n] = power
    o = 4 + 2 * n
    qw, qx, qy, qz = y[o:o + 4]
    wx, wy, wz = w
    dy[o:o + 4] = 0.5 * np.array([-qx * wx - qy * wy - qz * wz, qw * wx + qy * wz - qz * wy,
                                  qw * wy + qz * wx - qx * wz, qw * wz + qx * wy - qy * wx])
    return dy
