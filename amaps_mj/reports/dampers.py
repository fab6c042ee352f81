"""``amaps-mj dampers``: which ring-damper configuration completes the AMAPS transfer, how
fast, and at what mercury mass (docs/model.md §15).

The configurations are the TOML files of ``configs/dampers/`` (each a configuration a user
can edit, run alone with ``amaps-mj simulate --config FILE``, or add to the study by
adding a file); their leading comment lines are their description. For each:

* analytic ``full`` model, 24 h (``--quick``: 2 h), rtol 1e-12: the first separatrix
  crossing, the final sense, the times at which the cycle-mean of nu (docs/model.md §9.2,
  §9.5) first falls below 10 deg and 1 deg, and where a threshold is not reached an
  extrapolation (below), the per-damper Reynolds range and the time and dissipation
  shares outside the Blasius band 2000 < Rn < 1e5 (docs/model.md §3), the energy each
  damper dissipates, and the tilt of the loaded assembly's major principal axis from
  body z at the end (the floor of nu when a slug at rest breaks the symmetry);
* the same at rtol 1e-13 (the twin run): the crossing and everything after it are
  sensitive to the last digits of the state (two correct integrations part there), so
  the twin's times and sense show how much of each number is one realization;
* MuJoCo (ball joint, RK4, the default step) over the deterministic part, to 1.25 times
  the analytic crossing time, against analytic runs at rtol 1e-12, 1e-13 and 1e-14 of
  the same window: its crossing time beside their spread (the crossing's own
  sensitivity), and its largest theta difference from the rtol 1e-14 run within the
  deterministic horizon, the time up to which the rtol 1e-13 and 1e-14 runs agree to
  1e-6 rad in theta.

Extrapolation of a threshold not reached: ln(cycle-mean nu) is fitted by a straight line
over the last quarter of the run (ordinary least squares, on the cycle means), giving
t_thr = t_end + ln(nu_thr / nu_fit(t_end)) / slope; its uncertainty is the spread of the
same fit over the two halves of that window. A slope >= 0, or a principal-axis floor at or
above the threshold, is reported as never.

* the final sense over initial conditions: an ambiguity sweep (analytic, rtol 1e-10, as
  the ambiguity report's; :mod:`amaps_mj.ambiguity`) of ``sweep_n`` runs with the tilt
  direction drawn in [0, 360) deg and theta0 in [80, 89.5] deg, each run to its
  decided sense: P(+z) with its 95 % Wilson interval (full mode only).
"""

from __future__ import annotations

import datetime as _dt
import math
from pathlib import Path

import numpy as np

from amaps_mj.reports.common import (
    Task,
    Timer,
    command_line,
    default_workers,
    fmt,
    md_table,
    provenance_lines,
    pyplot,
    run_tasks,
    savefig,
    versions,
    write_report_files,
)
from analytic.errors import AmapsError

H = 3600.0
CONFIG_DIR = Path(__file__).resolve().parents[2] / "configs" / "dampers"
"""The study's configurations (the source checkout's ``configs/dampers``)."""
FULL = {"t_end_h": 24.0, "mujoco": True, "sweep_n": 100, "mujoco_window_s": None}
QUICK = {"t_end_h": 2.0, "mujoco": True, "sweep_n": 0, "mujoco_window_s": 300.0}
"""``mujoco_window_s``: MuJoCo's run, s of motion (None: to :data:`MUJOCO_WINDOW` times the
analytic crossing). The quick study's 300 s lie before every configuration's first
crossing (the earliest at 0.20 h): MuJoCo is held against the analytic runs within the
deterministic horizon only, and the report says that its crossing is not in the window."""
SWEEP_VARY = "tilt-direction,theta0"
NU_THRESHOLDS_DEG = (10.0, 1.0)
PAPER_PROJECTION_H = 4.5
"""The paper's projected stabilization time at w0 = 60 rad/min, h."""
BAINES_H = 2.5
"""The older estimate the paper quotes (Baines), h."""
MUJOCO_WINDOW = 1.25
"""MuJoCo runs to this multiple of the analytic first-crossing time."""


def _shown(path: str) -> str:
    """A configuration's path as the report records it: relative to the repository when
    inside it (the committed report names no machine's folders), else as given."""
    p = Path(path).resolve()
    root = CONFIG_DIR.parents[1]
    return str(p.relative_to(root)) if p.is_relative_to(root) else str(p)


