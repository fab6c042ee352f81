"""``amaps-mj validate``: every engine under test held against exact and analytic references.

Each registered engine declares what validate may run on it
(:class:`amaps_mj.engines.base.ValidationPlan`: its integrators and their nominal orders,
the option names of the integrator and of the step, which checks apply); validate runs
it only through :meth:`Engine.run`, on the same two matrices of integrators times steps:

* **rigid**: the engine's ``rigid`` model (the bus alone on a ball joint, no slug) against
  the exact torque-free solution (:mod:`analytic.rigid_exact`, Jacobi elliptic functions;
  exact to ~1e-13): AMAPS inertia, w0 = 1 rad/s, theta0 = 89 deg (minor-axis polhode
  family);
* **damped**: the engine's ``full`` model (ball-jointed bus, hinged slug, Blasius friction)
  against the analytic ``full`` model (DOP853 at rtol 1e-14, its own error measured against
  rtol 1e-13), case K, in a window ending well before the first separatrix crossing
  (after it two correct integrations part in phase).

Errors (maxima over samples): angular velocity |w - w_ref| / |w(0)|; attitude, the angle
of the rotation between the two quaternions (rad); T, |T - T_ref| / T0 (damped) or the
drift |T/T0 - 1| (rigid); |h| drift |(|h|/|h0| - 1)|; energy balance |T + E - T0| / T0
(damped; E the dissipated energy the engine integrates); theta and alpha (rad).
Measured convergence orders from step halving, pass/fail against the thresholds below
(each with its reason), cost per simulated second and per accuracy, and findings about
the C engine with evidence.

Quick and full mode share the windows (20 nutation periods, 300 s) and the thresholds;
the quick grid is the finest part of the full grid (each quick step pair is a full step
pair), so a quick run's metrics are a subset of a full run's, comparable with a full
baseline (:mod:`amaps_mj.reports.baseline`).

An engine's plan may declare its own grid and windows (``full_grid``, ``quick_grid``; the
same rule: each quick step pair a full one, the same windows), its own error floors
(``rounding_floor``, ``error_floors``) and its own value thresholds (``thresholds``),
each with its reason: MuJoCo Warp runs in float32, so its floors are float32 rounding
(measured, 2e-7 to 2e-4 by error) instead of 1e-13, its steps are chosen so that the
measured orders come from errors well above them, and its agreement bounds are float32's
(:data:`amaps_mj.engines.warp.VALIDATION_GRID`). They apply to that engine only
(:func:`engine_thresholds`, :func:`error_floor`); a float64 engine's are validate's.
"""

from __future__ import annotations

import ctypes
import dataclasses
import datetime as _dt
import itertools
import math
from pathlib import Path

import numpy as np

from amaps_mj.engines.base import FLOAT64_ROUNDING_FLOOR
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

FULL = {
    "rigid_periods": 20,
    "rigid_steps": {4: (0.2, 0.1, 0.05, 0.025), 1: (2e-3, 1e-3, 5e-4, 2.5e-4)},
    "damped_case": "K",
    "damped_window_s": 300.0,
    "damped_steps": {4: (0.4, 0.2, 0.1, 0.05, 0.025), 1: (4e-3, 2e-3, 1e-3, 5e-4)},
}
"""Steps, s, by nominal order of the integrator (4: RK4; 1: Euler, implicit, ...)."""
QUICK = {
    "rigid_periods": 20,
    "rigid_steps": {4: (0.2, 0.1, 0.05), 1: (1e-3, 5e-4)},
    "damped_case": "K",
    "damped_window_s": 300.0,
    "damped_steps": {4: (0.1, 0.05, 0.025), 1: (1e-3, 5e-4)},
}
"""The quick grid: the full windows, the finest steps of the full grid (in the
asymptotic range: the coarse first-order pair 4 ms / 2 ms of the damped model gives
implicit an apparent order 0.84 in |h| drift, pre-asymptotic; the quick pairs are the
full run's finest assessed pairs, so quick and full checks agree)."""
SAMPLE_DT_S = 0.4
"""Damped-matrix sampling, s: a multiple of every step, so all runs share the grid."""
THETA0_DEG = 89.0

THRESHOLDS = {
    "rk4_order_state": {
        "band": [3.5, 5.0],
        "reason": "RK4 is fourth order; the apparent order of a max-norm state error mixes "
                  "the dt^4 phase error with the fifth-order drift of the invariants, so it "
                  "lies between 4 and 5; 0.5 below 4 for the scatter of a maximum over "
                  "samples (as tests/test_mujoco_rigid.py)."},
    "rk4_order_invariant": {
        "band": [3.5, 5.5],
        "reason": "RK4 keeps a quadratic invariant of a rotation to (Omega dt)^6 per step "
                  "(fifth order globally, tests/test_mujoco_rigid.py), while the energy "
                  "state integrates the Blasius power at fourth order "
                  "(tests/test_damping.py): the band covers 4 to 5 with 0.5 either side."},
    "rk4_order_damped_T": {
        "band": [1.0, 5.0],
        "reason": "the Blasius torque -K sign(a')|a'|^(7/4) is only C^1 at a' = 0 and the slug "
                  "reverses dozens of times in the window, so RK4 steps straddling a "
                  "reversal lose order in T (tests/test_mujoco_vs_analytic.py measured 4.5, "
                  "4.9, 1.6, 2.8 from dt = 0.2 to 0.0125 s; a smooth law gives 4.0 to 4.2): "
                  "only convergence (at least first order) is required of T, the state "
                  "errors theta, alpha, w and attitude carry the fourth-order check."},
    "first_order": {
        "band": [0.9, 1.3],
        "reason": "Euler, implicit and implicitfast are first order; the dt^2 term can only "
                  "raise the apparent order while it matters: 0.1 below, 0.3 above."},
    "floor_factor": {
        "value": 10.0,
        "reason": "an order is measured only on step pairs whose finer error is at least "
                  "10 times the error floor (reference error, or 1e-13 of rounding), so the "
                  "floor changes the ratio by under 10 %."},
    "rounding_floor": dataclasses.asdict(FLOAT64_ROUNDING_FLOOR),
    "damped_T_agreement": {
        "value": 1e-6,
        "reason": "the reproduce report prints energies to 0.01 % (1e-4); MuJoCo's RK4 at "
                  "its finest step here must agree with the analytic full model two digits "
                  "better, in the window before the first crossing."},
    "rigid_rk4_phase_bound": {
        "reason": "a priori (not fitted): RK4's local phase error at rate Omega is "
                  "(Omega dt)^5/120 per step, so after t the w and attitude errors are at "
                  "most (Omega dt)^4 Omega t / 120 (tests/test_mujoco_rigid.py)."},
    "energy_balance_target": {
        "value": 1e-6,
        "reason": "cost per accuracy is read at the energy-balance error the reproduce "
                  "report accepts for a run (1e-6)."},
}


REFERENCE_ENGINE = "analytic"
"""The registry's engine the damped runs are held against (DOP853 far below their error)."""
FINDINGS_ENGINE = "mujoco"
"""The engine whose build the findings section probes (MuJoCo's C library)."""


# =============================================================== workers (picklable)
def _engine_run(engine: str, model: str, cfg, integrator: str, dt: float, t_end_s: float,
                sample_dt_s: float):
    """One run of a registered engine with its plan's integrator and step options."""
    from amaps_mj.engines import get_engine

    e = get_engine(engine)
    p = e.validation
    return e.run(cfg, model, t_end_s=t_end_s, sample_dt_s=sample_dt_s,
                 **{p.integrator_option: integrator, p.step_option: dt})


def rigid_config():
    """Case K's bus at w0 = 1 rad/s, theta0 = THETA0_DEG (the rigid matrix)."""
    from analytic.config import case_config

    return case_config("K", theta0_rad=math.radians(THETA0_DEG), spin_rate_rad_s=1.0)


