"""Cost per simulated second of the MJX and Warp engines beside the C engine and
mujoco.rollout: one run, then batches of 1, 64 and 256 initial conditions, all measured
in one run of this script.

Case K, model full, paper inertia, RK4, damped, each run at its own default step (the
step rule gives each initial energy its own step; every engine uses it).

1. One run (the default sampling): the engines' own ``simulate`` loops (columns
   included), ``--seconds`` of motion.
2. Batches: N initial conditions of a sweep (``SweepSpec`` of case K varying the tilt
   direction and theta0 over their default ranges, seed 0; the sweep's sampling, 8 per
   spin period), ``--seconds`` of motion each, no early stop (so the cost is per
   simulated second). MJX: :func:`amaps_mj.engines.mjx_batch.run_batch` with all N in
   one batch (width N; ``jax.vmap``); C: ``mujoco_c.simulate`` of the N runs one after
   another in this process (the sweep's single-run path, one core); rollout: the same N
   runs on ``mujoco.rollout``'s C threads in this process
   (:func:`amaps_mj.engines.mujoco_rollout.run_batch`, ``--threads`` threads, the native
   callback, the sweep's threads path); Warp:
   :func:`amaps_mj.engines.warp_batch.run_batch` with all N in the N worlds of one
   MuJoCo Warp data (``nworld`` = N, float32, the CPU here), ``--warp-seconds`` of
   motion each (default ``--seconds``). The cost is the wall
   time of all N runs divided by N x seconds (wall s per simulated s of one run), and
   the process CPU time the same way (XLA may use both cores; the C loop uses one).

An engine whose extra is not installed ([mjx]: mujoco-mjx and jax; [warp]: mujoco-warp
and warp-lang) is skipped, the reason written in place of its rows.

Both batch timings are of the whole call (each run's setup included: physics, MJX data).
MJX's compile happens in the first repeat of each width (timed apart as ``compile_s``,
about 10 to 150 s on a loaded CPU; Warp's kernels are compiled once per machine and
loaded from its cache, ``compile_s`` the load); with ``--repeats`` >= 2 the minimum is a compiled
repeat. Each timing is the minimum of ``--repeats`` runs, interleaved between the
engines (the least disturbed by other load on a shared machine); ratios are of timings
taken in this run. On a shared machine the CPU times are the steadier figure.

Run: ``.venv/bin/python benchmarks/bench_mjx.py [--seconds 60] [--warp-seconds S]
[--repeats 2] [--sizes 1,64,256]``; prints one JSON object and writes
benchmarks/results/mjx.json and mjx.md.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

from amaps_mj.ambiguity import SweepSpec, parse_vary
from amaps_mj.ambiguity.spec import sample_dt_s
from amaps_mj.engines import mjx, mjx_batch, mujoco_c, mujoco_rollout, warp, warp_batch
from analytic.config import case_config


def skipped(engine) -> str | None:
    """Why an engine is not measured here (None: it is)."""
    if engine.available():
        return None
    return f"not measured: the {engine.name} engine is not installed ({engine.install_hint})"


def timed(fn):
    """(result, wall s, process CPU s) of fn()."""
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w0, time.process_time() - c0


def one_run(cfg, seconds: float, repeats: int, warp_seconds: float) -> dict:
    walls = {"mujoco": []}
    use_mjx, use_warp = skipped(mjx.ENGINE) is None, skipped(warp.ENGINE) is None
    if use_mjx:
        walls["mjx"] = []
    if use_warp:
        walls["warp"] = []
    compile_s = {}
    c_dt = None
    sim = {"mujoco": seconds, "mjx": seconds, "warp": warp_seconds}
    steps = {}
    for _ in range(repeats):
        if use_mjx:
            r = mjx.simulate(cfg, "full", t_end_s=seconds)
            compile_s.setdefault("mjx", r.extra_summary["compile_s"])
            walls["mjx"].append(r.wall_s)
            steps["mjx"] = r.steps
        if use_warp:
            r = warp.simulate(cfg, "full", t_end_s=warp_seconds)
            compile_s.setdefault("warp", r.extra_summary["compile_s"])
            walls["warp"].append(r.wall_s)
            steps["warp"] = r.steps
        c = mujoco_c.simulate(cfg, "full", t_end_s=seconds)
        walls["mujoco"].append(c.wall_s)
        steps["mujoco"], c_dt = c.steps, c.dt_s
    out = {"dt_s": c_dt, "steps": steps["mujoco"], "simulated_s": seconds,
           "warp_simulated_s": warp_seconds if use_warp else None,
           "first_compile_s": compile_s.get("mjx"), "warp_first_compile_s":
           compile_s.get("warp"),
           "wall_s_per_simulated_s": {k: min(v) / sim[k] for k, v in walls.items()},
           "us_per_step": {k: 1e6 * min(v) / steps[k] for k, v in walls.items()},
           "skipped": {e.name: skipped(e) for e in (mjx.ENGINE, warp.ENGINE) if skipped(e)}}
    w = out["wall_s_per_simulated_s"]
    out["mjx_over_c"] = w["mjx"] / w["mujoco"] if use_mjx else None
    out["warp_over_c"] = w["warp"] / w["mujoco"] if use_warp else None
    return out


def _rollout(cfgs, seconds: float, sdt: float, nthread: int) -> int:
    """The N runs on rollout threads; returns their total steps."""
    steps = []
    mujoco_rollout.run_batch(((i, c, lambda cols: None) for i, c in enumerate(cfgs)), "full",
                             t_end_s=seconds, sample_dt_s=sdt, nthread=nthread,
                             on_done=lambda key, n: steps.append(n))
    return sum(steps)


def batches(seconds: float, repeats: int, sizes: list[int], nthread: int = 2,
            warp_seconds: float | None = None) -> list[dict]:
    warp_seconds = seconds if warp_seconds is None else warp_seconds
    use_mjx, use_warp = skipped(mjx.ENGINE) is None, skipped(warp.ENGINE) is None
    spec = SweepSpec(cfg=case_config("K"), engine="mujoco",
                     vary=parse_vary("tilt-direction,theta0"), seed=0)
    rows = []
    for n in sizes:
        cfgs = [spec.run_config(i) for i in range(n)]
        sdt = sample_dt_s(cfgs[0])
        t = {"mujoco": [], "rollout": []}
        if use_mjx:
            t["mjx"] = []
        if use_warp:
            t["warp"] = []
        compile_s, steps, mjx_steps, warp_steps = {}, None, None, None
        for _ in range(repeats):
            if use_mjx:
                res, wall, cpu = timed(lambda cfgs=cfgs, sdt=sdt, n=n: mjx_batch.run_batch(
                    cfgs, "full", t_end_s=seconds, sample_dt_s=sdt, width=n))
                compile_s.setdefault("mjx", res.compile_s)
                t["mjx"].append((wall, cpu))  # the whole call: setup, (compile,) stepping
                mjx_steps = res.steps
            if use_warp:
                res, wall, cpu = timed(lambda cfgs=cfgs, sdt=sdt, n=n: warp_batch.run_batch(
                    cfgs, "full", t_end_s=warp_seconds, sample_dt_s=sdt, width=n))
                compile_s.setdefault("warp", res.compile_s)
                t["warp"].append((wall, cpu))
                warp_steps = res.steps
            c_runs, wall, cpu = timed(lambda cfgs=cfgs, sdt=sdt: [
                mujoco_c.simulate(c, "full", t_end_s=seconds, sample_dt_s=sdt)
                for c in cfgs])
            t["mujoco"].append((wall, cpu))
            steps = sum(r.steps for r in c_runs)
            assert mjx_steps in (None, steps)  # the same steps, same schedule
            r_steps, wall, cpu = timed(lambda cfgs=cfgs, sdt=sdt: _rollout(cfgs, seconds, sdt,
                                                                          nthread))
            t["rollout"].append((wall, cpu))
            assert r_steps == steps
            if use_warp and warp_seconds == seconds:
                assert warp_steps == steps
        sim = {k: n * (warp_seconds if k == "warp" else seconds) for k in t}
        best = {k: min(v) for k, v in t.items()}
        wall = {k: best[k][0] / sim[k] for k in t}
        cpu = {k: best[k][1] / sim[k] for k in t}
        row = {
            "n": n, "simulated_s_per_run": seconds, "steps": steps,
            "mjx_compile_s": compile_s.get("mjx"),
            "wall_s_per_simulated_s": wall, "cpu_s_per_simulated_s": cpu,
            "rollout_threads": nthread,
            "rollout_over_c_wall": wall["rollout"] / wall["mujoco"],
            "rollout_over_c_cpu": cpu["rollout"] / cpu["mujoco"],
            "us_per_run_step": {"mujoco": 1e6 * best["mujoco"][0] / steps},
        }
        if use_mjx:
            row["us_per_run_step"]["mjx"] = 1e6 * best["mjx"][0] / steps
            row["mjx_over_c_wall"] = wall["mjx"] / wall["mujoco"]
            row["mjx_over_c_cpu"] = cpu["mjx"] / cpu["mujoco"]
        if use_warp:
            row.update({"warp_simulated_s_per_run": warp_seconds, "warp_steps": warp_steps,
                        "warp_compile_s": compile_s["warp"],
                        "warp_over_c_wall": wall["warp"] / wall["mujoco"],
                        "warp_over_c_cpu": cpu["warp"] / cpu["mujoco"]})
            row["us_per_run_step"]["warp"] = 1e6 * best["warp"][0] / warp_steps
        rows.append(row)
        print(json.dumps(rows[-1]), flush=True)
    return rows


def _cell(r: dict, k: str) -> str:
    """wall (CPU) s per simulated s of one run, or a dash for an engine not measured."""
    w, c = r["wall_s_per_simulated_s"], r["cpu_s_per_simulated_s"]
    return f"{w[k]:.2e} ({c[k]:.2e})" if k in w else "-"


def _against_c_table(b: list[dict], key: str, name: str, setup: str,
                     setup_digits: int) -> list[str]:
    """The table lines of one batch engine (``key`` in the rows, ``name`` in the header)
    against the C engine: wall and CPU s per simulated s, their ratios, us per run-step
    and the engine's one-off setup (``setup``: its compile or kernel load, s)."""
    lines = [f"| N | {name} wall s/sim s | C wall s/sim s | {name}/C wall | "
             f"{name} CPU s/sim s | C CPU s/sim s | {name}/C CPU | {name} us/run-step | "
             f"C us/run-step | {name} {setup} |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in b:
        w, c, u = (r["wall_s_per_simulated_s"], r["cpu_s_per_simulated_s"],
                   r["us_per_run_step"])
        lines.append(
            f"| {r['n']} | {w[key]:.2e} | {w['mujoco']:.2e} | "
            f"{r[f'{key}_over_c_wall']:.2f} | {c[key]:.2e} | {c['mujoco']:.2e} | "
            f"{r[f'{key}_over_c_cpu']:.2f} | {u[key]:.2f} | {u['mujoco']:.2f} | "
            f"{r[f'{key}_compile_s']:.{setup_digits}f} |")
    return [*lines, ""]


def write_md(res: dict, path: Path) -> None:
    one, v, b = res["one_run"], res["versions"], res["batches"]
    skips = one["skipped"]
    warp_s = one.get("warp_simulated_s")
    lines = [
        "# MJX and Warp engine benchmark", "",
        f"Case K, ball model, paper inertia, RK4 at each run's default step, damped; "
        f"mujoco {v.get('mujoco')}, mujoco-mjx {v.get('mujoco-mjx', '-')}, jax "
        f"{v.get('jax', '-')}, mujoco-warp {v.get('mujoco-warp', '-')}, warp-lang "
        f"{v.get('warp-lang', '-')} (float32, CPU), "
        f"Python {res['python']}, {res['machine']} CPU (2 shared cores, other jobs "
        f"running); `{res['command']}` (minimum of {res['repeats']} interleaved repeats, "
        "all rows measured in this one run).", "",
        *[f"- {s}" for s in skips.values()], *([""] if skips else []),
        "## Cost per simulated second of one run, N initial conditions", "",
        "Wall s per simulated s of one run (process CPU s in brackets): the wall (CPU) time "
        "of all N runs / (N x simulated s per run). C: the N runs one after another, one "
        f"process; rollout: mujoco.rollout's C threads ({b[0]['rollout_threads']}); MJX: "
        "one vmapped batch of width N; Warp: the N worlds of one MuJoCo Warp data "
        "(nworld = N). Compiles excluded, each run's setup included.", "",
        "| N | C | rollout | MJX | Warp |", "|---|---|---|---|---|",
        *[f"| {r['n']} | {_cell(r, 'mujoco')} | {_cell(r, 'rollout')} | {_cell(r, 'mjx')} | "
          f"{_cell(r, 'warp')} |" for r in b], "",
        f"{b[0]['simulated_s_per_run']:g} s of motion per run"
        + (f" ({warp_s:g} s for Warp: the cost per simulated second is still comparable)"
           if warp_s is not None and warp_s != b[0]['simulated_s_per_run'] else "")
        + ", sweep sampling (8 per spin period), no early stop.", "",
        "## One run (the engines' simulate loops)", "",
        "| engine | us/step | wall s per simulated s |", "|---|---|---|",
        *[f"| {name} | {one['us_per_step'][k]:.2f} | {one['wall_s_per_simulated_s'][k]:.2e} |"
          for k, name in (("mujoco", "C (mj_step)"), ("mjx", "MJX"), ("warp", "Warp"))
          if k in one["us_per_step"]], "",
        f"dt = {one['dt_s'] * 1e3:.3f} ms, {one['steps']} C steps"
        + (f"; MJX / C = {one['mjx_over_c']:.2f}, first compile "
           f"{one['first_compile_s']:.1f} s" if one.get("mjx_over_c") else "")
        + (f"; Warp / C = {one['warp_over_c']:.2f} ({warp_s:g} s), kernel load "
           f"{one['warp_first_compile_s']:.1f} s" if one.get("warp_over_c") else "")
        + ".", "",
    ]
    if "mjx" in skips:
        lines += ["## MJX batches", "", skips["mjx"], ""]
    else:
        lines += [
            "## Batches of N initial conditions, three paths (MJX: one vmapped batch of "
            "width N; C: the N runs one after another, one process; rollout: the N runs on "
            "mujoco.rollout's C threads in one process)", "",
            "| N | C wall s/sim s | rollout wall s/sim s | MJX wall s/sim s | rollout/C wall | "
            "MJX/C wall | C CPU s/sim s | rollout CPU s/sim s | MJX CPU s/sim s | rollout/C "
            "CPU | MJX/C CPU |", "|---|---|---|---|---|---|---|---|---|---|---|",
            *[f"| {r['n']} | {r['wall_s_per_simulated_s']['mujoco']:.2e} | "
              f"{r['wall_s_per_simulated_s']['rollout']:.2e} | "
              f"{r['wall_s_per_simulated_s']['mjx']:.2e} | "
              f"{r['rollout_over_c_wall']:.2f} | {r['mjx_over_c_wall']:.2f} | "
              f"{r['cpu_s_per_simulated_s']['mujoco']:.2e} | "
              f"{r['cpu_s_per_simulated_s']['rollout']:.2e} | "
              f"{r['cpu_s_per_simulated_s']['mjx']:.2e} | "
              f"{r['rollout_over_c_cpu']:.2f} | {r['mjx_over_c_cpu']:.2f} |" for r in b], "",
            "## Batches of N initial conditions (MJX: one vmapped batch of width N; C: the N "
            "runs one after another, one process)", "",
            "Cost = wall (or process CPU) time of all N runs / (N x simulated s per run). "
            "Compile excluded (its own column; the minimum of the repeats is a compiled one); "
            "each run's setup included.", "",
            *_against_c_table(b, "mjx", "MJX", "compile s", 1),
        ]
    if "warp" in skips:
        lines += ["## Warp batches", "", skips["warp"], ""]
    else:
        lines += [
            "## Batches of N initial conditions (Warp: the N worlds of one MuJoCo Warp data; "
            "C: the N runs one after another, one process)", "",
            "Cost as above; us/run-step: wall time / (N x steps of a run). The kernel "
            "load: Warp's kernels come from its cache (compiled once per machine).", "",
            *_against_c_table(b, "warp", "Warp", "load s", 3),
        ]
    lines += ["The C column includes its per-sample columns and MuJoCo diagnostics (the "
              "sweep's run path); MJX and Warp batches compute no columns when nothing asks "
              "for them (a sweep asks for each chunk's).", ""]
    path.write_text("\n".join(lines), encoding="utf-8")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--warp-seconds", type=float, default=None,
                    help="seconds of motion of the Warp runs (default --seconds)")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--sizes", default="1,64,256")
    ap.add_argument("--threads", type=int, default=2, help="rollout threads")
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    a = ap.parse_args()
    sizes = [int(x) for x in a.sizes.split(",")]
    warp_s = a.seconds if a.warp_seconds is None else a.warp_seconds
    out = {"case": "K", "model": "full", "integrator": "RK4", "repeats": a.repeats,
           "command": f"python benchmarks/bench_mjx.py --seconds {a.seconds:g} "
                      + (f"--warp-seconds {warp_s:g} " if warp_s != a.seconds else "")
                      + f"--repeats {a.repeats} --sizes {a.sizes} --threads {a.threads}",
           "machine": platform.machine(), "python": platform.python_version(),
           "versions": mjx.ENGINE.versions() | warp.ENGINE.versions()}
    out["one_run"] = one_run(case_config("K"), a.seconds, a.repeats, warp_s)
    print(json.dumps(out["one_run"]), flush=True)
    out["batches"] = batches(a.seconds, a.repeats, sizes, a.threads, warp_s)
    print(json.dumps(out, indent=1))
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "mjx.json").write_text(json.dumps(out, indent=2), encoding="utf-8")
    write_md(out, a.out / "mjx.md")


if __name__ == "__main__":
    main()