def study_configs(directory: Path = CONFIG_DIR) -> list[tuple[str, str]]:
    """(name, path) of every ``*.toml`` in the study folder, sorted by name."""
    files = sorted(Path(directory).glob("*.toml"))
    if not files:
        raise AmapsError(f"no damper configurations (*.toml) in {directory}")
    return [(f.stem, str(f)) for f in files]


def description(path: str) -> str:
    """The configuration file's leading comment lines, joined."""
    lines = []
    for line in Path(path).read_text(encoding="utf-8").splitlines():
        if not line.startswith("#"):
            break
        text = line[1:].strip()
        if text.startswith("AMAPS configuration"):
            break
        lines.append(text)
    return " ".join(lines)


# ------------------------------------------------------------------------- metrics
def _fit_log(t_h: np.ndarray, nu_deg: np.ndarray):
    """(slope per h, intercept) of ln(nu) against t, least squares."""
    slope, icpt = np.polyfit(t_h, np.log(nu_deg), 1)
    return float(slope), float(icpt)


def extrapolate(t_h: np.ndarray, nu_deg: np.ndarray, threshold_deg: float,
                floor_deg: float) -> dict:
    """The threshold time from the late exponential fit (module docstring), h."""
    if floor_deg >= threshold_deg:
        return {"t_h": None, "lo_h": None, "hi_h": None,
                "why": f"never: the principal-axis floor is {floor_deg:.3g} deg"}
    late = t_h >= t_h[-1] - 0.25 * (t_h[-1] - t_h[0])
    if np.count_nonzero(late) < 8:
        return {"t_h": None, "lo_h": None, "hi_h": None, "why": "too few cycles to fit"}
    tl, nl = t_h[late], nu_deg[late]
    slope, icpt = _fit_log(tl, nl)
    if slope >= 0.0:
        return {"t_h": None, "lo_h": None, "hi_h": None,
                "why": "never at the late rate: nu is not decreasing"}

    def cross(s, c):
        return (math.log(threshold_deg) - c) / s if s < 0.0 else math.inf

    half = tl.size // 2
    ends = [cross(*_fit_log(tl[:half], nl[:half])), cross(*_fit_log(tl[half:], nl[half:]))]
    t = cross(slope, icpt)
    return {"t_h": t, "lo_h": min([t, *ends]), "hi_h": max([t, *ends]),
            "why": "extrapolated (late exponential fit)"}


def _ring_rates(cfg, run):
    """alpha-dot (M, N) of every damper from a run's states."""
    if cfg.original_geometry:
        return run.columns["alpha_dot_rad_s"][:, None]
    from analytic import multi_ring as mr

    p = mr.params_vector(cfg)
    return mr.sample_rates(cfg, run.states, p)[1]


def _locked_inertia_end(cfg, run) -> np.ndarray:
    """The assembly's inertia with every slug locked at its last angle, body axes."""
    if cfg.original_geometry:
        from analytic import discrete_model as dm

        p = dm.params_vector(cfg, "full")
        return dm.inertia_matrix(float(run.states[-1, dm.IDX_ALPHA]), p)
    from analytic import multi_ring as mr

    n = len(cfg.rings)
    return mr.locked_inertia(run.states[-1, 3:3 + n], mr.params_vector(cfg))[0]


def principal_offset_deg(j: np.ndarray) -> float:
    """Angle between body z and the major principal axis of j (either end), deg."""
    w, v = np.linalg.eigh(j)
    return math.degrees(math.acos(min(1.0, abs(float(v[2, np.argmax(w)])))))


