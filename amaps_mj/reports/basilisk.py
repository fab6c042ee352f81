"""Basilisk beside MuJoCo: the checks of the Basilisk engine (:mod:`amaps_mj.engines.basilisk`).

Writes ``basilisk.md``, ``basilisk.json`` and ``basilisk.png`` into a folder (default
``reports/validation``; ``--quick``: ``out/reports-quick/validation``):

1. Frictionless, the same RK4 step: Basilisk's ``free`` model against the MuJoCo
   engine's ``free`` model (the same bus, slug and initial state), body rates, slug
   angle, attitude and energy over the run (case K, 600 s).
2. The pinned limit: Basilisk's ``heavy-hub`` model at several hub masses against the
   MuJoCo ``full`` (ball) model at the same step, frictionless; the gap times the mass
   should be constant (convergence as 1 / mass).
3. The held Blasius torque: the energy lost in the run at several task steps, the
   observed order, Richardson extrapolation, and MuJoCo's value (the law at every RK4
   stage, converged at its step).
4. Cost per simulated second (CPU and wall) beside MuJoCo's at the same step.

Regenerate: ``python -m amaps_mj.reports.basilisk`` (``make report-basilisk``): one
process; 6 to 9 min of wall time on 2 shared cores at a load average of 16 to 20 (the
report records its own).
Needs the ``basilisk`` extra (``pip install 'amaps-mj[basilisk]'``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from amaps_mj.reports.common import (
    QUICK_ROOT,
    clean_json,
    fmt,
    md_table,
    pyplot,
    savefig,
    versions,
    write_json,
    write_text,
)
from analytic.config import case_config

DEFAULT_OUT = Path("reports/validation")
STEMS = ("basilisk.md", "basilisk.json", "basilisk.png")

FULL = {"case": "K", "t_end_s": 600.0, "dt_s": 0.005, "sample_dt_s": 1.0,
        "hub_masses_kg": [1e6, 1e8, 1e10, 1e12],
        "held_dts_s": [0.01, 0.005, 0.0025, 0.00125, 0.000625],
        "mujoco_dts_s": [0.005, 0.0025], "cost_t_s": 60.0, "cost_repeats": 3}
QUICK = {"case": "K", "t_end_s": 60.0, "dt_s": 0.005, "sample_dt_s": 1.0,
         "hub_masses_kg": [1e6, 1e8, 1e10],
         "held_dts_s": [0.01, 0.005, 0.0025],
         "mujoco_dts_s": [0.005, 0.0025], "cost_t_s": 20.0, "cost_repeats": 2}

STATE = ("wx_rad_s", "wy_rad_s", "wz_rad_s")

COST_LABELS = {
    "basilisk_none": "Basilisk, frictionless",
    "basilisk_blasius": "Basilisk, Blasius held over the task step (Python module)",
    "mujoco_none": "MuJoCo C, frictionless",
    "mujoco_blasius": "MuJoCo C, Blasius at every RK4 stage (native callback)"}


# ------------------------------------------------------------------------ the runs
def _mujoco_undamped(cfg, joint: str, dt_s: float, t_end_s: float, sample_dt_s: float):
    """The MuJoCo engine's columns with no slug friction (no callback installed), and the
    wall time of the steps, s."""
    from amaps_mj.engines import mujoco_c
    from amaps_mj.physics import AmapsPhysics

    ph = AmapsPhysics(cfg, joint=joint, dt_s=dt_s)
    raw = mujoco_c.run_loop(ph, t_end_s, round(sample_dt_s / dt_s),
                            diagnostics_columns=False)
    return raw.columns, raw.wall_s


def _w(c: dict) -> np.ndarray:
    return np.column_stack([c[k] for k in STATE])


def _q(c: dict) -> np.ndarray:
    return np.column_stack([c["qw"], c["qx"], c["qy"], c["qz"]])


def frictionless(cfg, s: dict) -> dict:
    """Check 1: Basilisk free against MuJoCo free, frictionless, the same RK4 step."""
    from amaps_mj.engines import basilisk

    b = basilisk.simulate(cfg, "free", dt_s=s["dt_s"], friction="none",
                          t_end_s=s["t_end_s"], sample_dt_s=s["sample_dt_s"])
    m, _ = _mujoco_undamped(cfg, "free", s["dt_s"], s["t_end_s"], s["sample_dt_s"])
    cb = b.columns
    qb, qm = _q(cb), _q(m)
    qb = qb * np.sign(np.einsum("ij,ij->i", qb, qm))[:, None]  # q and -q: one attitude
    t0 = float(m["T_J"][0])
    return {
        "samples": int(cb["t_s"].size),
        "w_diff_max_rad_s": float(np.max(np.abs(_w(cb) - _w(m)))),
        "w_max_rad_s": float(np.max(np.abs(_w(m)))),
        "alpha_diff_max_rad": float(np.max(np.abs(cb["alpha_rad"] - m["alpha_rad"]))),
        "alpha_dot_diff_max_rad_s": float(np.max(np.abs(cb["alpha_dot_rad_s"]
                                                        - m["alpha_dot_rad_s"]))),
        "q_diff_max": float(np.max(np.abs(qb - qm))),
        "T_diff_max_rel": float(np.max(np.abs(cb["T_J"] - m["T_J"])) / t0),
        "h_diff_max_rel": float(np.max(np.linalg.norm(b.h_body() - np.column_stack(
            [m["hx_kg_m2_s"], m["hy_kg_m2_s"], m["hz_kg_m2_s"]]), axis=1)) / cfg.h_mag),
        "bsk_T_drift_rel": float(np.max(np.abs(cb["T_J"] - cb["T_J"][0])) / t0),
        "mujoco_T_drift_rel": float(np.max(np.abs(m["T_J"] - m["T_J"][0])) / t0),
        "bsk_h_vs_formula_max_rel": b.extra_summary["bsk_h_vs_formula_max_rel"],
        "bsk_T_vs_formula_max_rel": b.extra_summary["bsk_T_vs_formula_max_rel"],
    }


def heavy_hub(cfg, s: dict) -> dict:
    """Check 2: Basilisk heavy-hub at each hub mass against MuJoCo full (ball), same step,
    frictionless: max |w_bsk - w_ball| over the run, and that times the mass."""
    from amaps_mj.engines import basilisk

    ball, _ = _mujoco_undamped(cfg, "ball", s["dt_s"], s["t_end_s"], s["sample_dt_s"])
    rows = []
    for mass in s["hub_masses_kg"]:
        b = basilisk.simulate(cfg, "heavy-hub", dt_s=s["dt_s"], friction="none",
                              hub_mass_kg=mass, t_end_s=s["t_end_s"],
                              sample_dt_s=s["sample_dt_s"])
        err = float(np.max(np.abs(_w(b.columns) - _w(ball))))
        rows.append({"hub_mass_kg": mass, "w_diff_max_rad_s": err,
                     "w_diff_times_mass": err * mass,
                     "alpha_diff_max_rad": float(np.max(np.abs(b.columns["alpha_rad"]
                                                               - ball["alpha_rad"])))})
    lm = np.log10([r["hub_mass_kg"] for r in rows])
    le = np.log10([max(r["w_diff_max_rad_s"], 1e-300) for r in rows])
    slopes = [float((le[i + 1] - le[i]) / (lm[i + 1] - lm[i])) for i in range(len(rows) - 1)]
    return {"rows": rows, "log_slopes": slopes}


def held_blasius(cfg, s: dict) -> dict:
    """Check 3: the energy lost over the run with the held Blasius torque at each task
    step; observed orders, Richardson extrapolation; MuJoCo's value at its steps."""
    from amaps_mj.engines import basilisk, mujoco_c

    rows = []
    for dt in s["held_dts_s"]:
        b = basilisk.simulate(cfg, "free", dt_s=dt, friction="blasius",
                              t_end_s=s["t_end_s"], sample_dt_s=s["sample_dt_s"])
        c = b.columns
        rows.append({"dt_s": dt, "dt_ms": 1e3 * dt, "e_lost_J": float(c["e_diss_J"][-1]),
                     "energy_balance_J": float(np.max(np.abs(c["T_J"][0] - c["T_J"]
                                                             - c["e_diss_J"])))})
    mj = []
    for dt in s["mujoco_dts_s"]:
        m = mujoco_c.simulate(cfg, "free", "RK4", dt, t_end_s=s["t_end_s"],
                              sample_dt_s=s["sample_dt_s"])
        mj.append({"dt_s": dt, "dt_ms": 1e3 * dt, "e_lost_J": float(m.columns["e_diss_J"][-1])})
    e = np.array([r["e_lost_J"] for r in rows])
    d = np.diff(e)  # halving steps: E(h/2) - E(h)
    orders = [float(math.log2(d[i] / d[i + 1])) for i in range(len(d) - 1)]
    r1 = 2.0 * e[1:] - e[:-1]  # removes the dt term
    r2 = (4.0 * r1[1:] - r1[:-1]) / 3.0  # then the dt^2 term
    ref = mj[-1]["e_lost_J"]
    for r in rows:
        r["minus_mujoco_J"] = r["e_lost_J"] - ref
    return {"rows": rows, "observed_orders": orders,
            "richardson_order1_J": r1.tolist(), "richardson_order12_J": r2.tolist(),
            "best_extrapolation_J": float(r2[-1] if r2.size else r1[-1]),
            "mujoco": mj, "mujoco_reference_J": ref,
            "mujoco_step_change_J": float(mj[-1]["e_lost_J"] - mj[0]["e_lost_J"]),
            "extrapolation_minus_mujoco_J": float((r2[-1] if r2.size else r1[-1]) - ref),
            "error_times_inverse_dt": [float((r["e_lost_J"] - ref) / r["dt_s"])
                                       for r in rows]}


