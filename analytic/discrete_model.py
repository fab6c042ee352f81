"""The paper's discrete-parameter model, in a singularity-free state.

State vector y (10 entries, SI):

    y[0:3]  h = (hx, hy, hz)   total angular momentum in body axes, kg m^2/s
    y[3]    alpha              slug trailing-edge angle from body x, rad
    y[4]    p_alpha            slug generalized momentum dT/d(alpha-dot) = Iz (wz + alpha-dot)
    y[5]    e_diss             energy dissipated by the Blasius friction so far, J
    y[6:10] q = (w, x, y, z)   attitude quaternion, body to inertial (MuJoCo's order)

Equations (docs/model.md §4, with the fidelities of §4.6):

    rates   [hx, hy] = [[B + Ix, -f Pxy], [-f Pxy, C + Iy]] [wx, wy]
            wz = (hz - p_alpha - h_r) / A,  alpha-dot = p_alpha / Iz - wz
    Euler   dh/dt = h x w                               (body axes, no external torque)
    slug    dp_alpha/dt = dT/dalpha + Q
                       = Pxy (wx^2 - wy^2) - f (Iy - Ix) wx wy + Q
            (dIx/dalpha = 2 Pxy, dIy/dalpha = -2 Pxy, dPxy/dalpha = Iy - Ix)
    Blasius Q = -K sign(alpha-dot) |alpha-dot|^(7/4),  de_diss/dt = K |alpha-dot|^(11/4)
            (or the configuration's other law, (Q, -Q alpha-dot), docs/model.md §3.1)
    attitude dq/dt = q (x) (0, w) / 2

with f = 0 for the ``paper`` fidelity (Pxy neglected in h and T, as published)
and f = 1 for ``full`` (a rigid slug). Both are exact Lagrangian systems, so
|h| is constant and dT/dt = Q alpha-dot hold as identities.

Optional gyrostat rotor (the design measure against the final-spin ambiguity):
an axisymmetric rotor on a frictionless hinge about body z carries a constant
axial angular momentum h_r (``AmapsConfig.rotor_momentum_kg_m2_s``), which adds
to hz; its transverse inertia is taken as part of A, B, C. T excludes the
rotor's own axial energy h_r^2 / (2 J_r), a constant: T = ((h - h_r e_z).w +
p_alpha alpha-dot) / 2. With h_r = 0 the equations are exactly the plain model.

The right-hand side is written once, as scalar Python, and compiled with numba
for the integrator (its machine code kept in a cache that later processes load
without numba, :mod:`analytic._native`); the un-compiled function is the readable
reference. The slug's
thin-ring moments and its friction law are the scalar kernels of
:mod:`analytic.slug`; the law is the configuration's (``AmapsConfig.friction_law``).
"""

from __future__ import annotations

import ctypes
import functools
import math
import sys
from dataclasses import dataclass

import numpy as np

from analytic import _native, slug
from analytic._jit import source_key, with_globals
from analytic.config import AmapsConfig, ConfigError
from analytic.quaternion import quat_313
from analytic.slug import ring_moments

FIDELITIES = ("paper", "full")
N_STATE = 10
IDX_H = slice(0, 3)
IDX_ALPHA = 3
IDX_P = 4
IDX_E = 5
IDX_Q = slice(6, 10)

# Parameter vector layout passed to the compiled right-hand side.
P_A, P_B, P_C, P_SCALE, P_BETA, P_K, P_FULL, P_HR, P_AC = range(9)
N_PARAMS = 9

DEFAULT_FRICTION_LAW = "blasius"
"""The law of :func:`derivative_into` called directly, and of a bare :func:`compiled`."""
_friction = slug.friction_law(DEFAULT_FRICTION_LAW).law
"""The friction kernel :func:`derivative_into` calls: (a', K, a_c) -> (Q, P)."""


def params_vector(cfg: AmapsConfig, fidelity: str) -> np.ndarray:
    """Pack (A, B, C, rho S R^3/4, beta, K, full flag, h_r, a_c) for the right-hand
    side, SI.

    K is the friction law's coefficient (Blasius: N m s^(7/4)), a_c its crossover slug
    rate (rad/s; 0 for Blasius)."""
    if fidelity not in FIDELITIES:
        raise ConfigError(f"unknown model fidelity {fidelity!r}; choose one of "
                          f"{', '.join(FIDELITIES)}")
    if not cfg.original_geometry:
        raise ConfigError("this configuration has a damper list: its model is "
                          "analytic.multi_ring (docs/model.md §15), not the one-ring model")
    return np.array([cfg.A_kg_m2, cfg.B_kg_m2, cfg.C_kg_m2, cfg.ring_inertia_scale_kg_m2,
                     cfg.slug_angle_rad, cfg.friction_coefficient,
                     1.0 if fidelity == "full" else 0.0, cfg.rotor_momentum_kg_m2_s,
                     cfg.friction_crossover_rate_rad_s])