def rigid_period_s(cfg) -> float:
    """The exact solution's nutation period, s, of the configuration's bus moments and
    initial state (h from :func:`analytic.discrete_model.initial_state`, w = h / diag(B,
    C, A)): it sets the rigid runs' length and sampling before any run."""
    from analytic.benchmarks import bus_rigid_solution

    return bus_rigid_solution(cfg).period


def rigid_task(engine: str, integrator: str, steps: tuple, n_periods: int) -> list[dict]:
    """The engine's rigid model (bus on a ball joint, no slug) against the exact
    torque-free solution, one row per step dt (s). The solution starts from the run's own
    t = 0 sample and the run's compiled bus moments (``run.cfg``)."""
    from analytic import rigid_exact as rx

    cfg = rigid_config()
    model = _engine_plan(engine).rigid_model
    period = rigid_period_s(cfg)
    out = []
    for dt in steps:
        every = max(1, round(period / 20.0 / dt))
        run = _engine_run(engine, model, cfg, integrator, dt, n_periods * period, every * dt)
        c = run.columns
        t = c["t_s"]
        w = np.column_stack([c["wx_rad_s"], c["wy_rad_s"], c["wz_rad_s"]])
        q = np.column_stack([c["qw"], c["qx"], c["qy"], c["qz"]])
        sol = rx.RigidSolution([run.cfg.B_kg_m2, run.cfg.C_kg_m2, run.cfg.A_kg_m2], w[0],
                               q[0])
        hm, en = c["h_mag_kg_m2_s"], c["T_J"]
        rate = run.extra_summary.get("dt_rate_bound_rad_s")
        out.append({
            "engine": engine, "integrator": integrator, "dt_s": dt,
            "omega_dt_rad": None if rate is None else dt * rate,
            "rate_bound_rad_s": rate, "period_s": sol.period, "family": sol.family,
            "t_end_s": float(t[-1]), "steps": run.steps, "wall_s": run.wall_s,
            "w": float(np.max(np.linalg.norm(w - sol.omega(t), axis=1))
                       / np.linalg.norm(w[0])),
            "attitude": float(np.max(rx.rotation_angle(q, sol.quat(t)))),
            "h_drift": float(np.max(np.abs(hm / hm[0] - 1.0))),
            "T_drift": float(np.max(np.abs(en / en[0] - 1.0))),
            "T_signed_end": float(en[-1] / en[0] - 1.0),
            "h_signed_end": float(hm[-1] / hm[0] - 1.0),
            "phase_bound": (None if rate is None else
                            (dt * rate) ** 4 * rate * float(t[-1]) / 120.0),
            "state_digest": _digest(np.column_stack([w, q])),
        })
    return out


def _engine_plan(engine: str):
    """An engine's validation plan: a declaration, read without the engine installed (an
    unknown name: one error line)."""
    from amaps_mj.engines import get_engine, registry

    e = registry.get(engine)
    return (e if e is not None else get_engine(engine)).validation


def _digest(a: np.ndarray) -> str:
    import hashlib

    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()[:16]


def _reference(case: str, window: float, rtol: float):
    from amaps_mj.engines import get_engine
    from analytic.config import case_config

    cfg = case_config(case, theta0_rad=math.radians(THETA0_DEG))
    return get_engine(REFERENCE_ENGINE).run(cfg, "full", t_end_s=window,
                                            sample_dt_s=SAMPLE_DT_S, rtol=rtol).columns


def _compare(a: dict, b: dict) -> dict:
    """Errors of columns a against reference columns b (shared samples)."""
    from analytic.rigid_exact import rotation_angle

    n = min(a["t_s"].size, b["t_s"].size)
    if np.max(np.abs(a["t_s"][:n] - b["t_s"][:n])) > 1e-9:
        raise RuntimeError("sample grids differ")
    t0 = float(b["T_J"][0])
    wa = np.column_stack([a["wx_rad_s"], a["wy_rad_s"], a["wz_rad_s"]])[:n]
    wb = np.column_stack([b["wx_rad_s"], b["wy_rad_s"], b["wz_rad_s"]])[:n]
    qa = np.column_stack([a["qw"], a["qx"], a["qy"], a["qz"]])[:n]
    qb = np.column_stack([b["qw"], b["qx"], b["qy"], b["qz"]])[:n]
    return {
        "T": float(np.max(np.abs(a["T_J"][:n] - b["T_J"][:n]))) / t0,
        "theta": float(np.max(np.abs(a["theta_rad"][:n] - b["theta_rad"][:n]))),
        "alpha": float(np.max(np.abs(a["alpha_rad"][:n] - b["alpha_rad"][:n]))),
        "w": float(np.max(np.linalg.norm(wa - wb, axis=1)) / np.linalg.norm(wb[0])),
        "attitude": float(np.max(rotation_angle(qa, qb))),
    }


def reference_floor_task(case: str, window: float) -> dict:
    """The analytic reference's own error: rtol 1e-13 against 1e-14, and the first
    separatrix crossing (to place the window before it)."""
    from amaps_mj.engines import get_engine
    from analytic.config import case_config

    ref = _reference(case, window, 1e-14)
    coarse = _reference(case, window, 1e-13)
    cfg = case_config(case, theta0_rad=math.radians(THETA0_DEG))
    long = get_engine(REFERENCE_ENGINE).run(cfg, "full", t_end_s=max(3000.0, 4 * window),
                                            rtol=1e-12).summary()
    return {"errors": _compare(coarse, ref), "t_sep_s": long["separatrix_time_s"],
            "window_s": window, "window_over_t_sep": (window / long["separatrix_time_s"]
                                                      if long["separatrix_time_s"] else None)}


def damped_task(engine: str, case: str, integrator: str, steps: tuple,
                window: float) -> list[dict]:
    """The engine's damped model (ball joint, slug friction) against analytic full, one
    row per step dt (s)."""
    from analytic.config import case_config

    cfg = case_config(case, theta0_rad=math.radians(THETA0_DEG))
    model = _engine_plan(engine).damped_model
    ref = _reference(case, window, 1e-14)
    out = []
    for dt in steps:
        run = _engine_run(engine, model, cfg, integrator, dt, window, SAMPLE_DT_S)
        c = run.columns
        errs = _compare(c, ref)
        t0 = float(c["T_J"][0])
        hm = c["h_mag_kg_m2_s"]
        x = run.extra_summary
        errs.update({
            "h_drift": float(np.max(np.abs(hm / hm[0] - 1.0))),
            "energy_balance": float(np.max(np.abs(c["T_J"] + c["e_diss_J"] - t0)) / t0),
            "energy_balance_signed_end": float((c["T_J"][-1] + c["e_diss_J"][-1] - t0) / t0),
            "mj_h_vs_formula": x.get("mj_h_vs_formula_max_rel"),
            "mj_T_vs_formula": x.get("mj_T_vs_formula_max_rel"),
        })
        st = np.column_stack([c[k] for k in ("wx_rad_s", "wy_rad_s", "wz_rad_s", "alpha_rad",
                                             "alpha_dot_rad_s", "e_diss_J", "qw", "qx", "qy",
                                             "qz")])
        out.append({"engine": engine, "integrator": integrator, "dt_s": dt,
                    "omega_dt_rad": x.get("dt_times_rate_bound_rad"),
                    "steps": run.steps, "wall_s": run.wall_s,
                    "t_end_s": float(c["t_s"][-1]), "errors": errs,
                    "state_digest": _digest(st)})
    return out


