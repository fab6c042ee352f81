"""Benchmark of the MuJoCo engine on case K (one run prints and writes every figure).

1. Per-step cost of the builder's ball model (RK4, the default step) with the native
   Blasius callback, with no callback, and with the Python-callable callback, in MuJoCo's
   own C loop (``mj_step(m, d, nstep=N)``). Target: native at most 5 % over none.
2. The step that keeps the energy balance max |T + E - T0| / T0 under 1e-6 over 6 h of
   case K with RK4: the largest dt = sample_dt / k (k = 1, 2, ...: an integer number of
   steps per sample of the default sampling, 1/20 of the spin period) that passes, found
   by running the 6 h for k = 1, 2, ... until two successive k pass. Then the wall time of
   the 6 h ``simulate`` run at that step, next to the analytic engine (DOP853, rtol 1e-10,
   its default) on the same case, 6 h, same sampling.
3. The ``simulate`` loop (chunks of mj_step, state capture per sample, the columns and
   MuJoCo's own diagnostics per sample) against bare ``mj_step(nstep=N)`` on the same
   model with the same callback, the same number of steps. Target: at most 15 % over.
   At the default step (54 steps per sample) and at the step of 2 (4 to 5 per sample).
4. The free-vs-ball difference over 30 min (amaps_mj.reports.free_vs_ball), for the
   record.

Every timing is the minimum of ``--repeats`` runs, interleaved between variants (the
least disturbed by other load on a shared machine).

Run: ``.venv/bin/python benchmarks/bench_mujoco.py [--repeats 5]``; writes
benchmarks/results/mujoco.json and .md.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import platform
import time
from pathlib import Path

import mujoco
import numpy as np

from amaps_mj import damping, physics
from amaps_mj.engines import mujoco_c
from amaps_mj.engines.mujoco_c import run_loop
from amaps_mj.reports.free_vs_ball import free_vs_ball
from analytic import integrate
from analytic.config import case_config

CASE = "K"
HOURS = 6.0
BALANCE_TARGET = 1e-6


def per_step_costs(cfg, steps: int, repeats: int, integrator: str = "RK4") -> dict:
    """Cost of one mj_step (C loop) with no, the native and a Python callback; the
    minimum over ``repeats`` interleaved timings of ``steps`` steps each."""
    ph = physics.AmapsPhysics(cfg, integrator=integrator,
                         sample_dt_s=integrate.default_sample_dt(cfg))
    m, d = ph.model, ph.data
    state0 = np.empty(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_INTEGRATION))
    mujoco.mj_getState(m, d, state0, mujoco.mjtState.mjSTATE_INTEGRATION)
    damping.native_callback()  # compile outside the timing

    def variant(name):
        if name == "none":
            return contextlib.nullcontext()
        return ph.damping(native=name == "native")

    def once(n):
        mujoco.mj_setState(m, d, state0, mujoco.mjtState.mjSTATE_INTEGRATION)
        t = time.perf_counter()
        mujoco.mj_step(m, d, nstep=n)
        return (time.perf_counter() - t) / n

    names = ("none", "native", "python")
    best = dict.fromkeys(names, math.inf)
    for name in names:
        with variant(name):
            once(max(steps // 10, 1))
    for _ in range(repeats):
        for name in names:
            with variant(name):
                best[name] = min(best[name], once(steps))
    return {"dt_s": ph.dt, "steps": steps, "us_per_step": {k: v * 1e6 for k, v in best.items()},
            "native_over_none": best["native"] / best["none"] - 1.0,
            "python_over_none": best["python"] / best["none"] - 1.0}


def balance_scan(cfg, hours: float, target: float) -> dict:
    sample = integrate.default_sample_dt(cfg)
    rows = []
    k, passes = 0, 0
    chosen = None
    while passes < 2 and k < 40:
        k += 1
        dt = sample / k
        run = mujoco_c.simulate(cfg, "full", "RK4", dt, t_end_s=hours * 3600.0, sample_dt_s=sample)
        s = run.summary()
        ok = s["energy_balance_rel"] < target
        rows.append({"k": k, "dt_s": dt, "omega_dt_rad": dt * run.extra_summary[
            "dt_rate_bound_rad_s"], "energy_balance_rel": s["energy_balance_rel"],
            "h_drift_rel": s["h_drift_rel"], "wall_s": run.wall_s, "passes": ok})
        print(f"  k={k} dt={dt:.5f} s: balance {s['energy_balance_rel']:.2e}, |h| drift "
              f"{s['h_drift_rel']:.2e} ({run.wall_s:.1f} s)", flush=True)
        if ok:
            passes += 1
            chosen = chosen or rows[-1]
        else:
            passes, chosen = 0, None
    return {"sample_dt_s": sample, "scan": rows, "chosen": chosen}


def time_six_hours(cfg, dt: float, hours: float, repeats: int) -> dict:
    sample = integrate.default_sample_dt(cfg)
    t_end = hours * 3600.0
    integrate.integrate(cfg, "full", t_end_s=60.0)  # compile the analytic engine
    best_mj, best_an = math.inf, math.inf
    run = ana = None
    for _ in range(repeats):
        t = time.perf_counter()
        run = mujoco_c.simulate(cfg, "full", "RK4", dt, t_end_s=t_end, sample_dt_s=sample)
        best_mj = min(best_mj, time.perf_counter() - t)
        t = time.perf_counter()
        ana = integrate.integrate(cfg, "full", t_end_s=t_end, sample_dt_s=sample, rtol=1e-10)
        best_an = min(best_an, time.perf_counter() - t)
    s, a = run.summary(), ana.summary()
    return {"hours": hours, "mujoco_dt_s": dt, "mujoco_steps": run.steps,
            "mujoco_wall_s": best_mj, "mujoco_energy_balance_rel": s["energy_balance_rel"],
            "mujoco_h_drift_rel": s["h_drift_rel"], "mujoco_final_sense": s["final_sense"],
            "mujoco_separatrix_time_s": s["separatrix_time_s"],
            "mujoco_energy_lost_fraction": s["energy_lost_fraction"],
            "analytic_rtol": 1e-10, "analytic_steps": ana.steps, "analytic_wall_s": best_an,
            "analytic_energy_balance_rel": a["energy_balance_rel"],
            "analytic_h_drift_rel": a["h_drift_rel"], "analytic_final_sense": a["final_sense"],
            "analytic_separatrix_time_s": a["separatrix_time_s"],
            "analytic_energy_lost_fraction": a["energy_lost_fraction"],
            "mujoco_over_analytic": best_mj / best_an}


def loop_overhead(cfg, dt: float, t_end: float, repeats: int) -> dict:
    """simulate's loop against bare mj_step(nstep) on the same model and callback."""
    sample = integrate.default_sample_dt(cfg)
    ph = physics.AmapsPhysics(cfg, dt_s=dt, sample_dt_s=sample)
    every = max(1, round(sample / ph.dt))
    n = math.ceil(t_end / ph.dt * (1.0 - 1e-12))
    best_bare, best_loop, best_nodiag = math.inf, math.inf, math.inf
    with ph.damping():
        for _ in range(repeats):
            ph.set_initial_state()
            t = time.perf_counter()
            mujoco.mj_step(ph.model, ph.data, nstep=n)
            best_bare = min(best_bare, time.perf_counter() - t)
            ph.set_initial_state()
            t = time.perf_counter()
            run_loop(ph, t_end, every)
            best_loop = min(best_loop, time.perf_counter() - t)
            ph.set_initial_state()
            t = time.perf_counter()
            run_loop(ph, t_end, every, diagnostics_columns=False)
            best_nodiag = min(best_nodiag, time.perf_counter() - t)
    return {"dt_s": ph.dt, "steps": n, "steps_per_sample": every, "bare_mj_step_s": best_bare,
            "simulate_loop_s": best_loop, "loop_without_mujoco_diagnostics_s": best_nodiag,
            "overhead": best_loop / best_bare - 1.0,
            "overhead_without_mujoco_diagnostics": best_nodiag / best_bare - 1.0}