def damper_stats(cfg, run) -> list[dict]:
    """Per damper: fluid mass, Reynolds range, band shares, its share of the dissipation."""
    from analytic import paper, slug

    lo, hi = paper.BLASIUS_RN_RANGE
    t = run.columns["t_s"]
    dt = np.diff(t)
    adot = _ring_rates(cfg, run)
    law = slug.friction_law(cfg.friction_law)
    powers = []
    out = []
    for k, d in enumerate(cfg.rings):
        rn = d.reynolds(adot[:, k])
        mid = 0.5 * (rn[1:] + rn[:-1])
        pw = law.law(adot[:, k], d.friction_coefficient(cfg.friction_law))[1]
        e = 0.5 * (pw[1:] + pw[:-1]) * dt
        powers.append(float(e.sum()))
        tot = float(e.sum())
        span = float(t[-1] - t[0])
        out.append({
            "axis": list(d.axis), "centre_m": list(d.centre_m), "radius_m": d.ring_radius_m,
            "tube_diameter_m": d.tube_diameter_m, "slug_angle_rad": d.slug_angle_rad,
            "fluid_mass_kg": d.slug_mass_kg,
            "rn_max": float(rn.max()),
            "rn_p50": float(np.median(rn)), "rn_p99": float(np.percentile(rn, 99)),
            "rn_below_time_pct": 100.0 * float(dt[mid <= lo].sum()) / span,
            "rn_above_time_pct": 100.0 * float(dt[mid >= hi].sum()) / span,
            "diss_below_pct": 100.0 * float(e[mid <= lo].sum()) / tot if tot > 0 else None,
            "diss_above_pct": 100.0 * float(e[mid >= hi].sum()) / tot if tot > 0 else None,
            "dissipated_J": tot})
    total = sum(powers)
    for s in out:
        s["dissipated_share_pct"] = 100.0 * s["dissipated_J"] / total if total > 0 else None
    return out


def analytic_task(name: str, path: str, t_end_h: float, rtol: float = 1e-12) -> dict:
    """One configuration's analytic run and its numbers (module docstring)."""
    from analytic import diagnostics
    from analytic.config import load_toml
    from analytic.integrate import integrate
    from analytic.run_metrics import run_metrics

    cfg = load_toml(path)
    with Timer() as tm:
        run = integrate(cfg, "full", t_end_s=t_end_h * H, rtol=rtol)
    c = run.columns
    m = run_metrics(cfg, c, False)
    nu = diagnostics.nu_angle(c["theta_rad"], m["nu_sense"])
    tmid, means = diagnostics.cycle_mean_nutation(c["t_s"], nu)
    nu_deg = np.degrees(means)
    t_h = tmid / H
    floor = principal_offset_deg(_locked_inertia_end(cfg, run))
    out = {"name": name, "config": _shown(path), "description": description(path), "rtol": rtol,
           "n_dampers": len(cfg.rings), "fluid_mass_kg": cfg.fluid_mass_kg,
           "w0_rad_min": cfg.spin_rate_rad_s * 60.0, "theta0_deg": math.degrees(cfg.theta0_rad),
           "original_geometry": cfg.original_geometry, "wall_s": tm.s, "steps": run.steps,
           "t_sep_h": m["t_sep_h"], "final_sense": m["final_sense"],
           "nu_sense": m["nu_sense"], "nu_mean_end_deg": m["nu_mean_end_deg"],
           "nu_mean_min_deg": m["nu_mean_min_deg"], "principal_floor_deg": floor,
           "energy_balance_rel": m["energy_balance_rel"], "h_drift_rel": m["h_drift_rel"],
           "dampers": damper_stats(cfg, run)}
    for thr in NU_THRESHOLDS_DEG:
        key = f"nu{thr:g}"
        below = np.nonzero(nu_deg < thr)[0]
        reached = float(t_h[below[0]]) if below.size else None
        out[f"t_{key}_h"] = reached
        out[f"t_{key}_extrapolated"] = (None if reached is not None
                                        else extrapolate(t_h, nu_deg, thr, floor))
    idx = np.unique(np.geomspace(1, max(1, t_h.size), 400).astype(int) - 1)
    out["series"] = {"t_h": [float(f"{x:.5g}") for x in t_h[idx]],
                     "nu_mean_deg": [float(f"{x:.5g}") for x in nu_deg[idx]]}
    return out