def findings_task() -> dict:
    """Engine facts checked on this MuJoCo build (evidence for the findings section); on a
    build whose API differs (an older release), the error instead, in one line."""
    import mujoco

    try:
        return _findings()
    except Exception as exc:  # an API of another release: reported, not fatal
        return {"mujoco_version": mujoco.__version__,
                "error": f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"}


def _findings() -> dict:
    import mujoco

    from amaps_mj import damping
    from amaps_mj import physics as me
    from analytic import slug
    from analytic.config import case_config

    out = {"mujoco_version": mujoco.__version__}
    cfg = case_config("K", theta0_rad=math.radians(THETA0_DEG))
    # 1. MjData.qM (removed in 4.0) vs MjData.M.
    ph = me.AmapsPhysics(cfg, integrator="RK4")
    out["mjdata_has_qM"] = hasattr(ph.data, "qM")
    out["mjdata_has_M"] = hasattr(ph.data, "M")
    # 2. Callback forces are explicit in the implicit integrators (MuJoCo issue 2433).
    h = 0.005
    for integ in ("implicit", "implicitfast"):
        runs = {}
        for with_cb in (False, True):
            p = me.AmapsPhysics(cfg, integrator=integ, dt_s=h)
            p.alpha_dot = 0.5
            mujoco.mj_forward(p.model, p.data)
            q0 = damping.blasius_law(p.alpha_dot, p.cfg.blasius_K)[0]
            if with_cb:
                with p.damping():
                    p.step()
            else:
                p.step()
            mf = np.empty((p.model.nv, p.model.nv))
            mujoco.mj_fullM(p.model, p.data, mf)
            dm = np.zeros((p.model.nv, p.model.nv))
            for i in range(p.model.nv):
                for k in range(p.model.D_rownnz[i]):
                    j = p.model.D_rowadr[i] + k
                    dm[i, p.model.D_colind[j]] = p.data.qDeriv[j]
            runs[with_cb] = (p.data.qvel.copy(), p.data.qDeriv.copy(), dm, mf,
                             p.layout.alpha_dot, q0)
        v0, d0, dm, mf, k, q0 = runs[False]
        v1, d1 = runs[True][0], runs[True][1]
        e = np.zeros(len(v0))
        e[k] = 1.0
        explicit = h * np.linalg.solve(mf - h * dm, q0 * e)
        dq_dv = slug.blasius_law_slope(0.5, cfg.blasius_K)
        implicit = h * np.linalg.solve(mf - h * (dm + dq_dv * np.outer(e, e)), q0 * e)
        dv = v1 - v0
        out[f"callback_{integ}"] = {
            "qDeriv_equal_with_and_without_callback": bool(np.array_equal(d0, d1)),
            "dv_vs_explicit_rel": float(abs(dv[k] - explicit[k]) / abs(explicit[k])),
            "dv_vs_implicit_rel": float(abs(dv[k] - implicit[k]) / abs(explicit[k])),
        }
    # 3. The compiler calls mjcb_passive on the model it is compiling.
    calls = []

    @ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)
    def counter(m, d):
        calls.append(m)

    xml = ('<mujoco><option integrator="{}"/><worldbody><body><joint type="hinge"/>'
           '<geom size="0.1" mass="1"/></body></worldbody></mujoco>')
    for integ in ("Euler", "RK4"):
        calls.clear()
        mujoco.set_mjcb_passive(counter)
        try:
            m = mujoco.MjModel.from_xml_string(xml.format(integ))
        finally:
            mujoco.set_mjcb_passive(None)
        out[f"compile_callback_calls_{integ}"] = len(calls)
        out[f"compile_callback_same_model_{integ}"] = bool(calls and all(
            c == m._address for c in calls))
    return out


# ================================================================================ compute
def engines_under_test(names: list[str] | None = None) -> list[str]:
    """The engines validate runs: ``names`` (each checked: registered, available, with a
    validation plan), or every available engine that has a plan."""
    from amaps_mj.engines import available_engines, get_engine, registry
    from analytic.errors import AmapsError

    if not names:
        return [n for n in available_engines() if registry[n].validation is not None]
    out = []
    for n in names:
        e = get_engine(n)  # unknown or unavailable: one error line
        if e.validation is None:
            raise AmapsError(f"the {n} engine is a reference, not an engine under test "
                             f"(validate holds the others against it); choose among "
                             f"{', '.join(engines_under_test())}")
        if n not in out:
            out.append(n)
    return out


def grid(quick: bool, engine: str) -> dict:
    """The step grid and windows for an engine: its plan's own grid (``full_grid``,
    ``quick_grid``) over validate's, else validate's (the quick grid for a short-grid
    engine)."""
    p = _engine_plan(engine)
    own = p.quick_grid if quick else p.full_grid
    if own is not None:
        return {**(QUICK if quick else FULL), **own}
    return QUICK if quick or p.short_grid else FULL


def per_order(value, order: int):
    """A grid's window for an integrator of a nominal order (a number, or {order: number};
    4 stands for every order of at least 4)."""
    if isinstance(value, dict):
        return value[4 if order >= 4 else 1]
    return value


def windows(quick: bool, engine: str) -> dict:
    """Per integrator of an engine: its rigid window (nutation periods) and damped window
    (s) in this mode."""
    p = _engine_plan(engine)
    g = grid(quick, engine)
    return {integ: {"rigid_periods": per_order(g["rigid_periods"], order) if p.rigid_model
                    else None,
                    "damped_window_s": per_order(g["damped_window_s"], order)
                    if p.damped_model else None}
            for integ, order in p.integrators}


def grid_label(quick: bool, engine: str) -> str:
    """How the report names an engine's grid."""
    p = _engine_plan(engine)
    own = (p.quick_grid if quick else p.full_grid) is not None
    g = grid(quick, engine)
    return ("the engine's own " + ("quick" if quick else "full") if own
            else "quick" if g is QUICK else "full")


def plan(quick: bool, engines: list[str] | None = None) -> tuple[dict, list[Task]]:
    s = QUICK if quick else FULL
    tasks = []
    names = engines_under_test(engines)
    for eng in names:
        p = _engine_plan(eng)
        g = grid(quick, eng)
        # scheduling weight only
        slow = max(p.cost_factor, 10.0 if p.short_grid else 1.0)
        for integ, order in p.integrators:
            if p.rigid_model:
                steps = g["rigid_steps"][4 if order >= 4 else 1]
                periods = per_order(g["rigid_periods"], order)
                tasks.append(Task(f"{eng}/rigid/{integ}", rigid_task,
                                  dict(engine=eng, integrator=integ, steps=steps,
                                       n_periods=periods),
                                  slow * sum(0.2 + periods * 9.0 / dt * 2e-6
                                             for dt in steps)))
            if p.damped_model:
                steps = g["damped_steps"][4 if order >= 4 else 1]
                window = per_order(g["damped_window_s"], order)
                unit = 30e-6 if order >= 4 else 8e-6
                tasks.append(Task(f"{eng}/damped/{integ}", damped_task,
                                  dict(engine=eng, case=g["damped_case"], integrator=integ,
                                       steps=steps, window=window),
                                  slow * sum(window / dt * unit + 0.3 for dt in steps)))
    tasks.append(Task("reference_floor", reference_floor_task,
                      dict(case=s["damped_case"], window=s["damped_window_s"]), 1.0))
    if FINDINGS_ENGINE in names:
        tasks.append(Task("findings", findings_task, {}, 1.0))
    return dict(s), tasks


