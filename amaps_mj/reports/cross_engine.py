"""Every engine on the same runs: the cross-engine table of ``reports/validation``.

Writes ``cross-engine.md`` and ``cross-engine.json`` into a folder (default
``reports/validation``; ``--quick``: ``out/reports-quick/validation``).

The runs. For each case (K and the slower D: the same ring, w0 9.5 against 60 rad/min),
each system (the bus in free flight about the system mass centre; the bus pinned at the
ring centre) and each slug (frictionless; damped by the configuration's friction law),
every registered engine that is installed and declares the run (:class:`PeerRuns` of
:mod:`amaps_mj.engines.base`: which model is which system, which options leave the slug
frictionless, which select its fixed-step RK4) runs ``t_end_s`` of motion through
``Engine.run``, sampled every ``sample_dt_s``:

* at equal steps: its classical RK4 at ``equal_dt_s`` (5 ms, about the MuJoCo engine's
  default step of case K, 5.82 ms);
* at its default options (and any tighter option sets it declares, e.g. the analytic
  engine's rtol 1e-13 and 1e-14, to show the default's own error).

Read at the end: the body rates w (rad/s) and the energy lost T(0) - T(t_end), J, at
the sample at exactly t_end (no interpolation; a run whose last sample is elsewhere is
flagged with its time offset).

The reference of a run (case, system, slug) is one engine at a step below what it
checks: among the installed float64 engines with a fixed-step RK4, the exact system
(no limit form) and, when damped, the friction at every stage, the one of least declared
cost (``ValidationPlan.cost_factor``), at the first of ``reference_dts_s`` (a quarter of
the equal step). Its own error is shown by a tighter run, at the second (half the
reference's step): for RK4, X(h) - X(h/2) is 15/16 of the reference's error where the
error goes as h^4. A difference from the reference not above it is printed as not
determined. Beside it, the equal-step consensus: the median of
the float64 engines eligible as reference, at the equal step (how far implementations
of one method on one step agree).

Cost: CPU and wall seconds per simulated second of each run, measured once (after a
1 s warm-up run of the same engine, model and options in the same process), with the
machine's load average; on a shared machine CPU time is the steadier measure.

Regenerate: ``python -m amaps_mj.reports.cross_engine`` (``make report-cross-engine``);
``--quick`` for a short run; ``--engines a,b`` restricts the engines.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from amaps_mj.reports.common import (
    QUICK_ROOT,
    Task,
    clean_json,
    fmt,
    json_and_render,
    md_table,
    report_out_dir,
    run_tasks,
    versions,
    write_text,
)
from analytic.errors import AmapsError

DEFAULT_OUT = Path("reports/validation")
STEMS = ("cross-engine.md", "cross-engine.json")

FULL = {"cases": ["K", "D"], "t_end_s": 600.0, "sample_dt_s": 1.0, "equal_dt_s": 0.005,
        "reference_dts_s": [0.00125, 0.000625], "warmup_s": 1.0}
QUICK = {"cases": ["K"], "t_end_s": 20.0, "sample_dt_s": 1.0, "equal_dt_s": 0.005,
         "reference_dts_s": [0.00125, 0.000625], "warmup_s": 1.0}

SYSTEMS = ("free", "pinned")
SLUGS = ("none", "damped")
KIND_LABELS = {("free", "none"): "free flight, frictionless",
               ("free", "damped"): "free flight, damped",
               ("pinned", "none"): "pinned, frictionless",
               ("pinned", "damped"): "pinned, damped"}
END_TOL_S = 1e-9
"""A sample within this of t_end is the sample at t_end (k dt sums carry rounding of
order 1e-13 s over 1e5 steps); any other last sample is flagged with its offset."""
RATES = ("wx_rad_s", "wy_rad_s", "wz_rad_s")


# ----------------------------------------------------------------------- the plan
def model_of(peers, system: str) -> str | None:
    """The engine's model of a system ('free' or 'pinned'), None when it has none."""
    return peers.free_model if system == "free" else peers.pinned_model


