"""Benchmark of MuJoCo sweeps of case K: the sweep step, the paths, the 1000-run target.

1. Baseline: the process pool at the engine's default step (Omega dt 0.01 rad), the
   sweep before the sweep step rule, on the first ``--n-baseline`` runs (its runs per
   second; the full 1000 would take about 10 minutes).
2. Paths on the same ``--n-paths`` runs at the sweep step (amaps_mj.step_size, "Sweep
   step"): the process pool (one Python process per core), MuJoCo's rollout threads in
   one process (amaps_mj.ambiguity.threads), the MJX batch path (a slot, below), and a
   Dask LocalCluster of 2 single-threaded worker processes (its start and the per-run
   overhead over the pool stated). Every path's records are compared run by run with the
   pool's.
3. The target: ``--n`` runs (1000) to a decision on the fastest local path, under 90 s on
   2 cores.
4. The sweep answer does not depend on the step: the same ``--n`` runs at a step 4 times
   smaller; P(+z) with 95 % Wilson intervals (must overlap) and the fraction of runs
   whose sense changes (past the crossing the sense of one run depends on the last
   digits, docs/model.md: a large fraction is expected; the statistic must agree, the
   runs need not).

Every figure comes from this one run; ratios are against the baseline measured here. The
machine is shared: its load average is recorded at the start and the end.

Run: ``.venv/bin/python benchmarks/bench_sweeps.py [--n 1000 --n-paths 256]`` (about
10 min on 2 free cores); writes benchmarks/results/sweeps.json and .md.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from collections.abc import Callable
from pathlib import Path

import mujoco

from amaps_mj import ambiguity as amb
from amaps_mj import step_size
from amaps_mj.ambiguity import runner
from analytic.config import case_config

CASE = "K"
VARY = "tilt-direction"
TARGET_S = 90.0
TARGET_N = 1000

PathFn = Callable[[amb.SweepSpec, list[int], int], list[dict]]
"""A sweep path: (spec, run indices, cores) -> the runs' records (the format of
:func:`amaps_mj.ambiguity.runner.record`), in any order."""

# ---------------------------------------------------------------- MJX batch path
def _mjx_batch_path(spec, indices, cores):
    """The same runs on the MJX engine as batches (:func:`amaps_mj.ambiguity.
    run_as_batches`, jax.vmap in one process; ``cores`` does not apply: XLA uses them)."""
    import dataclasses

    return amb.run_as_batches(dataclasses.replace(spec, engine="mjx"), indices)


def _mjx_available() -> bool:
    from amaps_mj.engines import registry

    return registry["mjx"].available()


MJX_BATCH_PATH: PathFn | None = _mjx_batch_path if _mjx_available() else None
"""None (the row says so) when the [mjx] extra is not installed."""


def pool_path(spec, indices, cores):
    return amb.run_sweep(spec, len(indices), workers=cores)["records"]


def threads_path(spec, indices, cores):
    return amb.run_sweep(spec, len(indices), workers=cores, threads=True)["records"]


def make_dask_path(info: dict) -> PathFn:
    """A Dask LocalCluster of ``cores`` worker processes with one thread each; its start
    (processes, imports, a warm-up run per worker) goes to ``info``, not into the sweep."""
    def dask_path(spec, indices, cores):
        from distributed import LocalCluster

        t0 = time.perf_counter()
        with LocalCluster(n_workers=cores, threads_per_worker=1, processes=True,
                          protocol="tcp", host="127.0.0.1", dashboard_address=None) as cl:
            warm = amb.SweepSpec(cfg=spec.cfg, engine=spec.engine, vary=spec.vary,
                                 seed=spec.seed + 1, cap_s=60.0)
            amb.run_sweep(warm, cores, scheduler=cl.scheduler_address)
            info["start_s"] = time.perf_counter() - t0
            t1 = time.perf_counter()
            recs = amb.run_sweep(spec, len(indices), scheduler=cl.scheduler_address)
            info["sweep_s"] = time.perf_counter() - t1
        return recs["records"]
    return dask_path


def _cpu_s() -> float:
    """CPU time of this process (all threads) and of its waited-for children, s."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def timed(fn: PathFn, spec, n: int, cores: int, info: dict | None = None) -> dict:
    """Wall and CPU time of a path on runs 0..n-1. CPU per run is what the load of other
    jobs does not change: ``projected_wall_s`` = n x CPU per run / cores is the wall time
    on free cores (the pool's workers count once the pool has joined them; a path that
    reports its own sweep time in ``info["sweep_s"]`` (Dask) has no CPU figure)."""
    t0, c0 = time.perf_counter(), _cpu_s()
    recs = sorted(fn(spec, list(range(n)), cores), key=lambda r: r["i"])
    wall, cpu = time.perf_counter() - t0, _cpu_s() - c0
    if info is not None and "sweep_s" in info:
        wall, cpu = info["sweep_s"], None
    s = amb.summarize(recs)
    return {"n": n, "wall_s": wall, "runs_per_s": n / wall, "records": recs,
            "cpu_s_per_run": None if cpu is None else cpu / n,
            "projected_wall_s": None if cpu is None else cpu / cores,
            "projected_runs_per_s": None if cpu is None else n * cores / cpu,
            **{k: s[k] for k in ("plus_z", "minus_z", "undecided", "p_plus", "ci95")}}