def compute(quick: bool = False, workers: int | None = None, progress: bool = True,
            console=None, engines: list[str] | None = None) -> dict:
    from amaps_mj.engines import get_engine

    settings, tasks = plan(quick, engines)
    names = engines_under_test(engines)
    with Timer() as tm:
        raw = run_tasks(tasks, workers, progress, "validate", console)
    runs = {}
    for key, val in raw.items():
        if isinstance(val, list):  # one row per step
            for row in val:
                runs[f"{key}/{row['dt_s']:g}"] = row
        else:
            runs[key] = val
    res = {
        "report": "validate", "mode": "quick" if quick else "full",
        "command": command_line(),
        "date": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "wall_s": tm.s, "workers": default_workers() if workers is None else workers,
        "versions": versions(),
        "settings": {**settings, "sample_dt_s": SAMPLE_DT_S, "theta0_deg": THETA0_DEG,
                     "rigid_w0_rad_s": 1.0, "reference_rtol": 1e-14,
                     "reference_check_rtol": 1e-13},
        "engines": {n: {"plan": dataclasses.asdict(get_engine(n).validation),
                        "versions": get_engine(n).versions(),
                        "grid": grid_label(quick, n), "windows": windows(quick, n)}
                    for n in names},
        "thresholds": THRESHOLDS,
        "runs": runs,
    }
    res["derived"] = derive(res)
    return res


# ================================================================================ derive
RIGID_KEYS = ("w", "attitude", "T_drift", "h_drift")
DAMPED_KEYS = ("T", "theta", "alpha", "w", "attitude", "h_drift", "energy_balance")
INVARIANTS = ("T_drift", "h_drift", "energy_balance")


def engine_names(res) -> list[str]:
    """The engines of a result (a result from before engines were named: mujoco)."""
    return list(res.get("engines", {FINDINGS_ENGINE: None}))


def integrators(res, engine) -> list[tuple[str, int]]:
    """(integrator, nominal order) pairs validated on an engine."""
    if "engines" not in res:
        return [("RK4", 4), ("Euler", 1), ("implicit", 1), ("implicitfast", 1)]
    return [tuple(x) for x in res["engines"][engine]["plan"]["integrators"]]


def run_key(key: str) -> str:
    """A run's key with its engine (results from before engines were named: mujoco)."""
    return key if key.split("/")[0] not in ("rigid", "damped") else f"{FINDINGS_ENGINE}/{key}"


def _rows(res, engine, kind, integ):
    pre = f"{engine}/{kind}/{integ}/"
    rows = [v for k, v in res["runs"].items() if run_key(k).startswith(pre)]
    return sorted(rows, key=lambda r: -r["dt_s"])


def _err(r, key):
    return r["errors"][key] if "errors" in r else r[key]


def _recorded_plan(res, engine) -> dict:
    """The validation plan a result recorded for an engine (empty for a result from
    before plans were recorded, or for ``engine`` None)."""
    return (res.get("engines") or {}).get(engine, {}).get("plan") or {}


def engine_thresholds(res, engine) -> dict:
    """validate's thresholds with an engine's own in place (its plan's rounding floor and
    ``thresholds``, :class:`amaps_mj.engines.base.ValidationPlan`); a result from before
    plans declared them: validate's."""
    th = dict(res["thresholds"])
    p = _recorded_plan(res, engine)
    if p.get("rounding_floor"):
        th["rounding_floor"] = p["rounding_floor"]
    for name, t in p.get("thresholds") or ():
        th[name] = t
    return th


def own_thresholds(res, engine) -> dict:
    """The thresholds of an engine that differ from validate's (name -> threshold)."""
    th = engine_thresholds(res, engine)
    return {k: v for k, v in th.items() if res["thresholds"].get(k) != v}


def own_error_floors(res, engine) -> dict:
    """An engine's floors of single errors (``kind/integrator/error`` or ``kind/error`` ->
    floor), empty for most."""
    p = _recorded_plan(res, engine)
    return {k: v for k, v in p.get("error_floors") or ()}


def error_floor(res, kind, key, engine=None, integrator=None) -> float:
    """The floor under an error: the engine's floor of that error of that integrator (its
    plan's ``error_floors``) or its rounding floor (validate's float64 one for ``engine``
    None), or the analytic reference's own error, whichever is larger."""
    own = own_error_floors(res, engine)
    floor = own.get(f"{kind}/{integrator}/{key}", own.get(
        f"{kind}/{key}", engine_thresholds(res, engine)["rounding_floor"]["value"]))
    ref = res["runs"]["reference_floor"]["errors"]
    if kind == "damped" and key in ref:
        floor = max(floor, ref[key])
    return floor


def orders(res, engine, kind, integ, key, floor) -> dict:
    """Pairwise orders log(e1/e2)/log(dt1/dt2) and the finest assessed one."""
    rows = _rows(res, engine, kind, integ)
    fac = res["thresholds"]["floor_factor"]["value"]
    pairs = []
    for a, b in itertools.pairwise(rows):
        ea, eb = _err(a, key), _err(b, key)
        ok = eb is not None and ea is not None and eb >= fac * floor and ea > 0 and eb > 0
        p = math.log(ea / eb) / math.log(a["dt_s"] / b["dt_s"]) if ok else None
        pairs.append({"dt": [a["dt_s"], b["dt_s"]], "order": p, "assessed": ok})
    assessed = [q["order"] for q in pairs if q["assessed"]]
    return {"pairs": pairs, "order": assessed[-1] if assessed else None}


def _check(engine, cid, what, value, band, threshold, ok) -> dict:
    result = "n/a (at floor)" if ok is None else "pass" if ok else "FAIL"
    return {"engine": engine, "id": f"{engine}/{cid}", "what": what,
            "value": value, "band": band, "threshold": threshold, "result": result}


