r"""The energy-sink approximation of the AMAPS spin transfer (docs/model.md §12.2).

The idea (the paper's "energy sink method", Fitzgibbon and Smith): the damper
takes so little energy per nutation cycle that, cycle by cycle, the assembly
moves like a torque-free rigid body. The slow variable is the kinetic energy T
at the fixed angular momentum magnitude |h| = C w0; for each T the motion is
the torque-free polhode of that energy, and

    dT/dt = - < K |alpha-dot|^(11/4) >                                   (1)

with < . > the average over one polhode cycle and K the Blasius coefficient
(docs/model.md §3). T runs from T_start (the initial state of docs/model.md §6)
towards T_final = |h|^2 / (2 (A + Iz)) (pure spin about the major axis, the
slug riding along). What is approximate is alpha-dot: the slug's rate relative
to the ring has to be supplied by a *closure*.

Inertia of the polhode
----------------------
The rigid body carrying the polhode is the bus plus the slug locked to the
ring and averaged over the slug angle alpha (``inertia="averaged"``, default):

    Jx = B + Iz/2,   Jy = C + Iz/2,   Jz = A + Iz,

because the thin-ring moments of docs/model.md §2.3 average over alpha to
<Ix> = <Iy> = rho S beta R^3 / 2 = Iz/2 and <Pxy> = 0. With Jz = A + Iz the
polhode family ends exactly at T_final of docs/model.md §10. ``inertia="bus"`` keeps
(B, C, A + Iz) instead. Jz > Jx > Jy holds either way.

Body axes keep the paper's labels (z major, x intermediate, y minor). The
polhode energies are ordered

    T_final = h^2/(2 Jz)  <  T_sep = h^2/(2 Jx)  <  T_max = h^2/(2 Jy).

Above the separatrix T_sep the body-frame h circles the minor axis y
("minor" family, theta oscillates about 90 deg); below it h circles +z or -z
("major" family; this module reports the +z branch, theta < 90 deg, and the
mirror branch has theta -> pi - theta and the same rates).

Torque-free polhode (Jacobi elliptic functions, Landau-Lifshitz section 37)
--------------------------------------------------------------------------
With (I1, I2, I3) = (Jz, Jx, Jy) (a cyclic relabelling of (x, y, z), so the
Euler equations keep their form), e1 = 2 T I1 - h^2 >= 0, e3 = h^2 - 2 T I3 >= 0:

  major family (T < T_sep), tau = omega_p t,
    omega_p = sqrt((I1 - I2) e3 / (I1 I2 I3)),   m = (I2 - I3) e1 / ((I1 - I2) e3)
    wz =  sqrt(e3 / (I1 (I1 - I3))) dn(tau|m)
    wx = -sqrt(e1 / (I2 (I1 - I2))) sn(tau|m)
    wy =  sqrt(e1 / (I3 (I1 - I3))) cn(tau|m)
  minor family (T > T_sep),
    omega_p = sqrt((I2 - I3) e1 / (I1 I2 I3)),   m = (I1 - I2) e3 / ((I2 - I3) e1)
    wz =  sqrt(e3 / (I1 (I1 - I3))) cn(tau|m)
    wx = -sqrt(e3 / (I2 (I2 - I3))) sn(tau|m)
    wy =  sqrt(e1 / (I3 (I1 - I3))) dn(tau|m)

The period of the rate vector is P = 4 K(m) / omega_p (K the complete elliptic
integral of the first kind). Both families start (t = 0) at the same point
hx = 0, hy > 0, hz > 0 of the sphere |h| = const, so the slug state can be
carried across the separatrix. theta = arccos(hz/|h|) with hz = Jz wz.

Closure 1, ``paper`` (Fitzgibbon and Smith): alpha-dot = psi-dot
-----------------------------------------------------------------
psi is the 3-1-3 spin angle about body z; with H on inertial Z,
psi = atan2(hx, hy) and

    psi-dot = wz - hz (hx wx + hy wy) / (hx^2 + hy^2),                  (2)

i.e. the slug is assumed to stay fixed about z in the frame that precesses
with the line of nodes. The rate is K <|psi-dot|^(11/4)> over one cycle. The
assumption does not switch itself off near the major axis: on a small polhode
about z psi still turns once per polhode period, so the rate tends to a
non-zero limit as T -> T_final (the closure only claims validity for theta
above about 10 deg, where the slug regime holds). The integration of (1)
therefore reaches T_final in finite time, and T is held there afterwards.

Closure 2, ``driven``: the slug driven by the prescribed polhode (one-way coupling)
--------------------------------------------------------------------------------
The slug obeys its own Lagrange equation (docs/model.md §4.4 and §4.6, full fidelity)
with the body rates w(t) of the rigid polhode prescribed:

    d/dt[ Iz (wz + alpha-dot) ] = Pxy (wx^2 - wy^2) - f (Iy - Ix) wx wy + Q
    i.e.  Iz alpha-ddot = Pxy (wx^2 - wy^2) - f (Iy - Ix) wx wy + Q - Iz wz-dot,   (3)
    Q = - K sign(alpha-dot) |alpha-dot|^(7/4),   Jz wz-dot = (Jx - Jy) wx wy,

with Ix, Iy, Pxy the thin-ring moments at alpha (they depend on alpha), f = 1
(``slug_fidelity="full"``, the product of inertia kept) or 0 (``"paper"``).
The body does not feel the slug (that is the approximation). Equation (3) is
integrated with classical RK4 at a fixed step (P/n, n >= 256 and at most 1/64
of the minor-axis spin period) over whole polhode cycles; the rigid rates come
from the elliptic functions above at every half step, so the forcing is exactly
periodic. The energy dissipated in each cycle, E_c = integral K |alpha-dot|^(11/4)
dt, is followed until the slug reaches its steady response (block means of 8
cycles agreeing to 1e-3); the rate is E_c / P averaged over the last block, or
over the second half of the run when the response is not periodic (chaotic or
subharmonic responses exist near the separatrix) or the time cap is hit.

The forced slug is multistable: over wide ranges of T a librating response
(the slug swings about its centrifugal equilibrium, small dissipation) and a
rotating one (the slug slips by pi per cycle, several times more dissipation)
coexist. Which one holds depends on history, so the branch is an explicit
choice: ``branch="follow"`` (default) starts the slug at the configured
(alpha0, alpha-dot0) at T_start and carries its state from each tabulated T to
the next (the adiabatic history); ``branch="ensemble"`` averages the rates of
``n_phase`` such histories started at alpha0 + j pi / n_phase (the forcing has
period pi in alpha), and keeps their spread (``rate_min_W``, ``rate_max_W``).

Near the separatrix
-------------------
The polhode period diverges like P ~ (2/lambda) ln(16/(1 - m)) (two passages
near the unstable intermediate-axis spin, lambda its growth rate), while the
energy lost per cycle stays finite: during the long dwell near the saddle
(spin about body x) psi-dot -> 0 and the driven slug relaxes, so only the two
fast excursions dissipate. The cycle-averaged rate E_c / P therefore stays
finite and tends to zero only logarithmically, and the time to cross,
integral dT / rate ~ integral ln|T - T_sep| dT, is finite. In practice the
table is built in the coordinate sigma = logit(x), with x = (T_max - T) /
(T_max - T_sep) on the minor side and x = (T - T_final) / (T_sep - T_final) on
the major side, nodes uniform in sigma up to |1 - x| = 1e-5 on both sides of
the separatrix (and down to x = 1e-6 near T_final): the separatrix and both
ends are approached geometrically, ln(rate) is interpolated linearly in sigma,
and the time

    t(T) = integral_T^T_start dT' / rate(T')                             (4)

is accumulated by the trapezoid rule in sigma on a 16-fold refined grid, where
the integrand |dT/dsigma| / rate is smooth (|dT/dsigma| = W x (1 - x), W the
energy width of the side, tames the logarithm and the power laws at the ends).
The band |1 - x| < 1e-5 around the separatrix (1e-5 of each side's width) is
crossed at the smaller of the two edge rates; since E_c is finite there and P
grows like ln(1/|1 - x|), the band average of P exceeds its edge value by only
1/ln(1e5) ~ 9 %, so this underestimates a crossing time that is itself a
fraction of a second for the Table 1 cases. T(t) is the inverse of (4).

Starting energy and comparison with the full model
--------------------------------------------------
T_start defaults to the initial momentum h(0) of docs/model.md §6 on the polhode body,
sum h_i^2/(2 J_i); the discrete model's T(0) uses J(alpha0) and the slug's
alpha0 (case K: 1049.0 J against T_start = 1040.8 J), and part of its energy
sits in the slug's swing about its centrifugal equilibrium rather than in the
polhode. The comparable quantity is therefore the discrete model's polhode
energy T_p(t) = sum h_i(t)^2/(2 J_i), averaged over a cycle;
:func:`compare_with_discrete` reports from-start, matched-start and
rate-at-equal-T_p comparisons with the full model.

Units: SI throughout (J, W, s, rad, kg m^2); names carry the unit.
Units: SI throughout (J, W, s, rad, kg m^2); names carry the unit.
"""

