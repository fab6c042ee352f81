"""Cost per simulated second of the MJX engine beside the C engine, one initial condition.

Case K, model full, RK4 at the default step (the same for both engines), damped, the
default sampling, ``--seconds`` of motion per run; the engines' own ``simulate`` loops
(columns included). MJX's compile is timed apart (``compile_s``, the first call of a
process) and not counted in the run's wall time. Each timing is the minimum of
``--repeats`` runs, interleaved (the least disturbed by other load on a shared machine).
Batches of initial conditions (``jax.vmap``) are not measured here yet.

Run: ``.venv/bin/python benchmarks/bench_mjx.py [--seconds 120] [--repeats 3]``; prints one
JSON object.
"""

from __future__ import annotations

import argparse
import json
import platform

from amaps_mj.engines import mjx, mujoco_c
from analytic.config import case_config


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=120.0)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    cfg = case_config("K")
    walls = {"mjx": [], "mujoco": []}
    compile_s = None
    steps = dt = None
    for _ in range(a.repeats):
        r = mjx.simulate(cfg, "full", t_end_s=a.seconds)
        compile_s = r.extra_summary["compile_s"] if compile_s is None else compile_s
        walls["mjx"].append(r.wall_s)
        c = mujoco_c.simulate(cfg, "full", dt_s=r.dt_s, t_end_s=a.seconds)
        walls["mujoco"].append(c.wall_s)
        steps, dt = r.steps, r.dt_s
    out = {
        "case": "K", "model": "full", "integrator": "RK4", "dt_s": dt, "steps": steps,
        "simulated_s": a.seconds, "first_compile_s": compile_s,
        "wall_s_per_simulated_s": {k: min(v) / a.seconds for k, v in walls.items()},
        "us_per_step": {k: 1e6 * min(v) / steps for k, v in walls.items()},
        "machine": platform.machine(), "python": platform.python_version(),
        "versions": mjx.ENGINE.versions(),
    }
    out["mjx_over_c"] = (out["wall_s_per_simulated_s"]["mjx"]
                         / out["wall_s_per_simulated_s"]["mujoco"])
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