def derive_engine(res: dict, engine: str) -> dict:
    """Orders, checks, cost and same-state findings of one engine's runs."""
    th = engine_thresholds(res, engine)
    d = {"orders": {}, "checks": [], "cost": {}, "same": {}, "speed": {}}
    integs = integrators(res, engine)
    names = [i for i, _ in integs]
    kinds = [(k, keys) for k, keys in (("rigid", RIGID_KEYS), ("damped", DAMPED_KEYS))
             if any(_rows(res, engine, k, i) for i in names)]
    for kind, keys in kinds:
        for integ, nominal in integs:
            for key in keys:
                o = orders(res, engine, kind, integ, key,
                           error_floor(res, kind, key, engine, integ))
                d["orders"][f"{kind}/{integ}/{key}"] = o
                if nominal >= 4:
                    tname = ("rk4_order_invariant" if key in INVARIANTS
                             else "rk4_order_damped_T" if (kind, key) == ("damped", "T")
                             else "rk4_order_state")
                else:
                    tname = "first_order"
                band = th[tname]["band"]
                p = o["order"]
                d["checks"].append(_check(
                    engine, f"{kind}/{integ}/order/{key}", f"{kind} {integ} order of {key}",
                    p, band, tname, None if p is None else band[0] <= p <= band[1]))
    # A-priori phase bound, rigid RK4.
    for integ, nominal in integs:
        if nominal < 4:
            continue
        for r in _rows(res, engine, "rigid", integ):
            if r["phase_bound"] is None:
                continue
            worst = max(r["w"], r["attitude"])
            d["checks"].append(_check(
                engine, f"rigid/{integ}/phase_bound/{r['dt_s']:g}",
                f"rigid {integ} dt {fmt(r['dt_s'], 3)} s: max(w, attitude) error under the "
                "phase bound", worst, [0.0, r["phase_bound"]], "rigid_rk4_phase_bound",
                worst <= r["phase_bound"]))
    # Documented signs of the first-order energy drift: Euler (and implicitfast, equal to
    # it on this model, MuJoCo issue 3553) is explicit in the gyroscopic terms, so the
    # energy grows; implicit includes the Coriolis derivatives and dissipates (pinned on
    # the rigid bus by tests/test_mujoco_rigid.py, on the damped model by
    # test_energy_drifts_as_documented_on_the_damped_model).
    for integ, sign in (("Euler", 1), ("implicitfast", 1), ("implicit", -1)):
        for r in _rows(res, engine, "rigid", integ):
            ok = (r["T_signed_end"] > 0) if sign > 0 else (r["T_signed_end"] < 0)
            d["checks"].append(_check(
                engine, f"rigid/{integ}/energy_sign/{r['dt_s']:g}",
                f"rigid {integ} dt {fmt(r['dt_s'], 3)} s: energy "
                + ("grows (explicit gyroscopic terms)" if sign > 0
                   else "falls (implicit Coriolis derivatives)"),
                r["T_signed_end"], None, None, ok))
    # Agreement with the analytic model at the finest step of the highest-order method.
    hi = max(integs, key=lambda x: x[1])[0]
    dm = _rows(res, engine, "damped", hi)
    if dm:
        fin = dm[-1]
        lim = th["damped_T_agreement"]["value"]
        # The reference at its own error level: its T error (rtol 1e-13 against 1e-14, an
        # upper bound of the 1e-14 run's) must lie below the threshold it checks.
        ref_t = res["runs"]["reference_floor"]["errors"]["T"]
        d["checks"].append(_check(
            engine, f"damped/{hi}/T_agreement",
            f"damped {hi} dt {fmt(fin['dt_s'], 3)} s: |T - T_analytic|/T0 (the "
            f"reference's own error {fmt(ref_t, 2, 'e')} below the threshold)",
            fin["errors"]["T"], [0.0, lim], "damped_T_agreement",
            fin["errors"]["T"] <= lim and ref_t < lim))
        if "damped_energy_balance" in th:  # an engine's own bound (float32)
            lim = th["damped_energy_balance"]["value"]
            eb = fin["errors"]["energy_balance"]
            d["checks"].append(_check(
                engine, f"damped/{hi}/energy_balance_bound",
                f"damped {hi} dt {fmt(fin['dt_s'], 3)} s: max |T + E - T0|/T0", eb,
                [0.0, lim], "damped_energy_balance", eb <= lim))
    # Cost per accuracy at the target energy-balance error; cost per simulated second.
    target = th["energy_balance_target"]["value"]
    window = res["settings"]["damped_window_s"]
    for integ in names:
        rows = _rows(res, engine, "damped", integ)
        if not rows:
            continue
        floor = th["floor_factor"]["value"] * error_floor(res, "damped", "energy_balance",
                                                          engine, integ)
        pts = [(r["wall_s"] * _window_scale(window, r["t_end_s"]),
                r["errors"]["energy_balance"], r["dt_s"]) for r in rows]
        o = d["orders"][f"damped/{integ}/energy_balance"]["order"]
        d["cost"][integ] = (_cost_at(pts, target, o) if target >= floor else
                            {"target": target, "points": [list(p) for p in pts],
                             "wall_s": None, "how": "target below the engine's error floor"})
        fin = rows[-1]
        d["speed"][integ] = {
            "dt_s": fin["dt_s"], "wall_per_sim_s": fin["wall_s"] / fin["t_end_s"],
            "us_per_step": 1e6 * fin["wall_s"] / fin["steps"] if fin["steps"] else None,
            "energy_balance": fin["errors"]["energy_balance"], "T": fin["errors"]["T"]}
    # implicitfast == Euler: same bytes of the sampled state.
    for kind, _ in kinds:
        eu = {r["dt_s"]: r["state_digest"] for r in _rows(res, engine, kind, "Euler")}
        fa = {r["dt_s"]: r["state_digest"] for r in _rows(res, engine, kind, "implicitfast")}
        im = {r["dt_s"]: r["state_digest"] for r in _rows(res, engine, kind, "implicit")}
        d["same"][kind] = {"implicitfast_eq_euler": [eu[k] == fa[k] for k in eu if k in fa],
                           "implicit_eq_euler": [eu[k] == im[k] for k in eu if k in im],
                           "n_steps": len(eu)}
    _counts(d)
    d["by_integrator"] = {}
    for integ in names:
        ch = [c for c in d["checks"] if f"/{integ}/" in c["id"]]
        d["by_integrator"][integ] = {"pass": sum(c["result"] == "pass" for c in ch),
                                     "fail": sum(c["result"] == "FAIL" for c in ch)}
    return d


def _counts(d: dict) -> None:
    d["n_pass"] = sum(c["result"] == "pass" for c in d["checks"])
    d["n_fail"] = sum(c["result"] == "FAIL" for c in d["checks"])
    d["n_na"] = sum(c["result"].startswith("n/a") for c in d["checks"])


def derive(res: dict) -> dict:
    """Per engine (:func:`derive_engine`) and every check together."""
    per = {e: derive_engine(res, e) for e in engine_names(res)}
    d = {"engines": per, "checks": [c for e in per.values() for c in e["checks"]]}
    _counts(d)
    return d


def _window_scale(window: float, t_end: float) -> float:
    """The factor that scales a damped run's wall time to the shared window (1 for a run
    of that window; an engine with a shorter window of its own, wall ~ length)."""
    return 1.0 if abs(t_end / window - 1.0) < 1e-6 else window / t_end


def _cost_at(pts, target, order) -> dict:
    """Wall time to reach an energy-balance error: log-log interpolation between measured
    (wall, error) points, or extrapolation from the finest point with error ~ wall^-p."""
    pts = sorted(pts, key=lambda x: x[0])
    walls = np.array([p[0] for p in pts])
    errs = np.array([p[1] for p in pts])
    out = {"target": target, "points": [[p[0], p[1], p[2]] for p in pts]}
    for (w1, e1, _), (w2, e2, _) in itertools.pairwise(pts):
        if (e1 - target) * (e2 - target) <= 0 and e1 > 0 and e2 > 0 and e1 != e2:
            f = math.log(target / e1) / math.log(e2 / e1)
            out.update(wall_s=math.exp(math.log(w1) + f * math.log(w2 / w1)),
                       how="interpolated")
            return out
    if order is None or order <= 0:
        out.update(wall_s=None, how="not reached")
        return out
    i = int(np.argmin(errs))
    if errs[i] <= target:  # every point below target: the cheapest already meets it
        out.update(wall_s=float(walls[0]), how="cheapest step already below")
        return out
    # error ~ dt^p ~ wall^-p (wall ~ 1/dt)
    out.update(wall_s=float(walls[i] * (errs[i] / target) ** (1.0 / order)),
               how="extrapolated")
    return out


# ================================================================================ render
def _regen(res) -> str:
    return "amaps-mj validate " + ("--quick" if res["mode"] == "quick"
                                   else "--out reports/validation --force")


def render(res: dict) -> str:
    d = res["derived"]
    th = res["thresholds"]
    names = engine_names(res)
    L = [f"# Validating the engines against exact and analytic references ({res['mode']} "
         "run)", ""]
    L += provenance_lines(res, _regen(res))
    L += ["", f"Engines: {', '.join(names)}. Checks: **{d['n_pass']} pass, {d['n_fail']} "
          f"fail**, {d['n_na']} not assessed (error at the floor).", ""]
    L += summary_lines(res)
    for eng in names:
        L += engine_section(res, eng)
    # Thresholds
    L += ["## Thresholds and their reasons", "",
          "The same thresholds hold for every engine and in quick and full mode, except "
          "where an engine's plan declares its own (listed after them).", ""]
    for k, v in th.items():
        L.append(f"- `{k}` ({_threshold_value(v)}): {v['reason']}")
    L.append("")
    for eng in names:
        own = own_thresholds(res, eng)
        if own:
            L += [f"The `{eng}` engine's own thresholds:", ""]
            L += [f"- `{k}` ({_threshold_value(v)}): {v['reason']}" for k, v in own.items()]
            floors = own_error_floors(res, eng)
            if floors:
                L.append("- floors of single errors (in place of `rounding_floor`; its "
                         "reason): " + ", ".join(f"{k} {fmt(v, 2, 'e')}"
                                                  for k, v in floors.items()))
            L.append("")
    if "findings" in res["runs"]:
        L += ["## Findings about the C engine (with the evidence from this run)", ""]
        L += findings_text(res)
    return "\n".join(L) + "\n"