def cost(cfg, s: dict) -> dict:
    """Check 4: CPU and wall seconds per simulated second of the four runs (Basilisk and
    MuJoCo C, frictionless and with friction) at the same step and sampling, interleaved
    and repeated, the least of the repeats (the machine may be shared: CPU time is the
    steadier measure)."""
    from amaps_mj.engines import basilisk, mujoco_c
    from amaps_mj.physics import AmapsPhysics

    t_end, dt, sample = s["cost_t_s"], s["dt_s"], s["sample_dt_s"]

    def bsk(friction):
        basilisk.simulate(cfg, "free", dt_s=dt, friction=friction, t_end_s=t_end,
                          sample_dt_s=sample)

    def mj(damped):
        ph = AmapsPhysics(cfg, joint="free", dt_s=dt)
        every = round(sample / dt)
        if damped:  # the native callback: the law at every RK4 stage
            with ph.damping():
                mujoco_c.run_loop(ph, t_end, every, diagnostics_columns=False)
        else:
            mujoco_c.run_loop(ph, t_end, every, diagnostics_columns=False)

    runs = {"basilisk_none": lambda: bsk("none"), "basilisk_blasius": lambda: bsk("blasius"),
            "mujoco_none": lambda: mj(False), "mujoco_blasius": lambda: mj(True)}
    for fn in runs.values():  # warm up: imports, numba compiles, caches
        fn()
    best = {k: {"cpu_s": math.inf, "wall_s": math.inf} for k in runs}
    for _ in range(s["cost_repeats"]):
        for k, fn in runs.items():
            c0, w0 = time.process_time(), time.perf_counter()
            fn()
            c1, w1 = time.process_time(), time.perf_counter()
            best[k]["cpu_s"] = min(best[k]["cpu_s"], c1 - c0)
            best[k]["wall_s"] = min(best[k]["wall_s"], w1 - w0)
    steps = t_end / dt
    out = {k: {"cpu_s_per_sim_s": v["cpu_s"] / t_end, "wall_s_per_sim_s": v["wall_s"] / t_end,
               "cpu_us_per_step": 1e6 * v["cpu_s"] / steps} for k, v in best.items()}
    try:
        load = os.getloadavg()[0]
    except OSError:
        load = None
    return {"runs": out, "load_average_1min": load,
            "blasius_over_mujoco_cpu": (out["basilisk_blasius"]["cpu_s_per_sim_s"]
                                        / out["mujoco_blasius"]["cpu_s_per_sim_s"])}