def _rates(y, p):
    """Body rates (wx, wy, wz) and alpha-dot from the state (see module docstring)."""
    ix, iy, iz, pxy = ring_moments(y[3], p[P_BETA], p[P_SCALE])
    f = p[P_FULL]
    jxx = p[P_B] + ix
    jyy = p[P_C] + iy
    jxy = -f * pxy
    det = jxx * jyy - jxy * jxy
    wx = (jyy * y[0] - jxy * y[1]) / det
    wy = (jxx * y[1] - jxy * y[0]) / det
    wz = (y[2] - y[4] - p[P_HR]) / p[P_A]
    adot = y[4] / iz - wz
    return wx, wy, wz, adot, ix, iy, iz, pxy


def derivative_into(dy, t, y, p):
    """Write dy/dt of the discrete-parameter model into ``dy`` (module docstring equations)."""
    wx, wy, wz, adot, ix, iy, iz, pxy = _rates(y, p)
    hx, hy, hz = y[0], y[1], y[2]
    dy[0] = hy * wz - hz * wy
    dy[1] = hz * wx - hx * wz
    dy[2] = hx * wy - hy * wx
    dy[3] = adot
    q_friction, power = _friction(adot, p[P_K], p[P_AC])
    dy[4] = pxy * (wx * wx - wy * wy) - p[P_FULL] * (iy - ix) * wx * wy + q_friction
    dy[5] = power
    qw, qx, qy, qz = y[6], y[7], y[8], y[9]
    dy[6] = 0.5 * (-qx * wx - qy * wy - qz * wz)
    dy[7] = 0.5 * (qw * wx + qy * wz - qz * wy)
    dy[8] = 0.5 * (qw * wy + qz * wx - qx * wz)
    dy[9] = 0.5 * (qw * wz + qx * wy - qy * wx)


def derivative_numpy(t: float, y: np.ndarray, p: np.ndarray,
                     friction_law: str = DEFAULT_FRICTION_LAW) -> np.ndarray:
    """dy/dt as a new array (plain Python reference; the same code numba compiles)."""
    dy = np.empty(N_STATE)
    _python_derivative(friction_law)(dy, t, y, p)
    return dy


@functools.cache
def _python_derivative(friction_law: str):
    """:func:`derivative_into` with the named law's friction kernel, plain Python."""
    if friction_law == DEFAULT_FRICTION_LAW:
        return derivative_into
    return with_globals(derivative_into,
                              {"_friction": slug.friction_law(friction_law).law})


def body_rates(y: np.ndarray, p: np.ndarray):
    """(w (3,) rad/s, alpha-dot rad/s) for one state."""
    wx, wy, wz, adot, *_ = _rates(y, p)
    return np.array([wx, wy, wz]), adot


def inertia_matrix(alpha: float, p: np.ndarray) -> np.ndarray:
    """The whole system's inertia about the ring centre with the slug locked, body axes."""
    ix, iy, iz, pxy = ring_moments(alpha, p[P_BETA], p[P_SCALE])
    jxy = -p[P_FULL] * pxy
    return np.array([[p[P_B] + ix, jxy, 0.0], [jxy, p[P_C] + iy, 0.0],
                     [0.0, 0.0, p[P_A] + iz]])


def kinetic_energy(y: np.ndarray, p: np.ndarray) -> float:
    """T = (h - h_r e_z).w/2 + p_alpha alpha-dot/2 (the sum of squares of docs/model.md §4.2), J."""
    w, adot = body_rates(y, p)
    h = y[IDX_H] - np.array([0.0, 0.0, p[P_HR]])
    return 0.5 * float(np.dot(h, w)) + 0.5 * y[IDX_P] * adot


def quat_from_313(phi: float, theta: float, psi: float) -> np.ndarray:
    """Quaternion (w, x, y, z), body to inertial, of 3-1-3 angles Rz(phi) Rx(theta) Rz(psi)."""
    return quat_313(phi, theta, psi)


def initial_state(cfg: AmapsConfig, fidelity: str) -> np.ndarray:
    """y(0) of docs/model.md §6: H = C w0 along inertial Z, tilt theta0, slug at alpha0.

    The body rates follow from h(0) = J(alpha0) w(0) with the slug rate alpha-dot0
    (0 by default): hz = A wz + Iz (wz + alpha-dot0). The attitude is the 3-1-3
    rotation (phi = 0, theta, psi) that takes h(0) onto inertial Z.
    """
    p = params_vector(cfg, fidelity)
    h = cfg.h0_body()
    iz = ring_moments(cfg.alpha0_rad, p[P_BETA], p[P_SCALE])[2]
    wz = (h[2] - cfg.rotor_momentum_kg_m2_s - iz * cfg.alpha_dot0_rad_s) / (cfg.A_kg_m2 + iz)
    y = np.zeros(N_STATE)
    y[IDX_H] = h
    y[IDX_ALPHA] = cfg.alpha0_rad
    y[IDX_P] = iz * (wz + cfg.alpha_dot0_rad_s)
    theta = math.acos(max(-1.0, min(1.0, h[2] / cfg.h_mag)))
    psi = math.atan2(h[0], h[1])
    y[IDX_Q] = quat_from_313(0.0, theta, psi)
    return y


