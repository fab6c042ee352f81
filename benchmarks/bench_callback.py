"""Per-step cost of the Blasius damping callback: native cfunc vs none vs Python callable.

Run:  .venv/bin/python benchmarks/bench_callback.py [--steps N] [--repeats R]

The model is the ball-jointed AMAPS assembly of case K (paper inertia A, B, C on the bus,
the slug as a hinged rigid body about bus z with its thin-ring inertia at alpha = 0,
4 dofs), built inline so the benchmark does not depend on the model builder. The steps
run in MuJoCo's own C loop (``mj_step(m, d, nstep=N)``), so the figures are the engine's
cost per step, without Python loop overhead. Each variant is timed ``repeats`` times,
interleaved with the others, and the minimum is reported (least disturbed by other load
on a shared machine). Target (issue 4): native overhead at most 5 % over no callback.
"""

from __future__ import annotations

import argparse
import contextlib
import time

import mujoco
import numpy as np

from amaps_mj import damping
from analytic.config import case_config


def amaps_ball_spec(cfg, integrator: str, dt: float) -> mujoco.MjSpec:
    """Bus on a ball joint at the ring centre, slug as a hinged body (SI units)."""
    spec = mujoco.MjSpec()
    spec.option.gravity = [0.0, 0.0, 0.0]
    spec.option.timestep = dt
    spec.option.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{integrator.upper()}")
    bus = spec.worldbody.add_body(name="bus", mass=1000.0, ipos=[0, 0, 0],
                                  inertia=[cfg.B_kg_m2, cfg.C_kg_m2, cfg.A_kg_m2])
    bus.explicitinertial = True
    bus.add_joint(name="ball", type=mujoco.mjtJoint.mjJNT_BALL)
    ix, iy, iz, pxy = cfg.slug_moments(0.0)
    ms = cfg.slug_mass_kg
    half = 0.5 * cfg.slug_angle_rad
    c = cfg.slug_centroid_offset_m * np.array([np.cos(half), np.sin(half), 0.0])
    about_centre = np.array([[ix, -pxy, 0.0], [-pxy, iy, 0.0], [0.0, 0.0, iz]])
    about_com = about_centre - ms * (c @ c * np.eye(3) - np.outer(c, c))
    slug = bus.add_body(name="slug", mass=ms, ipos=c,
                        fullinertia=[about_com[0, 0], about_com[1, 1], about_com[2, 2],
                                     about_com[0, 1], about_com[0, 2], about_com[1, 2]])
    slug.explicitinertial = True
    slug.add_joint(name="slug", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1])
    damping.add_energy_state(spec, joint="slug")
    return spec


def time_per_step(m, d, state0, nstep: int) -> float:
    mujoco.mj_setState(m, d, state0, mujoco.mjtState.mjSTATE_INTEGRATION)
    t = time.perf_counter()
    mujoco.mj_step(m, d, nstep=nstep)
    return (time.perf_counter() - t) / nstep


def bench(integrator: str, steps: int, repeats: int, dt: float) -> dict[str, float]:
    cfg = case_config("K")
    m = amaps_ball_spec(cfg, integrator, dt).compile()
    d = mujoco.MjData(m)
    d.qvel[:] = (0.02, cfg.spin_rate_rad_s, 0.01, 0.0)
    mujoco.mj_forward(m, d)
    size = mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_INTEGRATION)
    state0 = np.empty(size)
    mujoco.mj_getState(m, d, state0, mujoco.mjtState.mjSTATE_INTEGRATION)
    damping.native_callback()  # compile outside the timing

    def variant(name):
        if name == "none":
            return contextlib.nullcontext()
        return damping.blasius_damping(m, cfg.blasius_K, dof="slug",
                                       energy_act=damping.ENERGY_ACTUATOR,
                                       native=name == "native")

    names = ("none", "native", "python")
    best = dict.fromkeys(names, float("inf"))
    for name in names:  # warm-up
        with variant(name):
            time_per_step(m, d, state0, max(steps // 10, 1))
    for _ in range(repeats):
        for name in names:
            with variant(name):
                best[name] = min(best[name], time_per_step(m, d, state0, steps))
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=5000, help="steps per timing")
    ap.add_argument("--repeats", type=int, default=25, help="timings per variant (min kept)")
    ap.add_argument("--dt", type=float, default=0.005, help="time step, s")
    args = ap.parse_args()
    print(f"mujoco {mujoco.__version__}; case K ball model, 4 dofs; dt {args.dt} s; "
          f"{args.steps} steps x {args.repeats} repeats, min per variant (C loop)")
    print(f"{'integrator':<10} {'none us':>9} {'native us':>10} {'python us':>10} "
          f"{'native/none':>12} {'python/none':>12}")
    for integ in ("RK4", "Euler"):
        b = bench(integ, args.steps, args.repeats, args.dt)
        print(f"{integ:<10} {b['none'] * 1e6:9.3f} {b['native'] * 1e6:10.3f} "
              f"{b['python'] * 1e6:10.3f} {b['native'] / b['none']:12.3f} "
              f"{b['python'] / b['none']:12.3f}")
    print("target: native/none <= 1.05")


if __name__ == "__main__":
    main()