def compute(quick: bool = False) -> dict:
    """Every check (the module docstring) as a JSON-ready dict."""
    from amaps_mj.engines import basilisk
    from amaps_mj.engines.base import package_versions

    if not basilisk.ENGINE.available():
        from amaps_mj.engines.base import EngineUnavailable

        raise EngineUnavailable(f"the basilisk report needs bsk: {basilisk.ENGINE.install_hint}")
    s = dict(QUICK if quick else FULL)
    s["dt_ms"] = 1e3 * s["dt_s"]
    cfg = case_config(s["case"])
    wall0 = time.perf_counter()
    res = {"mode": "quick" if quick else "full", "settings": s,
           "command": "python -m amaps_mj.reports.basilisk" + (" --quick" if quick else ""),
           "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
           "versions": {**versions(), **package_versions("bsk")}}
    res["frictionless"] = frictionless(cfg, s)
    res["heavy_hub"] = heavy_hub(cfg, s)
    res["held_blasius"] = held_blasius(cfg, s)
    res["cost"] = cost(cfg, s)
    res["wall_s"] = time.perf_counter() - wall0
    return clean_json(res)


# ----------------------------------------------------------------------- rendering
def render(res: dict) -> str:
    """The Markdown report, from the JSON only."""
    s, f, hh, hb = res["settings"], res["frictionless"], res["heavy_hub"], res["held_blasius"]
    co = res["cost"]
    dt_ms = fmt(s["dt_ms"], 3)
    L = ["# Basilisk beside MuJoCo", "",
         f"Case {s['case']}, {fmt(s['t_end_s'], 4)} s of motion, samples every "
         f"{fmt(s['sample_dt_s'], 3)} s. Basilisk {res['versions'].get('bsk', '-')} "
         "(`--engine basilisk`): the bus a free-flying `spacecraft.Spacecraft` hub, the "
         "slug a `spinningBodyOneDOFStateEffector` on the ring axis at the ring centre, "
         "Basilisk's RK4 at the task step; the MuJoCo engine's `free` model has the same "
         "bus, slug and initial state (docs/model.md; amaps_mj/engines/basilisk.py).", "",
         f"## 1. Frictionless, the same RK4 step ({dt_ms} ms)", "",
         md_table(["quantity", "max over the run"], [
             ["abs(w_bsk - w_mujoco) (rad/s)", fmt(f["w_diff_max_rad_s"], 2)],
             ["abs(w) (rad/s)", fmt(f["w_max_rad_s"], 4)],
             ["abs(alpha_bsk - alpha_mujoco) (rad)", fmt(f["alpha_diff_max_rad"], 2)],
             ["abs(alpha-dot difference) (rad/s)", fmt(f["alpha_dot_diff_max_rad_s"], 2)],
             ["abs(q_bsk - q_mujoco), sign aligned", fmt(f["q_diff_max"], 2)],
             ["abs(T difference) / T0", fmt(f["T_diff_max_rel"], 2)],
             ["norm(h difference) / H", fmt(f["h_diff_max_rel"], 2)],
             ["Basilisk energy drift / T0", fmt(f["bsk_T_drift_rel"], 2)],
             ["MuJoCo energy drift / T0", fmt(f["mujoco_T_drift_rel"], 2)],
             ["Basilisk's own momentum vs the formula / H",
              fmt(f["bsk_h_vs_formula_max_rel"], 2)],
             ["Basilisk's own energy vs the formula / T0",
              fmt(f["bsk_T_vs_formula_max_rel"], 2)]]), "",
         "The two engines integrate the same equations with the same classical RK4; the "
         "attitude differs more than the rates because Basilisk integrates modified "
         "Rodrigues parameters and MuJoCo a quaternion (different truncation errors of "
         "the same order). Basilisk's own momentum about its mass centre and its "
         "energy (`totRotAngMomPntC_N`, `totRotEnergy`) equal the project's free-flight "
         "formulas applied to its states.", "",
         f"## 2. The pinned limit: a heavy hub against MuJoCo `full` ({dt_ms} ms, "
         "frictionless)", "",
         "A Basilisk hub always flies free. With the hub mass M the system mass centre "
         "sits m_s r_c / M from the ring centre, and the motion tends to the pinned "
         "(`full`) model as 1 / M:", "",
         md_table(["hub mass (kg)", "max abs(w - w_full) (rad/s)", "times M (kg rad/s)",
                   "max abs(alpha - alpha_full) (rad)"],
                  [[fmt(r["hub_mass_kg"], 2), fmt(r["w_diff_max_rad_s"], 2),
                    fmt(r["w_diff_times_mass"], 3), fmt(r["alpha_diff_max_rad"], 2)]
                   for r in hh["rows"]]), "",
         "Slopes of log(gap) against log(M) between successive masses: "
         + ", ".join(fmt(x, 3) for x in hh["log_slopes"]) + " (-1 is 1 / M).", "",
         "## 3. The Blasius torque held over the task step", "",
         "A Python Basilisk module computes Q = -K sign(a')|a'|^(7/4) "
         "(`analytic.slug.blasius_law`) from the hinge rate at the start of each task step "
         "and writes it to `motorTorqueInMsg`; Basilisk holds it over the step, so the "
         "damped motion is first order in the step. MuJoCo evaluates the law at every "
         "RK4 stage (fourth order).", "",
         md_table(["task step (ms)", "energy lost (J)", "minus MuJoCo (J)",
                   "(minus MuJoCo) / dt (J/s)", "energy balance error (J)"],
                  [[fmt(r["dt_ms"], 4), fmt(r["e_lost_J"], 10),
                    fmt(r["minus_mujoco_J"], 3), fmt(q, 3),
                    fmt(r["energy_balance_J"], 2)]
                   for r, q in zip(hb["rows"], hb["error_times_inverse_dt"], strict=True)]),
         "",
         "Observed orders from successive halvings: "
         + ", ".join(fmt(x, 3) for x in hb["observed_orders"]) + ". Richardson "
         "extrapolation assuming order 1 (pairs): "
         + ", ".join(fmt(x, 10) for x in hb["richardson_order1_J"]) + " J; assuming "
         "orders 1 and 2 (triples): "
         + ", ".join(fmt(x, 10) for x in hb["richardson_order12_J"]) + " J.", "",
         md_table(["MuJoCo step (ms)", "energy lost (J)"],
                  [[fmt(r["dt_ms"], 4), fmt(r["e_lost_J"], 10)] for r in hb["mujoco"]]),
         "",
         f"MuJoCo's value changes by {fmt(hb['mujoco_step_change_J'], 2)} J between its "
         f"two steps; the best Basilisk extrapolation, {fmt(hb['best_extrapolation_J'], 10)}"
         f" J, differs from it by {fmt(hb['extrapolation_minus_mujoco_J'], 2)} J.", "",
         "## 4. Cost", "",
         f"{fmt(s['cost_t_s'], 3)} s of case {s['case']} at {dt_ms} ms, samples every "
         f"{fmt(s['sample_dt_s'], 3)} s, the least of {s['cost_repeats']} interleaved "
         "repeats (1-minute load average at the end: "
         f"{fmt(co['load_average_1min'], 3)}; on a shared machine CPU time is the steadier "
         "measure):", "",
         md_table(["run", "CPU s per simulated s", "CPU us per step",
                   "wall s per simulated s"],
                  [[label, fmt(co["runs"][k]["cpu_s_per_sim_s"], 3),
                    fmt(co["runs"][k]["cpu_us_per_step"], 3),
                    fmt(co["runs"][k]["wall_s_per_sim_s"], 3)]
                   for k, label in COST_LABELS.items()]), "",
         "Basilisk with the held torque costs "
         f"{fmt(co['blasius_over_mujoco_cpu'], 3)} times MuJoCo C with its per-stage "
         "callback: a Python module call per task step against a compiled callback.", "",
         "![Basilisk checks](basilisk.png)", "",
         f"Regenerate: `{res['command']}` (`make report-basilisk`; "
         f"{fmt(res['wall_s'], 3)} s wall, {res['date']}). Versions: Python "
         f"{res['versions']['python']}, MuJoCo {res['versions']['mujoco']}, bsk "
         f"{res['versions'].get('bsk', '-')}, numpy {res['versions']['numpy']}; "
         f"`{res['versions']['platform']}`.", ""]
    return "\n".join(L)