def rates_batch_into(w_out, adot_out, energy_out, ys, p):
    """Body rates, alpha-dot and T (J) for each row of an (N, 10) state array."""
    for i in range(ys.shape[0]):
        y = ys[i]
        wx, wy, wz, adot, ix, iy, iz, pxy = _rates(y, p)
        w_out[i, 0] = wx
        w_out[i, 1] = wy
        w_out[i, 2] = wz
        adot_out[i] = adot
        energy_out[i] = 0.5 * (y[0] * wx + y[1] * wy + (y[2] - p[P_HR]) * wz + y[4] * adot)


@dataclass(frozen=True)
class CompiledModel:
    """The compiled right-hand side as a C callback (the address CyRK's C++ solver
    calls) and a batch evaluator of body rates and energy (:func:`rates_batch_into`'s
    signature, run as a C callback too)."""

    address: int
    batch_address: int
    source: str
    """Where the machine code came from: "native cache" (loaded without numba,
    :mod:`analytic._native`) or "numba" (compiled in this process)."""

    def rates_batch_into(self, w_out, adot_out, energy_out, ys, p) -> None:
        """Body rates (rad/s), alpha-dot (rad/s) and T (J) of each row of ``ys``
        (N, 10) written into ``w_out`` (N, 3), ``adot_out`` (N,) and ``energy_out``
        (N,); every array float64 and C-contiguous, ``p`` of :data:`N_PARAMS`."""
        n = _check_batch_arrays(w_out, adot_out, energy_out, ys, p)
        _BATCH_SIGNATURE(self.batch_address)(
            w_out.ctypes.data, adot_out.ctypes.data, energy_out.ctypes.data,
            ys.ctypes.data, n, p.ctypes.data)


_BATCH_SIGNATURE = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                                    ctypes.c_void_p, ctypes.c_int64, ctypes.c_void_p)


def _check_batch_arrays(w_out, adot_out, energy_out, ys, p) -> int:
    """N rows, after checking the shapes, dtypes and layout the C callback assumes
    (it reads and writes through raw pointers)."""
    n = ys.shape[0] if isinstance(ys, np.ndarray) and ys.ndim == 2 else -1
    shapes = ((w_out, (n, 3)), (adot_out, (n,)), (energy_out, (n,)), (ys, (n, N_STATE)),
              (p, (N_PARAMS,)))
    for a, shape in shapes:
        if not (isinstance(a, np.ndarray) and a.dtype == np.float64 and a.shape == shape
                and a.flags.c_contiguous):
            raise TypeError(f"rates_batch_into: float64 C-contiguous arrays of shapes "
                            f"{[s for _, s in shapes]} expected")
    for a in (w_out, adot_out, energy_out):
        if not a.flags.writeable:
            raise TypeError("rates_batch_into: the output arrays must be writeable")
    return n


_COMPILED: dict[str, CompiledModel] = {}
_KEEP_ALIVE: list = []


def compiled(friction_law: str = DEFAULT_FRICTION_LAW) -> CompiledModel:
    """The right-hand side for CyRK and the batch evaluator with the named friction law
    (once per process and law), from the native cache when it holds them, else
    compiled with numba and stored there for the next process (:mod:`analytic._native`:
    a fresh process then loads them without importing numba).

    The kernels of :mod:`analytic.slug` and the functions above are compiled into two
    C callbacks that close over one integer (:mod:`analytic._jit`): a hash of the law's
    name and of this module's and :mod:`analytic.slug`'s source. An edited kernel or
    another law gets its own cache entry instead of a stale one.
    """
    if friction_law not in _COMPILED:
        slug.friction_law(friction_law)  # an unknown law: the registry's error
        key = source_key(friction_law, sys.modules[__name__], slug)
        names = (f"discrete_model-{friction_law}-rhs", f"discrete_model-{friction_law}-batch")
        addresses = [_native.load(name, key) for name in names]
        source = "native cache"
        if None in addresses:
            cfuncs = _compile_with_numba(friction_law, key)
            _KEEP_ALIVE.extend(cfuncs)
            for name, cfunc in zip(names, cfuncs, strict=True):
                _native.store(name, key, cfunc)
            addresses = [c.address for c in cfuncs]
            source = "numba"
        _COMPILED[friction_law] = CompiledModel(address=addresses[0],
                                                batch_address=addresses[1], source=source)
    return _COMPILED[friction_law]