from __future__ import annotations

import functools
import itertools
import math
import sys
from dataclasses import dataclass

import numba as nb
import numpy as np

from analytic import slug as _slug
from analytic._jit import source_key, with_globals
from analytic.config import AmapsConfig, ConfigError
from analytic.rigid_exact import RigidSolution
from analytic.slug import ring_moments

CLOSURES = ("paper", "driven")
BRANCHES = ("follow", "ensemble")
INERTIAS = ("averaged", "bus")
SLUG_FIDELITIES = ("paper", "full")

SEPARATRIX_GAP = 1e-5
"""Relative distance |1 - x| from the separatrix at which the table stops on each side."""
FINAL_GAP = 1e-6
"""Relative distance x = (T - T_final)/(T_sep - T_final) of the last node near T_final."""
_STEPS_PER_SPIN = 64
_MIN_STEPS_PER_CYCLE = 256
_BLOCK_CYCLES = 8
_REFINE = 16


# --------------------------------------------------------------------- inertia
def polhode_inertia(cfg: AmapsConfig, inertia: str = "averaged") -> np.ndarray:
    """(Jx, Jy, Jz) of the rigid body carrying the polhode, kg m^2 (module docstring).

    ``averaged``: (B + Iz/2, C + Iz/2, A + Iz), the bus plus the locked slug
    averaged over alpha; ``bus``: (B, C, A + Iz).
    """
    if inertia not in INERTIAS:
        raise ConfigError(f"unknown polhode inertia {inertia!r}; choose one of "
                          f"{', '.join(INERTIAS)}")
    iz = cfg.slug_Iz_kg_m2
    half = 0.5 * iz if inertia == "averaged" else 0.0
    return np.array([cfg.B_kg_m2 + half, cfg.C_kg_m2 + half, cfg.A_kg_m2 + iz])


def energy_levels(J: np.ndarray, h_mag: float) -> tuple[float, float, float]:
    """(T_final, T_sep, T_max) = h^2 / (2 (Jz, Jx, Jy)), J."""
    h2 = h_mag * h_mag
    return h2 / (2.0 * J[2]), h2 / (2.0 * J[0]), h2 / (2.0 * J[1])


def polhode_energy(J: np.ndarray, h_body: np.ndarray) -> np.ndarray:
    """T = sum h_i^2 / (2 J_i) of body-frame momenta (..., 3) on the polhode body, J."""
    h_body = np.asarray(h_body, dtype=float)
    return 0.5 * np.sum(h_body * h_body / J, axis=-1)