def _threshold_value(v: dict) -> str:
    return (f"{fmt(v['band'][0], 2)} .. {fmt(v['band'][1], 2)}" if "band" in v
            else fmt(v["value"], 2, "e") if "value" in v else "per run")


def _own_windows(res, eng, kind) -> str | None:
    """'RK4 20 periods (180 s), Euler ...' for an engine whose windows are its own; None
    when every run of the kind has the shared window."""
    s = res["settings"]
    w = (res.get("engines") or {}).get(eng, {}).get("windows")
    if not w:  # a result from before engines had windows of their own
        return None
    parts, own = [], False
    for integ, _ in integrators(res, eng):
        rr = _rows(res, eng, kind, integ)
        if not rr:
            continue
        if kind == "rigid":
            n = w[integ]["rigid_periods"]
            own |= n != s["rigid_periods"]
            parts.append(f"{integ} {fmt(n, 3)} periods ({fmt(rr[0]['t_end_s'], 4)} s)")
        else:
            t = w[integ]["damped_window_s"]
            own |= t != s["damped_window_s"]
            parts.append(f"{integ} {fmt(t, 4)} s")
    return ", ".join(parts) if own else None


def summary_lines(res) -> list[str]:
    """The per-engine summary table: checks, and cost per simulated second beside
    accuracy at each integrator's finest damped step."""
    d = res["derived"]["engines"]
    rows = []
    for eng in engine_names(res):
        e = d[eng]
        for integ, _ in integrators(res, eng):
            sp = e["speed"].get(integ, {})
            cost = e["cost"].get(integ, {})
            n = e["by_integrator"][integ]
            rows.append([eng, integ, f"{n['pass']} pass, {n['fail']} fail",
                         fmt(sp.get("dt_s"), 3),
                         fmt(sp.get("us_per_step"), 3), fmt(sp.get("wall_per_sim_s"), 3, "e"),
                         fmt(sp.get("energy_balance"), 2, "e"), fmt(sp.get("T"), 2, "e"),
                         fmt(cost.get("wall_s"), 3)])
    target = fmt(res["thresholds"]["energy_balance_target"]["value"], 2, "e")
    return ["## Summary per engine", "",
            "Cost and accuracy at each integrator's finest damped step (case "
            f"{res['settings']['damped_case']}, {fmt(res['settings']['damped_window_s'], 4)} "
            "s window, one core); the last column the wall time of the window for an "
            f"energy-balance error of {target} (section 'Cost per accuracy').", "",
            md_table(["engine", "integrator", "checks", "finest dt s", "us per step",
                      "wall s per simulated s", "energy balance", "T err",
                      f"wall s at {target}"], rows), ""]


def engine_section(res, eng) -> list[str]:
    s = res["settings"]
    de = res["derived"]["engines"][eng]
    th = res["thresholds"]
    ref = res["runs"]["reference_floor"]
    integs = [i for i, _ in integrators(res, eng)]
    info = res.get("engines", {}).get(eng) or {}
    ver = ", ".join(f"{k} {v}" for k, v in (info.get("versions") or {}).items())
    L = [f"## Engine `{eng}`", ""]
    if info:
        L += [f"Integrators {', '.join(integs)}; {info['grid']} step grid; {ver}."
              + (f" {info['plan']['note']}." if info["plan"].get("note") else ""), ""]
    L += [f"Checks: **{de['n_pass']} pass, {de['n_fail']} fail**, {de['n_na']} not "
          "assessed.", ""]
    rig = [i for i in integs if _rows(res, eng, "rigid", i)]
    if rig:
        r0 = _rows(res, eng, "rigid", rig[0])[0]
        span = (_own_windows(res, eng, "rigid")
                or f"{fmt(s['rigid_periods'], 3)} periods ({fmt(r0['t_end_s'], 4)} s)")
        L += [f"### `{eng}`: rigid bus against the exact torque-free solution", "",
              f"AMAPS inertia (paper A, B, C), w0 = {fmt(s['rigid_w0_rad_s'], 2)} rad/s, "
              f"theta0 = {fmt(s['theta0_deg'], 3)} deg ({r0['family']} polhode family, "
              f"nutation period {fmt(r0['period_s'], 4)} s), "
              f"{span}; Omega = {fmt(r0['rate_bound_rad_s'], 4)} rad/s.", ""]
        rows = []
        for integ in rig:
            for r in _rows(res, eng, "rigid", integ):
                rows.append([integ, fmt(r["dt_s"], 3), fmt(r["omega_dt_rad"], 3),
                             *(fmt(r[k], 2, "e") for k in RIGID_KEYS),
                             fmt(r["T_signed_end"], 2, "e"), fmt(r["wall_s"], 3)])
        L += [md_table(["integrator", "dt s", "Omega dt rad", "w err", "attitude rad",
                        "T drift", "|h| drift", "T end - T0 (rel)", "wall s"], rows), ""]
        L += _order_table(res, eng, "rigid", RIGID_KEYS, rig)
        L += [f"![rigid errors against step]({_figure_name(eng, 'rigid_errors.png')})", ""]
    dam = [i for i in integs if _rows(res, eng, "damped", i)]
    if dam:
        own = _own_windows(res, eng, "damped")
        span = (f"window {fmt(s['damped_window_s'], 4)} s, ending at " if own is None else
                f"the engine's own windows {own}, within the shared "
                f"{fmt(s['damped_window_s'], 4)} s window that ends at ")
        L += [f"### `{eng}`: damped model against the analytic full model", "",
              f"Case {s['damped_case']}, theta0 = {fmt(s['theta0_deg'], 3)} deg, ball joint, "
              f"slug friction; {span}"
              f"{fmt(ref['window_over_t_sep'], 3)} of the first separatrix crossing "
              f"({fmt(ref['t_sep_s'], 5)} s): past it two correct integrations part in "
              f"phase. Reference: analytic full at rtol {fmt(s['reference_rtol'], 1, 'e')}; "
              f"its own error (against rtol {fmt(s['reference_check_rtol'], 1, 'e')}): T "
              f"{fmt(ref['errors']['T'], 2, 'e')}, theta {fmt(ref['errors']['theta'], 2, 'e')}"
              f" rad, attitude {fmt(ref['errors']['attitude'], 2, 'e')} rad.", ""]
        rows = []
        for integ in dam:
            for r in _rows(res, eng, "damped", integ):
                e = r["errors"]
                rows.append([integ, fmt(r["dt_s"], 3), fmt(r["omega_dt_rad"], 3),
                             *(fmt(e[k], 2, "e") for k in DAMPED_KEYS),
                             fmt(e["mj_h_vs_formula"], 2, "e"), fmt(r["wall_s"], 3)])
        L += [md_table(["integrator", "dt s", "Omega dt rad", "T err", "theta rad",
                        "alpha rad", "w err", "attitude rad", "|h| drift", "energy balance",
                        "MuJoCo h vs formula", "wall s"], rows), ""]
        L += _order_table(res, eng, "damped", DAMPED_KEYS, dam)
        L += [f"![damped errors against step]({_figure_name(eng, 'damped_errors.png')})", ""]
    L += [f"### `{eng}`: pass / fail", ""]
    rows = [[c["what"], fmt(c["value"], 3),
             "-" if c["band"] is None else f"{fmt(c['band'][0], 3)} .. {fmt(c['band'][1], 3)}",
             c["threshold"] or "documented sign", c["result"]] for c in de["checks"]]
    L += [md_table(["check", "value", "accepted", "threshold", "result"], rows), ""]
    if de["cost"]:
        L += [f"### `{eng}`: cost per accuracy", "",
              f"Wall time of the {fmt(s['damped_window_s'], 4)} s damped window for an "
              f"energy-balance error of {fmt(th['energy_balance_target']['value'], 2, 'e')} "
              "(log-log interpolation between measured steps, or extrapolation with the "
              "measured order; a run of a shorter window of the engine's own scaled to it, "
              "wall time ~ length).", ""]
        rows = []
        for integ in dam:
            c = de["cost"][integ]
            rows.append([integ, fmt(c.get("wall_s"), 3), c["how"],
                         fmt(de["orders"][f"damped/{integ}/energy_balance"]["order"], 3)])
        L += [md_table(["integrator", "wall s", "how", "energy-balance order"], rows), ""]
        if eng == engine_names(res)[0]:
            L += ["![cost per accuracy, every engine](cost.png)", ""]
    return L