def figures(res: dict, out_dir: Path) -> None:
    plt = pyplot()
    hh, hb = res["heavy_hub"], res["held_blasius"]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    m = [r["hub_mass_kg"] for r in hh["rows"]]
    a1.loglog(m, [r["w_diff_max_rad_s"] for r in hh["rows"]], "o-", label="Basilisk heavy hub")
    a1.loglog(m, [hh["rows"][0]["w_diff_times_mass"] / x for x in m], "k:", label="1 / M")
    a1.set_xlabel("hub mass (kg)")
    a1.set_ylabel("max abs(w - w_full) (rad/s)")
    a1.set_title("pinned limit")
    a1.legend()
    dts = [r["dt_s"] for r in hb["rows"]]
    a2.loglog(dts, [abs(r["e_lost_J"] - hb["mujoco_reference_J"]) for r in hb["rows"]],
              "o-", label="Basilisk, held torque")
    a2.loglog(dts, [abs(hb["error_times_inverse_dt"][-1]) * d for d in dts], "k:",
              label="first order")
    a2.set_xlabel("task step (s)")
    a2.set_ylabel("|E_lost - E_lost(MuJoCo)| (J)")
    a2.set_title(f"energy lost in {fmt(res['settings']['t_end_s'], 4)} s")
    a2.legend()
    savefig(fig, out_dir / "basilisk.png")