# --------------------------------------------------------------------- polhode
@dataclass(frozen=True)
class Polhode:
    """The torque-free motion of energy ``energy_J`` at |h| = ``h_mag`` (module docstring).

    ``family`` is "major" (h circles +z) or "minor" (h circles +y); t = 0 is the
    point hx = 0, hy > 0, hz > 0. The motion itself is the exact solution of
    :mod:`analytic.rigid_exact` from that point (``solution``).
    """

    J: np.ndarray
    h_mag: float
    energy_J: float
    family: str
    omega_p: float
    """lam of :class:`analytic.rigid_exact.RigidSolution`, 1/s."""
    m: float
    solution: RigidSolution

    @property
    def period_s(self) -> float:
        """Period of the body rates, P = 4 K(m) / omega_p, s."""
        return self.solution.period

    def rates(self, t) -> np.ndarray:
        """Body rates (..., 3) = (wx, wy, wz) at times t (s), rad/s."""
        return self.solution.omega(t)

    def momenta(self, t) -> np.ndarray:
        """Body-frame angular momentum (..., 3) at times t, kg m^2/s."""
        return self.J * self.rates(t)

    def sample_times(self, n: int | None = None) -> np.ndarray:
        """n times uniform over one period, [0, P) (n defaults to one that resolves the
        narrow excursions near the separatrix: 64 per unit of tau, at least 1024)."""
        if n is None:
            n = max(1024, math.ceil(64 * self.period_s * self.omega_p))
        return np.arange(n) * (self.period_s / n)


def polhode(J: np.ndarray, h_mag: float, energy_J: float) -> Polhode:
    """The polhode of energy T (J) at |h| (kg m^2/s) on the body (Jx, Jy, Jz).

    Its t = 0 point hx = 0 solves hy^2/Jy + hz^2/Jz = 2T with hy^2 + hz^2 = |h|^2:
    wy = sqrt((2 T Jz - h^2) / (Jy (Jz - Jy))), wz = sqrt((h^2 - 2 T Jy) / (Jz (Jz - Jy))).
    """
    jx, jy, jz = (float(v) for v in J)
    h2 = h_mag * h_mag
    t_final, t_sep, t_max = energy_levels(J, h_mag)
    if not t_final < energy_J < t_max or energy_J == t_sep:
        raise ConfigError(f"polhode energy {energy_J!r} J outside ({t_final:g}, {t_max:g}) J "
                          "or on the separatrix")
    wy = math.sqrt((2.0 * energy_J * jz - h2) / (jy * (jz - jy)))
    wz = math.sqrt((h2 - 2.0 * energy_J * jy) / (jz * (jz - jy)))
    sol = RigidSolution(np.array([jx, jy, jz]), np.array([0.0, wy, wz]))
    family = "major" if energy_J < t_sep else "minor"
    return Polhode(J=np.array([jx, jy, jz]), h_mag=float(h_mag), energy_J=float(energy_J),
                   family=family, omega_p=sol.lam, m=sol.m, solution=sol)


def theta_stats(pol: Polhode, n: int | None = None) -> tuple[float, float, float]:
    """(mean, min, max) of theta = arccos(hz/|h|) over one cycle, rad (+z branch).

    The mean is the time average over the period (periodic trapezoid rule on
    uniform samples, spectrally accurate for this smooth periodic function).
    For the minor family it is pi/2 by the symmetry hz -> -hz.
    """
    h = pol.momenta(pol.sample_times(n))
    theta = np.arccos(np.clip(h[:, 2] / pol.h_mag, -1.0, 1.0))
    return float(theta.mean()), float(theta.min()), float(theta.max())