def _order_table(res, eng, kind, keys, integs) -> list[str]:
    d = res["derived"]["engines"][eng]["orders"]
    rows = []
    for integ in integs:
        row = [integ]
        for k in keys:
            o = d[f"{kind}/{integ}/{k}"]
            pairs = ", ".join(fmt(p["order"], 3) for p in o["pairs"])
            row.append(f"{fmt(o['order'], 3)} ({pairs})")
        rows.append(row)
    return ["Measured orders (finest assessed pair; all pairs from coarse to fine, '-' at "
            "the error floor):", "", md_table(["integrator", *keys], rows), ""]


def findings_text(res) -> list[str]:
    """The C engine's findings (needs its full integrator set and the findings task)."""
    f = res["runs"]["findings"]
    d = res["derived"]["engines"][FINDINGS_ENGINE]
    out = []
    for kind in ("rigid", "damped"):
        sm = d["same"][kind]
        out.append(
            f"- **implicitfast is Euler on this model** ({kind}): the sampled states of "
            f"implicitfast and Euler are bitwise equal at {sum(sm['implicitfast_eq_euler'])} "
            f"of {len(sm['implicitfast_eq_euler'])} steps (implicit: "
            f"{sum(sm['implicit_eq_euler'])} of {len(sm['implicit_eq_euler'])}). "
            "implicitfast drops the Coriolis derivatives except for a free body without "
            "jointed descendants (MuJoCo issue 3553, PR 3554); a user reading 'implicitfast' "
            "would expect the implicit integrator's stability without its cost.")
    if "error" in f:
        out.append(f"- The build's probes (callback forces in the implicit integrators, "
                   f"MjData.M, the compiler's callback calls) did not run on MuJoCo "
                   f"{f['mujoco_version']}: `{f['error']}`.")
    for integ in ("implicit", "implicitfast"):
        if "error" in f:
            break
        c = f[f"callback_{integ}"]
        out.append(
            f"- **Callback forces are explicit in {integ}** (MuJoCo issue 2433): qDeriv with "
            "and without the Blasius callback bitwise equal: "
            f"{'yes' if c['qDeriv_equal_with_and_without_callback'] else 'no'}; the slug's "
            f"velocity change after one step differs from the explicit update by "
            f"{fmt(c['dv_vs_explicit_rel'], 2, 'e')} (relative) and from an implicit "
            f"treatment by {fmt(c['dv_vs_implicit_rel'], 2, 'e')}.")
    if "error" not in f:
        out.append(
            f"- **MjData.qM is gone in MuJoCo {f['mujoco_version']}** (the joint-space "
            f"inertia is `MjData.M`): hasattr qM = {f['mjdata_has_qM']}, hasattr M = "
            f"{f['mjdata_has_M']}.")
    if "error" not in f:
        out.append(
            "- **The compiler calls the passive callback on the model it compiles**: "
            f"mjcb_passive ran {fmt(f['compile_callback_calls_Euler'], 2)} time(s) while "
            f"compiling an Euler model and {fmt(f['compile_callback_calls_RK4'], 2)} with "
            "RK4, each time with the returned model's pointer: "
            f"{'yes' if f['compile_callback_same_model_RK4'] else 'no'}. A callback must "
            "check the model it is given (amaps_mj.damping does); a Python callable makes "
            "the compile fail.")
    eu = _rows(res, FINDINGS_ENGINE, "rigid", "Euler")
    im = _rows(res, FINDINGS_ENGINE, "rigid", "implicit")
    out.append(
        "- **First-order energy drift has a sign**: on the rigid bus Euler's energy grows "
        f"({fmt(eu[0]['T_signed_end'], 2, 'e')} at dt {fmt(eu[0]['dt_s'], 3)} s) and "
        f"implicit's falls ({fmt(im[0]['T_signed_end'], 2, 'e')}): the gyroscopic terms are "
        "explicit in Euler and differentiated (damped) in implicit.")
    tp = d["orders"]["damped/RK4/T"]["pairs"]
    out.append(
        "- **RK4 loses order in T on the damped model**: pairwise orders of |T - T_ref| "
        + ", ".join(fmt(p["order"], 3) for p in tp)
        + " from the coarsest step down, against "
        + ", ".join(fmt(p["order"], 3) for p in d["orders"]["damped/RK4/theta"]["pairs"])
        + " for theta: the Blasius law is only C^1 where the slug reverses, which a "
        "fixed-step RK4 straddles (not a MuJoCo defect; any fixed-step fourth-order method "
        "would show it).")
    rk = d["orders"]["damped/RK4/energy_balance"]["order"]
    out.append(
        f"- RK4 behaves as documented: energy-balance order {fmt(rk, 3)} on the damped "
        "model (the callback runs at every RK4 stage, so the dissipated-energy state is "
        "integrated at the method's order).")
    return out


ERROR_AXES = {
    # key: (panel title, y-axis label: the error's definition and unit)
    "w": ("angular velocity", "max |w - w_ref| / |w(0)|  (-)"),
    "attitude": ("attitude", "max rotation angle q to q_ref (rad)"),
    "T_drift": ("kinetic energy drift", "max |T / T0 - 1|  (-)"),
    "h_drift": ("angular momentum drift", "max | |h| / |h0| - 1 |  (-)"),
    "T": ("kinetic energy", "max |T - T_ref| / T0  (-)"),
    "theta": ("nutation angle theta", "max |theta - theta_ref| (rad)"),
    "alpha": ("slug angle alpha", "max |alpha - alpha_ref| (rad)"),
    "energy_balance": ("energy balance", "max |T + E - T0| / T0  (-)"),
}
"""Axis text of each error (the definitions of the module docstring)."""
ERROR_CLIP = 1e-17
"""Errors of exactly 0 are drawn at this value (log axes)."""


def _figure_name(engine: str, name: str) -> str:
    """The C engine's figures keep their names; another engine's get its name in front."""
    return name if engine == FINDINGS_ENGINE else f"{engine}_{name}"


def _integrator_labels(res, eng) -> dict:
    """Legend names; implicitfast says so when its states equal Euler's bit for bit."""
    same = res["derived"]["engines"][eng]["same"]
    eq = bool(same) and all(same[k]["implicitfast_eq_euler"]
                            and all(same[k]["implicitfast_eq_euler"]) for k in same)
    return {i: i + (" (bitwise = Euler here)" if i == "implicitfast" and eq else "")
            for i, _ in integrators(res, eng)}


def style_for(integ: str) -> dict:
    from amaps_mj.reports import style

    return style.INTEGRATOR_STYLE.get(integ, {"marker": "d", "ls": ":"})