def mujoco_task(name: str, path: str, t_sep_h: float | None,
                window_s: float | None = None) -> dict:
    """MuJoCo over the deterministic part: to 1.25 t_sep (analytic) or 30 min; over
    ``window_s`` seconds of motion when given (the quick study)."""
    from amaps_mj.engines import mujoco_c
    from analytic.config import load_toml
    from analytic.integrate import integrate

    cfg = load_toml(path)
    t_end = (window_s if window_s is not None else
             MUJOCO_WINDOW * t_sep_h * H if t_sep_h is not None else 1800.0)
    with Timer() as tm:
        run = mujoco_c.simulate(cfg, "full", "RK4", None, t_end_s=t_end)
    refs = {rt: integrate(cfg, "full", t_end_s=t_end, rtol=rt) for rt in (1e-12, 1e-13, 1e-14)}
    a, b, b13 = run.columns, refs[1e-14].columns, refs[1e-13].columns
    n = min(a["t_s"].size, b["t_s"].size, b13["t_s"].size)
    parted = np.nonzero(np.abs(b13["theta_rad"][:n] - b["theta_rad"][:n]) > 1e-6)[0]
    horizon = parted[0] if parted.size else n
    s = run.summary()
    t_mj = s["separatrix_time_s"]
    t_refs = [r.summary()["separatrix_time_s"] for r in refs.values()]
    return {"name": name, "wall_s": tm.s, "dt_s": run.dt_s, "steps": run.steps,
            "t_end_s": t_end, "t_sep_h": None if t_mj is None else t_mj / H,
            "analytic_t_sep_h": {f"{rt:g}": None if t is None else t / H
                                 for rt, t in zip(refs, t_refs, strict=True)},
            "horizon_s": float(a["t_s"][max(horizon - 1, 0)]),
            "theta_diff_max_rad": float(np.max(np.abs(a["theta_rad"][:horizon]
                                                      - b["theta_rad"][:horizon]))),
            "energy_balance_rel": s["energy_balance_rel"],
            "mj_h_vs_formula_max_rel": run.extra_summary.get("mj_h_vs_formula_max_rel")}


def sweep_task(name: str, path: str, n: int) -> dict:
    """P(+z) over n initial conditions (module docstring), one process."""
    from amaps_mj.ambiguity.scheduling import run_sweep
    from amaps_mj.ambiguity.spec import SweepSpec, parse_vary
    from analytic.config import load_toml

    spec = SweepSpec(load_toml(path), engine="analytic", vary=parse_vary(SWEEP_VARY))
    with Timer() as tm:
        s = run_sweep(spec, n, workers=1)
    keys = ("n", "plus_z", "minus_z", "undecided", "p_plus", "ci95", "t_sep_median_s")
    return {"name": name, "wall_s": tm.s, "vary": SWEEP_VARY, **{k: s[k] for k in keys}}


# ------------------------------------------------------------------------- compute
def compute(quick: bool = False, workers: int | None = None, progress: bool = True,
            console=None, directory: Path = CONFIG_DIR, settings: dict | None = None) -> dict:
    """Every configuration of ``directory``; ``settings`` overrides FULL / QUICK keys
    (``t_end_h``, ``mujoco``: tests run a short study without MuJoCo)."""
    s = {**(QUICK if quick else FULL), **(settings or {})}
    configs = study_configs(directory)
    for _, path in configs:  # every file checked before the first run
        from analytic.config import load_toml

        load_toml(path)
    with Timer() as tm:
        tasks = [Task(f"analytic/{n}", analytic_task, dict(name=n, path=p,
                                                           t_end_h=s["t_end_h"]),
                      1.0 * s["t_end_h"]) for n, p in configs]
        tasks += [Task(f"twin/{n}", analytic_task, dict(name=n, path=p, t_end_h=s["t_end_h"],
                                                        rtol=1e-13), 1.5 * s["t_end_h"])
                  for n, p in configs]
        if s["sweep_n"]:
            tasks += [Task(f"sweep/{n}", sweep_task, dict(name=n, path=p, n=s["sweep_n"]),
                           1.2 * s["sweep_n"]) for n, p in configs]
        runs = run_tasks(tasks, workers, progress, "dampers analytic", console)
        if s["mujoco"]:
            tasks = [Task(f"mujoco/{n}", mujoco_task,
                          dict(name=n, path=p, t_sep_h=runs[f"analytic/{n}"]["t_sep_h"],
                               window_s=s.get("mujoco_window_s")), 5.0)
                     for n, p in configs]
            runs.update(run_tasks(tasks, workers, progress, "dampers mujoco", console))
    res = {"report": "dampers", "mode": "quick" if quick else "full",
           "command": command_line(),
           "date": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
           "wall_s": tm.s, "workers": default_workers() if workers is None else workers,
           "versions": versions(), "settings": {**s, "rtol": 1e-12,
                                                 "nu_thresholds_deg": list(NU_THRESHOLDS_DEG),
                                                 "configs": [_shown(p) for _, p in configs]},
           "runs": runs}
    res["derived"] = derive(res)
    return res


