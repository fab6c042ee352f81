"""The free-flying model's mass properties and formulas (MuJoCo model ``free``), numpy.

With the bus on a free joint the conserved angular momentum is the one about the system
mass centre G, and the kinetic energy includes the translation:

    rho = (m_s c(alpha) + m_bus c_bus) / M       G relative to the bus origin P (body)
    u   = w x rho + (m_s / M) dc/dalpha alpha-dot   velocity of G relative to P (body)
    h   = L_G = h_P - M rho x u
    T   = T_P + M v_P . u + M |v_P|^2 / 2        (v_P the bus origin velocity, body axes)

with c(alpha) = r_c (cos(alpha + beta/2), sin(alpha + beta/2), 0) the slug centroid and
h_P, T_P the pivot momentum and energy of the analytic ``full`` model
(:func:`analytic.discrete_model.pivot_momentum_energy`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from analytic.discrete_model import P_BETA, inertia_matrix, pivot_momentum_energy


@dataclass(frozen=True)
class MassProperties:
    """The compiled model's masses and the parameters of the formulas of docs/model.md §4.2
    and §8, SI."""

    params: np.ndarray
    """analytic.discrete_model.params_vector layout, A, B, C of the compiled bus (full)."""
    bus_mass_kg: float
    bus_com_m: np.ndarray
    """Bus mass centre in bus axes (0 up to rounding: the ring centre)."""
    slug_mass_kg: float
    """0 without a slug."""
    total_mass_kg: float
    centroid_offset_m: float
    """r_c = R sin(beta/2)/(beta/2), 0 without a slug."""
    bus_offdiag_rel: float
    """Largest off-diagonal element of the bus inertia about the ring centre over A."""

    @property
    def beta(self) -> float:
        return float(self.params[P_BETA])

    def rho(self, alpha):
        """System mass centre G relative to the bus origin, body axes, (N, 3)."""
        alpha = np.atleast_1d(np.asarray(alpha, float))
        ang = alpha + 0.5 * self.beta
        k = self.slug_mass_kg * self.centroid_offset_m / self.total_mass_kg
        c = self.bus_mass_kg / self.total_mass_kg * self.bus_com_m
        return np.stack([k * np.cos(ang) + c[0], k * np.sin(ang) + c[1],
                         np.zeros_like(ang) + c[2]], axis=-1)

    def rho_dot(self, alpha, alpha_dot):
        """d rho / dt relative to the bus (slug motion only), body axes, (N, 3)."""
        alpha = np.atleast_1d(np.asarray(alpha, float))
        ang = alpha + 0.5 * self.beta
        k = self.slug_mass_kg * self.centroid_offset_m / self.total_mass_kg * alpha_dot
        return np.stack([-k * np.sin(ang), k * np.cos(ang), np.zeros_like(ang)], axis=-1)

    def rho_max_m(self) -> float:
        return (self.slug_mass_kg * self.centroid_offset_m
                + self.bus_mass_kg * float(np.linalg.norm(self.bus_com_m))) / self.total_mass_kg


def free_initial_state(mp: MassProperties, q, w, alpha: float, alpha_dot: float,
                       h0=None):
    """(bus rates w (3,) rad/s, bus origin position (3,) m, its velocity (3,) m/s, world)
    that put the system mass centre G at the world origin and at rest.

    The bus origin is at -R rho, moving at -R u (R = R(q), body to world; rho, u of the
    module docstring). ``h0`` (body axes, kg m^2/s) given: the bus rates are solved from
    L_G(0) = h0, i.e. (J_P - M (|rho|^2 1 - rho rho^T)) w = h0 - (h_P(0, alpha, alpha-dot)
    - M rho x rho_dot); else ``w`` is kept (the MuJoCo ``free`` model's two initial states,
    :mod:`amaps_mj.physics`).
    """
    rho = mp.rho(alpha)[0]
    rdot = mp.rho_dot(alpha, alpha_dot)[0]
    if h0 is not None:
        h_p0, _ = pivot_momentum_energy(mp.params, np.zeros(3), alpha, alpha_dot)
        b = h_p0[0] - mp.total_mass_kg * np.cross(rho, rdot)
        j_p = inertia_matrix(alpha, mp.params)
        j_g = j_p - mp.total_mass_kg * (rho @ rho * np.eye(3) - np.outer(rho, rho))
        w = np.linalg.solve(j_g, h0 - b)
    u = np.cross(w, rho) + rdot
    q = np.asarray(q)[None]
    return w, -rotate_to_world(q, rho[None])[0], -rotate_to_world(q, u[None])[0]


def free_momentum_energy(mp: MassProperties, w, alpha, alpha_dot, v_p_body):
    """(L_G (N, 3) body axes, total T (N,)) of the free-flying model (module docstring)."""
    h_p, t_p = pivot_momentum_energy(mp.params, w, alpha, alpha_dot)
    rho = mp.rho(alpha)
    u = np.cross(np.atleast_2d(w), rho) + mp.rho_dot(alpha, alpha_dot)
    m = mp.total_mass_kg
    v = np.atleast_2d(v_p_body)
    h = h_p - m * np.cross(rho, u)
    t = t_p + m * np.einsum("ij,ij->i", v, u) + 0.5 * m * np.einsum("ij,ij->i", v, v)
    return h, t


def rotate_to_body(q: np.ndarray, v_world: np.ndarray) -> np.ndarray:
    """R(q)^T v for quaternions (N, 4) (w, x, y, z, body to world) and vectors (N, 3)."""
    from analytic.quaternion import quat_to_matrix

    return np.einsum("nji,nj->ni", quat_to_matrix(q), v_world)


def rotate_to_world(q: np.ndarray, v_body: np.ndarray) -> np.ndarray:
    """R(q) v for quaternions (N, 4) (w, x, y, z, body to world) and vectors (N, 3)."""
    from analytic.quaternion import quat_to_matrix

    return np.einsum("nij,nj->ni", quat_to_matrix(q), v_body)


