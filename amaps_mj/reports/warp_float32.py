"""What float32 costs on this problem: the Warp engine against the analytic ``full``
model and the C engine, as functions of run length and step (reports/validation/warp.md).

Case K, the ``full`` model (bus on a ball joint, paper inertia), damped. For each step
(an integer divisor dt = sample_dt / k of the default sampling interval, so that every
run samples on the analytic engine's time grid) the Warp engine (float32) and the C engine
(float64, same model, same integrator, same step) run side by side; the analytic engine
(``full`` model, DOP853 at the engine's default rtol, 1e-14) is the reference. The C
engine's error at the same step is the integrator's truncation error; what Warp adds
beyond it is float32.

Measured at each checkpoint time t (running maxima over [0, t]):

* energy balance: max |T + E - T0| / T0 (T kinetic energy from the state, E the
  dissipated energy the integrator carries; zero for the exact motion);
* |h| drift: max | |h| - |h(0)| | / |h(0)| (|h| conserved by the exact motion);
* theta error: max |theta - theta_analytic| (rad), theta the nutation angle of body z
  from h (docs/model.md), against the analytic run at the same sample times;
* energy lost: E(t) against the analytic run's, relative.

Also: the cost per simulated second of Warp and C at each step, the cost of Warp's
default constraint buffers (the model as it is, ``njmax``/``nconmax`` left to Warp) against
``njmax=0, nconmax=0`` with contacts and constraints disabled, and the kernel compile
time (a fresh kernel cache in a child process, then the warm cache).

Regenerate: ``python -m amaps_mj.reports.warp_float32`` (writes reports/validation/warp.md
and warp.json; about 30 min on a loaded 2-core CPU, Warp costs milliseconds a step there);
``--quick`` runs short runs into out/reports-quick/validation.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import pickle
import subprocess
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from amaps_mj.reports.common import (
    Task,
    fmt,
    md_table,
    run_tasks,
    versions,
    write_json,
    write_text,
)

CASE = "K"
MODEL = "full"

# (integrator, k = steps per sampling interval, run length s), the runs of the study.
FULL_RUNS = (("RK4", 1, 7200.0), ("RK4", 3, 1800.0), ("RK4", 54, 60.0),
             ("Euler", 54, 30.0))
"""Steps: k = 1 and 3 (Omega dt 0.54 and 0.18 rad) over 2 h and 30 min, the default step
(k = 54, Omega dt 0.01) over 60 s, Euler at its largest accepted step over 30 s: about
55 000 Warp steps, what a shared 2-core CPU does in the half hour the study may take."""
QUICK_RUNS = (("RK4", 1, 120.0), ("RK4", 6, 60.0), ("Euler", 54, 10.0))
FULL_CHECKPOINTS_S = (30.0, 60.0, 600.0, 1800.0, 7200.0)
QUICK_CHECKPOINTS_S = (10.0, 60.0, 120.0)

BUFFERS_T_S = 5.0
"""Run length of the constraint-buffer cost comparison, s (default step)."""

THETA_FIT_RAD = math.radians(0.01)
ENERGY_FIT_REL = 1e-4
"""The accuracy a run is called fit for in the conclusion: theta within 0.01 deg of the
analytic model and the energy balance within 1e-4 of T0 (case K's energy drops by 70 %:
1e-4 is far below any effect the report looks at, far above float64 rounding)."""


def _key(integrator: str, k: int) -> str:
    return f"{integrator}/k{k}"


def engine_pair(integrator: str, k: int, t_end_s: float) -> dict:
    """Warp and C at dt = sample_dt / k over t_end_s: their columns (the few the study
    needs), steps, wall times, Warp's compile time and device."""
    from amaps_mj.engines import mujoco_c
    from amaps_mj.engines import warp as warp_engine
    from analytic.config import case_config
    from analytic.integrate import default_sample_dt

    cfg = case_config(CASE)
    sample_dt = default_sample_dt(cfg)
    dt = sample_dt / k
    t_end_s = math.ceil(t_end_s / sample_dt - 1e-9) * sample_dt  # ends on the grid
    keys = ("t_s", "T_J", "e_diss_J", "h_mag_kg_m2_s", "theta_rad")
    out = {}
    for name, run in (("warp", lambda: warp_engine.simulate(
                          cfg, MODEL, integrator, dt, t_end_s=t_end_s, sample_dt_s=sample_dt)),
                      ("c", lambda: mujoco_c.simulate(
                          cfg, MODEL, integrator, dt, t_end_s=t_end_s,
                          sample_dt_s=sample_dt))):
        r = run()
        out[name] = {"columns": {c: r.columns[c] for c in keys}, "steps": r.steps,
                     "wall_s": r.wall_s, "dt_s": r.dt_s,
                     "omega_dt_rad": r.extra_summary["dt_times_rate_bound_rad"],
                     "compile_s": r.extra_summary.get("compile_s"),
                     "device": r.extra_summary.get("device"),
                     "separatrix_time_s": r.summary()["separatrix_time_s"]}
    return out