def _time_to(r: dict, thr: float):
    """(hours, how) to cycle-mean nu < thr: reached, extrapolated, or None (never)."""
    key = f"nu{thr:g}"
    if r[f"t_{key}_h"] is not None:
        return r[f"t_{key}_h"], "reached"
    ex = r[f"t_{key}_extrapolated"]
    return ex["t_h"], ex["why"]


def derive(res: dict) -> dict:
    """The ranking: configurations by time to cycle-mean nu < 10 deg (reached first)."""
    rows = []
    for key, r in res["runs"].items():
        if not key.startswith("analytic/"):
            continue
        t10, how10 = _time_to(r, 10.0)
        t1, how1 = _time_to(r, 1.0)
        mj = res["runs"].get(f"mujoco/{r['name']}")
        tw = res["runs"].get(f"twin/{r['name']}")
        twin = {} if tw is None else {"twin_t10_h": _time_to(tw, 10.0)[0],
                                      "twin_t1_h": _time_to(tw, 1.0)[0],
                                      "twin_final_sense": tw["final_sense"],
                                      "twin_t_sep_h": tw["t_sep_h"]}
        sw = res["runs"].get(f"sweep/{r['name']}")
        if sw is not None:
            twin.update(p_plus=sw["p_plus"], p_plus_ci95=sw["ci95"], sweep_n=sw["n"])
        rows.append({"name": r["name"], "t10_h": t10, "t10_how": how10, "t1_h": t1,
                     "t1_how": how1, "fluid_mass_kg": r["fluid_mass_kg"],
                     "final_sense": r["final_sense"], "t_sep_h": r["t_sep_h"],
                     "mujoco_t_sep_h": None if mj is None else mj["t_sep_h"], **twin})
    rows.sort(key=lambda x: (x["t10_h"] is None or x["t10_how"] != "reached",
                             x["t10_h"] if x["t10_h"] is not None else math.inf))
    best = rows[0] if rows and rows[0]["t10_how"] == "reached" else None
    an = {k.split("/", 1)[1]: r for k, r in res["runs"].items() if k.startswith("analytic/")}
    mj = {k.split("/", 1)[1]: r for k, r in res["runs"].items() if k.startswith("mujoco/")}
    swept = [r for r in rows if r.get("p_plus") is not None]
    spread = {}
    for name, m in mj.items():
        ts = [t for t in m["analytic_t_sep_h"].values() if t is not None]
        if len(ts) == 3:
            spread[name] = {"lo_h": min(ts), "hi_h": max(ts),
                            "mujoco_inside": (m["t_sep_h"] is not None
                                              and min(ts) <= m["t_sep_h"] <= max(ts))}
    return {"ranking": rows, "best": best, "paper_projection_h": PAPER_PROJECTION_H,
            "baines_h": BAINES_H,
            "reached_10_before_baines": [r["name"] for r in rows if r["t10_how"] == "reached"
                                         and r["t10_h"] <= BAINES_H],
            "not_reached_10": [r["name"] for r in rows if r["t10_how"] != "reached"],
            "floors_above_1deg": {n: r["principal_floor_deg"] for n, r in an.items()
                                  if r["principal_floor_deg"] >= 1.0},
            "p_plus_min": min((r["p_plus"] for r in swept), default=None),
            "p_plus_max": max((r["p_plus"] for r in swept), default=None),
            "every_interval_holds_half": (all(r["p_plus_ci95"][0] <= 0.5 <= r["p_plus_ci95"][1]
                                              for r in swept) if swept else None),
            "crossing_spread": spread,
            "mostly_laminar": [f"{n}[{k}]" for n, r in an.items()
                               for k, dm in enumerate(r["dampers"])
                               if dm["rn_below_time_pct"] > 50.0],
            "mostly_fast_dissipation": [f"{n}[{k}]" for n, r in an.items()
                                        for k, dm in enumerate(r["dampers"])
                                        if (dm["diss_above_pct"] or 0.0) > 50.0]}


