"""The MuJoCo model of a configuration with a list of ring dampers (docs/model.md §15):
:class:`RingsPhysics`, an :class:`amaps_mj.physics.AmapsPhysics` with one hinge body per
damper.

Built by :func:`amaps_mj.model_builder.build_spec` (one slug body per damper at its ring
centre, turned to the ring's frame, on its own hinge; names of
:func:`amaps_mj.model_builder.damper_names`), with one energy-state actuator per damper
(:func:`amaps_mj.damping.add_energy_state`; E_diss is their sum) and every hinge damped
by its own friction coefficient through the one native callback
(:func:`amaps_mj.damping.blasius_dampers`). The initial state, the formula columns (h
about the pivot, T) and the rates are those of :mod:`analytic.multi_ring`; the columns
alpha, alpha-dot and the Reynolds number are the first damper's.

Ball joint only (the analytic ``full`` model about the pivot); free flight and the
gyrostat rotor are built for the original ring only and refused here in one line.

Step rule: Omega = sqrt(2 T0 / lambda) with lambda the smallest eigenvalue of the mass
matrix of (w, alpha-dot_1..N) over 64 sets of slug angles (a uniform grid shifted per
ring), times 0.9 for the angles between them (:mod:`amaps_mj.step_size`).
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator

import mujoco
import numpy as np

from amaps_mj import damping, step_size
from amaps_mj import model_builder as mb
from amaps_mj.free_flight import MassProperties
from amaps_mj.physics import AmapsPhysics, MujocoEngineError
from analytic import diagnostics
from analytic import multi_ring as mr
from analytic.config import AmapsConfig

LAMBDA_SAMPLES = 64
LAMBDA_SAFETY = 0.9


def energy_actuator(k: int) -> str:
    """Name of damper k's energy-state actuator (k = 0: the one-ring name)."""
    return damping.ENERGY_ACTUATOR if k == 0 else f"{damping.ENERGY_ACTUATOR}_{k}"