def figures(res: dict, out_dir: Path) -> list[str]:
    from amaps_mj.reports import style

    plt = pyplot()
    names = []
    s = res["settings"]
    for eng in engine_names(res):
        eth = engine_thresholds(res, eng)
        rounding = fmt(eth["rounding_floor"]["value"], 1, "e")
        floor_label = {"rigid": f"error floor (rounding, {rounding})",
                       "damped": f"error floor (reference's own error, at least {rounding})"}
        labels = _integrator_labels(res, eng)
        integs = [i for i, _ in integrators(res, eng)]
        for kind, keys, base in (("rigid", RIGID_KEYS, "rigid_errors.png"),
                                 ("damped", DAMPED_KEYS, "damped_errors.png")):
            have = [i for i in integs if _rows(res, eng, kind, i)]
            if not have:
                continue
            r0 = _rows(res, eng, kind, have[0])[0]
            own = _own_windows(res, eng, kind)
            span = (own if own is not None else
                    f"{fmt(s['rigid_periods'], 3)} nutation periods "
                    f"({fmt(r0['t_end_s'], 3)} s)" if kind == "rigid" else
                    f"{fmt(s['damped_window_s'], 3)} s")
            title = (f"{eng}: rigid bus (ball joint, no slug) against the exact torque-free "
                     f"solution: max error over {span}, w0 = "
                     f"{fmt(s['rigid_w0_rad_s'], 2)} rad/s" if kind == "rigid" else
                     f"{eng}: full model (ball joint, slug friction) against analytic full "
                     f"(rtol {fmt(s['reference_rtol'], 1, 'e')}): max error over "
                     f"{span}, case {s['damped_case']}")
            n = len(keys)
            cols = 4
            rows_ = math.ceil(n / cols)
            fig, axes = plt.subplots(rows_, cols, figsize=(style.SIZE_CELL[0] * cols,
                                                           style.SIZE_CELL[1] * rows_ + 0.9))
            axes = np.atleast_1d(axes).ravel()
            for ax, k in zip(axes, keys, strict=False):
                for integ in have:
                    rr = _rows(res, eng, kind, integ)
                    ax.loglog([r["dt_s"] for r in rr],
                              [max(_err(r, k), ERROR_CLIP) for r in rr],
                              label=labels[integ], **style_for(integ))
                if not own_error_floors(res, eng):
                    style.reference_line(ax, floor_label[kind],
                                         y=error_floor(res, kind, k, eng))
                else:  # floors of the engine's own, one per integrator in its colour
                    for integ in have:
                        style.reference_line(
                            ax, f"{labels[integ]}: error floor (the engine's rounding)",
                            y=error_floor(res, kind, k, eng, integ),
                            color=style_for(integ).get("color", "0.3"))
                if kind == "rigid" and k in ("w", "attitude"):
                    rk = [r for i in have for r in _rows(res, eng, kind, i)
                          if i == "RK4" and r["phase_bound"] is not None]
                    if rk:
                        ax.loglog([r["dt_s"] for r in rk], [r["phase_bound"] for r in rk],
                                  color="0.45", ls="--", lw=1.0, zorder=1.6,
                                  label="RK4 a-priori phase bound")
                title_k, ylabel = ERROR_AXES[k]
                ax.set_title(title_k), ax.set_xlabel("step dt (s)"), ax.set_ylabel(ylabel)
                ax.grid(alpha=0.3, which="both")
            for ax in axes[n:]:
                ax.axis("off")
            handles = {}
            for ax in axes[:n]:
                for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
                    handles.setdefault(lab, h)
            names_ = list(handles)
            name = _figure_name(eng, base)
            fig.suptitle(title, fontsize=10)
            if n < len(axes):  # a free cell: the legend goes there
                axes[n].legend([handles[x] for x in names_], names_, loc="center",
                               fontsize=8, title=f"{eng} integrator / reference")
                savefig(fig, out_dir / name)
            else:
                fig.legend([handles[x] for x in names_], names_, loc="lower center",
                           ncol=len(names_), fontsize=8, frameon=False)
                fig.tight_layout(rect=(0, 0.07, 1, 1))
                savefig(fig, out_dir / name, tight=False)
            names.append(name)
    names.append(cost_figure(res, out_dir))
    return names


def cost_figure(res: dict, out_dir: Path) -> str:
    """cost.png: the energy-balance error against the wall time of the damped window, one
    point per step, every engine and integrator (colour from the integrator, line style
    and marker from the engine: :func:`amaps_mj.reports.style.engine_mark`)."""
    from amaps_mj.reports import style

    plt = pyplot()
    s = res["settings"]
    th = res["thresholds"]
    fig, ax = plt.subplots(figsize=(style.SIZE_ONE[0] + 2.5, style.SIZE_ONE[1]))
    for eng in engine_names(res):
        labels = _integrator_labels(res, eng)
        for integ, _ in integrators(res, eng):
            rr = _rows(res, eng, "damped", integ)
            if not rr:
                continue
            # Colour from the integrator, line style and marker from the engine.
            st = style.engine_mark(eng, style_for(integ))
            scale = _window_scale(s["damped_window_s"], rr[0]["t_end_s"])
            note = "" if scale == 1.0 else f" (wall x {fmt(scale, 3)}: own window)"
            ax.loglog([r["wall_s"] * scale for r in rr],
                      [r["errors"]["energy_balance"] for r in rr],
                      label=f"{eng} {labels[integ]}{note}", **st)
    target = th["energy_balance_target"]["value"]
    style.reference_line(ax, f"target {fmt(target, 2, 'e')}: the largest balance\nerror "
                         "the reproduce report accepts", y=target)
    ax.set_xlabel(f"wall time of the {fmt(s['damped_window_s'], 3)} s damped window, "
                  "one core (s)")
    ax.set_ylabel("energy balance error max |T + E - T0| / T0  (-)")
    ax.set_title(f"Cost per accuracy, full model, case {s['damped_case']} "
                 "(one point per step dt)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(title="engine, integrator / reference", loc="upper left",
              bbox_to_anchor=(1.01, 1.0), fontsize=8)
    savefig(fig, out_dir / "cost.png")
    return "cost.png"


def write_report(res: dict, out_dir: Path) -> dict:
    """results.json, README.md and the PNGs into out_dir; returns the file paths."""
    return write_report_files(res, out_dir, figures, render)


def summary(res: dict) -> dict:
    """Per engine, per check: value, threshold (accepted band), pass (None: not assessed)."""
    out = {}
    for eng, e in res["derived"]["engines"].items():
        out[eng] = {"pass": e["n_pass"], "fail": e["n_fail"], "not_assessed": e["n_na"],
                    "checks": {c["id"].split("/", 1)[1]: {
                        "value": c["value"], "threshold": c["threshold"], "band": c["band"],
                        "pass": (None if c["result"].startswith("n/a")
                                 else c["result"] == "pass")} for c in e["checks"]},
                    "speed": e["speed"],
                    "cost_wall_s_at_target": {i: c.get("wall_s") for i, c in e["cost"].items()}}
    return out


def failed_checks(res: dict) -> list[str]:
    """The ids of the checks that failed (engine/kind/integrator/check)."""
    return [c["id"] for c in res["derived"]["checks"] if c["result"] == "FAIL"]


def key_results(res: dict) -> dict:
    """The ``--json`` summary's results: pass/fail counts, the failed checks, per engine
    every check (value, threshold, pass), cost at the target accuracy."""
    d = res["derived"]
    return {"checks": {"pass": d["n_pass"], "fail": d["n_fail"], "not_assessed": d["n_na"],
                       "failed": failed_checks(res)},
            "engines": summary(res),
            "findings_error": (res["runs"].get("findings") or {}).get("error"),
            "energy_balance_target": res["thresholds"]["energy_balance_target"]["value"]}
