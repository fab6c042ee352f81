"""Exact torque-free motion of a rigid body (Euler-Poinsot case), SI units.

The reference the engine is held against (docs/model.md §12.1): body
angular velocity by Jacobi elliptic functions, attitude by the precession angle
about H as an elliptic integral of the third kind. Pure numpy/scipy.

Sources: Landau & Lifshitz, *Mechanics* (3rd ed.), sec. 37 "The asymmetrical
top"; Hughes, *Spacecraft Attitude Dynamics* (Wiley 1986, Dover 2004), the
chapter on torque-free motion of an asymmetric rigid body (polhodes,
separatrix); Leimanis, *The General Problem of the Motion of Coupled Rigid
Bodies about a Fixed Point* (Springer 1965), ch. 1 (Euler-Poinsot case);
Whittaker, *Analytical Dynamics*, sec. 69 (the precession angle). Elliptic
functions: DLMF sec. 22.20 (arithmetic-geometric mean), DLMF sec. 19.25(i)
(Legendre integrals as Carlson integrals R_F, R_J).

Notation
--------
The body's principal moments are sorted I1 > I2 > I3 (major, intermediate,
minor), whatever body axes carry them: the internal frame S has S1, S2, S3
along the body axes of I1, I2, I3, one of them reversed if that permutation of
body x, y, z is odd, so S is right-handed and Euler's equations keep their form

    I1 w1' = (I2 - I3) w2 w3,  I2 w2' = (I3 - I1) w3 w1,  I3 w3' = (I1 - I2) w1 w2.

Invariants (from the state w(0) alone), with cancellation-free forms:

    2T = I1 w1^2 + I2 w2^2 + I3 w3^2               (T kinetic energy, J)
    H^2 = I1^2 w1^2 + I2^2 w2^2 + I3^2 w3^2        (H = |h|, kg m^2/s)
    X = 2T I1 - H^2 = I2 (I1-I2) w2^2 + I3 (I1-I3) w3^2   >= 0
    Y = H^2 - 2T I3 = I1 (I1-I3) w1^2 + I2 (I2-I3) w2^2   >= 0
    d = H^2 - 2T I2 = I1 (I1-I2) w1^2 - I3 (I2-I3) w3^2

d > 0: the polhode circles the major axis (family "major"); d < 0: the minor
axis ("minor"); d = 0: the separatrix T = H^2 / (2 I2).

Body rates (L&L sec. 37), u = lam t + u0, sn, cn, dn of parameter m = k^2,
m1 = 1 - m:

major family (d > 0), s = sign w1(0):

    w1 = s a1 dn u,  w2 = a2 sn u,  w3 = -s a3 cn u
    a1^2 = Y / (I1 (I1-I3)),  a2^2 = X / (I2 (I1-I2)),  a3^2 = X / (I3 (I1-I3))
    lam^2 = (I1-I2) Y / (I1 I2 I3),  m = (I2-I3) X / ((I1-I2) Y),
    m1 = (I1-I3) d / ((I1-I2) Y)

minor family (d < 0), s = sign w3(0):

    w3 = s a3 dn u,  w2 = a2 sn u,  w1 = -s a1 cn u
    a3^2 = X / (I3 (I1-I3)),  a2^2 = Y / (I2 (I2-I3)),  a1^2 = Y / (I1 (I1-I3))
    lam^2 = (I2-I3) X / (I1 I2 I3),  m = (I1-I2) Y / ((I2-I3) X),
    m1 = (I1-I3) (-d) / ((I2-I3) X)

The body rates have period P = 4 K(m) / lam (dn alone has 2K); u0 follows from
sn u0, cn u0 at t = 0 via u0 = F(am u0 | m).

Separatrix (d = 0, m = 1, P infinite): sn = tanh, cn = dn = sech,

    w1 = s1 a1 sech u,  w2 = s2 a2 tanh u,  w3 = s3 a3 sech u,  s1 s2 s3 = -1,

a heteroclinic orbit that reaches the intermediate axis as t -> +-infinity
(the major-family amplitudes and lam, which equal the minor-family ones there).
Pure spins about a principal axis (two rate components exactly zero) are
uniform rotations. w = 0 is refused.

Attitude (Whittaker sec. 69; L&L sec. 37): the 3-1-3 Euler angles (phi, theta,
psi) of the body-fixed frame E relative to an inertial frame N with N3 along H,
E3 the axis the polhode circles (S1 for "major" and on the separatrix, S3 for
"minor"; E = (S2, S3, S1) or (S1, S2, S3), a cyclic relabelling):

    h_E / H = (sin theta sin psi, sin theta cos psi, cos theta)
    phi' = H (I_E1 w_E1^2 + I_E2 w_E2^2) / (I_E1^2 w_E1^2 + I_E2^2 w_E2^2)
         = H / Ic + f H (I1 - I3) / (I1 I3) / (1 - n sn^2 u)

with Ic the circled moment, f = +1 ("major", n = -I1 (I2-I3) / (I3 (I1-I2)))
or f = -1 ("minor", n = -I3 (I1-I2) / (I1 (I2-I3))); n < 0 always. Hence

    phi(t) = H t / Ic + f H (I1-I3) / (I1 I3 lam) [G(u) - G(u0)],
    G(u) = integral_0^u dv / (1 - n sn^2 v) = Pi(n; am u | m)

the incomplete integral of the third kind. G is evaluated with Carlson's
integrals (DLMF 19.25(i)) after reducing u = 2 K j + r, |r| <= K:

    G(u) = 2 j Pi(n|m) + s R_F(c^2, d^2, 1) + (n/3) s^3 R_J(c^2, d^2, 1, 1 - n s^2)
    s, c, d = sn r, cn r, dn r;   Pi(n|m) = R_F(0, m1, 1) + (n/3) R_J(0, m1, 1, 1 - n)

and on the separatrix in closed form,
G(u) = [u + sqrt(-n) atan(sqrt(-n) tanh u)] / (1 - n).
theta = atan2(|(h_E1, h_E2)|, h_E3) and psi = atan2(h_E1, h_E2), the latter
unwrapped analytically (it moves by exactly pi per 2K of u, monotonically),
so phi, psi and the quaternion are continuous in t.

The attitude quaternion (w, x, y, z), body to inertial, is

    q(t) = qN (x) q313(phi(t), theta(t), psi(t)) (x) qE

with qE the constant rotation taking body components to E components, and qN
the constant N-to-inertial rotation fixed by q(0) = q0 with phi(0) = 0.
Default q0: the rotation that takes h(0) onto inertial +Z with body-z 3-1-3
angles (phi, theta, psi) = (0, atan2(hypot(hx, hy), hz), atan2(hx, hy)), the
convention of analytic.discrete_model.initial_state. For the AMAPS inertia
(A major on z) and the major family, E is the body frame and these are also the
angles above. With q0 given, H points along R(q0) h(0) in inertial axes.

Numerical notes: Jacobi functions come from scipy.special.ellipj except for
0 < m1 < 1e-9, where scipy switches to a first-order expansion about m = 1
(errors up to ~1e-11, checked against mpmath); there the AGM of DLMF 22.20 is
used with m1 itself (absolute errors ~1e-13 even at m1 = 1e-15). For |r| > K/2
the functions are formed by the quarter-period shift from K - |r|, so cn and
dn keep their relative accuracy where they are small (near the intermediate
axis), which the R_F, R_J logarithms need. phi and psi are reduced mod 4 pi
before the quaternion is formed. Near the separatrix the solution is
ill-conditioned in the state itself: a relative change eps of w(0) changes m1
by ~eps / m1 relative and the phase by ~2 eps / m1 per period, so no
reference (this one or an integrator) is better than that.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import ellipj, ellipkm1, elliprf, elliprj

from analytic.errors import AmapsError
from analytic.quaternion import (  # re-exported: part of this module's API
    quat_313,
    quat_conj,
    quat_from_matrix,
    quat_mul,
    quat_to_matrix,
    rotation_angle,
)

__all__ = ["RigidSolution", "quat_313", "quat_conj", "quat_from_matrix", "quat_mul",
           "quat_to_matrix", "rigid_solution", "rotation_angle"]

FAMILIES = ("major", "minor", "separatrix")

# |d| below this fraction of I1 (I1-I2) w1^2 + I3 (I2-I3) w3^2 is the rounding
# level of d itself: the family of such a state is decided by rounding, so it is
# treated as exactly on the separatrix.
SEPARATRIX_RTOL = 1e-14

# Below this m1 = 1 - m scipy's ellipj uses a first-order expansion about m = 1.
_AGM_M1 = 1e-9


# ---------------------------------------------------------- elliptic functions
def _ellipj_agm(u: np.ndarray, m1: float):
    """sn, cn, dn(u | m = 1 - m1) by the descending AGM (DLMF 22.20(ii)), for m1 -> 0.

    dn is formed as sqrt(cn^2 + m1 sn^2), which keeps its absolute accuracy
    where dn is small (u near K).
    """
    a, b, c = [1.0], math.sqrt(m1), [math.sqrt(1.0 - m1)]
    while abs(c[-1]) > 1e-17 * a[-1] and len(a) < 60:
        a_n, b_n = a[-1], b
        a.append(0.5 * (a_n + b_n))
        c.append(0.5 * (a_n - b_n))
        b = math.sqrt(a_n * b_n)
    n = len(a) - 1
    ph = (2.0 ** n) * a[n] * np.asarray(u, float)
    for k in range(n, 0, -1):
        ph = 0.5 * (ph + np.arcsin(np.clip(c[k] / a[k] * np.sin(ph), -1.0, 1.0)))
    sn, cn = np.sin(ph), np.cos(ph)
    return sn, cn, np.sqrt(cn * cn + m1 * sn * sn)


def _jacobi_raw(u: np.ndarray, m: float, m1: float):
    """sn, cn, dn(u | m), m1 = 1 - m, accurate in absolute terms for 0 <= m < 1."""
    if 0.0 < m1 < _AGM_M1:
        return _ellipj_agm(u, m1)
    sn, cn, dn, _ = ellipj(u, m)
    return sn, cn, dn


def _jacobi(r: np.ndarray, m: float, m1: float, k: float):
    """sn, cn, dn(r | m) for |r| <= K, with cn and dn accurate *relative* to their size.

    Near m = 1, cn and dn are small around r = +-K, and Pi(n; am r | m) depends
    on them through R_F(cn^2, dn^2, 1) ~ log: absolute errors there would show
    as noise in the precession angle. For |r| > K/2 the reflection
    (DLMF 22.4 quarter-period shift, v = K - |r|)

        sn r = sign(r) cn v / dn v,   cn r = k' sn v / dn v,   dn r = k' / dn v

    keeps full relative accuracy (k' = sqrt(m1); sn v, dn v are not small for
    0 <= v <= K/2).
    """
    r = np.asarray(r, float)
    sn, cn, dn = _jacobi_raw(r, m, m1)
    far = np.abs(r) > 0.5 * k
    if np.any(far):
        v = k - np.abs(r[far])
        sv, cv, dv = _jacobi_raw(v, m, m1)
        kp = math.sqrt(m1)
        sn = np.array(sn, float)
        cn = np.array(cn, float)
        dn = np.array(dn, float)
        sn[far] = np.sign(r[far]) * cv / dv
        cn[far] = kp * sv / dv
        dn[far] = kp / dv
    return sn, cn, dn


def _pi_incomplete(s, c, d, n):
    """Pi(n; am r | m) from s, c, d = sn r, cn r, dn r with cn r >= 0 (DLMF 19.25(i))."""
    c2, d2 = c * c, d * d
    return s * elliprf(c2, d2, 1.0) + (n / 3.0) * s ** 3 * elliprj(c2, d2, 1.0, 1.0 - n * s * s)


# ------------------------------------------------------------------- solution
class RigidSolution:
    """Exact torque-free motion from body inertia, initial body rates and attitude.

    Parameters
    ----------
    inertia_body : (3,) principal moments (Ixx, Iyy, Izz) on body x, y, z, kg m^2,
        positive and distinct, in any order.
    w0_body : (3,) body angular velocity at t = 0, rad/s (not all zero).
    q0 : (4,) attitude quaternion (w, x, y, z), body to inertial, at t = 0;
        normalized on input. Default: h(0) onto inertial +Z, body-z 3-1-3 phi0 = 0.
    sep_rtol : relative width of the band around the separatrix treated as exactly
        on it (default SEPARATRIX_RTOL, the rounding level of d).

    Attributes
    ----------
    energy : T, J.   h_mag : H = |h|, kg m^2/s.   h_inertial : (3,) H in inertial axes.
    family : "major", "minor" (axis the polhode circles) or "separatrix".
    period : period of the body rates 4 K / lam, s (inf on the separatrix; the
        small-nutation limit 2 pi / lam for a pure spin about the major or minor axis).
    m, m1 : elliptic parameter and 1 - m.   lam : time scale of u, 1/s.
    precession_per_period : phi(t + period) - phi(t), rad (nan where period is inf).

    Methods take t in s (scalar or array, any sign and size, t = 0 at the initial
    state) and return arrays of shape t.shape + (3,) or (4,).
    """

    def __init__(self, inertia_body, w0_body, q0=None, *, sep_rtol: float = SEPARATRIX_RTOL):
        inertia = np.asarray(inertia_body, float).reshape(-1)
        w0 = np.asarray(w0_body, float).reshape(-1)
        if inertia.shape != (3,) or w0.shape != (3,):
            raise AmapsError("inertia_body and w0_body must each have 3 components")
        if not (np.all(np.isfinite(inertia)) and np.all(np.isfinite(w0))):
            raise AmapsError("inertia_body and w0_body must be finite")
        if np.any(inertia <= 0):
            raise AmapsError(f"principal moments must be positive, got {inertia.tolist()}")
        order = np.argsort(-inertia, kind="stable")
        i1, i2, i3 = (float(inertia[k]) for k in order)
        if not (i1 > i2 > i3):
            raise AmapsError(f"principal moments must be distinct, got {inertia.tolist()}")
        if not np.any(w0 != 0):
            raise AmapsError("w0_body is zero: a body at rest has no polhode family")
        self.inertia_body = inertia
        self.w0_body = w0
        self.sep_rtol = float(sep_rtol)

        # S frame: sorted, right-handed signed permutation of the body axes, w_S = P w_B.
        p = np.zeros((3, 3))
        p[np.arange(3), order] = 1.0
        if np.linalg.det(p) < 0:
            p[2] *= -1.0
        self._p = p
        self._i = np.array([i1, i2, i3])
        ws = p @ w0
        w1, w2, w3 = ws
        self.energy = 0.5 * float(i1 * w1 * w1 + i2 * w2 * w2 + i3 * w3 * w3)
        h2 = i1 * i1 * w1 * w1 + i2 * i2 * w2 * w2 + i3 * i3 * w3 * w3
        self.h_mag = math.sqrt(h2)
        x = i2 * (i1 - i2) * w2 * w2 + i3 * (i1 - i3) * w3 * w3
        y = i1 * (i1 - i3) * w1 * w1 + i2 * (i2 - i3) * w2 * w2
        dpos, dneg = i1 * (i1 - i2) * w1 * w1, i3 * (i2 - i3) * w3 * w3
        d = dpos - dneg
        self._x, self._y = x, y
        self.precession_per_period = math.nan

        if q0 is None:
            hb = inertia * w0
            q0 = quat_313(0.0, math.atan2(math.hypot(hb[0], hb[1]), hb[2]),
                          math.atan2(hb[0], hb[1]))
        q0 = np.asarray(q0, float).reshape(-1)
        if q0.shape != (4,) or not np.all(np.isfinite(q0)) or np.linalg.norm(q0) == 0:
            raise AmapsError("q0 must be a nonzero quaternion (w, x, y, z)")
        self.q0 = q0 / np.linalg.norm(q0)
        self.h_inertial = quat_to_matrix(self.q0) @ (inertia * w0)

        # Exact pure spins: uniform rotation.
        if x == 0.0 or y == 0.0 or (w1 == 0.0 and w3 == 0.0):
            self._uniform = True
            if x == 0.0:
                self.family = "major"
                self.lam = math.sqrt((i1 - i2) * y / (i1 * i2 * i3))
            elif y == 0.0:
                self.family = "minor"
                self.lam = math.sqrt((i2 - i3) * x / (i1 * i2 * i3))
            else:
                self.family = "separatrix"
                self.lam = math.sqrt((i1 - i2) * y / (i1 * i2 * i3))
            self.m, self.m1 = 0.0, 1.0
            if self.family == "separatrix":
                self.m, self.m1 = 1.0, 0.0
                self.period = math.inf
            else:
                self.period = 2.0 * math.pi / self.lam
            return
        self._uniform = False

        if abs(d) <= self.sep_rtol * (dpos + dneg):
            self._init_separatrix(ws)
        elif d > 0:
            self._init_periodic(ws, "major", d)
        else:
            self._init_periodic(ws, "minor", d)
        self._init_attitude()

    # -------------------------------------------------------- set-up helpers
    def _init_periodic(self, ws, family, d):
        i1, i2, i3 = self._i
        w1, w2, w3 = ws
        x, y = self._x, self._y
        self.family = family
        if family == "major":
            self._c, self._o = 0, 2
            amp = np.array([math.sqrt(y / (i1 * (i1 - i3))), math.sqrt(x / (i2 * (i1 - i2))),
                            math.sqrt(x / (i3 * (i1 - i3)))])
            self.lam = math.sqrt((i1 - i2) * y / (i1 * i2 * i3))
            m1 = (i1 - i3) * d / ((i1 - i2) * y)
            sigma = 1.0 if w1 >= 0 else -1.0
            s0 = w2 * math.sqrt(i2 * (i1 - i2))
            c0 = -sigma * w3 * math.sqrt(i3 * (i1 - i3))
            self._n = -i1 * (i2 - i3) / (i3 * (i1 - i2))
            self._f = 1.0
        else:
            self._c, self._o = 2, 0
            amp = np.array([math.sqrt(y / (i1 * (i1 - i3))), math.sqrt(y / (i2 * (i2 - i3))),
                            math.sqrt(x / (i3 * (i1 - i3)))])
            self.lam = math.sqrt((i2 - i3) * x / (i1 * i2 * i3))
            m1 = (i1 - i3) * (-d) / ((i2 - i3) * x)
            sigma = 1.0 if w3 >= 0 else -1.0
            s0 = w2 * math.sqrt(i2 * (i2 - i3))
            c0 = -sigma * w1 * math.sqrt(i1 * (i1 - i3))
            self._n = -i3 * (i1 - i2) / (i1 * (i2 - i3))
            self._f = -1.0
        if m1 >= _AGM_M1:
            # scipy's ellipj takes m: round m once and use m1 = 1 - m (exact,
            # Sterbenz) everywhere, so K, Pi and the functions agree.
            self.m = max(1.0 - m1, 0.0)
            self.m1 = 1.0 - self.m
        else:
            # The AGM, ellipkm1 and Carlson's integrals all take m1 itself:
            # keep it unrounded (1 - m1 may round to 1 for m1 < 1.1e-16).
            self.m, self.m1 = 1.0 - m1, m1
        self._amp = amp
        self._sig = np.zeros(3)
        self._sig[self._c], self._sig[1], self._sig[self._o] = sigma, 1.0, -sigma
        self._k = float(ellipkm1(self.m1))
        n = self._n
        self._pi_c = float(elliprf(0.0, self.m1, 1.0)
                           + n / 3.0 * elliprj(0.0, self.m1, 1.0, 1.0 - n))
        self.period = 4.0 * self._k / self.lam
        # u0 = 2 K j0 + r0 with |r0| <= K (cn r0 >= 0).
        nrm = math.hypot(s0, c0)
        s0, c0 = s0 / nrm, c0 / nrm
        j0 = 0
        if c0 < 0:
            s0, c0, j0 = -s0, -c0, 1
        r0 = s0 * float(elliprf(c0 * c0, c0 * c0 + self.m1 * s0 * s0, 1.0))
        self._u0 = 2.0 * self._k * j0 + r0

    def _init_separatrix(self, ws):
        i1, i2, i3 = self._i
        w1, w2, w3 = ws
        x, y = self._x, self._y
        self.family = "separatrix"
        self._c, self._o = 0, 2
        self.m, self.m1 = 1.0, 0.0
        self._k = math.inf
        self.period = math.inf
        self.lam = math.sqrt((i1 - i2) * y / (i1 * i2 * i3))
        self._amp = np.array([math.sqrt(y / (i1 * (i1 - i3))), math.sqrt(y / (i2 * (i2 - i3))),
                              math.sqrt(x / (i3 * (i1 - i3)))])
        s1 = 1.0 if w1 >= 0 else -1.0
        s3 = 1.0 if w3 >= 0 else -1.0
        self._sig = np.array([s1, -s1 * s3, s3])
        self._n = -i1 * (i2 - i3) / (i3 * (i1 - i2))
        self._f = 1.0
        # tanh u0 / sech u0 = sinh u0 from (w1, w2): (w1/a1)^2 + (w2/a2)^2 = 1.
        self._u0 = math.asinh(self._sig[1] * w2 * math.sqrt(i2 * (i2 - i3))
                              / (abs(w1) * math.sqrt(i1 * (i1 - i3))))

    def _init_attitude(self):
        """E frame, psi coefficients, and qN from q0 with phi(0) = 0."""
        if self._c == 0:
            self._e_rows = (1, 2, 0)           # E = (S2, S3, S1)
        else:
            self._e_rows = (0, 1, 2)           # E = (S1, S2, S3)
        cmat = self._p[list(self._e_rows)]     # v_E = cmat v_B, det +1
        self._q_e = quat_from_matrix(cmat)     # the quaternion whose matrix is cmat
        i = self._i
        # h_S = I_S w_S / H: coefficients of sn (axis S2) and cn (other extreme axis).
        self._coef_sn = self._sig[1] * i[1] * self._amp[1]
        self._coef_cn = self._sig[self._o] * i[self._o] * self._amp[self._o]
        self._coef_dn = self._sig[self._c] * i[self._c] * self._amp[self._c]
        self._g0 = self._G(np.array(self._u0))
        q_ne0 = quat_313(*self._angles_from_u(np.array(0.0), np.array(self._u0), mod4pi=True))
        self._q_n = quat_mul(quat_mul(self.q0, quat_conj(self._q_e)), quat_conj(q_ne0))
        self._q_n = self._q_n / np.linalg.norm(self._q_n)
        if self.family != "separatrix":
            i_c = i[self._c]
            c_phi = self._f * self.h_mag * (i[0] - i[2]) / (i[0] * i[2] * self.lam)
            self.precession_per_period = self.h_mag * self.period / i_c + c_phi * 4.0 * self._pi_c

    # ------------------------------------------------------- core evaluation
    def _reduce(self, u: np.ndarray):
        """(j, r, sn r, cn r, dn r) with u = 2 K j + r, cn r >= 0 (j = 0 on the separatrix)."""
        if self.family == "separatrix":
            with np.errstate(over="ignore"):
                sech = 1.0 / np.cosh(u)
            return np.zeros_like(u), u, np.tanh(u), sech, sech
        k = self._k
        j = np.floor((u + k) / (2.0 * k))
        r = u - 2.0 * k * j
        sn, cn, dn = _jacobi(r, self.m, self.m1, k)
        return j, r, sn, cn, dn

    def _G(self, u: np.ndarray) -> np.ndarray:
        """G(u) = integral_0^u dv / (1 - n sn^2 v), continuous in u."""
        n = self._n
        if self.family == "separatrix":
            rn = math.sqrt(-n)
            return (u + rn * np.arctan(rn * np.tanh(u))) / (1.0 - n)
        j, _, sn, cn, dn = self._reduce(u)
        return 2.0 * j * self._pi_c + _pi_incomplete(sn, cn, dn, n)

    def _u(self, t) -> np.ndarray:
        return self.lam * np.asarray(t, float) + self._u0

    def _angles_from_u(self, t: np.ndarray, u: np.ndarray, mod4pi: bool = False):
        """(phi, theta, psi) of E relative to N at times t with u = lam t + u0.

        mod4pi: phi and psi less multiples of 4 pi (the quaternion is 4 pi
        periodic in both). The half-angle sums (phi +- psi) / 2 then carry no
        rounding of the size of phi, so q stays consistent with the rates at
        large t (psi exactly: j mod 4 is taken before the multiple of pi).
        """
        j, _, sn, cn, dn = self._reduce(u)
        a_sn, a_cn = self._coef_sn, self._coef_cn
        # g: continuous atan2(|a_sn| sin x, |a_cn| cos x), x = am u.
        jpsi = np.mod(j, 4.0) if mod4pi else j
        g = jpsi * math.pi + np.arctan2(abs(a_sn) * sn, abs(a_cn) * cn)
        chi = g if a_cn > 0 else math.pi - g
        if a_sn < 0:
            chi = -chi
        # chi = atan2(h_S2, h_So) continuously.
        psi = chi if self._c == 0 else 0.5 * math.pi - chi
        theta = np.arctan2(np.hypot(a_sn * sn, a_cn * cn), self._coef_dn * dn)
        i = self._i
        phi = (self.h_mag * t / i[self._c]
               + self._f * self.h_mag * (i[0] - i[2]) / (i[0] * i[2] * self.lam)
               * (self._G(u) - self._g0))
        if mod4pi:
            phi = np.mod(phi, 4.0 * math.pi)
        return phi, theta, psi

    # ----------------------------------------------------------------- API
    def omega(self, t) -> np.ndarray:
        """Body angular velocity w(t), rad/s, shape t.shape + (3,)."""
        t = np.asarray(t, float)
        if self._uniform:
            return np.broadcast_to(self.w0_body, (*t.shape, 3)).copy()
        j, _, sn, cn, dn = self._reduce(self._u(t))
        flip = 1.0 - 2.0 * np.mod(j, 2.0)
        ws = np.empty((*t.shape, 3))
        ws[..., self._c] = self._sig[self._c] * self._amp[self._c] * dn
        ws[..., 1] = self._sig[1] * self._amp[1] * sn * flip
        ws[..., self._o] = self._sig[self._o] * self._amp[self._o] * cn * flip
        return ws @ self._p   # w_B = P^T w_S

    def h_body(self, t) -> np.ndarray:
        """Angular momentum in body axes, I w(t), kg m^2/s, shape t.shape + (3,)."""
        return self.omega(t) * self.inertia_body

    def euler313(self, t):
        """(phi, theta, psi)(t), rad: 3-1-3 angles of the circled-axis frame E relative to N.

        N3 is along H; phi is the precession about H (phi(0) = 0, continuous),
        theta the angle between H and the circled axis E3, psi the spin about E3
        (continuous). Undefined for a pure spin about a principal axis.
        """
        if self._uniform:
            raise AmapsError("Euler angles are degenerate for a pure spin about a principal axis")
        t = np.asarray(t, float)
        return self._angles_from_u(t, self._u(t))

    def quat(self, t) -> np.ndarray:
        """Attitude quaternion (w, x, y, z), body to inertial, shape t.shape + (4,).

        Continuous in t (no sign flips between nearby times); q(0) = q0.
        """
        t = np.asarray(t, float)
        if self._uniform:
            wn = float(np.linalg.norm(self.w0_body))
            half = 0.5 * wn * t
            axis = self.w0_body / wn
            dq = np.concatenate([np.cos(half)[..., None], np.sin(half)[..., None] * axis], axis=-1)
            return quat_mul(self.q0, dq)
        q_ne = quat_313(*self._angles_from_u(t, self._u(t), mod4pi=True))
        return quat_mul(quat_mul(self._q_n, q_ne), self._q_e)

    def rotation_matrix(self, t) -> np.ndarray:
        """Body-to-inertial rotation matrix R(t), shape t.shape + (3, 3)."""
        return quat_to_matrix(self.quat(t))

    def __repr__(self) -> str:
        return (f"RigidSolution(family={self.family!r}, T={self.energy:.6g} J, "
                f"H={self.h_mag:.6g} kg m^2/s, period={self.period:.6g} s, m={self.m:.6g})")


def rigid_solution(inertia_body, w0_body, q0=None, **kwargs) -> RigidSolution:
    """Exact torque-free solution; see :class:`RigidSolution`."""
    return RigidSolution(inertia_body, w0_body, q0, **kwargs)