def slug_options(peers, slug: str) -> dict | None:
    """Options for the slug: {} when damped (the default friction), the frictionless
    options when asked for 'none', None when the engine has none."""
    if slug == "damped":
        return {}
    return None if peers.frictionless is None else dict(peers.frictionless)


def unavailable_reason(engine, system: str, slug: str) -> str | None:
    """Why an engine does not run (system, slug), None when it does."""
    peers = getattr(engine, "peers", None)
    if peers is None:
        return "declares no peer runs (PeerRuns in its module)"
    if model_of(peers, system) is None:
        return f"no {system} model"
    if slug_options(peers, slug) is None:
        return "no frictionless option"
    return None


def reference_eligible(engine, system: str, slug: str) -> bool:
    """May the engine's run be the reference (and count in the equal-step consensus)?"""
    p = engine.peers
    return (p.precision == "float64" and p.fixed_step is not None
            and not (system == "pinned" and p.pinned_limit)
            and (slug == "none" or p.friction_every_stage))


def reference_engine(engines: dict, system: str, slug: str) -> str | None:
    """The eligible engine of least declared cost (module docstring), None if none."""
    cands = [(getattr(e.validation, "cost_factor", math.inf), i, n)
             for i, (n, e) in enumerate(engines.items())
             if unavailable_reason(e, system, slug) is None
             and reference_eligible(e, system, slug)]
    return min(cands)[2] if cands else None


def engine_runs(engine, system: str, slug: str, s: dict) -> list[tuple[str, dict]]:
    """(label, options) of an engine's runs of one (system, slug): 'equal', 'default',
    'tighter-i'."""
    p = engine.peers
    base = slug_options(p, slug)
    out = []
    if p.fixed_step is not None:
        out.append(("equal", {**base, **p.fixed_step, p.step_option: s["equal_dt_s"]}))
    out.append(("default", dict(base)))
    out += [(f"tighter-{i + 1}", {**base, **t}) for i, t in enumerate(p.tighter)]
    return out


# ------------------------------------------------------------------------ one run
def end_values(run, t_end_s: float) -> dict:
    """Rates and energy lost at the sample at t_end (or the last sample, flagged)."""
    c = run.columns
    t = np.asarray(c["t_s"], dtype=float)
    hit = np.flatnonzero(np.abs(t - t_end_s) <= END_TOL_S)
    i = int(hit[-1]) if hit.size else int(t.size - 1)
    T = np.asarray(c["T_J"], dtype=float)
    return {"t_sample_s": float(t[i]), "end_offset_s": float(t[i] - t_end_s),
            "at_end": bool(hit.size), "w_end_rad_s": [float(c[k][i]) for k in RATES],
            "T0_J": float(T[0]), "e_lost_J": float(T[0] - T[i])}


def run_one(engine: str, case: str, model: str, options: dict, t_end_s: float,
            sample_dt_s: float, warmup_s: float) -> dict:
    """One run (a worker-process task): a warm-up run, then the timed run."""
    from amaps_mj.engines import get_engine
    from analytic.config import case_config

    e = get_engine(engine)
    cfg = case_config(case)
    if warmup_s > 0:
        e.run(cfg, model, t_end_s=warmup_s, sample_dt_s=sample_dt_s, **options)
    load0 = _load()
    c0, w0 = time.process_time(), time.perf_counter()
    run = e.run(cfg, model, t_end_s=t_end_s, sample_dt_s=sample_dt_s, **options)
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    o = run.options
    dt = o.get("dt_s")
    return {"engine": engine, "model": model, "asked": options,
            "integrator": o.get("integrator", "DOP853" if "rtol" in o else None),
            "dt_ms": None if dt is None else 1e3 * float(dt), "rtol": o.get("rtol"),
            "steps": int(run.steps), **end_values(run, t_end_s),
            "cpu_s_per_sim_s": cpu / t_end_s, "wall_s_per_sim_s": wall / t_end_s,
            "load_1min": [load0, _load()]}


