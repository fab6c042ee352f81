"""Ring dampers at any axis and place: the ring frame, the slug's moments in body axes,
and the overlap test (docs/model.md §15).

A ring k has a unit axis n (body axes), a centre c (body axes, m, possibly off the pivot),
a mean radius R and a tube diameter D. Its in-plane frame (u, v, n) is right-handed:
u is the body axis least aligned with n (the first of x, y, z on a tie) made
perpendicular to n, v = n x u. The slug occupies the arc alpha <= s <= alpha + beta of the
points c + R (cos s u + sin s v); for n = +z this is u = x, v = y, the paper's alpha.

With lambda = rho S (kg/m), the slug's moments about the ring centre (thin ring):

    m          = lambda R beta
    m rho_bar  = lambda R^2 [(sin(a+b) - sin a) u + (cos a - cos(a+b)) v]
    M2 = integral of rho rho^T dm
               = s [(2b + sin 2(a+b) - sin 2a) u u^T + (2b - sin 2(a+b) + sin 2a) v v^T
                    + (cos 2a - cos 2(a+b)) (u v^T + v u^T)],   s = lambda R^3 / 4

and about the pivot O (the body origin), r = c + rho:

    I_O = (tr M2) E - M2 + m (|c|^2 E - c c^T) + 2 (c . m rho_bar) E
          - (c (m rho_bar)^T + (m rho_bar) c^T)
    g   = integral of r x (n x rho) dm = c x (n x m rho_bar) + (tr M2) n
    Iz  = tr M2 = lambda R^3 beta        (the slug's moment about its own axis)

For n = z, c = 0 these are the thin-ring Ix, Iy, Iz, -Pxy of docs/model.md §2.3 and
g = (0, 0, Iz).
"""

from __future__ import annotations

import math

import numpy as np

RING_SAMPLES = 4096
"""Points per circle of the overlap test (its bound is pi R / RING_SAMPLES)."""


def ring_frame(axis) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(u, v, n): the unit axis n and the in-plane directions of the module docstring."""
    n = np.asarray(axis, dtype=float)
    n = n / math.sqrt(float(n @ n))
    k = int(np.argmin(np.abs(n)))  # argmin returns the first index on a tie
    e = np.zeros(3)
    e[k] = 1.0
    u = e - (e @ n) * n
    u = u / math.sqrt(float(u @ u))
    v = np.cross(n, u)
    return u, v, n


def slug_moments_body(alpha, beta, radius_m, lam_kg_m, u, v):
    """(m kg, m rho_bar (3,) kg m, M2 (3, 3) kg m^2) of the slug about its ring centre in
    body axes (module docstring), for one angle alpha (rad)."""
    s = lam_kg_m * radius_m**3 / 4.0
    ab = alpha + beta
    first = lam_kg_m * radius_m**2 * ((math.sin(ab) - math.sin(alpha)) * u
                                     + (math.cos(alpha) - math.cos(ab)) * v)
    d2 = math.sin(2.0 * ab) - math.sin(2.0 * alpha)
    m2 = s * ((2.0 * beta + d2) * np.outer(u, u) + (2.0 * beta - d2) * np.outer(v, v)
              + (math.cos(2.0 * alpha) - math.cos(2.0 * ab)) * (np.outer(u, v) + np.outer(v, u)))
    return lam_kg_m * radius_m * beta, first, m2


def slug_inertia_about_pivot(m, first, m2, centre):
    """I_O (3, 3) of the module docstring, kg m^2: the slug's inertia about the body origin."""
    c = np.asarray(centre, dtype=float)
    eye = np.eye(3)
    return (np.trace(m2) * eye - m2 + m * (float(c @ c) * eye - np.outer(c, c))
            + 2.0 * float(c @ first) * eye - (np.outer(c, first) + np.outer(first, c)))


def circle_points(centre, axis, radius_m: float, n: int = RING_SAMPLES) -> np.ndarray:
    """n points (n, 3) of the circle of a ring (centre m, axis, radius m), body axes."""
    u, v, _ = ring_frame(axis)
    s = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    return (np.asarray(centre, float)[None, :] + radius_m * np.cos(s)[:, None] * u[None, :]
            + radius_m * np.sin(s)[:, None] * v[None, :])


def distance_to_circle(points: np.ndarray, centre, axis, radius_m: float) -> np.ndarray:
    """Exact distance (m) of each point (n, 3) to a ring's centre circle:
    sqrt((rho - R)^2 + z^2), z the height above the ring plane, rho the distance from the
    axis."""
    _, _, n = ring_frame(axis)
    d = np.asarray(points, float) - np.asarray(centre, float)[None, :]
    z = d @ n
    rho = np.linalg.norm(d - z[:, None] * n[None, :], axis=1)
    return np.hypot(rho - radius_m, z)


def ring_gap_m(c1, n1, r1: float, t1: float, c2, n2, r2: float, t2: float) -> float:
    """A lower bound (m) of the gap between two ring tubes (centre, axis, mean radius,
    tube radius D/2); <= 0 means they may overlap.

    Minimum over RING_SAMPLES points of circle 1 of the exact distance to circle 2, less
    half a chord pi r1 / RING_SAMPLES (the distance is 1-Lipschitz in the point), less
    both tube radii. Each tube is the set of points within D/2 of its centre circle.
    """
    pts = circle_points(c1, n1, r1)
    d = distance_to_circle(pts, c2, n2, r2)
    return float(np.min(d)) - math.pi * r1 / RING_SAMPLES - t1 - t2