def same_records(a: list[dict], b: list[dict]) -> int:
    strip = [{k: v for k, v in r.items() if k != "wall_s"} for r in b]
    by_i = {r["i"]: r for r in strip}
    return sum({k: v for k, v in r.items() if k != "wall_s"} == by_i.get(r["i"]) for r in a)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=TARGET_N, help="runs of the target and step check")
    ap.add_argument("--n-paths", type=int, default=256, help="runs of the path comparison")
    ap.add_argument("--n-baseline", type=int, default=16, help="runs of the baseline")
    ap.add_argument("--cores", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    args = ap.parse_args()
    cfg = case_config(CASE)
    vary = amb.parse_vary(VARY)
    load0 = os.getloadavg()
    spec = amb.SweepSpec(cfg=cfg, engine="mujoco", vary=vary, seed=0)
    dt_sweep = runner.default_step_s(cfg, spec)
    base_spec = amb.SweepSpec(cfg=cfg, engine="mujoco", vary=vary, seed=0,
                              step_rule="default")
    dt_default = runner.default_step_s(cfg, base_spec)
    small_spec = amb.SweepSpec(cfg=cfg, engine="mujoco", vary=vary, seed=0,
                               dt_s=dt_sweep / 4.0)
    print(f"case {CASE}: sweep step {dt_sweep:.5f} s, default {dt_default:.5f} s, "
          f"load {load0}", flush=True)

    from amaps_mj.damping import native_callback

    native_callback()  # numba load/compile outside every timing
    amb.run_sweep(amb.SweepSpec(cfg=cfg, engine="mujoco", vary=vary, seed=99, cap_s=60.0),
                  2, workers=1)

    base = timed(pool_path, base_spec, args.n_baseline, args.cores)
    print(f"baseline pool, default step: {base['runs_per_s']:.3f} runs/s", flush=True)

    dask_info: dict = {}
    paths: list[tuple[str, str, PathFn | None]] = [
        ("mujoco", "process pool", pool_path),
        ("mujoco", "rollout threads", threads_path),
        ("mjx", "MJX batch (vmap)", MJX_BATCH_PATH),
        ("mujoco", "Dask LocalCluster", make_dask_path(dask_info)),
    ]
    rows = []
    pool_recs = None
    for engine, name, fn in paths:
        if fn is None:
            rows.append({"engine": engine, "path": name, "plugged_in": False})
            print(f"{name}: not available (pip install 'amaps-mj[mjx]')", flush=True)
            continue
        r = timed(fn, spec, args.n_paths, args.cores,
                  dask_info if name == "Dask LocalCluster" else None)
        if pool_recs is None:
            pool_recs = r["records"]
        r["same_records_as_pool"] = same_records(r["records"], pool_recs)
        rows.append({"engine": engine, "path": name, "plugged_in": True, **r})
        print(f"{name}: {r['runs_per_s']:.2f} runs/s, P(+z) {r['p_plus']:.3f}, same records "
              f"as pool {r['same_records_as_pool']}/{args.n_paths}", flush=True)
    pool_row = rows[0]
    for r in rows:
        if r.get("plugged_in"):
            r["vs_baseline"] = r["runs_per_s"] / base["runs_per_s"]
            r["vs_pool_sweep_step"] = r["runs_per_s"] / pool_row["runs_per_s"]
    dask_row = rows[3]
    if dask_row.get("plugged_in"):
        dask_info["per_run_overhead_s"] = (dask_info["sweep_s"] - pool_row["wall_s"]) / \
            args.n_paths
        dask_info["per_run_pool_s"] = pool_row["wall_s"] / args.n_paths

    fastest = max((r for r in rows if r.get("plugged_in") and r["path"] != "Dask LocalCluster"
                   and r["engine"] == "mujoco"), key=lambda r: r["runs_per_s"])
    fn = {"process pool": pool_path, "rollout threads": threads_path}[fastest["path"]]
    target = timed(fn, spec, args.n, args.cores)
    target["path"] = fastest["path"]
    target["pass"] = target["wall_s"] < TARGET_S
    target["pass_projected"] = target["projected_wall_s"] < TARGET_S
    print(f"target: {args.n} runs on {fastest['path']} in {target['wall_s']:.1f} s "
          f"({'PASS' if target['pass'] else 'FAIL'} < {TARGET_S:g} s)", flush=True)
    small = timed(fn, small_spec, args.n, args.cores)
    agree = amb.agreement(target["records"], small["records"])
    overlap = amb.intervals_overlap(target, small)
    print(f"step/4: P(+z) {small['p_plus']:.3f} vs {target['p_plus']:.3f}, overlap "
          f"{overlap}, changed {agree['changed_fraction']}", flush=True)
    load1 = os.getloadavg()

    def clean(r):
        return {k: v for k, v in r.items() if k != "records"}

    res = {
        "case": CASE, "vary": VARY, "cores": args.cores, "cpu_count": os.cpu_count(),
        "loadavg_start": load0, "loadavg_end": load1, "mujoco": mujoco.__version__,
        "python": platform.python_version(),
        "dt_sweep_s": dt_sweep, "dt_default_s": dt_default, "dt_small_s": dt_sweep / 4,
        "sweep_omega_dt_rad": step_size.sweep_omega_dt_rad("RK4", spec.cap_s),
        "bounds": {"energy_balance": step_size.SWEEP_ENERGY_BALANCE_MAX,
                   "h_drift": step_size.SWEEP_H_DRIFT_MAX},
        "baseline": {"path": "process pool", "step": "default", **clean(base)},
        "paths": [clean(r) for r in rows], "dask": dask_info,
        "target": {"n": args.n, "limit_s": TARGET_S, **clean(target),
                   "vs_baseline": target["runs_per_s"] / base["runs_per_s"]},
        "step_check": {"dt_s": [dt_sweep, dt_sweep / 4], "sweep_step": clean(target),
                       "quarter_step": clean(small), "intervals_overlap": overlap,
                       **agree},
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "sweeps.json").write_text(json.dumps(res, indent=2) + "\n")
    (args.out / "sweeps.md").write_text(render(res))
    print(render(res))
    print(f"wrote {args.out / 'sweeps.json'} and {args.out / 'sweeps.md'}")


def rerender(out: Path) -> None:
    """Write sweeps.md again from sweeps.json (the text changed, the numbers did not)."""
    (out / "sweeps.md").write_text(render(json.loads((out / "sweeps.json").read_text())))


def _f(x, nd: int) -> str:
    return "" if x is None else f"{x:.{nd}f}"


def _same(r) -> str:
    """The records column: run-by-run equality with the pool's runs means something for
    the C engine's paths only (another engine's decision times differ in the last digits
    while its statistic agrees)."""
    if r["engine"] != "mujoco":
        return "n/a (another engine: compare P(+z))"
    return f"{r['same_records_as_pool']}/{r['n']}"


def _ms(r) -> str:
    return "" if r.get("cpu_s_per_run") is None else f"{r['cpu_s_per_run'] * 1e3:.0f}"


def _ci(r) -> str:
    return f"{r['p_plus']:.3f} [{r['ci95'][0]:.3f}, {r['ci95'][1]:.3f}]"


def render(res: dict) -> str:
    b, t, sc, d = res["baseline"], res["target"], res["step_check"], res["dask"]
    L = [
        f"# MuJoCo sweeps of case {res['case']}",
        "",
        f"Case {res['case']}, ball model, RK4, `--vary {res['vary']}`, seed 0, cap 5 h, 10 "
        f"decision cycles; MuJoCo {res['mujoco']}, Python {res['python']}; "
        f"`python benchmarks/bench_sweeps.py` (`make bench`), {res['cores']} cores of "
        f"{res['cpu_count']}, shared: load average {res['loadavg_start'][0]:.1f} at the "
        f"start, {res['loadavg_end'][0]:.1f} at the end (a load above {res['cores']} means "
        "other jobs took part of the cores: every rate here is a lower bound).",
        "",
        f"Sweep step (amaps_mj.step_size, \"Sweep step\"): Omega dt <= "
        f"{res['sweep_omega_dt_rad']:.3f} rad for energy balance and |h| drift under "
        f"{res['bounds']['energy_balance']:g} and {res['bounds']['h_drift']:g} over the "
        f"cap, dt = {res['dt_sweep_s']:.4f} s here; the engine's default "
        f"{res['dt_default_s'] * 1e3:.2f} ms.",
        "",
        f"## Paths ({res['paths'][0]['n']} runs, the same on every path, sweep step)",
        "",
        "| engine | path | runs | wall s | runs/s | vs baseline | vs pool | CPU ms/run | "
        "runs/s on free cores | P(+z) [95 % Wilson] | records = pool's |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
        f"| mujoco | process pool, default step (baseline) | {b['n']} | {b['wall_s']:.1f} | "
        f"{b['runs_per_s']:.3f} | 1 | | {_ms(b)} | {_f(b['projected_runs_per_s'], 3)} | "
        f"{_ci(b)} | |",
    ]
    for r in res["paths"]:
        if not r.get("plugged_in"):
            L.append(f"| {r['engine']} | {r['path']} | | | | | | | "
                     "| not run: the [mjx] extra was not installed | |")
            continue
        L.append(f"| {r['engine']} | {r['path']} | {r['n']} | {r['wall_s']:.1f} | "
                 f"{r['runs_per_s']:.2f} | {r['vs_baseline']:.1f} | "
                 f"{r['vs_pool_sweep_step']:.2f} | {_ms(r)} | "
                 f"{_f(r['projected_runs_per_s'], 2)} | {_ci(r)} | "
                 f"{_same(r)} |")
    L += ["", "Runs per second are measured wall; CPU ms per run (this process's threads "
          "and the pool's joined workers) is what other jobs on the machine do not change, "
          "so runs/s on free cores = cores / CPU per run projects the wall time without "
          "them. The pool's CPU includes each run's model build and MuJoCo's own "
          "diagnostics per sample, which the threads path does not compute; the threads "
          "path's Python between chunks (columns, decisions: about 5 % of its CPU, "
          "amaps_mj/engines/mujoco_rollout.py) runs while its C threads wait, so its "
          "free-core wall is about that much above the projection.", ""]
    if d:
        L += [f"Dask: the cluster (2 worker processes, 1 thread each) took {d['start_s']:.1f} s "
              f"to start and warm up (not in its row); over the pool its sweep costs "
              f"{d['per_run_overhead_s'] * 1e3:+.1f} ms per run (pool "
              f"{d['per_run_pool_s'] * 1e3:.0f} ms per run of 2-core wall), the "
              "scheduling and transfer of the distributed path.", ""]
    L += [
        f"## Target: {t['n']} runs to a decision in under {t['limit_s']:g} s",
        "",
        f"{t['path']}: {t['wall_s']:.1f} s, {t['runs_per_s']:.2f} runs/s "
        f"({t['vs_baseline']:.1f} times the baseline), P(+z) = {_ci(t)}, "
        f"{t['undecided']} undecided: {'PASS' if t['pass'] else 'FAIL'} as measured; "
        f"CPU {t['cpu_s_per_run'] * 1e3:.0f} ms per run, so {t['projected_wall_s']:.1f} s "
        f"on {res['cores']} free cores: {'PASS' if t['pass_projected'] else 'FAIL'}.",
        "",
        "## The answer does not depend on the step",
        "",
        "| step s | n | P(+z) [95 % Wilson] | undecided | wall s |",
        "|---|---|---|---|---|",
    ]
    for dt, r in zip(sc["dt_s"], (sc["sweep_step"], sc["quarter_step"]), strict=True):
        L.append(f"| {dt:.5f} | {r['n']} | {_ci(r)} | {r['undecided']} | {r['wall_s']:.1f} |")
    L += [
        "",
        f"Intervals overlap: {'yes' if sc['intervals_overlap'] else 'NO'}. Runs decided at "
        f"both steps: {sc['both_decided']}; sense changed with the step in {sc['changed']} "
        f"({100 * sc['changed_fraction']:.1f} %). Past the first separatrix crossing the "
        "sense of one run depends on the last digits of its integration (docs/model.md, "
        "the ambiguity), so a large changed fraction is expected: the runs are not "
        "reproduced across steps, the statistic is.",
        "",
    ]
    return "\n".join(L)


if __name__ == "__main__":
    main()