def psi_dot(J: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Equation (2): the 3-1-3 spin rate psi-dot = d/dt atan2(hx, hy), rad/s, for rates (..., 3)."""
    h = J * w
    hx, hy, hz = h[..., 0], h[..., 1], h[..., 2]
    return w[..., 2] - hz * (hx * w[..., 0] + hy * w[..., 1]) / (hx * hx + hy * hy)


# ------------------------------------------------------- closures on one polhode
@dataclass(frozen=True)
class CycleResult:
    """One polhode cycle of a closure: rate_W = energy_per_cycle_J / period_s."""

    rate_W: float
    rate_min_W: float
    rate_max_W: float
    energy_per_cycle_J: float
    period_s: float
    adot_rms_rad_s: float
    converged: bool


def paper_cycle(pol: Polhode, blasius_K: float, n: int | None = None,
                friction_law: str = "blasius", crossover_rate_rad_s: float = 0.0
                ) -> CycleResult:
    """Closure 1: rate = <P(psi-dot)> over one period (periodic trapezoid), W; for the
    Blasius law P(a') = K |a'|^(11/4) (``blasius_K`` is the law's coefficient,
    ``crossover_rate_rad_s`` its crossover rate, :class:`analytic.slug.FrictionLaw`)."""
    pd = psi_dot(pol.J, pol.rates(pol.sample_times(n)))
    rate = float(np.mean(_slug.friction_law(friction_law).law(pd, blasius_K,
                                                              crossover_rate_rad_s)[1]))
    return CycleResult(rate, rate, rate, rate * pol.period_s, pol.period_s,
                       float(np.sqrt(np.mean(pd * pd))), True)


def _slug_acc(alpha, adot, wx, wy, wzdot, scale, beta, k, full, ac):  # pragma: no cover
    """(alpha-ddot of equation (3) rad/s^2, dissipated power W); ``ac`` the law's
    crossover rate, rad/s."""
    ix, iy, iz, pxy = ring_moments(alpha, beta, scale)
    q, power = _friction(adot, k, ac)
    return (pxy * (wx * wx - wy * wy) - full * (iy - ix) * wx * wy + q) / iz - wzdot, power


def _run_cycles(states, w, wzdot, dt, n_cycles, scale, beta, k, full, ac):  # pragma: no cover
    """RK4 of equation (3) for each slug state (rows of ``states``: alpha, alpha-dot)
    over ``n_cycles`` periods of the forcing sampled at half steps (w: (2n+1, 3)).
    Updates ``states``; returns (energy dissipated per cycle (n_ic, n_cycles) J,
    integral of alpha-dot^2 per cycle (n_ic, n_cycles) rad^2/s).

    Compiled by :func:`_cycle_runner` with the friction law's kernel as ``_friction``."""
    n = (w.shape[0] - 1) // 2
    n_ic = states.shape[0]
    e_out = np.zeros((n_ic, n_cycles))
    s_out = np.zeros((n_ic, n_cycles))
    h6 = dt / 6.0
    for r in range(n_ic):
        al = states[r, 0]
        ad = states[r, 1]
        for c in range(n_cycles):
            e = 0.0
            s2 = 0.0
            for i in range(n):
                j = 2 * i
                v1 = ad
                f1, p1 = _slug_acc(al, v1, w[j, 0], w[j, 1], wzdot[j], scale, beta, k, full, ac)
                v2 = ad + 0.5 * dt * f1
                f2, p2 = _slug_acc(al + 0.5 * dt * v1, v2, w[j + 1, 0], w[j + 1, 1],
                                   wzdot[j + 1], scale, beta, k, full, ac)
                v3 = ad + 0.5 * dt * f2
                f3, p3 = _slug_acc(al + 0.5 * dt * v2, v3, w[j + 1, 0], w[j + 1, 1],
                                   wzdot[j + 1], scale, beta, k, full, ac)
                v4 = ad + dt * f3
                f4, p4 = _slug_acc(al + dt * v3, v4, w[j + 2, 0], w[j + 2, 1], wzdot[j + 2],
                                   scale, beta, k, full, ac)
                e += h6 * (p1 + 2.0 * p2 + 2.0 * p3 + p4)
                s2 += h6 * (v1 * v1 + 2.0 * v2 * v2 + 2.0 * v3 * v3 + v4 * v4)
                al += h6 * (v1 + 2.0 * v2 + 2.0 * v3 + v4)
                ad += h6 * (f1 + 2.0 * f2 + 2.0 * f3 + f4)
            e_out[r, c] = e
            s_out[r, c] = s2
        states[r, 0] = al
        states[r, 1] = ad
    return e_out, s_out


_friction = _slug.blasius_law
"""The friction kernel of the un-compiled :func:`_slug_acc` (plain Python reference)."""


@functools.cache
def _cycle_runner(friction_law: str):
    """:func:`_run_cycles` compiled with the named law, disk-cached (:mod:`analytic._jit`)."""
    jit = nb.njit  # linked into the cached entry point
    key = source_key(friction_law, sys.modules[__name__], _slug)
    acc = jit(with_globals(_slug_acc, {
        "ring_moments": jit(_slug.ring_moments),
        "_friction": jit(_slug.friction_law(friction_law).law)}, key))
    impl = jit(with_globals(_run_cycles, {"_slug_acc": acc}, key))

    def run(states, w, wzdot, dt, n_cycles, scale, beta, k, full, ac):  # pragma: no cover
        if key < 0:  # never: ties the cache entry to the key
            raise RuntimeError("bad cache key")
        return _run_cycles(states, w, wzdot, dt, n_cycles, scale, beta, k, full, ac)

    return nb.njit(cache=True)(with_globals(run, {"_run_cycles": impl}, key))


@dataclass(frozen=True)
class SlugParams:
    """The slug constants equation (3) needs, SI."""

    scale_kg_m2: float
    """rho S R^3 / 4."""
    beta_rad: float
    blasius_K: float
    """The friction law's coefficient (Blasius: K, N m s^(7/4))."""
    full: float
    """1.0 to keep the product-of-inertia term (full fidelity), 0.0 to drop it."""
    friction_law: str = "blasius"
    crossover_rate_rad_s: float = 0.0
    """The friction law's crossover slug rate a_c, rad/s (0 for Blasius)."""

    @classmethod
    def from_config(cls, cfg: AmapsConfig, slug_fidelity: str = "full") -> SlugParams:
        if slug_fidelity not in SLUG_FIDELITIES:
            raise ConfigError(f"unknown slug fidelity {slug_fidelity!r}; choose one of "
                              f"{', '.join(SLUG_FIDELITIES)}")
        return cls(cfg.ring_inertia_scale_kg_m2, cfg.slug_angle_rad, cfg.friction_coefficient,
                   1.0 if slug_fidelity == "full" else 0.0, cfg.friction_law,
                   cfg.friction_crossover_rate_rad_s)


def _forcing(pol: Polhode, dt_max_s: float | None):
    """(dt, w at half steps (2n+1, 3), wz-dot at half steps) for one period of ``pol``."""
    period = pol.period_s
    if dt_max_s is None:
        dt_max_s = 2.0 * math.pi * pol.J[1] / pol.h_mag / _STEPS_PER_SPIN
    n = max(_MIN_STEPS_PER_CYCLE, math.ceil(period / dt_max_s))
    dt = period / n
    w = np.ascontiguousarray(pol.rates(np.arange(2 * n + 1) * (0.5 * dt)))
    wzdot = np.ascontiguousarray((pol.J[0] - pol.J[1]) * w[:, 0] * w[:, 1] / pol.J[2])
    return dt, w, wzdot


def drive_slug(pol: Polhode, slug: SlugParams, states: np.ndarray, n_cycles: int,
               dt_max_s: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Integrate equation (3) over ``n_cycles`` polhode periods from t = 0 (the point
    hx = 0, hy > 0, hz > 0) for each row (alpha rad, alpha-dot rad/s) of ``states``,
    updated in place. Returns the energy dissipated in each cycle (n_ic, n_cycles), J,
    and the integral of alpha-dot^2 over each cycle (n_ic, n_cycles), rad^2/s.
    Fixed-step RK4, dt = P/n with n >= 256 and dt <= ``dt_max_s`` (default 1/64 of the
    minor-axis spin period 2 pi Jy / |h|).
    """
    dt, w, wzdot = _forcing(pol, dt_max_s)
    return _cycle_runner(slug.friction_law)(states, w, wzdot, dt, int(n_cycles),
                                            slug.scale_kg_m2, slug.beta_rad, slug.blasius_K,
                                            slug.full, slug.crossover_rate_rad_s)


def driven_cycle(pol: Polhode, slug: SlugParams, states: np.ndarray, *,
                 rtol: float = 1e-3, max_cycles: int = 200, max_time_s: float = 4000.0,
                 dt_max_s: float | None = None) -> CycleResult:
    """Closure 2 on one polhode: equation (3) run to its steady response.

    ``states`` (n_ic, 2) holds (alpha rad, alpha-dot rad/s) per history and is
    updated in place (the continuation of the branch). Cycles are run in blocks
    of 8; a history has converged when two successive block means of the
    energy per cycle agree to ``rtol``. The run stops when all have converged,
    or after ``max_cycles`` cycles or ``max_time_s`` of motion; a history that
    has not converged contributes the mean over the second half of its run.
    Returns the mean rate over the histories and their min and max, W.
    """
    period = pol.period_s
    dt, w, wzdot = _forcing(pol, dt_max_s)
    n_ic = states.shape[0]
    blocks_e: list[np.ndarray] = []
    blocks_s: list[np.ndarray] = []
    done = np.zeros(n_ic, dtype=bool)
    cycles = 0
    while True:
        e, s2 = drive_slug(pol, slug, states, _BLOCK_CYCLES, dt_max_s)
        cycles += _BLOCK_CYCLES
        blocks_e.append(e.mean(axis=1))
        blocks_s.append(s2.mean(axis=1))
        if len(blocks_e) >= 2:
            a, b = blocks_e[-2], blocks_e[-1]
            done = np.abs(b - a) <= rtol * np.maximum(np.abs(b), 1e-300)
        if done.all() or cycles >= max_cycles or cycles * period >= max_time_s:
            break
    be = np.array(blocks_e)
    bs = np.array(blocks_s)
    half = be.shape[0] // 2
    e_c = np.where(done, be[-1], be[half:].mean(axis=0))
    s_c = np.where(done, bs[-1], bs[half:].mean(axis=0))
    rates = e_c / period
    return CycleResult(float(rates.mean()), float(rates.min()), float(rates.max()),
                       float(e_c.mean()), period, float(math.sqrt(max(s_c.mean(), 0.0) / period)),
                       bool(done.all()))


# --------------------------------------------------------------------- table
@dataclass(frozen=True)
class RateTable:
    """The cycle-averaged dissipation rate on a grid of polhode energies (descending T).

    ``sigma`` is the node coordinate logit(x) of the module docstring; ``side``
    is +1 on the minor side (x measured from T_max) and -1 on the major side
    (x measured from T_final). Rates in W, energies in J, angles in rad.
    """

    closure: str
    branch: str
    J: np.ndarray
    h_mag: float
    T_final_J: float
    T_sep_J: float
    T_max_J: float
    T_J: np.ndarray
    side: np.ndarray
    sigma: np.ndarray
    rate_W: np.ndarray
    rate_min_W: np.ndarray
    rate_max_W: np.ndarray
    energy_per_cycle_J: np.ndarray
    period_s: np.ndarray
    theta_mean_rad: np.ndarray
    theta_min_rad: np.ndarray
    theta_max_rad: np.ndarray
    adot_rms_rad_s: np.ndarray
    reynolds_rms: np.ndarray
    converged: np.ndarray

    def rate_at(self, T_J) -> np.ndarray:
        """The tabulated rate at energies T (J), ln(rate) linear in sigma between nodes, W.

        Outside the tabulated range the end value is held.
        """
        T_J = np.atleast_1d(np.asarray(T_J, dtype=float))
        out = np.empty_like(T_J)
        for sd in (1, -1):
            sel = self.side == sd
            if not sel.any():
                continue
            on = (T_J >= self.T_sep_J) if sd == 1 else (T_J < self.T_sep_J)
            sig = _sigma_of_T(T_J[on], sd, self.T_final_J, self.T_sep_J, self.T_max_J)
            order = np.argsort(self.sigma[sel])
            out[on] = np.exp(np.interp(sig, self.sigma[sel][order],
                                       _safe_log(self.rate_W[sel][order])))
        return out


def _safe_log(x):
    return np.log(np.maximum(x, 1e-300))


def _x_of_sigma(sigma):
    return 1.0 / (1.0 + np.exp(-sigma))


def _T_of_sigma(sigma, side, t_final, t_sep, t_max):
    x = _x_of_sigma(np.asarray(sigma, dtype=float))
    if side == 1:
        return t_max - x * (t_max - t_sep)
    return t_final + x * (t_sep - t_final)


def _sigma_of_T(T, side, t_final, t_sep, t_max):
    T = np.asarray(T, dtype=float)
    if side == 1:
        x = (t_max - T) / (t_max - t_sep)
    else:
        x = (T - t_final) / (t_sep - t_final)
    x = np.clip(x, 1e-300, 1.0 - 1e-16)
    return np.log(x) - np.log1p(-x)


def _dT_dsigma(sigma, side, t_final, t_sep, t_max):
    """|dT/dsigma| = Delta x (1 - x), J."""
    x = _x_of_sigma(np.asarray(sigma, dtype=float))
    width = (t_max - t_sep) if side == 1 else (t_sep - t_final)
    return width * x * (1.0 - x)


def start_energy(cfg: AmapsConfig, J: np.ndarray) -> float:
    """T_start: the initial momentum h(0) of docs/model.md §6 on the polhode body, J.

    (Differs from the discrete model's T(0), which uses J(alpha0) and not the
    alpha-average, by a fraction of the slug's inertia; see the module docstring.)
    """
    return float(polhode_energy(J, cfg.h0_body()))


def rate_table(cfg: AmapsConfig, closure: str = "paper", *, T_start_J: float | None = None,
               branch: str = "follow", inertia: str = "averaged",
               slug_fidelity: str = "full", n_nodes: int = 48, n_phase: int = 4,
               max_cycles: int = 200, max_time_s: float = 4000.0) -> RateTable:
    """Tabulate the closure's cycle-averaged rate from T_start down to near T_final.

    ``n_nodes`` nodes per side of the separatrix, uniform in sigma (module
    docstring); ``n_phase`` histories for ``branch="ensemble"``. The driven
    closure is evaluated in order of descending T so that each node starts from
    the slug state the previous one ended with.
    """
    if closure not in CLOSURES:
        raise ConfigError(f"unknown energy-sink closure {closure!r}; choose one of "
                          f"{', '.join(CLOSURES)}")
    if branch not in BRANCHES:
        raise ConfigError(f"unknown slug branch {branch!r}; choose one of {', '.join(BRANCHES)}")
    if n_nodes < 4:
        raise ConfigError(f"n_nodes must be at least 4, got {n_nodes!r}")
    J = polhode_inertia(cfg, inertia)
    h = cfg.h_mag
    t_final, t_sep, t_max = energy_levels(J, h)
    t_start = start_energy(cfg, J) if T_start_J is None else float(T_start_J)
    if not t_final < t_start < t_max:
        raise ConfigError(f"T_start = {t_start:g} J lies outside the polhode range "
                          f"({t_final:g}, {t_max:g}) J of the {inertia} inertia")
    sig_gap = math.log((1.0 - SEPARATRIX_GAP) / SEPARATRIX_GAP)
    sig_final = math.log(FINAL_GAP / (1.0 - FINAL_GAP))
    nodes: list[tuple[int, float]] = []
    if t_start > t_sep:
        s0 = float(_sigma_of_T(t_start, 1, t_final, t_sep, t_max))
        nodes += [(1, s) for s in np.linspace(s0, max(sig_gap, s0 + 1.0), n_nodes)]
        s_major0 = sig_gap
    else:
        s_major0 = min(float(_sigma_of_T(t_start, -1, t_final, t_sep, t_max)), sig_gap)
    nodes += [(-1, s) for s in np.linspace(s_major0, sig_final, n_nodes)]

    slug = SlugParams.from_config(cfg, slug_fidelity)
    n_ic = n_phase if branch == "ensemble" else 1
    states = np.empty((n_ic, 2))
    states[:, 0] = cfg.alpha0_rad + np.pi * np.arange(n_ic) / n_ic
    states[:, 1] = cfg.alpha_dot0_rad_s
    rows = []
    for sd, s in nodes:
        T = float(_T_of_sigma(s, sd, t_final, t_sep, t_max))
        pol = polhode(J, h, T)
        if closure == "paper":
            res = paper_cycle(pol, cfg.friction_coefficient, friction_law=cfg.friction_law,
                              crossover_rate_rad_s=cfg.friction_crossover_rate_rad_s)
        else:
            res = driven_cycle(pol, slug, states, max_cycles=max_cycles, max_time_s=max_time_s)
        th = theta_stats(pol)
        rows.append((T, sd, s, res, th))
    T_arr = np.array([r[0] for r in rows])
    adot_rms = np.array([r[3].adot_rms_rad_s for r in rows])
    return RateTable(
        closure=closure, branch=branch if closure == "driven" else "-", J=J, h_mag=h,
        T_final_J=t_final, T_sep_J=t_sep, T_max_J=t_max, T_J=T_arr,
        side=np.array([r[1] for r in rows], dtype=int), sigma=np.array([r[2] for r in rows]),
        rate_W=np.array([r[3].rate_W for r in rows]),
        rate_min_W=np.array([r[3].rate_min_W for r in rows]),
        rate_max_W=np.array([r[3].rate_max_W for r in rows]),
        energy_per_cycle_J=np.array([r[3].energy_per_cycle_J for r in rows]),
        period_s=np.array([r[3].period_s for r in rows]),
        theta_mean_rad=np.array([r[4][0] for r in rows]),
        theta_min_rad=np.array([r[4][1] for r in rows]),
        theta_max_rad=np.array([r[4][2] for r in rows]),
        adot_rms_rad_s=adot_rms, reynolds_rms=np.asarray(cfg.reynolds(adot_rms), dtype=float),
        converged=np.array([r[3].converged for r in rows], dtype=bool))


# ------------------------------------------------------------- time integration
@dataclass(frozen=True)
class SinkResult:
    """T(t) of the energy-sink model and its rate table, SI units.

    ``theta_mean_rad`` is the cycle mean of theta on the polhode of T(t) (+z
    branch below the separatrix), ``theta_min_rad``/``theta_max_rad`` its
    envelope. ``fraction_lost`` = (T_start - T)/(T_start - T_final).
    ``t_separatrix_s`` is the time T crosses T_sep (None if not within t_end).
    """

    closure: str
    branch: str
    t_s: np.ndarray
    T_J: np.ndarray
    energy_lost_J: np.ndarray
    fraction_lost: np.ndarray
    theta_mean_rad: np.ndarray
    theta_min_rad: np.ndarray
    theta_max_rad: np.ndarray
    rate_W: np.ndarray
    T_start_J: float
    T_final_J: float
    T_sep_J: float
    t_separatrix_s: float | None
    table: RateTable

    def energy_at(self, t_s) -> np.ndarray:
        """T at times t (s) by linear interpolation of the output samples, J."""
        return np.interp(t_s, self.t_s, self.T_J)


def _time_of_energy(table: RateTable, t_start: float):
    """Equation (4) on a refined sigma grid: (T descending, t ascending), from T_start."""
    Ts, ts = [np.array([t_start])], [np.array([0.0])]
    t_acc = 0.0
    last_rate = None
    for sd in (1, -1):
        sel = table.side == sd
        if not sel.any():
            continue
        sig = table.sigma[sel]  # in order of descending T
        lr = _safe_log(table.rate_W[sel])
        if sig.size > 1:
            fine = np.concatenate([np.linspace(a, b, _REFINE, endpoint=False)
                                   for a, b in itertools.pairwise(sig)]
                                  + [sig[-1:]])
        else:
            fine = sig.copy()
        order = np.argsort(sig)
        rate = np.exp(np.interp(fine, sig[order], lr[order]))
        g = _dT_dsigma(fine, sd, table.T_final_J, table.T_sep_J, table.T_max_J) / rate
        T_f = _T_of_sigma(fine, sd, table.T_final_J, table.T_sep_J, table.T_max_J)
        if last_rate is not None:
            # The separatrix band between the two sides, at the smaller edge rate.
            t_acc += (Ts[-1][-1] - T_f[0]) / min(last_rate, rate[0])
        cum = np.concatenate(([0.0], np.cumsum(0.5 * (g[1:] + g[:-1]) * np.abs(np.diff(fine)))))
        Ts.append(T_f)
        ts.append(t_acc + cum)
        t_acc += cum[-1]
        last_rate = rate[-1]
    T_all = np.concatenate(Ts)
    t_all = np.concatenate(ts)
    keep = np.concatenate(([True], np.diff(t_all) > 0.0))
    return T_all[keep], t_all[keep]


def energy_sink(cfg: AmapsConfig, closure: str = "paper", t_end_s: float = 1800.0,
                n_out: int = 400, *, T_start_J: float | None = None, branch: str = "follow",
                inertia: str = "averaged", slug_fidelity: str = "full", n_nodes: int = 48,
                n_phase: int = 4, sense: str = "+z") -> SinkResult:
    """Integrate dT/dt = -rate(T) (equation (1)) from T_start for t_end_s seconds.

    The rate is tabulated once (:func:`rate_table`) and equation (4) is
    inverted. ``n_out`` samples uniform in [0, t_end_s]. ``sense`` chooses the
    major-axis branch reported in theta below the separatrix: "+z" (theta -> 0)
    or "-z" (theta -> pi, the reversed spin; rates are the same by symmetry).
    T_start defaults to the initial momentum of docs/model.md §6 on the polhode body.
    After the last node (T - T_final < 1e-6 of T_sep - T_final) T is held there.
    """
    if not (t_end_s > 0.0 and math.isfinite(t_end_s)):
        raise ConfigError(f"t_end_s must be positive, got {t_end_s!r}")
    if n_out < 2:
        raise ConfigError(f"n_out must be at least 2, got {n_out!r}")
    if sense not in ("+z", "-z"):
        raise ConfigError(f"sense must be '+z' or '-z', got {sense!r}")
    table = rate_table(cfg, closure, T_start_J=T_start_J, branch=branch, inertia=inertia,
                       slug_fidelity=slug_fidelity, n_nodes=n_nodes, n_phase=n_phase)
    J = table.J
    t_start = start_energy(cfg, J) if T_start_J is None else float(T_start_J)
    T_curve, t_curve = _time_of_energy(table, t_start)
    t_out = np.linspace(0.0, t_end_s, n_out)
    T_out = np.interp(t_out, t_curve, T_curve, right=T_curve[-1])
    T_out = np.minimum.accumulate(T_out)  # guards rounding only: the curve is monotone
    t_sep = None
    if T_curve[-1] < table.T_sep_J <= t_start:
        t_sep_val = float(np.interp(-table.T_sep_J, -T_curve, t_curve))
        t_sep = t_sep_val if t_sep_val <= t_end_s else None
    th_mean = np.empty(n_out)
    th_min = np.empty(n_out)
    th_max = np.empty(n_out)
    for i, T in enumerate(T_out):
        if abs(T - table.T_sep_J) < 1e-12 * table.T_sep_J:
            T = table.T_sep_J * (1.0 + 1e-12)
        th_mean[i], th_min[i], th_max[i] = theta_stats(polhode(J, table.h_mag, T), 512)
    if sense == "-z":
        th_mean, th_min, th_max = np.pi - th_mean, np.pi - th_max, np.pi - th_min
    return SinkResult(
        closure=closure, branch=table.branch, t_s=t_out, T_J=T_out,
        energy_lost_J=t_start - T_out,
        fraction_lost=(t_start - T_out) / (t_start - table.T_final_J),
        theta_mean_rad=th_mean, theta_min_rad=th_min, theta_max_rad=th_max,
        rate_W=table.rate_at(T_out), T_start_J=t_start, T_final_J=table.T_final_J,
        T_sep_J=table.T_sep_J, t_separatrix_s=t_sep, table=table)


# ------------------------------------------------------ comparison with the full model
def _window_means(t: np.ndarray, x: np.ndarray, centres: np.ndarray, width: float):
    """Mean of the sampled x over [c - width/2, c + width/2] for each centre c."""
    cum = np.concatenate(([0.0], np.cumsum(0.5 * (x[1:] + x[:-1]) * np.diff(t))))
    a = np.clip(centres - 0.5 * width, t[0], t[-1])
    b = np.clip(centres + 0.5 * width, t[0], t[-1])
    return (np.interp(b, t, cum) - np.interp(a, t, cum)) / np.maximum(b - a, 1e-300)


def compare_with_discrete(cfg: AmapsConfig, *, t_end_s: float = 1600.0,
                          matched_windows_s=None, rate_window_s: float = 60.0,
                          inertia: str = "averaged",
                          variants=(("paper", "follow"), ("driven", "follow")),
                          rtol: float = 1e-10) -> dict:
    """Energy-sink closures against the full discrete-parameter model, SI numbers.

    The discrete model (:func:`analytic.integrate.integrate`, fidelity "full")
    runs from the initial state of docs/model.md §6 for ``t_end_s``. Its polhode energy
    T_p(t) = sum h_i^2 / (2 J_i) (body momenta on the polhode body J) is the
    quantity the energy sink predicts; its cycle mean is the mean over a
    ``rate_window_s`` window. Three comparisons per closure:

    - ``from_start``: the sink from T_start (h(0) of docs/model.md §6) for t_end_s: its
      energy lost vs the discrete model's dissipated energy e_diss, and the time
      of the separatrix crossing (discrete: first zero of hy);
    - ``matched``: for each window (t0, length) of ``matched_windows_s``, the sink
      started at the discrete model's cycle-mean T_p(t0) and run for the length:
      its energy decrease vs the decrease of the discrete cycle-mean T_p. The
      default windows are (300 s, 300 s), after the start-up transient of the
      slug, and, if the discrete run crosses the separatrix early enough,
      (t_sep + 60 s, 300 s) on the major-axis side;
    - ``rates``: in consecutive rate_window_s windows, the discrete model's
      dissipation rate (increase of e_diss / window) vs the closure's tabulated
      rate at the window's mean T_p, as ratios sink/discrete, per side of the
      separatrix (median and range).

    Returns a nested dict (printed by :func:`format_comparison`).
    """
    from analytic import diagnostics
    from analytic.integrate import integrate

    traj = integrate(cfg, "full", t_end_s=t_end_s, sample_dt_s=0.25, rtol=rtol)
    c = traj.columns
    t = c["t_s"]
    J = polhode_inertia(cfg, inertia)
    t_final, t_sep_energy, _ = energy_levels(J, cfg.h_mag)
    h = traj.h_body()
    tp = polhode_energy(J, h)
    ediss = c["e_diss_J"]
    T0_d = float(c["T_J"][0])
    t_sep_d = diagnostics.separatrix_time(t, h)
    half = 0.5 * rate_window_s
    if matched_windows_s is None:
        matched_windows_s = [(300.0, 300.0)]
        if t_sep_d is not None:
            matched_windows_s.append((t_sep_d + rate_window_s, 300.0))
    windows = [(max(float(a), half), float(w)) for a, w in matched_windows_s
               if max(float(a), half) + float(w) + half <= t_end_s]
    centres = np.arange(half, t_end_s - half + 1e-9, rate_window_s)
    tp_w = _window_means(t, tp, centres, rate_window_s)
    rate_d = (np.interp(centres + half, t, ediss) - np.interp(centres - half, t, ediss)
              ) / rate_window_s
    minor = tp_w > t_sep_energy
    matched_d = []
    for a, w in windows:
        tp_m = _window_means(t, tp, np.array([a, a + w]), rate_window_s)
        ed_m = np.interp([a, a + w], t, ediss)
        matched_d.append({"t0_s": a, "t1_s": a + w, "T_p_J": (float(tp_m[0]), float(tp_m[1])),
                          "T_p_decrease_J": float(tp_m[0] - tp_m[1]),
                          "e_diss_J": float(ed_m[1] - ed_m[0])})
    out = {
        "case": cfg.name, "inertia": inertia, "t_end_s": t_end_s,
        "T_final_J": t_final, "T_sep_J": t_sep_energy,
        "discrete": {
            "T0_J": T0_d, "T_p0_J": float(tp[0]),
            "energy_lost_J": float(ediss[-1]),
            "fraction_lost": float(ediss[-1] / (T0_d - cfg.energy_final_J)),
            "t_separatrix_s": t_sep_d,
            "matched": matched_d,
            "window_centres_s": centres, "window_T_p_J": tp_w, "window_rate_W": rate_d,
        },
        "variants": {},
    }
    for closure, branch in variants:
        key = closure if closure == "paper" else f"{closure}-{branch}"
        fs = energy_sink(cfg, closure, t_end_s, n_out=400, branch=branch, inertia=inertia)
        matched = []
        for md in matched_d:
            mt = energy_sink(cfg, closure, md["t1_s"] - md["t0_s"], n_out=50, branch=branch,
                             inertia=inertia, T_start_J=md["T_p_J"][0])
            matched.append({"decrease_J": float(mt.energy_lost_J[-1]),
                            "ratio": float(mt.energy_lost_J[-1] / md["T_p_decrease_J"])})
        sink_rate = fs.table.rate_at(tp_w)
        ratio = sink_rate / np.maximum(rate_d, 1e-300)

        def stats(sel, ratio=ratio):
            if not sel.any():
                return None
            r = ratio[sel]
            return {"median": float(np.median(r)), "min": float(r.min()), "max": float(r.max())}

        out["variants"][key] = {
            "from_start_energy_lost_J": float(fs.energy_lost_J[-1]),
            "from_start_ratio": float(fs.energy_lost_J[-1] / ediss[-1]),
            "from_start_rate_at_T_start_W": float(fs.table.rate_W[0]),
            "t_separatrix_s": fs.t_separatrix_s,
            "matched": matched,
            "window_rate_W": sink_rate,
            "rate_ratio_minor": stats(minor),
            "rate_ratio_major": stats(~minor),
        }
    return out


def format_comparison(res: dict) -> str:
    """The numbers of :func:`compare_with_discrete` as a short text report."""
    d = res["discrete"]
    tsep_d = "-" if d["t_separatrix_s"] is None else f"{d['t_separatrix_s']:.0f} s"
    lines = [
        f"case {res['case']} ({res['inertia']} polhode inertia), {res['t_end_s']:.0f} s; "
        f"T_sep {res['T_sep_J']:.1f} J, T_final {res['T_final_J']:.1f} J",
        f"  discrete (full): T0 {d['T0_J']:.1f} J (polhode T_p0 {d['T_p0_J']:.1f} J), lost "
        f"{d['energy_lost_J']:.1f} J = {100 * d['fraction_lost']:.1f} % of the energy to be "
        f"lost; separatrix at {tsep_d}",
    ]
    for md in d["matched"]:
        lines.append(f"  matched window {md['t0_s']:.0f}-{md['t1_s']:.0f} s: discrete T_p "
                     f"{md['T_p_J'][0]:.1f} -> {md['T_p_J'][1]:.1f} J (decrease "
                     f"{md['T_p_decrease_J']:.1f} J; e_diss {md['e_diss_J']:.1f} J)")

    def st(s):
        return "-" if s is None else f"{s['median']:.3g} [{s['min']:.3g}..{s['max']:.3g}]"

    for key, v in res["variants"].items():
        tsep = "-" if v["t_separatrix_s"] is None else f"{v['t_separatrix_s']:.0f} s"
        m = "; ".join(f"{x['decrease_J']:.1f} J (x{x['ratio']:.3g})" for x in v["matched"])
        lines.append(
            f"  {key}: from start lost {v['from_start_energy_lost_J']:.2f} J "
            f"(x{v['from_start_ratio']:.3g} of discrete; rate at T_start "
            f"{v['from_start_rate_at_T_start_W']:.3g} W), separatrix {tsep}")
        lines.append(f"      matched: {m}")
        lines.append("      rate ratio sink/discrete at equal T_p: minor side "
                     f"{st(v['rate_ratio_minor'])}, major side {st(v['rate_ratio_major'])}")
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover - manual report
    import sys

    from analytic.config import case_config

    for name in sys.argv[1:] or ["K"]:
        print(format_comparison(compare_with_discrete(case_config(name))))