def _load() -> float | None:
    try:
        return os.getloadavg()[0]
    except OSError:
        return None


# ------------------------------------------------------------------- comparisons
def w_gap(a: dict, b: dict) -> float:
    """max over components |w_a - w_b| at the end, rad/s."""
    return float(np.max(np.abs(np.subtract(a["w_end_rad_s"], b["w_end_rad_s"]))))


def compare(run: dict, ref: dict | None, err: dict | None) -> dict:
    """The run against the reference: rate gap, energy difference, and whether each lies
    above the reference's own error (None: not determined)."""
    if ref is None:
        return {"w_gap_rad_s": None, "e_minus_J": None, "w_determined": None,
                "e_determined": None}
    dw, de = w_gap(run, ref), run["e_lost_J"] - ref["e_lost_J"]
    return {"w_gap_rad_s": dw, "e_minus_J": de,
            "w_determined": bool(dw > err["w_gap_rad_s"]),
            "e_determined": bool(abs(de) > abs(err["e_minus_J"]))}


def kind_result(case: str, system: str, slug: str, engines: dict, runs: dict,
                s: dict) -> dict:
    """The reference, the consensus and every engine's comparison of one (case, system,
    slug) from the finished runs."""
    key = f"{case}/{system}/{slug}"
    ref_name = reference_engine(engines, system, slug)
    ref = err = None
    if ref_name is not None:
        ref, tighter = (runs[f"{key}/{ref_name}/reference-{i}"] for i in (0, 1))
        err = {"w_gap_rad_s": w_gap(ref, tighter),
               "e_minus_J": ref["e_lost_J"] - tighter["e_lost_J"],
               "tighter_dt_ms": tighter["dt_ms"]}
    eq_members = [n for n, e in engines.items()
                  if unavailable_reason(e, system, slug) is None
                  and reference_eligible(e, system, slug)]
    eq = [runs[f"{key}/{n}/equal"] for n in eq_members]
    consensus = None
    if eq:
        consensus = {"engines": eq_members,
                     "w_end_rad_s": np.median([r["w_end_rad_s"] for r in eq], axis=0).tolist(),
                     "e_lost_J": float(np.median([r["e_lost_J"] for r in eq]))}
    rows, missing = [], []
    for n, e in engines.items():
        why = unavailable_reason(e, system, slug)
        if why is not None:
            missing.append({"engine": n, "reason": why})
            continue
        for label, _ in engine_runs(e, system, slug, s):
            r = dict(runs[f"{key}/{n}/{label}"])
            r["run"] = label
            r["limit"] = e.peers.pinned_limit if system == "pinned" else ""
            r["vs_reference"] = compare(r, ref, err)
            if label == "equal" and consensus is not None:
                r["w_gap_consensus_rad_s"] = w_gap(r, consensus)
                r["e_minus_consensus_J"] = r["e_lost_J"] - consensus["e_lost_J"]
            rows.append(r)
    return {"case": case, "system": system, "slug": slug, "label": KIND_LABELS[system, slug],
            "reference_engine": ref_name, "reference": ref, "reference_error": err,
            "consensus": consensus, "rows": rows, "missing": missing}


# --------------------------------------------------------------------------- compute
def plan(engines: dict, s: dict) -> list[Task]:
    """Every run of the table as tasks (keys case/system/slug/engine/label)."""
    tasks = []
    for case in s["cases"]:
        for system in SYSTEMS:
            for slug in SLUGS:
                key = f"{case}/{system}/{slug}"
                for n, e in engines.items():
                    if unavailable_reason(e, system, slug) is not None:
                        continue
                    model = model_of(e.peers, system)
                    factor = getattr(e.validation, "cost_factor", 0.05)
                    for label, opts in engine_runs(e, system, slug, s):
                        tasks.append(Task(f"{key}/{n}/{label}", run_one,
                                          _kw(n, case, model, opts, s), factor))
                ref = reference_engine(engines, system, slug)
                if ref is not None:
                    p = engines[ref].peers
                    for i, dt in enumerate(s["reference_dts_s"]):
                        opts = {**slug_options(p, slug), **p.fixed_step, p.step_option: dt}
                        cost = engines[ref].validation.cost_factor * s["equal_dt_s"] / dt
                        tasks.append(Task(f"{key}/{ref}/reference-{i}", run_one,
                                          _kw(ref, case, model_of(p, system), opts, s), cost))
    return tasks