# ------------------------------------------------------------------------- figures
def figures(res: dict, out_dir: Path) -> list[str]:
    plt = pyplot()
    from amaps_mj.reports import style

    fig, ax = plt.subplots(figsize=(style.SIZE_ONE[0] + 2.3, style.SIZE_ONE[1]))
    names = []
    for i, (key, r) in enumerate(sorted(res["runs"].items())):
        if not key.startswith("analytic/"):
            continue
        ser = r["series"]
        ax.plot(ser["t_h"], ser["nu_mean_deg"], label=r["name"], **style.case_style(
            "ABCDEFGHIJK"[i % 11], i), lw=1.2)
    # Each reference line its own look (style.REFERENCE_LOOKS), the legend beside the
    # axes: inside it covered the curves' ends.
    for i, thr in enumerate(NU_THRESHOLDS_DEG):
        style.reference_line(ax, f"threshold nu = {thr:g} deg", y=thr,
                             **style.REFERENCE_LOOKS[i])
    style.reference_line(ax, "the paper's projected stabilization at w0 = 60 rad/min, "
                         f"{PAPER_PROJECTION_H:g} h", x=PAPER_PROJECTION_H,
                         **style.REFERENCE_LOOKS[len(NU_THRESHOLDS_DEG)])
    ax.set_yscale("log")
    ax.set_xlabel("time (h)")
    ax.set_ylabel("cycle-mean nu (deg)")
    ax.set_title("Angle of body z to its final direction, cycle means")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0),
              title="configuration / reference")
    savefig(fig, out_dir / "nu_mean.png")
    names.append("nu_mean.png")
    return names