def analytic_reference(t_end_s: float) -> dict:
    """The analytic ``full`` model at the engine's default rtol on the default sampling
    grid."""
    from amaps_mj.engines import get_engine
    from analytic.config import case_config

    r = get_engine("analytic").run(case_config(CASE), MODEL, t_end_s=t_end_s)
    keys = ("t_s", "T_J", "e_diss_J", "h_mag_kg_m2_s", "theta_rad")
    return {"columns": {c: r.columns[c] for c in keys}, "wall_s": r.wall_s,
            "rtol": r.options["rtol"],
            "separatrix_time_s": r.summary()["separatrix_time_s"]}


def buffer_cost() -> dict:
    """Cost per step of Warp with njmax = nconmax = 0 (contacts, constraints and the energy
    flag off, the engine's setting) against the model as it is with Warp's default
    buffers, both at the default step over BUFFERS_T_S, and the passive calls per step."""
    from amaps_mj.engines import warp as warp_engine
    from analytic.config import case_config

    cfg = case_config(CASE)
    out = {}
    for label, flag in (("njmax0", False), ("default_buffers", True)):
        r = warp_engine.simulate(cfg, MODEL, t_end_s=BUFFERS_T_S, constraint_buffers=flag)
        out[label] = {"s_per_step": r.wall_s / r.steps, "steps": r.steps,
                      "e_diss_J": float(r.columns["e_diss_J"][-1]),
                      "passive_calls_per_step": r.extra_summary["passive_calls_per_step"]}
    out["ratio"] = out["default_buffers"]["s_per_step"] / out["njmax0"]["s_per_step"]
    return out


_COMPILE_PROBE = ("import json, sys; from analytic.config import case_config; "
                  "from amaps_mj.engines import warp as w; "
                  "r = w.simulate(case_config('K'), t_end_s=0.05, sample_dt_s=0.05); "
                  "json.dump({'compile_s': r.extra_summary['compile_s']}, sys.stdout)")


def compile_times() -> dict:
    """compile_s of a child process with an empty kernel cache (cold: every kernel
    compiled), then of a second child with that cache (warm: loaded)."""
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, WARP_CACHE_PATH=cache)
        for label in ("cold", "warm"):
            t0 = time.perf_counter()
            p = subprocess.run([sys.executable, "-c", _COMPILE_PROBE], env=env,
                               capture_output=True, text=True, check=True)
            out[label] = {"compile_s": json.loads(p.stdout)["compile_s"],
                          "process_s": time.perf_counter() - t0}
    return out


# ------------------------------------------------------------------------------ study
def errors_at(cols: dict, ref: dict, checkpoints: tuple[float, ...]) -> list[dict]:
    """The study's errors (module docstring) at each checkpoint within the run."""
    t = cols["t_s"]
    n = min(t.size, ref["t_s"].size)
    n = int(np.argmin(np.abs(t[:n] - ref["t_s"][:n]) < 1e-6)) or n  # the common grid
    t0 = cols["T_J"][0]
    bal = np.abs(cols["T_J"] + cols["e_diss_J"] - t0) / t0
    h = cols["h_mag_kg_m2_s"]
    hd = np.abs(h - h[0]) / h[0]
    th = np.abs(cols["theta_rad"][:n] - ref["theta_rad"][:n])
    out = []
    # Each checkpoint's last sample at or before it, and the run's last common sample.
    ends = sorted({int(np.searchsorted(t[:n], tc + 1e-9, side="right"))
                   for tc in checkpoints if tc <= t[n - 1] + 1e-9} | {n})
    for i in ends:
        j = i
        out.append({"t_s": float(t[i - 1]),
                    "energy_balance_rel": float(np.max(bal[:i])),
                    "h_drift_rel": float(np.max(hd[:i])),
                    "theta_err_rad": float(np.max(th[:j])),
                    "e_diss_err_rel": float(abs(cols["e_diss_J"][j - 1]
                                                / ref["e_diss_J"][j - 1] - 1.0))})
    return out