def _kw(engine, case, model, options, s):
    return {"engine": engine, "case": case, "model": model, "options": options,
            "t_end_s": s["t_end_s"], "sample_dt_s": s["sample_dt_s"],
            "warmup_s": s["warmup_s"]}


def select_engines(names: list[str] | None = None) -> tuple[dict, list[dict]]:
    """The installed registered engines (or the named ones), and the absent ones."""
    from amaps_mj.engines import registry

    if names:
        unknown = [n for n in names if n not in registry]
        if unknown:
            raise AmapsError(f"--engines: unknown engine(s) {', '.join(unknown)}; choose "
                             f"from {', '.join(registry)}")
    chosen, absent = {}, []
    for n, e in registry.items():
        if names and n not in names:
            if e.available():
                absent.append({"engine": n, "reason": "installed, left out of this run "
                               "(--engines)"})
            continue
        if e.available():
            chosen[n] = e
        else:
            absent.append({"engine": n, "reason": f"not installed here ({e.install_hint})"})
    return chosen, absent


def compute(quick: bool = False, engines: list[str] | None = None,
            workers: int | None = None, progress: bool = True) -> dict:
    """Every run and comparison (the module docstring) as a JSON-ready dict."""
    s = dict(QUICK if quick else FULL)
    chosen, absent = select_engines(engines)
    if len(chosen) < 2:
        raise AmapsError(f"the cross-engine table needs two installed engines, found "
                         f"{', '.join(chosen) or 'none'}")
    wall0 = time.perf_counter()
    load0 = _load()
    tasks = plan(chosen, s)
    runs = run_tasks(tasks, workers=workers, progress=progress, description="cross-engine")
    kinds = [kind_result(c, sy, sl, chosen, runs, s)
             for c in s["cases"] for sy in SYSTEMS for sl in SLUGS]
    compared = sum(1 for k in kinds for r in k["rows"] if r["vs_reference"]["e_minus_J"]
                   is not None and r["engine"] != k["reference_engine"])
    if compared == 0:
        raise AmapsError("the cross-engine table found no run to compare with a reference")
    from amaps_mj.engines import registry

    engine_versions = {}
    for n in chosen:
        engine_versions.update(registry[n].versions())
    cmd = "python -m amaps_mj.reports.cross_engine" + (" --quick" if quick else "")
    if engines:
        cmd += " --engines " + ",".join(engines)
    res = {"mode": "quick" if quick else "full", "settings": s, "command": cmd,
           "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
           "versions": {**versions(), **engine_versions},
           "engines": list(chosen), "absent": absent, "kinds": kinds,
           "compared": compared, "load_1min": [load0, _load()],
           "workers": workers, "wall_s": time.perf_counter() - wall0}
    res["equal_dt_ms"] = 1e3 * s["equal_dt_s"]
    res["reference_dts_ms"] = [1e3 * d for d in s["reference_dts_s"]]
    return clean_json(res)


# ------------------------------------------------------------------------ rendering
def _how(r: dict) -> str:
    """The integrator and its step or tolerance, from the JSON."""
    parts = [r["integrator"] or "-"]
    if r["dt_ms"] is not None:
        parts.append(f"{fmt(r['dt_ms'], 4)} ms")
    if r["rtol"] is not None:
        parts.append(f"rtol {fmt(r['rtol'], 2)}")
    return " ".join(parts)


def _gap(x, determined) -> str:
    if x is None:
        return "-"
    return fmt(x, 2) if determined else f"({fmt(x, 2)})"


