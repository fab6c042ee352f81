"""Per-step cost of the Blasius damping callback: native cfunc vs none vs Python callable.

Run:  .venv/bin/python benchmarks/bench_callback.py [--steps N] [--repeats R]

The model is the project's ball-jointed AMAPS assembly of case K (4 dofs). The steps
run in MuJoCo's own C loop (``mj_step(m, d, nstep=N)``), so the figures are the
engine's cost per step, without Python loop overhead; each variant is timed
``repeats`` times, interleaved with the others, and the minimum is reported (least
disturbed by other load on a shared machine). Target (the project's): native overhead at
most 5 % over no callback. The timing itself is bench_mujoco.per_step_costs, which
the MuJoCo benchmark also reports (for RK4); this script adds Euler beside it.
"""

from __future__ import annotations

import argparse

import mujoco
from bench_mujoco import per_step_costs

from analytic.config import case_config


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=5000, help="steps per timing")
    ap.add_argument("--repeats", type=int, default=25, help="timings per variant (min kept)")
    args = ap.parse_args()
    cfg = case_config("K")
    print(f"mujoco {mujoco.__version__}; case K ball model, 4 dofs; "
          f"{args.steps} steps x {args.repeats} repeats, min per variant (C loop)")
    print(f"{'integrator':<10} {'dt s':>9} {'none us':>9} {'native us':>10} {'python us':>10} "
          f"{'native/none':>12} {'python/none':>12}")
    for integ in ("RK4", "Euler"):
        b = per_step_costs(cfg, args.steps, args.repeats, integrator=integ)
        us = b["us_per_step"]
        print(f"{integ:<10} {b['dt_s']:9.3g} {us['none']:9.3f} {us['native']:10.3f} "
              f"{us['python']:10.3f} {us['native'] / us['none']:12.3f} "
              f"{us['python'] / us['none']:12.3f}")
    print("target: native/none <= 1.05")


if __name__ == "__main__":
    main()
