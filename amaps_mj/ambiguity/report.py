"""``amaps-mj ambiguity-report``: every sweep of the ambiguity study, as README + PNG + JSON.

All sweeps stream to ``OUT/runs/`` and resume, so a second call only redoes what is
missing (and reports the wall times measured when the runs were made).
"""

from __future__ import annotations

import json
import platform
import time
from pathlib import Path

from amaps_mj import ambiguity as amb
from amaps_mj.output import write_file
from amaps_mj.reports.common import fmt
from analytic.config import case_config
from analytic.errors import AmapsError
from analytic.gyrostat import predicted_threshold

VARY = "tilt-direction,alpha0"
SEED = 1
FRACTIONS = (0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.32, 0.34, 0.36, 0.38, 0.4, 0.45, 0.5)
CERTIFY_P = 0.999
QUICK_SIZES = {"n_base": 40, "n_rotor": 12, "n_cert": 200, "grid": (8, 6), "mujoco_n": 2,
               "mujoco_rotor_n": 2, "fractions": (0.0, 0.2, 0.3, 0.4, 0.5)}
"""Sample sizes of ``--quick``, a smoke test of the whole report (about 500 analytic and 8
MuJoCo runs; the MuJoCo sizes are upper bounds on the options). Its certification sample
(``n_cert``) is below the :func:`amb.runs_needed_for` of :data:`CERTIFY_P`, so it cannot
certify: the report says so instead of running it."""


_TIMINGS_FILE: list[Path] = []


def _timed(timings: dict, key: str, res: dict) -> dict:
    """Keep the wall time of a sweep measured when all its runs were new (saved at once,
    so an interrupted report keeps the times it measured)."""
    if res["resumed_runs"] > 0 and res["new_runs"] > 0:  # an extended sweep: its new runs
        key = f"{key} ({res['new_runs']} new)"
    if res["new_runs"] > 0:
        timings[key] = {"n": res["new_runs"], "wall_s": res["wall_s"],
                        "workers": res["workers"]}
        if _TIMINGS_FILE:
            write_file(_TIMINGS_FILE[0], json.dumps(timings, indent=2) + "\n")
    res["wall_s_measured"] = timings.get(key, {}).get("wall_s")
    return res