def fit_length(cols: dict, ref: dict) -> float:
    """The longest run time (s) over which the run stays fit (THETA_FIT_RAD in theta and
    ENERGY_FIT_REL in energy balance at every sample up to it)."""
    n = min(cols["t_s"].size, ref["t_s"].size)
    n = int(np.argmin(np.abs(cols["t_s"][:n] - ref["t_s"][:n]) < 1e-6)) or n
    t0 = cols["T_J"][0]
    bal = np.abs(cols["T_J"][:n] + cols["e_diss_J"][:n] - t0) / t0
    th = np.abs(cols["theta_rad"][:n] - ref["theta_rad"][:n])
    bad = (bal > ENERGY_FIT_REL) | (th > THETA_FIT_RAD)
    return float(cols["t_s"][n - 1] if not bad.any() else cols["t_s"][int(np.argmax(bad))])


def _run_all(runs, workers, progress) -> tuple[dict, dict]:
    t_ref = max(t for _, _, t in runs)
    # Warp's kernels are compiled (and cached) before the pool starts, so the workers load
    # them instead of compiling them twice.
    compile = compile_times()
    tasks = [Task("analytic", analytic_reference, {"t_end_s": t_ref + 1.0}, cost=5.0),
             Task("buffers", buffer_cost, {}, cost=60.0)]
    tasks += [Task(_key(i, k), engine_pair, {"integrator": i, "k": k, "t_end_s": t},
                   cost=t * k * 0.01 * (0.32 if i == "RK4" else 0.1)) for i, k, t in runs]
    return compile, run_tasks(tasks, workers=workers, progress=progress,
                              description="Warp float32 study")


def run_study(quick: bool = False, workers: int | None = None,
              progress: bool = True, raw: Path | None = None) -> dict:
    """The study's results (module docstring). ``raw``: a pickle of the runs, written
    after they finish and read instead of running them when it exists (to re-render)."""
    runs = QUICK_RUNS if quick else FULL_RUNS
    checkpoints = QUICK_CHECKPOINTS_S if quick else FULL_CHECKPOINTS_S
    t_start = time.perf_counter()
    if raw is not None and raw.is_file():
        with raw.open("rb") as f:
            compile, res, wall = pickle.load(f)
    else:
        compile, res = _run_all(runs, workers, progress)
        wall = time.perf_counter() - t_start
        if raw is not None:  # whole or not at all: a torn pickle would be read next time
            from amaps_mj.output import write_file

            write_file(raw, pickle.dumps((compile, res, wall)))
    ref = res["analytic"]["columns"]
    rows = []
    for integrator, k, t_end in runs:
        pair = res[_key(integrator, k)]
        w, c = pair["warp"], pair["c"]
        rows.append({
            "integrator": integrator, "k": k, "t_end_s": t_end, "dt_s": w["dt_s"],
            "omega_dt_rad": w["omega_dt_rad"], "steps": w["steps"],
            "warp_s_per_sim_s": w["wall_s"] / (w["steps"] * w["dt_s"]),
            "c_s_per_sim_s": c["wall_s"] / (c["steps"] * c["dt_s"]),
            "warp_s_per_step": w["wall_s"] / w["steps"],
            "c_s_per_step": c["wall_s"] / c["steps"],
            "device": w["device"],
            "separatrix_time_s": {"warp": w["separatrix_time_s"],
                                  "c": c["separatrix_time_s"],
                                  "analytic": res["analytic"]["separatrix_time_s"]},
            "warp": errors_at(w["columns"], ref, checkpoints),
            "c": errors_at(c["columns"], ref, checkpoints),
            "warp_fit_s": fit_length(w["columns"], ref),
            "c_fit_s": fit_length(c["columns"], ref),
        })
    return {"mode": "quick" if quick else "full", "case": CASE, "model": MODEL,
            "analytic_rtol": res["analytic"]["rtol"],
            "command": " ".join(["python -m amaps_mj.reports.warp_float32", *sys.argv[1:]]),
            "date": datetime.now(UTC).strftime("%Y-%m-%d"),
            "wall_s": wall, "workers": workers or 0, "versions": _versions(),
            "fit": {"theta_rad": THETA_FIT_RAD, "energy_balance_rel": ENERGY_FIT_REL},
            "checkpoints_s": list(checkpoints), "compile": compile,
            "buffers": res["buffers"], "runs": rows}


def _versions() -> dict:
    from amaps_mj.engines import get_engine

    v = versions()
    v.update(get_engine("warp").versions())
    return v


