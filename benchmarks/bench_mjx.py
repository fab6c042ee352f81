"""Cost per simulated second of the MJX engine beside the C engine: one run, then batches
of 1, 64 and 256 initial conditions.

Case K, model full, paper inertia, RK4, damped, each run at its own default step (the
step rule gives each initial energy its own step; both engines use it).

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
   callback, the sweep's threads path). The cost is the wall
   time of all N runs divided by N x seconds (wall s per simulated s of one run), and
   the process CPU time the same way (XLA may use both cores; the C loop uses one).

Both batch timings are of the whole call (each run's setup included: physics, MJX data).
MJX's compile happens in the first repeat of each width (timed apart as ``compile_s``,
about 10 to 150 s on a loaded CPU); with ``--repeats`` >= 2 the minimum is a compiled
repeat. Each timing is the minimum of ``--repeats`` runs, interleaved between the
engines (the least disturbed by other load on a shared machine); ratios are of timings
taken in this run. On a shared machine the CPU times are the steadier figure.

Run: ``.venv/bin/python benchmarks/bench_mjx.py [--seconds 60] [--repeats 2]
[--sizes 1,64,256]``; prints one JSON object and writes benchmarks/results/mjx.json and
mjx.md.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

from amaps_mj.ambiguity import SweepSpec, parse_vary
from amaps_mj.ambiguity.spec import sample_dt_s
from amaps_mj.engines import mjx, mjx_batch, mujoco_c, mujoco_rollout
from analytic.config import case_config


def timed(fn):
    """(result, wall s, process CPU s) of fn()."""
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w0, time.process_time() - c0


def one_run(cfg, seconds: float, repeats: int) -> dict:
    walls = {"mjx": [], "mujoco": []}
    compile_s = steps = dt = None
    for _ in range(repeats):
        r = mjx.simulate(cfg, "full", t_end_s=seconds)
        compile_s = r.extra_summary["compile_s"] if compile_s is None else compile_s
        walls["mjx"].append(r.wall_s)
        c = mujoco_c.simulate(cfg, "full", dt_s=r.dt_s, t_end_s=seconds)
        walls["mujoco"].append(c.wall_s)
        steps, dt = r.steps, r.dt_s
    out = {"dt_s": dt, "steps": steps, "simulated_s": seconds, "first_compile_s": compile_s,
           "wall_s_per_simulated_s": {k: min(v) / seconds for k, v in walls.items()},
           "us_per_step": {k: 1e6 * min(v) / steps for k, v in walls.items()}}
    out["mjx_over_c"] = (out["wall_s_per_simulated_s"]["mjx"]
                         / out["wall_s_per_simulated_s"]["mujoco"])
    return out


def _rollout(cfgs, seconds: float, sdt: float, nthread: int) -> int:
    """The N runs on rollout threads; returns their total steps."""
    steps = []
    mujoco_rollout.run_batch(((i, c, lambda cols: None) for i, c in enumerate(cfgs)), "full",
                             t_end_s=seconds, sample_dt_s=sdt, nthread=nthread,
                             on_done=lambda key, n: steps.append(n))
    return sum(steps)


def batches(seconds: float, repeats: int, sizes: list[int], nthread: int = 2) -> list[dict]:
    spec = SweepSpec(cfg=case_config("K"), engine="mjx",
                     vary=parse_vary("tilt-direction,theta0"), seed=0)
    rows = []
    for n in sizes:
        cfgs = [spec.run_config(i) for i in range(n)]
        sdt = sample_dt_s(cfgs[0])
        mjx_t, c_t, r_t, compile_s, steps = [], [], [], None, None
        for _ in range(repeats):
            res, wall, cpu = timed(lambda cfgs=cfgs, sdt=sdt, n=n: mjx_batch.run_batch(
                cfgs, "full", t_end_s=seconds, sample_dt_s=sdt, width=n))
            compile_s = res.compile_s if compile_s is None else compile_s
            mjx_t.append((wall, cpu))  # the whole call: setup, (compile,) stepping
            steps = res.steps
            c_runs, wall, cpu = timed(lambda cfgs=cfgs, sdt=sdt: [
                mujoco_c.simulate(c, "full", t_end_s=seconds, sample_dt_s=sdt)
                for c in cfgs])
            c_t.append((wall, cpu))
            assert sum(r.steps for r in c_runs) == steps  # the same steps, same schedule
            r_steps, wall, cpu = timed(lambda cfgs=cfgs, sdt=sdt: _rollout(cfgs, seconds, sdt,
                                                                          nthread))
            r_t.append((wall, cpu))
            assert r_steps == steps
        sim = n * seconds
        m_wall, m_cpu = min(mjx_t)
        c_wall, c_cpu = min(c_t)
        r_wall, r_cpu = min(r_t)
        rows.append({
            "n": n, "simulated_s_per_run": seconds, "steps": steps,
            "mjx_compile_s": compile_s,
            "wall_s_per_simulated_s": {"mjx": m_wall / sim, "mujoco": c_wall / sim,
                                       "rollout": r_wall / sim},
            "cpu_s_per_simulated_s": {"mjx": m_cpu / sim, "mujoco": c_cpu / sim,
                                      "rollout": r_cpu / sim},
            "rollout_threads": nthread,
            "rollout_over_c_wall": r_wall / c_wall, "rollout_over_c_cpu": r_cpu / c_cpu,
            "us_per_run_step": {"mjx": 1e6 * m_wall / steps, "mujoco": 1e6 * c_wall / steps},
            "mjx_over_c_wall": m_wall / c_wall, "mjx_over_c_cpu": m_cpu / c_cpu,
        })
        print(json.dumps(rows[-1]), flush=True)
    return rows


def write_md(res: dict, path: Path) -> None:
    one, v = res["one_run"], res["versions"]
    lines = [
        "# MJX engine benchmark", "",
        f"Case K, ball model, paper inertia, RK4 at each run's default step, damped; "
        f"mujoco-mjx {v.get('mujoco-mjx')}, jax {v.get('jax')}, mujoco {v.get('mujoco')}, "
        f"Python {res['python']}, {res['machine']} CPU (2 shared cores, other jobs "
        f"running); `{res['command']}` (minimum of {res['repeats']} interleaved repeats).",
        "", "## One run (the engines' simulate loops)", "",
        "| engine | us/step | wall s per simulated s |", "|---|---|---|",
        f"| C (mj_step) | {one['us_per_step']['mujoco']:.2f} | "
        f"{one['wall_s_per_simulated_s']['mujoco']:.2e} |",
        f"| MJX | {one['us_per_step']['mjx']:.2f} | "
        f"{one['wall_s_per_simulated_s']['mjx']:.2e} |", "",
        f"MJX / C = {one['mjx_over_c']:.2f}; dt = {one['dt_s'] * 1e3:.3f} ms, "
        f"{one['steps']} steps; first compile {one['first_compile_s']:.1f} s.", "",
        "## Batches of N initial conditions, three paths (MJX: one vmapped batch of width "
        "N; C: the N runs one after another, one process; rollout: the N runs on "
        "mujoco.rollout's C threads in one process)", "",
        "| N | C wall s/sim s | rollout wall s/sim s | MJX wall s/sim s | rollout/C wall | "
        "MJX/C wall | C CPU s/sim s | rollout CPU s/sim s | MJX CPU s/sim s | rollout/C CPU "
        "| MJX/C CPU |", "|---|---|---|---|---|---|---|---|---|---|---|",
        *[f"| {r['n']} | {r['wall_s_per_simulated_s']['mujoco']:.2e} | "
          f"{r['wall_s_per_simulated_s'].get('rollout', float('nan')):.2e} | "
          f"{r['wall_s_per_simulated_s']['mjx']:.2e} | "
          f"{r.get('rollout_over_c_wall', float('nan')):.2f} | {r['mjx_over_c_wall']:.2f} | "
          f"{r['cpu_s_per_simulated_s']['mujoco']:.2e} | "
          f"{r['cpu_s_per_simulated_s'].get('rollout', float('nan')):.2e} | "
          f"{r['cpu_s_per_simulated_s']['mjx']:.2e} | "
          f"{r.get('rollout_over_c_cpu', float('nan')):.2f} | {r['mjx_over_c_cpu']:.2f} |"
          for r in res["batches"]], "",
        "## Batches of N initial conditions (MJX: one vmapped batch of width N; C: the N "
        "runs one after another, one process)", "",
        "Cost = wall (or process CPU) time of all N runs / (N x simulated s per run). "
        "Compile excluded (its own column; the minimum of the repeats is a compiled one); each "
        "run's setup included.", "",
        "| N | MJX wall s/sim s | C wall s/sim s | MJX/C wall | MJX CPU s/sim s | "
        "C CPU s/sim s | MJX/C CPU | MJX us/run-step | C us/run-step | MJX compile s |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in res["batches"]:
        w, c, u = r["wall_s_per_simulated_s"], r["cpu_s_per_simulated_s"], r["us_per_run_step"]
        lines.append(
            f"| {r['n']} | {w['mjx']:.2e} | {w['mujoco']:.2e} | {r['mjx_over_c_wall']:.2f} | "
            f"{c['mjx']:.2e} | {c['mujoco']:.2e} | {r['mjx_over_c_cpu']:.2f} | "
            f"{u['mjx']:.2f} | {u['mujoco']:.2f} | {r['mjx_compile_s']:.1f} |")
    lines += ["", f"{res['batches'][0]['simulated_s_per_run']:g} s of motion per run, "
              "sweep sampling (8 per spin period), no early stop. The C column includes "
              "its per-sample columns and MuJoCo diagnostics (the sweep's run path); MJX "
              "batches compute no columns when nothing asks for them (a sweep asks for "
              "each chunk's).", ""]
    path.write_text("\n".join(lines), encoding="utf-8")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--sizes", default="1,64,256")
    ap.add_argument("--threads", type=int, default=2, help="rollout threads")
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    a = ap.parse_args()
    sizes = [int(x) for x in a.sizes.split(",")]
    out = {"case": "K", "model": "full", "integrator": "RK4", "repeats": a.repeats,
           "command": f"python benchmarks/bench_mjx.py --seconds {a.seconds:g} "
                      f"--repeats {a.repeats} --sizes {a.sizes} --threads {a.threads}",
           "machine": platform.machine(), "python": platform.python_version(),
           "versions": mjx.ENGINE.versions()}
    out["one_run"] = one_run(case_config("K"), a.seconds, a.repeats)
    print(json.dumps(out["one_run"]), flush=True)
    out["batches"] = batches(a.seconds, a.repeats, sizes, a.threads)
    print(json.dumps(out, indent=1))
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "mjx.json").write_text(json.dumps(out, indent=2), encoding="utf-8")
    write_md(out, a.out / "mjx.md")


if __name__ == "__main__":
    main()