def _compile_with_numba(friction_law: str, key: int):
    """(right-hand side, batch evaluator) as numba cfuncs compiled in this process."""
    import numba as nb

    law = slug.friction_law(friction_law)
    # numpy's error model: a division by zero gives inf or NaN (which the integrator and
    # the finite checks refuse) instead of raising, so no path of the callbacks can fail
    # (a cfunc cannot report an exception to its C caller; analytic._native).
    jit = functools.partial(nb.njit, error_model="numpy")  # linked into the entry points
    rates = jit(with_globals(_rates, {"ring_moments": jit(slug.ring_moments)}, key))
    deriv = jit(with_globals(derivative_into, {"_rates": rates,
                                               "_friction": jit(law.law)}, key))
    batch_impl = jit(with_globals(rates_batch_into, {"_rates": rates}, key))
    rhs_py, batch_py = _entry_points(key)
    f64p = nb.types.CPointer(nb.types.float64)
    rhs = nb.cfunc(nb.types.void(f64p, nb.types.float64, f64p, f64p), error_model="numpy")(
        with_globals(rhs_py, {"carray": nb.carray, "derivative_into": deriv}, key))
    batch = nb.cfunc(nb.types.void(f64p, f64p, f64p, f64p, nb.types.int64, f64p),
                     error_model="numpy")(
        with_globals(batch_py, {"carray": nb.carray, "rates_batch_into": batch_impl}, key))
    return rhs, batch


def _entry_points(key: int):
    """The two C callbacks, closing over ``key`` alone (see :func:`compiled`;
    ``carray``, ``derivative_into`` and ``rates_batch_into`` are bound to their
    compiled versions through the globals)."""

    def rhs(dy_ptr, t, y_ptr, p_ptr):  # pragma: no cover - runs in C
        if key < 0:  # never: ties the cache entry to the key
            return
        dy = carray(dy_ptr, (N_STATE,))  # noqa: F821 - bound in compiled()
        y = carray(y_ptr, (N_STATE,))  # noqa: F821
        p = carray(p_ptr, (N_PARAMS,))  # noqa: F821
        derivative_into(dy, t, y, p)

    def batch(w_ptr, adot_ptr, energy_ptr, ys_ptr, n, p_ptr):  # pragma: no cover - in C
        if key < 0:  # never: ties the cache entry to the key
            return
        rates_batch_into(carray(w_ptr, (n, 3)), carray(adot_ptr, (n,)),  # noqa: F821
                         carray(energy_ptr, (n,)), carray(ys_ptr, (n, N_STATE)),  # noqa: F821
                         carray(p_ptr, (N_PARAMS,)))  # noqa: F821

    return rhs, batch


# ------------------------------------------------------ vectorized forms (numpy arrays)
def slug_terms_array(alpha, p: np.ndarray):
    """(Ix, Iy, Iz, Pxy) arrays, kg m^2: the thin-ring slug terms (docs/model.md, state
    and equations) at the angles ``alpha`` (rad, any shape), for a parameter vector ``p``
    (:func:`params_vector` layout). The numpy twin of the scalar kernel of the
    right-hand side (:func:`analytic.slug.ring_moments`), for whole sample blocks."""
    alpha = np.atleast_1d(np.asarray(alpha, float))
    return slug.thin_ring_moments(alpha, p[P_BETA], p[P_SCALE])


def pivot_momentum_energy(p: np.ndarray, w: np.ndarray, alpha, alpha_dot):
    """(h (N, 3) body axes kg m^2/s, T (N,) J) of the ``full`` model (Pxy kept, rotor
    excluded) from body rates ``w`` (N, 3) rad/s, slug angle (rad) and rate (rad/s):

        h = [(B + Ix) wx - Pxy wy, (C + Iy) wy - Pxy wx, A wz + Iz (wz + alpha-dot)]
        T = [(B + Ix) wx^2 + (C + Iy) wy^2 + A wz^2 + Iz (wz + alpha-dot)^2] / 2 - Pxy wx wy

    (docs/model.md, state and equations): the momentum about the ring centre held fixed
    (the pivot) and the kinetic energy, the inverse of the rates of the right-hand side.
    """
    w = np.atleast_2d(w)
    ix, iy, iz, pxy = slug_terms_array(alpha, p)
    wx, wy, wz = w[:, 0], w[:, 1], w[:, 2]
    jxx, jyy = p[P_B] + ix, p[P_C] + iy
    sz = wz + alpha_dot
    h = np.stack([jxx * wx - pxy * wy, jyy * wy - pxy * wx, p[P_A] * wz + iz * sz], axis=-1)
    t = 0.5 * (jxx * wx * wx + jyy * wy * wy + p[P_A] * wz * wz + iz * sz * sz) - pxy * wx * wy
    return h, t