# ----------------------------------------------------------------------------- render
def _conclusion(res: dict) -> list[str]:
    rk4 = [r for r in res["runs"] if r["integrator"] == "RK4"]
    best = max(rk4, key=lambda r: r["warp_fit_s"])
    fit = res["fit"]
    lines = [
        f"- **Fit for**: RK4 runs up to {fmt(best['warp_fit_s'], 4)} s of motion at Omega dt "
        f"= {fmt(best['omega_dt_rad'], 3)} rad (dt = {fmt(best['dt_s'], 4)} s), the longest "
        f"fit run of the study: theta within {fmt(math.degrees(fit['theta_rad']), 2)} deg "
        f"of the analytic model and energy balance within {fmt(fit['energy_balance_rel'], 2)}"
        " of T0 at every sample up to then.",
    ]
    for r in rk4:
        lines.append(f"  - Omega dt {fmt(r['omega_dt_rad'], 3)} rad ({r['steps']} steps in "
                     f"{fmt(r['t_end_s'], 5)} s): Warp fit for {fmt(r['warp_fit_s'], 4)} s, "
                     f"C at the same step for {fmt(r['c_fit_s'], 4)} s.")
    longest = max(rk4, key=lambda r: r["t_end_s"])
    end = longest["warp"][-1]
    lines.append(
        f"- **Longest run** ({fmt(end['t_s'], 5)} s at Omega dt "
        f"{fmt(longest['omega_dt_rad'], 3)} rad): energy balance within "
        f"{fmt(end['energy_balance_rel'], 2)} and |h| within {fmt(end['h_drift_rel'], 2)} "
        f"(C at the same step: {fmt(longest['c'][-1]['energy_balance_rel'], 2)} and "
        f"{fmt(longest['c'][-1]['h_drift_rel'], 2)}): the conserved quantities stay usable; "
        "the trajectory (theta sample by sample) does not survive the first separatrix "
        f"crossing (analytic {fmt(longest['separatrix_time_s']['analytic'], 6)} s) in "
        "either engine at these steps: the crossing time is ill-conditioned.")
    at = {r["omega_dt_rad"]: next((e for e in r["warp"] if e["t_s"] >= 59.0), None)
          for r in rk4}
    parts = [f"{fmt(e['energy_balance_rel'], 2)} at Omega dt {fmt(w, 3)}"
             for w, e in sorted(at.items(), reverse=True) if e is not None]
    lines.append(
        "- **float32, not the step, sets Warp's error** below Omega dt ~0.2 rad: energy "
        f"balance over 60 s {', '.join(parts)} rad. A smaller step means more roundings: "
        "Warp's default step (the C engine's rule, Omega dt 0.01) takes 18 times the "
        "steps of Omega dt 0.18 for a larger error; use `--omega-dt 0.2` with Warp.")
    return lines


