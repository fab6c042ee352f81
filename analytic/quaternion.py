"""Quaternions (w, x, y, z) of rotations, body to inertial (MuJoCo's order).

The one place the project multiplies, converts and compares attitudes; every
function broadcasts over leading axes unless it says otherwise. v_I = R(q) v_B.
"""

from __future__ import annotations

import math

import numpy as np


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a (x) b of quaternions (w, x, y, z); broadcasts over leading axes."""
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def quat_conj(q: np.ndarray) -> np.ndarray:
    """Conjugate (inverse of a unit quaternion)."""
    q = np.asarray(q, float)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix R (body to inertial: v_I = R v_B) of unit quaternions (..., 4)."""
    q = np.asarray(q, float)
    w, x, y, z = np.moveaxis(q, -1, 0)
    r = np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
                  2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                  2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1)
    return r.reshape((*q.shape[:-1], 3, 3))


def quat_from_matrix(r: np.ndarray) -> np.ndarray:
    """Unit quaternion (w >= 0 where possible) of one proper rotation matrix (Shepperd's method)."""
    r = np.asarray(r, float)
    tr = np.trace(r)
    k = int(np.argmax([tr, r[0, 0], r[1, 1], r[2, 2]]))
    if k == 0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q = [s / 4, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    elif k == 1:
        s = 2.0 * math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        q = [(r[2, 1] - r[1, 2]) / s, s / 4, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s]
    elif k == 2:
        s = 2.0 * math.sqrt(1.0 - r[0, 0] + r[1, 1] - r[2, 2])
        q = [(r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, s / 4, (r[1, 2] + r[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 - r[0, 0] - r[1, 1] + r[2, 2])
        q = [(r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, s / 4]
    q = np.array(q)
    if q[0] < 0:
        q = -q
    return q / np.linalg.norm(q)


def quat_313(phi, theta, psi) -> np.ndarray:
    """Quaternion of Rz(phi) Rx(theta) Rz(psi) (3-1-3, body to inertial); broadcasts.

    q = (cos(theta/2) cos((phi+psi)/2), sin(theta/2) cos((phi-psi)/2),
         sin(theta/2) sin((phi-psi)/2), cos(theta/2) sin((phi+psi)/2)).
    """
    phi, theta, psi = np.broadcast_arrays(*(np.asarray(a, float) for a in (phi, theta, psi)))
    ct, st = np.cos(theta / 2), np.sin(theta / 2)
    sp, dp = (phi + psi) / 2, (phi - psi) / 2
    return np.stack([ct * np.cos(sp), st * np.cos(dp), st * np.sin(dp), ct * np.sin(sp)], axis=-1)


def rotation_angle(q_a: np.ndarray, q_b: np.ndarray) -> np.ndarray:
    """Angle (rad) of the rotation taking attitude q_b to q_a.

    2 atan2(|vec d|, |w d|) with d = q_a (x) q_b*, in [0, pi]; blind to the sign of q.
    """
    d = quat_mul(q_a, quat_conj(q_b))
    return 2.0 * np.arctan2(np.linalg.norm(d[..., 1:], axis=-1), np.abs(d[..., 0]))


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """v_I = R(q) v_B for unit quaternions q (..., 4) and vectors v (..., 3)."""
    q = np.asarray(q, float)
    v = np.asarray(v, float)
    w = q[..., :1]
    u = q[..., 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def quat_z_to(axis: np.ndarray) -> list[float]:
    """Unit quaternion (w, x, y, z) of the rotation taking +z onto the unit vector ``axis``;
    quarter turns and +-z get exact components (they are written into MJCF files)."""
    a = np.asarray(axis, float)
    if a[2] >= 1.0:
        return [1.0, 0.0, 0.0, 0.0]
    if a[2] <= -1.0:
        return [0.0, 1.0, 0.0, 0.0]
    if a[2] == 0.0 and (a[0] == 0.0 or a[1] == 0.0):
        # quarter turn: exact components sqrt(1/2)
        h = math.sqrt(0.5)
        k = np.cross([0.0, 0.0, 1.0], a)
        return [h, h * float(k[0]), h * float(k[1]), 0.0]
    k = np.cross([0.0, 0.0, 1.0], a)
    k /= np.linalg.norm(k)
    ang = math.acos(max(-1.0, min(1.0, float(a[2]))))
    return [math.cos(0.5 * ang), *(math.sin(0.5 * ang) * k)]