def _end(r: dict) -> str:
    return "" if r["at_end"] else f" (ends at {fmt(r['t_sample_s'], 8)} s)"


def _kind_section(k: dict, res: dict) -> list[str]:
    L = [f"### Case {k['case']}, {k['label']}", ""]
    ref, err = k["reference"], k["reference_error"]
    if ref is None:
        L += ["No reference: no installed float64 engine with a fixed-step RK4 runs this "
              "system exactly" + (" with the friction at every stage" if k["slug"] == "damped"
                                  else "") + ".", ""]
    else:
        w = ref["w_end_rad_s"]
        L += [f"Reference: {k['reference_engine']} `{ref['model']}`, {_how(ref)}: energy "
              f"lost {fmt(ref['e_lost_J'], 12)} J, w = ({fmt(w[0], 10)}, {fmt(w[1], 10)}, "
              f"{fmt(w[2], 10)}) rad/s at {fmt(ref['t_sample_s'], 8)} s"
              f"{_end(ref)}. Its own error (minus its tighter run at "
              f"{fmt(err['tighter_dt_ms'], 4)} ms): "
              f"rates {fmt(err['w_gap_rad_s'], 2)} rad/s, energy "
              f"{fmt(err['e_minus_J'], 2)} J.", ""]
    rows = []
    for r in k["rows"]:
        v = r["vs_reference"]
        cons_w = fmt(r.get("w_gap_consensus_rad_s"), 2) if "w_gap_consensus_rad_s" in r else ""
        cons_e = fmt(r.get("e_minus_consensus_J"), 2) if "e_minus_consensus_J" in r else ""
        name = r["engine"] + (" (limit)" if r["limit"] else "")
        rows.append([name, f"`{r['model']}`", r["run"], _how(r) + _end(r),
                     fmt(r["e_lost_J"], 12), _gap(v["e_minus_J"], v["e_determined"]),
                     _gap(v["w_gap_rad_s"], v["w_determined"]), cons_e, cons_w,
                     fmt(r["cpu_s_per_sim_s"], 2), fmt(r["wall_s_per_sim_s"], 2)])
    if rows:
        L += [md_table(["engine", "model", "run", "integrator, step", "energy lost (J)",
                        "minus reference (J)", "max abs(w - w_ref) (rad/s)",
                        "minus consensus (J)", "max abs(w - w_cons) (rad/s)",
                        "CPU s / sim s", "wall s / sim s"], rows), ""]
    if k["consensus"] is not None:
        L += [f"Consensus (equal steps, {fmt(res['equal_dt_ms'], 3)} ms): the median of "
              + ", ".join(k["consensus"]["engines"]) + ": energy lost "
              f"{fmt(k['consensus']['e_lost_J'], 12)} J.", ""]
    if k["missing"]:
        L += ["Not run: " + "; ".join(f"{m['engine']} ({m['reason']})" for m in k["missing"])
              + ".", ""]
    return L