def write_md(res: dict, path: Path) -> None:
    c, s, six = res["per_step"], res["balance_step"], res["six_hours"]
    lines = [
        "# MuJoCo engine benchmark",
        "",
        f"Case {res['case']}, ball model (`--model full`), paper inertia, RK4; MuJoCo "
        f"{res['mujoco']}, Python {res['python']}; `python benchmarks/bench_mujoco.py` "
        f"(minimum of {res['repeats']} interleaved repeats; 2 shared cores, other jobs "
        "running).",
        "",
        f"## Per-step cost (C loop, dt = {c['dt_s'] * 1e3:.3f} ms, {c['steps']} steps)",
        "",
        "| callback | us/step | over none |",
        "|---|---|---|",
        f"| none | {c['us_per_step']['none']:.3f} | |",
        f"| native (numba cfunc) | {c['us_per_step']['native']:.3f} | "
        f"{100 * c['native_over_none']:+.1f} % |",
        f"| Python callable | {c['us_per_step']['python']:.3f} | "
        f"{100 * c['python_over_none']:+.1f} % |",
        "",
        f"Target native <= +5 %: {'PASS' if c['native_over_none'] <= 0.05 else 'FAIL'}.",
        "",
        f"## Step for an energy balance under {BALANCE_TARGET:g} over {HOURS:g} h",
        "",
        "| k (steps per sample) | dt s | Omega dt rad | energy balance | abs h drift | pass |",
        "|---|---|---|---|---|---|",
    ]
    for r in s["scan"]:
        lines.append(f"| {r['k']} | {r['dt_s']:.5f} | {r['omega_dt_rad']:.3f} | "
                     f"{r['energy_balance_rel']:.2e} | {r['h_drift_rel']:.2e} | "
                     f"{'yes' if r['passes'] else 'no'} |")
    ch = s["chosen"]
    lines += [
        "",
        f"Chosen: dt = {ch['dt_s']:.5f} s (Omega dt = {ch['omega_dt_rad']:.3f} rad), the "
        "largest divisor of the sampling interval that passes, with the next one passing "
        "too.",
        "",
        f"## {HOURS:g} h of case {res['case']}",
        "",
        "| engine | step | steps | wall s | energy balance | abs h drift | first crossing s "
        "| final sense | lost fraction |",
        "|---|---|---|---|---|---|---|---|---|",
        f"| MuJoCo RK4 (simulate) | {six['mujoco_dt_s']:.5f} s | {six['mujoco_steps']} | "
        f"{six['mujoco_wall_s']:.2f} | {six['mujoco_energy_balance_rel']:.2e} | "
        f"{six['mujoco_h_drift_rel']:.2e} | {six['mujoco_separatrix_time_s']:.1f} | "
        f"{six['mujoco_final_sense']} | {six['mujoco_energy_lost_fraction']:.4f} |",
        f"| analytic DOP853 | rtol {six['analytic_rtol']:g} | {six['analytic_steps']} | "
        f"{six['analytic_wall_s']:.2f} | {six['analytic_energy_balance_rel']:.2e} | "
        f"{six['analytic_h_drift_rel']:.2e} | {six['analytic_separatrix_time_s']:.1f} | "
        f"{six['analytic_final_sense']} | {six['analytic_energy_lost_fraction']:.4f} |",
        "",
        f"MuJoCo takes {six['mujoco_over_analytic']:.1f} times the analytic engine's wall "
        "time. Past the first crossing the two agree in statistics, not in phase.",
        "",
        "## simulate loop over bare mj_step (same model, same callback, same steps)",
        "",
        "| dt s | steps per sample | bare s | simulate s | overhead | without MuJoCo "
        "diagnostics |",
        "|---|---|---|---|---|---|",
    ]
    for o in res["loop_overhead"]:
        lines.append(f"| {o['dt_s']:.5f} | {o['steps_per_sample']} | {o['bare_mj_step_s']:.3f}"
                     f" | {o['simulate_loop_s']:.3f} | {100 * o['overhead']:+.1f} % | "
                     f"{100 * o['overhead_without_mujoco_diagnostics']:+.1f} % |")
    o0 = res["loop_overhead"][0]
    lines += [
        "",
        f"Target <= +15 % at the default step: {'PASS' if o0['overhead'] <= 0.15 else 'FAIL'}."
        " The per-sample cost (state capture, columns, and mj_forward + mj_subtreeVel on a "
        "scratch MjData for MuJoCo's own momentum and energy) is fixed, so the overhead "
        "grows as the steps per sample fall.",
        "",
        "## Free vs ball, 30 min (reported, not a target)",
        "",
        "Same step, same initial angular momentum about the respective fixed point (pivot, "
        "or system mass centre). Both runs are converged to 5e-10 rad in theta up to 600 s "
        "(step halving), so the checkpoint differences are physical; the free model's "
        "first crossing time is ill-conditioned (1069 to 1100 s as dt goes from 6.25 to "
        "1.56 ms; the ball model's 1124.04 to 1124.09 s), so compare checkpoints and end "
        "statistics, not that time.",
        "",
        "```",
        json.dumps(res["free_vs_ball"], indent=1),
        "```",
        "",
    ]
    path.write_text("\n".join(lines), encoding="utf-8")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--steps", type=int, default=20000, help="steps per per-step timing")
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    args = ap.parse_args()
    cfg = case_config(CASE)
    print(f"mujoco {mujoco.__version__}, case {CASE}")
    per_step = per_step_costs(cfg, args.steps, 3 * args.repeats)
    print("per step (us):", {k: round(v, 3) for k, v in per_step["us_per_step"].items()},
          f"native over none {100 * per_step['native_over_none']:+.1f} %", flush=True)
    print(f"energy balance < {BALANCE_TARGET:g} over {HOURS:g} h:", flush=True)
    scan = balance_scan(cfg, HOURS, BALANCE_TARGET)
    dt = scan["chosen"]["dt_s"]
    six = time_six_hours(cfg, dt, HOURS, args.repeats)
    print(f"{HOURS:g} h: MuJoCo {six['mujoco_wall_s']:.2f} s at dt {dt:.5f} s, analytic "
          f"{six['analytic_wall_s']:.2f} s", flush=True)
    default_dt = physics.AmapsPhysics(cfg, sample_dt_s=integrate.default_sample_dt(cfg)).dt
    overhead = [loop_overhead(cfg, default_dt, 1800.0, args.repeats),
                loop_overhead(cfg, dt, HOURS * 3600.0, args.repeats)]
    for o in overhead:
        print(f"loop at dt {o['dt_s']:.5f} s ({o['steps_per_sample']} steps/sample): "
              f"{100 * o['overhead']:+.1f} % over bare mj_step (without MuJoCo diagnostics "
              f"{100 * o['overhead_without_mujoco_diagnostics']:+.1f} %)", flush=True)
    fvb = free_vs_ball(cfg, 1800.0)
    res = {"case": CASE, "mujoco": mujoco.__version__, "python": platform.python_version(),
           "repeats": args.repeats, "per_step": per_step, "balance_step": scan,
           "six_hours": six, "loop_overhead": overhead, "free_vs_ball": fvb,
           "targets": {"native_over_none": 0.05, "loop_overhead": 0.15,
                       "energy_balance": BALANCE_TARGET}}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "mujoco.json").write_text(json.dumps(res, indent=2), encoding="utf-8")
    write_md(res, args.out / "mujoco.md")
    print(f"wrote {args.out / 'mujoco.json'} and {args.out / 'mujoco.md'}")


if __name__ == "__main__":
    main()