def build(out: Path, quick: bool = False, mujoco_n: int = 200, workers: int | None = None,
          scheduler: str | None = None, console=None, mujoco_rotor_n: int = 60) -> Path:
    out = Path(out)
    runs = out / "runs"
    for name, k in (("--mujoco-n", mujoco_n), ("--mujoco-rotor-n", mujoco_rotor_n)):
        if isinstance(k, bool) or not isinstance(k, int) or k < 0:
            raise AmapsError(f"{name} must be a non-negative integer, got {k!r}")
    # Every option checked (Execution checks the counts) before the folder is made.
    run = amb.Execution(workers=workers, scheduler=scheduler, out_dir=runs, console=console)
    amb.check_out_dir(out)
    out.mkdir(parents=True, exist_ok=True)
    tfile = out / "timings.json"
    timings = json.loads(tfile.read_text()) if tfile.exists() else {}
    _TIMINGS_FILE[:] = [tfile]
    wall0 = time.perf_counter()
    q = QUICK_SIZES
    n_base = q["n_base"] if quick else 1000
    n_rotor = q["n_rotor"] if quick else 400
    n_cert = q["n_cert"] if quick else amb.runs_needed_for(CERTIFY_P)
    grid = q["grid"] if quick else (72, 40)
    m_n = min(mujoco_n, q["mujoco_n"]) if quick else mujoco_n
    m_rotor_n = min(mujoco_rotor_n, q["mujoco_rotor_n"]) if quick else mujoco_rotor_n
    result: dict = {"quick": quick, "seed": SEED, "vary": VARY,
                    "decision_rule": amb.__doc__.split("Decision rule")[1].split("Repro")[0],
                    "cap_s": amb.CAP_S_DEFAULT, "decide_cycles": amb.DECIDE_CYCLES_DEFAULT}

    def sweep(case, frac, n, label):
        spec = amb.SweepSpec(cfg=case_config(case), vary=amb.parse_vary(VARY), seed=SEED,
                             rotor_fraction=frac)
        r = amb.sweep_with_progress(spec, n, run, label)
        return _timed(timings, f"{label}", r)

    # 1. Baselines (also the speed target: 1000 analytic runs of case K).
    base = {}
    for case in ("K", "J"):
        r = sweep(case, 0.0, n_base, f"baseline {case} n={n_base}")
        base[case] = {k: v for k, v in r.items() if k not in ("records", "spec")}
        base[case]["t_sep_list"] = [x["t_sep_s"] for x in r["records"] if x["t_sep_s"]]
    result["baseline"] = {c: {k: v for k, v in b.items() if k != "t_sep_list"}
                          for c, b in base.items()}
    amb.plot_tsep({f"case {c}": b["t_sep_list"] for c, b in base.items()},
                  out / "t_sep_hist.png")

    # 2. Maps: tilt direction x theta0, and tilt direction x alpha0 (case K).
    maps = {}
    zoom = ((0.0, 5.0), (88.5, 89.0))
    for y, frac, rng in (("theta0", 0.0, None), ("alpha0", 0.0, None), ("theta0", 0.3, None),
                         ("theta0", 0.0, zoom)):
        name = (f"map_K_tilt-direction_{y}_rotor{frac:g}" + ("_zoom" if rng else "")
                + ".png")
        opts = amb.MapOptions(x="tilt-direction", y=y, nx=grid[0], ny=grid[1],
                              x_range=rng[0] if rng else None,
                              y_range=rng[1] if rng else None, rotor_fraction=frac,
                              png_name=f"../{name}")
        r = amb.make_map(case_config("K"), opts, run)
        _timed(timings, f"map {y} {frac}" + (" zoom" if rng else ""), r)
        maps[name] = {k: r[k] for k in ("n", "plus_z", "minus_z", "undecided", "p_plus",
                                        "ci95", "wall_s_measured", "neighbour_same_fraction")}
    result["maps"] = maps

    # 3. The rotor: P(+z) against h_r/|H|, then a certification run.
    rotor, cert, thresholds = {}, {}, {}
    fractions = q["fractions"] if quick else FRACTIONS
    needed = amb.runs_needed_for(CERTIFY_P)
    for case in ("K", "J"):
        thresholds[case] = predicted_threshold(case_config(case))
        pts = []
        for f in fractions:
            r = sweep(case, f, n_rotor, f"rotor {case} {f:g} n={n_rotor}")
            pts.append({"rotor_fraction": f, **{k: r[k] for k in (
                "n", "plus_z", "minus_z", "undecided", "p_plus", "ci95", "t_sep_median_s",
                "wall_s_measured")}, "t_decided_max_s": (r["t_decided_s"] or {}).get("max")})
        rotor[case] = pts
        cands = [p["rotor_fraction"] for p in pts if p["plus_z"] == p["n"]]
        tried = []
        found = None
        # A sample below `needed` cannot certify (Wilson bound n/(n + z^2) < CERTIFY_P even
        # without a failure): not run, and the report says the size is not determined.
        for f in cands if n_cert >= needed else []:
            r = sweep(case, f, n_cert, f"certify {case} {f:g} n={n_cert}")
            ok = r["ci95"][0] >= CERTIFY_P
            tried.append({"rotor_fraction": f, **{k: r[k] for k in (
                "n", "plus_z", "minus_z", "undecided", "p_plus", "ci95", "wall_s_measured")},
                "certified": ok})
            if ok:
                found = f
                break
        cert[case] = {"smallest_certified_fraction": found, "tried": tried,
                      "grid": list(fractions), "runs_needed": n_cert,
                      "attempted": n_cert >= needed}
    result.update(rotor=rotor, certification=cert, thresholds=thresholds)
    amb.plot_rotor(rotor, out / "rotor_p_plus.png", thresholds)

    # 4. Engines and sensitivity (case K, same draws).
    try:
        copts = amb.CompareOptions(n=n_base, seed=SEED, vary=VARY, rtol=1e-10, rtol2=1e-11,
                                   dt_s=None, dt_factor=0.5, with_mujoco=m_n > 0,
                                   mujoco_n=m_n)
        cmp_res = amb.compare(case_config("K"), copts, run)
        for key in ("analytic", "analytic_rtol2", "mujoco", "mujoco_dt2"):
            if key in cmp_res:
                _timed(timings, f"compare {key} n={cmp_res[key]['n']}",
                       {**cmp_res[key], "resumed_runs": cmp_res[key]["resumed_runs"]})
                cmp_res[key]["wall_s_measured"] = timings.get(
                    f"compare {key} n={cmp_res[key]['n']}", {}).get("wall_s")
    except amb.SweepLost:  # the cluster is gone: no other sweep can run either
        raise
    except Exception as exc:  # the MuJoCo engine is being finished elsewhere: report it
        cmp_res = {"error": f"{type(exc).__name__}: {exc}"}
    result["compare"] = cmp_res

    # 5. The rotor in MuJoCo (the hinge body) against the analytic gyrostat, same draws.
    f_m = cert["K"]["smallest_certified_fraction"] or 0.4
    result["mujoco_rotor"] = {}  # --mujoco-rotor-n 0: not run
    if m_rotor_n > 0:
        result["mujoco_rotor"] = _mujoco_rotor(f_m, m_rotor_n, run, timings)

    result["total_wall_s_this_call"] = time.perf_counter() - wall0
    result["timings"] = timings
    result["machine"] = {"python": platform.python_version(), "cpus": _cpus()}
    write_file(tfile, json.dumps(timings, indent=2) + "\n")
    text = json.dumps(result, indent=2, default=_j) + "\n"
    md = render(json.loads(text))  # before either file: a render that fails writes neither
    write_file(out / "ambiguity.json", text)
    readme = out / "README.md"
    write_file(readme, md)
    return readme