class RingsPhysics(AmapsPhysics):
    """AmapsPhysics for a damper list (module docstring); the same arguments."""

    def __init__(self, cfg: AmapsConfig, joint: str = "ball", inertia: str = "paper",
                 slug: bool = True, integrator: str = "RK4", dt_s: float | None = None,
                 sample_dt_s: float | None = None, free_initial: str = "momentum", *,
                 omega_dt_rad: float | None = None):
        if cfg.original_geometry:
            raise MujocoEngineError("RingsPhysics needs a damper list; use AmapsPhysics")
        if joint != "ball":
            raise MujocoEngineError("a damper list is built on the ball joint only (model "
                                    "full); free flight is built for the original ring only")
        if cfg.rotor_momentum_kg_m2_s != 0.0:
            raise MujocoEngineError("the gyrostat rotor is built with the original ring only")
        if not slug:
            raise MujocoEngineError("a damper list without slugs is the rigid bus: use the "
                                    "original configuration with slug=False")
        self.n_rings = len(cfg.dampers)
        spec = mb.build_spec(cfg, joint="ball", inertia=inertia, slug=True)
        for k in range(1, self.n_rings):
            damping.add_energy_state(spec, energy_actuator(k), joint=mb.damper_names(k)["joint"])
        super().__init__(cfg, inertia=inertia, integrator=integrator, dt_s=dt_s,
                         sample_dt_s=sample_dt_s, free_initial=free_initial,
                         omega_dt_rad=omega_dt_rad, spec=spec)

    # ----------------------------------------------------------------- construction
    def _addresses(self):
        """(hinge qpos addresses, dof addresses, act addresses) per damper."""
        if not hasattr(self, "_ring_adr"):
            m = self.model
            qpos, dofs, acts = [], [], []
            for k in range(self.n_rings):
                j = m.joint(mb.damper_names(k)["joint"])
                qpos.append(int(j.qposadr[0]))
                dofs.append(int(j.dofadr[0]))
                acts.append(int(m.actuator_actadr[m.actuator(energy_actuator(k)).id]))
            self._ring_adr = (np.array(qpos), np.array(dofs), np.array(acts))
        return self._ring_adr

    def _mass_properties(self, cfg: AmapsConfig) -> MassProperties:
        i_p, c, mass, off = self._bus_inertia()
        p = mr.params_vector(cfg).copy()
        p[mr.P_A], p[mr.P_B], p[mr.P_C] = i_p[2, 2], i_p[0, 0], i_p[1, 1]
        b = self._bus
        return MassProperties(params=p, bus_mass_kg=mass, bus_com_m=c,
                              slug_mass_kg=cfg.fluid_mass_kg,
                              total_mass_kg=float(self.model.body_subtreemass[b]),
                              centroid_offset_m=0.0, bus_offdiag_rel=float(off))

    def _rate_bound(self) -> float:
        p = self.mass.params
        lam = math.inf
        base = np.linspace(0.0, 2.0 * math.pi, LAMBDA_SAMPLES, endpoint=False)
        for i in range(LAMBDA_SAMPLES):
            alpha = np.array([base[(i * (2 * k + 1)) % LAMBDA_SAMPLES] + 0.1 * k
                              for k in range(self.n_rings)])
            j, g, iz = mr.locked_inertia(alpha, p)
            m = np.zeros((3 + self.n_rings, 3 + self.n_rings))
            m[:3, :3] = j
            m[:3, 3:] = g
            m[3:, :3] = g.T
            m[3:, 3:] = np.diag(iz)
            lam = min(lam, float(np.linalg.eigvalsh(m)[0]))
        return step_size.rate_bound_rad_s(self.kinetic_energy, LAMBDA_SAFETY * lam)

    def damper_entries(self) -> tuple[tuple[float, str, str, float], ...]:
        """(friction coefficient, hinge joint name, energy-state actuator name, crossover
        rate rad/s) of every damper, in order (:meth:`AmapsPhysics.damper_entries`)."""
        p = self.mass.params
        entries = []
        for k in range(self.n_rings):
            coeff = float(p[mr.N_HEADER + mr.RING_STRIDE * k + 15])
            crossover = float(p[mr.N_HEADER + mr.RING_STRIDE * k + 16])
            entries.append((coeff, mb.damper_names(k)["joint"], energy_actuator(k),
                            crossover))
        return tuple(entries)

    @contextlib.contextmanager
    def damping(self, native: bool = True) -> Iterator[tuple]:
        """Every hinge's friction (its own coefficient and energy state), one callback."""
        with damping.blasius_dampers(self.model, self.damper_entries(), native=native,
                                     friction_law=self.cfg.friction_law) as handles:
            yield handles

    # ---------------------------------------------------------------- initial state
    def set_initial_state(self, y0: np.ndarray | None = None) -> None:
        """The analytic initial state of :func:`analytic.multi_ring.initial_state` (or
        ``y0``, a state of that layout) of the effective configuration."""
        mujoco.mj_resetData(self.model, self.data)
        p = self.mass.params
        n = self.n_rings
        y = mr.initial_state(self.cfg) if y0 is None else np.asarray(y0, float)
        w, adot = mr.body_rates(y, p)
        q = y[4 + 2 * n:8 + 2 * n]
        self.bus_quat = q / np.linalg.norm(q)
        self.bus_omega = w
        qpos, dofs, acts = self._addresses()
        self.data.qpos[qpos] = y[3:3 + n]
        self.data.qvel[dofs] = adot
        self.data.act[acts] = 0.0
        mujoco.mj_forward(self.model, self.data)

    # ------------------------------------------------------------- named state access
    @property
    def energy_dissipated(self) -> float:
        """Dissipated energy of every slug, J."""
        return float(np.sum(self.data.act[self._addresses()[2]]))

    def _rings_state(self):
        qpos, dofs, _ = self._addresses()
        return self.data.qpos[qpos][None, :], self.data.qvel[dofs][None, :]

    @property
    def angular_momentum(self) -> np.ndarray:
        """Angular momentum about the pivot in bus axes (formula), kg m^2/s."""
        a, ad = self._rings_state()
        h, _ = mr.pivot_momentum_energy(self.mass.params, self.bus_omega[None], a, ad)
        return h[0]

    @property
    def kinetic_energy(self) -> float:
        """Kinetic energy T (formula), J."""
        a, ad = self._rings_state()
        _, t = mr.pivot_momentum_energy(self.mass.params, self.bus_omega[None], a, ad)
        return float(t[0])

    def split_states(self, rows: np.ndarray) -> dict:
        """Named views of state rows; alpha / alpha_dot (M, N) of every damper, e_diss the
        sum of their energy states."""
        nq, nv = self.model.nq, self.model.nv
        qpos = rows[:, 1:1 + nq]
        qvel = rows[:, 1 + nq:1 + nq + nv]
        act = rows[:, 1 + nq + nv:]
        qa, dofs, acts = self._addresses()
        lay = self.layout
        n = rows.shape[0]
        return {"time": rows[:, 0], "q": qpos[:, lay.bus_quat], "w": qvel[:, lay.bus_omega],
                "pos": np.zeros((n, 3)), "vel": np.zeros((n, 3)),
                "alpha": qpos[:, qa], "alpha_dot": qvel[:, dofs],
                "e_diss": act[:, acts].sum(axis=1), "rotor_rate": None}

    def columns(self, t: np.ndarray, rows: np.ndarray, with_mujoco: bool = True) -> dict:
        """The contract's columns (the first damper's alpha, alpha-dot, Reynolds number),
        plus MuJoCo's own momentum and energy (``mj_diagnostics``)."""
        s = self.split_states(rows)
        q, w, alpha, adot = s["q"], s["w"], s["alpha"], s["alpha_dot"]
        h, energy = mr.pivot_momentum_energy(self.mass.params, w, alpha, adot)
        cols = {
            "t_s": np.asarray(t, float),
            "theta_rad": diagnostics.nutation_angle(h),
            "T_J": energy,
            "e_diss_J": s["e_diss"].copy(),
            "alpha_rad": alpha[:, 0].copy(),
            "alpha_dot_rad_s": adot[:, 0].copy(),
            "wx_rad_s": w[:, 0].copy(), "wy_rad_s": w[:, 1].copy(), "wz_rad_s": w[:, 2].copy(),
            "hx_kg_m2_s": h[:, 0].copy(), "hy_kg_m2_s": h[:, 1].copy(),
            "hz_kg_m2_s": h[:, 2].copy(),
            "h_mag_kg_m2_s": np.linalg.norm(h, axis=1),
            "reynolds": self.cfg.rings[0].reynolds(adot[:, 0]),
            "qw": q[:, 0].copy(), "qx": q[:, 1].copy(), "qy": q[:, 2].copy(),
            "qz": q[:, 3].copy(),
        }
        if not with_mujoco:
            return cols
        mj_h, mj_t, _ = self._mujoco_columns(rows)
        cols.update({"mj_hx_kg_m2_s": mj_h[:, 0], "mj_hy_kg_m2_s": mj_h[:, 1],
                     "mj_hz_kg_m2_s": mj_h[:, 2], "mj_T_J": mj_t})
        return cols

    def ring_states(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(alpha (M, N), alpha-dot (M, N)) of every damper for state rows."""
        s = self.split_states(rows)
        return s["alpha"].copy(), s["alpha_dot"].copy()