def write_report(res: dict, out_dir: Path) -> dict:
    """basilisk.json, basilisk.md (rendered from the JSON as written) and basilisk.png."""
    out_dir.mkdir(parents=True, exist_ok=True)
    figures(res, out_dir)
    write_json(out_dir / "basilisk.json", res)
    loaded = json.loads((out_dir / "basilisk.json").read_text(encoding="utf-8"))
    write_text(out_dir / "basilisk.md", render(loaded))
    return {"markdown": out_dir / "basilisk.md", "json": out_dir / "basilisk.json",
            "figure": out_dir / "basilisk.png"}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m amaps_mj.reports.basilisk",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None,
                    help=f"folder (default {DEFAULT_OUT}; --quick: {QUICK_ROOT}/validation)")
    ap.add_argument("--quick", action="store_true", help="60 s runs, fewer steps and masses")
    a = ap.parse_args(argv)
    out = a.out or (QUICK_ROOT / "validation" if a.quick else DEFAULT_OUT)
    from analytic.errors import AmapsError

    try:
        res = compute(quick=a.quick)
    except AmapsError as exc:
        print(f"amaps-mj: error: {exc}", file=sys.stderr)
        return 2
    files = write_report(res, out)
    print(f"basilisk report ({res['mode']}): {res['wall_s']:.1f} s; {files['markdown']}, "
          f"{files['json']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