def render(res: dict) -> str:
    """The Markdown report, from the JSON only."""
    s = res["settings"]
    limits = sorted({(r["engine"], r["limit"]) for k in res["kinds"] for r in k["rows"]
                     if r["limit"]})
    L = ["# Every engine on the same runs", "",
         f"Cases {', '.join(s['cases'])}, {fmt(s['t_end_s'], 4)} s of motion each, samples "
         f"every {fmt(s['sample_dt_s'], 3)} s; engines installed here: "
         f"{', '.join(res['engines'])}. Each engine runs through its `run` and the facts it "
         "declares (`PeerRuns`, amaps_mj/engines/base.py: which model is the free or the "
         "pinned bus, which options leave the slug frictionless, which select its RK4).", "",
         "Read at the sample at exactly the end (no interpolation; a run whose last sample "
         "lies elsewhere says where): the energy lost T(0) - T(end), J, and the body "
         "rates w, rad/s. Runs: `equal` (classical RK4 at "
         f"{fmt(res['equal_dt_ms'], 3)} ms, every engine that has it), `default` (the "
         "engine's own default options), `tighter-N` (the tighter option sets an engine "
         "declares, to show its default's error).", "",
         "The reference of each run: the float64 engine of least declared cost with a "
         "fixed-step RK4 on the exact system (and, damped, the friction at every stage), "
         f"at {fmt(res['reference_dts_ms'][0], 3)} ms; its own error is shown by a tighter "
         f"run at {fmt(res['reference_dts_ms'][1], 3)} ms (where RK4's error goes as the "
         "step to the fourth, the difference is 15/16 of the reference's error). A "
         "difference from the reference that does not exceed it is printed in "
         "parentheses: not determined by this reference. The consensus: the median of the "
         "reference-eligible engines at equal steps (how closely implementations of one "
         "method on one step agree).", ""]
    if limits:
        L += ["Limit forms (the row says `(limit)`): " + "; ".join(
            f"{n}: {why}" for n, why in limits) + ".", ""]
    if res["absent"]:
        L += ["Absent: " + "; ".join(f"{a['engine']} ({a['reason']})" for a in res["absent"])
              + ".", ""]
    for k in res["kinds"]:
        L += _kind_section(k, res)
    lo, hi = res["load_1min"]
    L += ["## Cost", "",
          "CPU and wall seconds per simulated second are of each run once, after a "
          f"{fmt(s['warmup_s'], 2)} s warm-up run in the same process (compilation left "
          "out), on this machine shared with other work: 1-minute load average "
          f"{fmt(lo, 3)} at the start and {fmt(hi, 3)} at the end (2 cores), so wall times "
          "are inflated and CPU time is the steadier measure; ratios hold only within "
          "this run.", "",
          f"Regenerate: `{res['command']}` (`make report-cross-engine`; "
          f"{fmt(res['wall_s'], 3)} s wall, {res['date']}; {res['compared']} runs compared "
          "with a reference). Versions: "
          + ", ".join(f"{k} {v}" for k, v in res["versions"].items() if k != "platform")
          + f"; `{res['versions']['platform']}`.", ""]
    return "\n".join(L)


def write_report(res: dict, out_dir: Path) -> dict:
    """cross-engine.json and cross-engine.md (rendered from the JSON text), each written
    whole; both made in memory first, so that a render that fails writes neither."""
    text, md_text = json_and_render(res, render)
    out_dir.mkdir(parents=True, exist_ok=True)
    js, md = out_dir / STEMS[1], out_dir / STEMS[0]
    write_text(js, text)
    write_text(md, md_text)
    return {"markdown": md, "json": js}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m amaps_mj.reports.cross_engine",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None,
                    help=f"folder (default {DEFAULT_OUT}; --quick: {QUICK_ROOT}/validation)")
    ap.add_argument("--quick", action="store_true", help="case K only, 20 s runs")
    ap.add_argument("--engines", default=None,
                    help="comma-separated engine names (default: every installed engine)")
    ap.add_argument("--workers", type=int, default=None, help="worker processes (default 2)")
    ap.add_argument("--force", action="store_true",
                    help="replace the table an --out folder already holds (refused otherwise)")
    a = ap.parse_args(argv)
    if a.workers is not None and a.workers < 1:
        print("amaps-mj: error: --workers must be 1 or more", file=sys.stderr)
        return 2
    names = [n.strip() for n in a.engines.split(",") if n.strip()] if a.engines else None
    try:
        out = report_out_dir(a.out, a.quick, str(DEFAULT_OUT), [str(DEFAULT_OUT)], a.force,
                             STEMS)
        res = compute(quick=a.quick, engines=names, workers=a.workers)
    except AmapsError as exc:
        print(f"amaps-mj: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("amaps-mj: interrupted; nothing written", file=sys.stderr)
        return 130
    files = write_report(res, out)
    print(f"cross-engine table ({res['mode']}): {res['wall_s']:.1f} s; {files['markdown']}, "
          f"{files['json']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