# ------------------------------------------------------------------------- render
def render(res: dict) -> str:
    d = res["derived"]
    runs = res["runs"]
    lines = ["# Ring dampers: which configuration stabilizes AMAPS in hours", "",
             "Each configuration's own spin rate and tilt (printed with it; |H| = C w0), "
             f"analytic `full` model (docs/model.md §15), {fmt(res['settings']['t_end_h'], 3)} "
             "h, rtol "
             f"{fmt(res['settings']['rtol'], 2)}; MuJoCo (ball joint, RK4) over the "
             "deterministic part"
             + (f" (**quick**: its first {fmt(res['settings']['mujoco_window_s'], 4)} s, "
                "before every first crossing; MuJoCo's crossing is not compared)"
                if res["settings"].get("mujoco_window_s") else "")
             + ". The times and the final sense are those of one initial "
             "state per configuration (and of its twin run); P(+z) is from an ambiguity "
             "sweep over the tilt direction and theta0 (full mode). "
             "Configurations: `configs/dampers/*.toml` (edit or add one, run it alone with "
             "`amaps-mj simulate --config FILE`).", ""]
    best = d["best"]
    if best is not None:
        lines += [f"**Best configuration found: `{best['name']}`**: cycle-mean nu below "
                  f"10 deg at {fmt(best['t10_h'], 3)} h ({best['t10_how']}), below 1 deg at "
                  f"{fmt(best['t1_h'], 3)} h ({best['t1_how']}), "
                  f"{fmt(best['fluid_mass_kg'], 4)} kg of mercury, final sense "
                  f"{best['final_sense']}; the paper projected "
                  f"{fmt(d['paper_projection_h'], 2)} h (Baines {fmt(d['baines_h'], 2)} h).",
                  ""]
    rows = []
    for r in d["ranking"]:
        rows.append([f"`{r['name']}`", fmt(r["fluid_mass_kg"], 4), fmt(r["t_sep_h"], 3),
                     _mujoco_crossing(runs, r), fmt(r["t10_h"], 3), r["t10_how"],
                     fmt(r["t1_h"], 3), r["t1_how"], str(r["final_sense"]),
                     f"{fmt(r.get('twin_t10_h'), 3)} / {fmt(r.get('twin_t1_h'), 3)} / "
                     f"{r.get('twin_final_sense')}",
                     "-" if r.get("p_plus") is None else
                     f"{fmt(r['p_plus'], 2)} ({fmt(r['p_plus_ci95'][0], 2)} to "
                     f"{fmt(r['p_plus_ci95'][1], 2)}), n = {fmt(r['sweep_n'], 4)}"])
    lines += [md_table(["configuration", "mercury kg", "first crossing h (analytic)",
                        "first crossing h (MuJoCo)", "nu < 10 deg h", "how",
                        "nu < 1 deg h", "how", "final sense",
                        "twin (rtol 1e-13): nu < 10 / < 1 deg h / sense",
                        "P(+z) (95 % Wilson)"], rows), ""]
    lines += ["Extrapolations (a threshold not reached in the run): ln(cycle-mean nu) "
              "fitted linearly over the last quarter of the run; the range is the same "
              "fit over its two halves.", ""]
    rows = []
    for key, r in sorted(runs.items()):
        if not key.startswith("analytic/"):
            continue
        for thr in res["settings"]["nu_thresholds_deg"]:
            ex = r[f"t_nu{float(thr):g}_extrapolated"]
            if ex is not None:
                rows.append([f"`{r['name']}`", f"{fmt(thr, 2)} deg", fmt(ex["t_h"], 3),
                             f"{fmt(ex['lo_h'], 3)} to {fmt(ex['hi_h'], 3)}", ex["why"]])
    if rows:
        lines += [md_table(["configuration", "threshold", "t h", "range h", "note"], rows),
                  ""]
    lines += ["## Findings", ""]
    if d["reached_10_before_baines"]:
        lines += ["- Reach cycle-mean nu < 10 deg within Baines' "
                  f"{fmt(d['baines_h'], 2)} h: "
                  + ", ".join(f"`{n}`" for n in d["reached_10_before_baines"]) + "."]
    if d["not_reached_10"]:
        lines += ["- Do not reach 10 deg within the run (the time is an extrapolation, or "
                  "never): " + ", ".join(f"`{n}`" for n in d["not_reached_10"]) + "."]
    for name, floor in d["floors_above_1deg"].items():
        lines += [f"- `{name}`: with its slug at rest the assembly's major axis is "
                  f"{fmt(floor, 3)} deg from body z, so nu cannot fall below about that: the "
                  "spin ends about the loaded assembly's major axis, not about body z."]
    if d["p_plus_min"] is not None:
        lines += [f"- P(+z) lies between {fmt(d['p_plus_min'], 2)} and "
                  f"{fmt(d['p_plus_max'], 2)} over the configurations; every 95 % interval "
                  f"holds 1/2: {fmt(d['every_interval_holds_half'])}. A damper placement "
                  "changes how fast the transfer ends, not which end it ends on: the "
                  "reversed spin stays a coin toss (the gyrostat rotor of the ambiguity "
                  "report is what settles it)."]
    for name, sp in d["crossing_spread"].items():
        if sp["hi_h"] - sp["lo_h"] > 0.01 * sp["hi_h"]:
            lines += [f"- `{name}`: the first crossing is itself sensitive: analytic runs at "
                      f"three tolerances put it between {fmt(sp['lo_h'], 4)} and "
                      f"{fmt(sp['hi_h'], 4)} h; MuJoCo inside that range: "
                      f"{fmt(sp['mujoco_inside'])}."]
    lines += ["- Dampers (configuration[index]) that spend most of the run below Rn = 2000 "
              "(laminar, outside the Blasius law): "
              + (", ".join(f"`{n}`" for n in d["mostly_laminar"]) or "none")
              + "; dampers that do most of their dissipation above Rn = 1e5 (in a small "
              "share of the run's time, the tables below): "
              + (", ".join(f"`{n}`" for n in d["mostly_fast_dissipation"]) or "none")
              + ". Where a damper is mostly laminar, its stabilization time rests on the "
              "Blasius law where it does not hold (the tables below give each damper's "
              "shares).", ""]
    lines += ["## Each configuration", ""]
    for key, r in sorted(runs.items()):
        if not key.startswith("analytic/"):
            continue
        mj = runs.get(f"mujoco/{r['name']}")
        lines += [f"### `{r['name']}`", "", r["description"], "",
                  f"w0 = {fmt(r['w0_rad_min'], 4)} rad/min, theta0 = "
                  f"{fmt(r['theta0_deg'], 4)} deg, {fmt(r['n_dampers'], 2)} damper(s).", "",
                  f"End of run: cycle-mean nu {fmt(r['nu_mean_end_deg'], 3)} deg (minimum "
                  f"{fmt(r['nu_mean_min_deg'], 3)} deg) to the {r['nu_sense']} end; the "
                  "major principal axis of the assembly with its slugs at rest is "
                  f"{fmt(r['principal_floor_deg'], 3)} deg from body z (the floor of nu). "
                  f"Energy balance {fmt(r['energy_balance_rel'], 2)}, |h| drift "
                  f"{fmt(r['h_drift_rel'], 2)} (relative); {fmt(r['wall_s'], 3)} s wall.", ""]
        if mj is not None:
            ts = mj["analytic_t_sep_h"]
            lines += [f"MuJoCo to {fmt(mj['t_end_s'], 4)} s (dt {fmt(mj['dt_s'], 3)} s, "
                      f"{fmt(mj['steps'], 3)} steps, {fmt(mj['wall_s'], 3)} s wall): "
                      + (f"first crossing {fmt(mj['t_sep_h'], 4)} h" if mj["t_sep_h"]
                         is not None else "no first crossing in the window")
                      + "; analytic at rtol 1e-12, 1e-13, "
                      + ("1e-14: none in the window either" if all(
                          ts[k] is None for k in ('1e-12', '1e-13', '1e-14')) else
                         "1e-14: " + ", ".join(fmt(ts[k], 4) for k in ('1e-12', '1e-13',
                                                                      '1e-14')) + " h")
                      + ". Deterministic horizon (rtol 1e-13 and 1e-14 within 1e-6 rad): "
                      f"{fmt(mj['horizon_s'], 4)} s, within which MuJoCo's theta differs from "
                      f"the rtol 1e-14 run by at most {fmt(mj['theta_diff_max_rad'], 2)} rad; "
                      "its momentum formula matches MuJoCo's own to "
                      f"{fmt(mj['mj_h_vs_formula_max_rel'], 2)}.", ""]
        rows = []
        for k, s in enumerate(r["dampers"]):
            rows.append([str(k), ", ".join(fmt(x, 3) for x in s["axis"]),
                         ", ".join(fmt(x, 3) for x in s["centre_m"]), fmt(s["radius_m"], 3),
                         fmt(s["fluid_mass_kg"], 4), fmt(s["dissipated_share_pct"], 3),
                         fmt(s["rn_p50"], 2), fmt(s["rn_p99"], 2), fmt(s["rn_max"], 2),
                         fmt(s["rn_below_time_pct"], 3), fmt(s["rn_above_time_pct"], 3),
                         fmt(s["diss_below_pct"], 3), fmt(s["diss_above_pct"], 3)])
        lines += [md_table(["damper", "axis", "centre m", "R m", "mercury kg",
                            "share of dissipation %", "Rn median", "Rn 99th pct", "Rn max",
                            "time Rn < 2000 %", "time Rn > 1e5 %", "diss. Rn < 2000 %",
                            "diss. Rn > 1e5 %"], rows), ""]
    lines += ["## Validity", "",
              "The slug model holds for nu above about 10 deg; below about 5 deg the fluid "
              "fills the ring (docs/model.md §11.2), so times below 10 deg and the 1 deg "
              "times are the model's, not a claim about the real fluid. The Blasius law "
              "holds for 2000 < Rn < 1e5: the shares above say how much of each damper's "
              "time and dissipation fall outside it.", "", "![nu](nu_mean.png)", ""]
    lines += provenance_lines(res, "amaps-mj dampers --force")
    return "\n".join(lines) + "\n"


def _mujoco_crossing(runs: dict, row: dict) -> str:
    """MuJoCo's first crossing, h; 'not run', or 'none in T s' when its window ended first."""
    mj = runs.get(f"mujoco/{row['name']}")
    if mj is None:
        return "not run"
    if mj["t_sep_h"] is None:
        return f"none in {fmt(mj['t_end_s'], 4)} s"
    return fmt(mj["t_sep_h"], 3)


def write_report(res: dict, out_dir: Path) -> dict:
    """results.json, README.md and the PNG into out_dir; returns the file paths."""
    return write_report_files(res, out_dir, figures, render)


def key_results(res: dict) -> dict:
    d = res["derived"]
    return {"best": d["best"], "ranking": [{k: r[k] for k in ("name", "t10_h", "t1_h",
                                                              "fluid_mass_kg", "final_sense")}
                                           for r in d["ranking"]]}
