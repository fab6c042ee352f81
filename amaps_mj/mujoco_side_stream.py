"""The MuJoCo-side entries of a run's summary, computed as the run streams.

:func:`amaps_mj.mujoco_engine.mujoco_side_summary` takes the whole sampled columns;
:class:`MujocoSideStream` is fed the same columns block by block and keeps only first
values and running maxima, so that the MuJoCo run loop need not keep its trajectory. Its
``result()`` has the same column-derived entries, equal bit for bit (the same expressions
on the same numbers; a maximum does not depend on how the samples are grouped):

    mj_h_vs_formula_max_rel = max |h_mj - h| / |h(0)|
    mj_h_drift_rel          = max ||h_mj| - |h_mj(0)|| / |h_mj(0)|
    mj_T_vs_formula_max_rel = max |T_mj - T| / T(0)
    mj_energy_balance_rel   = max |T_mj + E_diss - T_mj(0)| / T(0)
    com_excursion_max_m     = max |r_com|,   bus_offset_max_m = max |r_bus|
    bus_translation_max_m   = max |r_bus - r_bus(0)|

(momenta kg m^2/s in body axes, energies J, positions m in world axes). The entries that
depend on the physics only (time step, rate bound, moments) are passed in ``static``.
"""

from __future__ import annotations

import numpy as np


def _stack(c: dict, keys) -> np.ndarray:
    return np.column_stack([c[k] for k in keys])


_H = ("hx_kg_m2_s", "hy_kg_m2_s", "hz_kg_m2_s")
_MJ_H = ("mj_hx_kg_m2_s", "mj_hy_kg_m2_s", "mj_hz_kg_m2_s")
_COM = ("com_x_m", "com_y_m", "com_z_m")
_BUS = ("bus_x_m", "bus_y_m", "bus_z_m")


class MujocoSideStream:
    """Running form of mujoco_side_summary (module docstring).

    Args:
        static: the physics-only entries (dt_rate_bound_rad_s, dt_limit_s, dt_rule, ...),
            copied into the result first.
    """

    def __init__(self, static: dict):
        self.static = dict(static)
        self._first: dict | None = None
        self._max: dict[str, float] = {}

    def _run_max(self, key: str, values: np.ndarray) -> None:
        m = float(np.max(values))
        self._max[key] = m if key not in self._max else float(np.maximum(self._max[key], m))

    def update(self, c: dict) -> None:
        """Add one block of the engine's columns."""
        if len(c["t_s"]) == 0:
            return
        h = _stack(c, _H)
        if self._first is None:
            first = {"h0": float(np.linalg.norm(h[0])), "t0": float(c["T_J"][0])}
            if "mj_T_J" in c:
                mj_h = _stack(c, _MJ_H)
                first["mj_mag0"] = np.linalg.norm(mj_h, axis=1)[0]
                first["mj_t0"] = c["mj_T_J"][0]
            if "com_x_m" in c:
                first["bus0"] = _stack(c, _BUS)[0]
            self._first = first
        f = self._first
        if "mj_T_J" in c:
            mj_h = _stack(c, _MJ_H)
            mj_mag = np.linalg.norm(mj_h, axis=1)
            self._run_max("h_vs", np.linalg.norm(mj_h - h, axis=1))
            self._run_max("h_drift", np.abs(mj_mag - f["mj_mag0"]))
            self._run_max("t_vs", np.abs(c["mj_T_J"] - c["T_J"]))
            self._run_max("balance", np.abs(c["mj_T_J"] + c["e_diss_J"] - f["mj_t0"]))
        if "com_x_m" in c:
            bus = _stack(c, _BUS)
            self._run_max("com", np.linalg.norm(_stack(c, _COM), axis=1))
            self._run_max("bus_tr", np.linalg.norm(bus - f["bus0"], axis=1))
            self._run_max("bus_off", np.linalg.norm(bus, axis=1))

    def result(self) -> dict:
        """The entries of mujoco_side_summary for everything fed so far."""
        out = dict(self.static)
        f, m = self._first, self._max
        if f is None:
            return out
        if "h_vs" in m:
            out.update({
                "mj_h_vs_formula_max_rel": float(m["h_vs"] / f["h0"]),
                "mj_h_drift_rel": float(m["h_drift"] / f["mj_mag0"]),
                "mj_T_vs_formula_max_rel": float(m["t_vs"] / f["t0"]),
                "mj_energy_balance_rel": float(m["balance"] / f["t0"]),
            })
        if "com" in m:
            out.update({"com_excursion_max_m": m["com"], "bus_translation_max_m": m["bus_tr"],
                        "bus_offset_max_m": m["bus_off"]})
        return out