def render(res: dict) -> str:
    L = ["# The Warp engine in float32: what it costs on case K", "",
         "MuJoCo Warp runs in float32 only. This report measures what that costs on the "
         "AMAPS problem (case K, the `full` model, damped): the Warp engine (`--engine "
         "warp`, float32) and the C engine (`--engine mujoco`, float64) at the same "
         "integrator and step, both against the analytic `full` model (DOP853, rtol "
         f"{res.get('analytic_rtol', 1e-12):g}) on the same sample times. The C engine's "
         "error is the integrator's truncation; what Warp adds beyond it is float32 "
         "rounding. Errors are running maxima over [0, t].", "",
         f"Mode **{res['mode']}**, {res['date']}, device `{res['runs'][0]['device']}`; "
         f"mujoco-warp {res['versions'].get('mujoco-warp')}, warp-lang "
         f"{res['versions'].get('warp-lang')}, MuJoCo {res['versions']['mujoco']}.", "",
         "## Conclusion", ""]
    L += _conclusion(res)
    L += ["", "The machine was a 2-core CPU shared with other jobs (load 15 to 20): the "
          "wall times below are several times those of an idle machine, for both engines.",
          "", "## Errors against the analytic model", ""]
    header = ["integrator", "Omega dt (rad)", "dt (s)", "t (s)", "engine",
              "energy balance", "abs h drift", "theta error (deg)", "energy lost error"]
    rows = []
    for r in res["runs"]:
        for eng in ("warp", "c"):
            for e in r[eng]:
                rows.append([r["integrator"], fmt(r["omega_dt_rad"], 3), fmt(r["dt_s"], 4),
                             fmt(e["t_s"], 5), "Warp f32" if eng == "warp" else "C f64",
                             fmt(e["energy_balance_rel"], 2), fmt(e["h_drift_rel"], 2),
                             fmt(math.degrees(e["theta_err_rad"]), 2),
                             fmt(e["e_diss_err_rel"], 2)])
    L += [md_table(header, rows), "",
          "Energy balance: max |T + E - T0| / T0. |h| drift: max | |h| - |h0| | / |h0|. "
          "Theta error: max |theta - theta_analytic|. Energy lost error: |E / "
          "E_analytic - 1| at t.", "",
          "## First separatrix crossing (s)", ""]
    rows = [[r["integrator"], fmt(r["omega_dt_rad"], 3), fmt(r["t_end_s"], 5),
             fmt(r["separatrix_time_s"]["warp"], 6), fmt(r["separatrix_time_s"]["c"], 6),
             fmt(r["separatrix_time_s"]["analytic"], 6)] for r in res["runs"]]
    L += [md_table(["integrator", "Omega dt (rad)", "run (s)", "Warp", "C", "analytic"],
                   rows), "", "## Cost", ""]
    rows = [[r["integrator"], fmt(r["omega_dt_rad"], 3), str(r["steps"]),
             fmt(r["warp_s_per_step"] * 1e3, 3), fmt(r["c_s_per_step"] * 1e6, 3),
             fmt(r["warp_s_per_sim_s"], 3), fmt(r["c_s_per_sim_s"], 3),
             fmt(r["warp_s_per_sim_s"] / r["c_s_per_sim_s"], 3)] for r in res["runs"]]
    L += [md_table(["integrator", "Omega dt (rad)", "steps", "Warp ms/step", "C us/step",
                    "Warp s per sim. s", "C s per sim. s", "Warp / C"], rows), ""]
    b, c = res["buffers"], res["compile"]
    L += [f"Constraint buffers (default step, {fmt(b['njmax0']['steps'], 6)} steps): "
          f"{fmt(b['njmax0']['s_per_step'] * 1e3, 3)} ms a step with `njmax=0, nconmax=0` "
          "(contacts, constraints and the energy flag off: the engine's setting), "
          f"{fmt(b['default_buffers']['s_per_step'] * 1e3, 3)} ms with the model as it is "
          f"and Warp's default buffers (the constraint solver runs every stage): "
          f"{fmt(b['ratio'], 3)} times the cost; the energy lost agrees to float32 "
          f"rounding ({fmt(b['njmax0']['e_diss_J'], 10)} and "
          f"{fmt(b['default_buffers']['e_diss_J'], 10)} J). The passive callback ran "
          f"{fmt(b['njmax0']['passive_calls_per_step'], 3)} times a step (RK4: once per "
          "stage).", "",
          f"Kernel compile: {fmt(c['cold']['compile_s'], 3)} s with an empty kernel cache "
          f"({fmt(c['cold']['process_s'], 3)} s for the whole process), "
          f"{fmt(c['warm']['compile_s'], 3)} s once cached "
          f"({fmt(c['warm']['process_s'], 3)} s).", "",
          f"Regenerate: `python -m amaps_mj.reports.warp_float32` (this run: "
          f"`{res['command']}`, {fmt(res['wall_s'], 3)} s wall).", ""]
    return "\n".join(L)


def write(res: dict, out_dir: Path) -> dict:
    """warp.json and warp.md (rendered from the JSON as written) in out_dir."""
    out_dir.mkdir(parents=True, exist_ok=True)
    write_json(out_dir / "warp.json", res)
    loaded = json.loads((out_dir / "warp.json").read_text(encoding="utf-8"))
    write_text(out_dir / "warp.md", render(loaded))
    return {"markdown": out_dir / "warp.md", "json": out_dir / "warp.json"}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m amaps_mj.reports.warp_float32",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short runs (minutes)")
    ap.add_argument("--out", type=Path, default=None,
                    help="folder (default reports/validation, quick: "
                         "out/reports-quick/validation)")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--raw", type=Path, default=None,
                    help="pickle of the runs: written after they run, read instead of "
                         "running them when it exists (re-render only)")
    a = ap.parse_args(argv)
    out = a.out or (Path("out/reports-quick/validation") if a.quick
                    else Path("reports/validation"))
    from amaps_mj.engines import get_engine

    get_engine("warp")  # one line and exit 2 when the extra is missing
    res = run_study(quick=a.quick, workers=a.workers, raw=a.raw)
    files = write(res, out)
    print(f"wrote {files['markdown']} and {files['json']}")
    return 0


if __name__ == "__main__":
    from analytic.errors import AmapsError

    try:
        sys.exit(main())
    except AmapsError as e:
        print(f"amaps-mj: error: {e}", file=sys.stderr)
        sys.exit(2)