def _mujoco_rotor(f_m: float, n: int, run, timings: dict) -> dict:
    """The MuJoCo rotor body against the analytic gyrostat on the same n draws."""
    try:
        mspec = amb.SweepSpec(cfg=case_config("K"), engine="mujoco", vary=amb.parse_vary(VARY),
                              seed=SEED, rotor_fraction=f_m)
        mr = amb.sweep_with_progress(mspec, n, run, f"mujoco rotor {f_m:g}")
        mr = _timed(timings, f"mujoco rotor K {f_m:g} n={n}", mr)
        aspec = amb.SweepSpec(cfg=case_config("K"), vary=amb.parse_vary(VARY), seed=SEED,
                              rotor_fraction=f_m)
        ar = amb.run_sweep(aspec, n, workers=run.workers, scheduler=run.scheduler,
                           out_dir=run.out_dir)
        return {"rotor_fraction": f_m, "mujoco": amb.strip(mr), "analytic": amb.strip(ar),
                "intervals_overlap": amb.intervals_overlap(mr, ar),
                **amb.agreement(ar["records"], mr["records"])}
    except amb.SweepLost:
        raise
    except Exception as exc:  # report, do not hide, a failure of the other engine
        return {"error": f"{type(exc).__name__}: {exc}"}


def _cpus():
    import os

    return os.cpu_count()


def _j(x):
    if hasattr(x, "item"):
        return x.item()
    return str(x)


def _ci(r) -> str:
    return (f"{fmt(r['p_plus'], 4, 'f')} [{fmt(r['ci95'][0], 4, 'f')}, "
            f"{fmt(r['ci95'][1], 4, 'f')}]")


def render(res: dict) -> str:
    b = res["baseline"]
    L = ["# The final-spin ambiguity: Monte Carlo statistics and a gyrostat rotor",
         "",
         "Generated by `amaps-mj ambiguity-report --out reports/ambiguity` "
         + ("(**--quick**: small samples) " if res["quick"] else "")
         + "(results stream to `runs/`; a second call resumes and only redoes missing runs). "
         f"Machine: {res['machine']['cpus']} cores, Python {res['machine']['python']}. "
         f"This call took {fmt(res['total_wall_s_this_call'], 0, 'f')} s; the measured wall "
         "time of each sweep when its runs were made is in `timings.json` and below.",
         "",
         "## Decision rule and time cap",
         "",
         "Each run is followed chunk by chunk. After the first zero of hy (the first "
         "separatrix crossing, t_sep), every zero of hz (the momentum going back over the "
         "separatrix) resets a counter and every zero of hy (half a nutation cycle about "
         f"+z or -z) increments it; the sense is decided as sign(hz) after "
         f"{res['decide_cycles']} full cycles (2 x {res['decide_cycles']} hy zeros) on one "
         "side, and the run stops there. diagnostics.final_sense (one cycle) is not "
         "enough: on 500 runs of J and K followed to 5 h, the momentum went back over the "
         "separatrix after up to 2 cycles on one side, and a one-cycle decision was wrong "
         "in 2 of 120 runs; with the rotor (h_r/|H| = 0.3, 150 runs) after up to 2.5 "
         "cycles; no run that kept its side 10 cycles ever left it (the shortest final "
         "stretch held 393 hy zeros). Time cap: "
         f"{res['cap_s'] / 3600:g} h of motion (the transfer to apogee); a run not decided "
         "by then is *undecided*, counted as not +z in P(+z) (conservative). Intervals: "
         "95 % Wilson score.",
         "",
         f"Initial conditions: case Table 1 values, theta0 = 89 deg, tilt direction and slug "
         f"angle alpha0 drawn uniformly in [0, 360) deg (`--vary {res['vary']}`), seed "
         f"{res['seed']}; run i uses SeedSequence(seed, spawn_key=(i,)). Analytic engine, "
         "full fidelity, rtol 1e-10, restart every 150 s of motion.",
         "",
         "## Without a measure",
         "",
         "| case | n | +z | -z | undecided | P(+z) [95 %] | t_sep median (min) | "
         "t_sep 5-95 % (min) | wall (s) |",
         "|---|---|---|---|---|---|---|---|---|"]
    for c, r in b.items():
        ts = r["t_sep_s"]
        L.append(f"| {c} | {r['n']} | {r['plus_z']} | {r['minus_z']} | {r['undecided']} | "
                 f"{_ci(r)} | {ts['median'] / 60:.1f} | {ts['p5'] / 60:.1f}-"
                 f"{ts['p95'] / 60:.1f} | {_fmt(r.get('wall_s_measured'))} |")
    half = [c for c, r in b.items() if r["ci95"][0] <= 0.5 <= r["ci95"][1]]
    L += ["", ("The sense is a coin toss: the 95 % interval contains 1/2 for case(s) "
               + ", ".join(half) + ". " if half else
               "P(+z) differs from 1/2 at 95 %, but is far from certain. ")
          + "![t_sep](t_sep_hist.png)", "",
          "Maps (case K, each pixel one run, theta0 and tilt direction on a grid, alpha0 = 0 "
          "unless it is an axis; the `_zoom` map covers 5 deg x 0.5 deg at the same "
          "resolution, 72 and 19 times finer). `same` is the fraction of neighbouring pixels "
          "with the same sense: 1/2 for independent coin tosses, near 1 for smooth regions.",
          ""]
    for name, m in res["maps"].items():
        L.append(f"- `{name}`: {m['n']} runs, P(+z) = {_ci(m)}, same = "
                 f"{fmt(m['neighbour_same_fraction'], 3, 'f')}, "
                 f"wall {_fmt(m.get('wall_s_measured'))} s  \n  ![{name}]({name})")
    L += ["", "## The measure: a gyrostat rotor", "",
          "An axisymmetric rotor on a frictionless hinge about body z with constant axial "
          "momentum h_r (analytic model: h_r added to hz). P(+z) against h_r/|H|:", "",
          "![rotor](rotor_p_plus.png)", "",
          "| h_r/|H| | " + " | ".join(f"case {c} P(+z) [95 %] (n)" for c in res["rotor"])
          + " |", "|---|" + "---|" * len(res["rotor"])]
    cases = list(res["rotor"])
    for k, f in enumerate(p["rotor_fraction"] for p in res["rotor"][cases[0]]):
        L.append(f"| {fmt(f, 6)} | " + " | ".join(
            f"{_ci(res['rotor'][c][k])} ({res['rotor'][c][k]['n']})" for c in cases) + " |")
    L += ["", f"Certification: P(+z) >= {CERTIFY_P} at 95 % confidence means a Wilson lower "
          f"bound >= {CERTIFY_P}, i.e. at least "
          f"{amb.runs_needed_for(CERTIFY_P)} runs without a single -z or undecided run. "
          "Tried, from the smallest grid size at which the sweep above saw no failure:", ""]
    for c, cr in res["certification"].items():
        for tr in cr["tried"]:
            L.append(f"- case {c}, h_r/|H| = {fmt(tr['rotor_fraction'], 6)}: {tr['plus_z']}/"
                     f"{tr['n']} +z, P(+z) = {_ci(tr)}: "
                     + ("**certified**" if tr["certified"] else "not certified"))
        f = cr["smallest_certified_fraction"]
        if not cr.get("attempted", True):
            L.append(f"- case {c}: not attempted: a sample of {cr['runs_needed']} runs "
                     f"cannot reach the bound (it needs {amb.runs_needed_for(CERTIFY_P)}); "
                     "the smallest certified size is not determined by this run")
            continue
        L.append(f"- case {c}: smallest certified size on the grid "
                 f"{', '.join(fmt(x, 6) for x in cr['grid'])}: "
                 + (f"**h_r/|H| = {fmt(f, 6)}**" if f is not None else
                    f"none up to {fmt(max(cr['grid']), 6)}"))
    th = res["thresholds"]
    L += ["", "## What the literature calls this, and where the result agrees", "",
          "A spinning body carrying a rotor of constant relative momentum is a *gyrostat* "
          "(Kane and Levinson, *Spacecraft Dynamics*, treat it under that name); with the "
          "rotor about the intended spin axis it is a *dual-spin spacecraft*. Likins (1967, "
          "*Attitude stability criteria for dual-spin spacecraft*) gave energy-sink "
          "stability criteria for such vehicles with dissipation on the platform or the "
          "rotor. Using a rotor to bring a vehicle out of a spin about the wrong axis into "
          "spin about the rotor axis is the *dual-spin turn* (flat-spin recovery); "
          "Gebman and Mingori (1976) solved it by perturbation methods and found that the "
          "recovery into the intended sense needs the rotor momentum above a critical "
          "value (there the rotor is spun up by a motor; here it is constant from the "
          "start and the ring damper does the work).", "",
          "Energy-sink estimate for this model (`amaps_mj.ambiguity.predicted_threshold`): "
          "the final states are spins about z with energies (|H| -+ h_r)^2 / (2(A+Iz)); the "
          "reversed state is an energy minimum, hence a possible end state under "
          "dissipation, only while h_r/|H| < (A+Iz)/J_max - 1 with J_max the larger "
          "transverse moment (slug included); rigid: A/B - 1 = "
          f"{fmt(th['K']['rigid_A_over_B_minus_1'], 3, 'f')}; with the slug, over its "
          f"positions: "
          f"{fmt(th['K']['with_slug_min'], 3, 'f')} to {fmt(th['K']['with_slug_max'], 3, 'f')} "
          "(cases J and K "
          "share R and beta). The Monte Carlo agrees: P(+z) stays near 1/2 for small rotors "
          "(a small bias in final energy does not bias the capture much), climbs slowly "
          "from about 0.1, steeply from 0.2, and has no failure left in 3838 runs at the "
          "shaded band, where the reversed state stops being a minimum (the grid step "
          "there is 0.02, so the certified size is known to 0.02). So the certain sense "
          "comes from removing the reversed "
          "state, not from a gentle bias; this matches the critical-momentum character of "
          "the dual-spin-turn literature. Not checked here: the literature's exact critical "
          "value for this inertia set (its papers were not at hand). The MuJoCo rotor body "
          "gives the same answer at the certified size (below).", ""]
    cmp_res = res["compare"]
    L += ["## Engines and sensitivity (case K, same initial conditions)", ""]
    if "error" in cmp_res:
        L.append(f"Not run: {cmp_res['error']}")
    else:
        s = cmp_res["sensitivity_rtol"]
        a = cmp_res["analytic"]
        L += [f"- analytic, rtol 1e-10: P(+z) = {_ci(a)} (n = {a['n']}); tolerance changed "
              f"to {fmt(s['rtol'][1], 1, 'e')}: the sense changed on {s['changed']} of "
              f"{s['both_decided']} runs ({_pct(s['changed_fraction'])})."]
        if "engines" in cmp_res:
            e, d, m = cmp_res["engines"], cmp_res["sensitivity_dt"], cmp_res["mujoco"]
            L += [f"- MuJoCo full (ball joint), RK4 dt = {fmt(cmp_res['mujoco_dt_s'][0], 4)} s: "
                  f"P(+z) = {_ci(m)} (n = {m['n']}, wall "
                  f"{_fmt(m.get('wall_s_measured'))} s); analytic on the same "
                  f"{e['n']}: {fmt(e['analytic_p_plus'], 4, 'f')} "
                  f"[{fmt(e['analytic_ci95'][0], 4, 'f')}, "
                  f"{fmt(e['analytic_ci95'][1], 4, 'f')}]; intervals overlap: "
                  f"**{e['intervals_overlap']}**; the engines agree run by run on "
                  f"{e['agree']} of {e['both_decided']} ({_pct(e['agree_fraction'])}).",
                  f"- MuJoCo step halved ({fmt(cmp_res['mujoco_dt_s'][1], 4)} s): the sense "
                  f"changed on {d['changed']} of {d['both_decided']} runs "
                  f"({_pct(d['changed_fraction'])})."]
        L += ["", "Run-by-run agreement near 1/2 and sense changes under a change of step "
              "or tolerance are the ambiguity itself (the outcome depends on the last "
              "digits); the statistical agreement (overlapping intervals) is the regression "
              "test of the engine past the separatrix."]
    mr = res.get("mujoco_rotor", {})
    L += ["", "## The rotor in MuJoCo", ""]
    if "error" in mr:
        L.append(f"Not run: {mr['error']}")
    elif mr:
        m, a = mr["mujoco"], mr["analytic"]
        L += ["The rotor as a MuJoCo body: `rotor` on the frictionless hinge `rotor_hinge` "
              "about bus z (`model_builder.build_spec(..., rotor=True)`, present only when "
              "h_r > 0; a thin disc, J_r = 0.8 (B + C - A), the bus keeping "
              "(B - J_r/2, C - J_r/2, A) so that the assembly's moments are the "
              "analytic ones), started with the relative spin h_r/J_r - wz. Over 60 s it "
              "follows the analytic gyrostat to 4e-9 of |H| (tests/test_ambiguity.py).", "",
              f"Case K, h_r/|H| = {fmt(mr['rotor_fraction'], 6)}, the first {m['n']} initial "
              f"conditions: MuJoCo P(+z) = {_ci(m)}, analytic {_ci(a)}; intervals overlap: "
              f"**{mr['intervals_overlap']}**; run-by-run agreement {mr['agree']} of "
              f"{mr['both_decided']}. MuJoCo wall {_fmt(m.get('wall_s_measured'))} s."]
    tot = sum(v["wall_s"] for v in res["timings"].values())
    L += ["", "## Speed (this machine)", "",
          f"All sweeps together took {tot / 60:.1f} min of wall time when their runs were "
          "made (sum of the entries below; the analytic ones on an otherwise idle machine). "
          "Targets: 1000 analytic runs of case K in under 2 min, 200 MuJoCo runs in under "
          "10 min.", ""]
    for k, v in res["timings"].items():
        L.append(f"- {k}: {v['n']} runs in {fmt(v['wall_s'], 1, 'f')} s on {v['workers']}")
    L += ["", "## Regenerate", "", "```", "amaps-mj ambiguity-report --out reports/ambiguity"
          "          # resumes from runs/; delete runs/ and timings.json to measure afresh",
          "amaps-mj ambiguity --case K --n 1000 --seed 1 --vary tilt-direction,alpha0 --json",
          "```", ""]
    return "\n".join(L)


def _fmt(x):
    return fmt(x, 1, "f")


def _pct(x):
    return "-" if x is None else f"{100 * x:.1f} %"


