"""GPU check: the C engine, MJX and MuJoCo Warp on a short case K run, on the GPU where
there is one, with their agreement and cost per simulated second.

For a user with a CUDA GPU (these project machines have none; here the GPU rows are
skipped with the reason and the CPU rows run). Prints the devices JAX and Warp find, then
one row per engine and device: precision, compile time (first call of the process; not in
the run's wall time), wall seconds per simulated second, and the agreement with the C
engine at the same step (max |theta - theta_C| in rad, |E / E_C - 1| of the energy
lost at the end). Case K, model full, RK4 at the C engine's default step, damped,
``--seconds`` of motion. MJX runs in float64 on JAX's device; Warp in float32, so expect
agreement to float32 rounding (1e-7 to 1e-5 over a short run), MJX to float64 rounding.

Run: ``.venv/bin/python benchmarks/gpu_check.py [--seconds 10] [--json]`` (extras:
``pip install -e ".[mjx,warp]"``; a missing extra skips its rows with the reason).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import platform
import time

import numpy as np

from amaps_mj.engines import mujoco_c, registry
from analytic.config import case_config


def jax_devices() -> tuple[list[str], str | None]:
    """(JAX's devices, the reason there are none)."""
    if not registry["mjx"].available():
        return [], f"mjx extra not installed ({registry['mjx'].install_hint})"
    import jax

    return [f"{d.platform}:{d.id}" for d in jax.devices()], None


def warp_devices() -> tuple[list[str], str | None]:
    if not registry["warp"].available():
        return [], f"warp extra not installed ({registry['warp'].install_hint})"
    from amaps_mj.engines.warp import _warp

    wp, _ = _warp()
    return [str(d) for d in wp.get_devices()], None


def run_mjx(cfg, dt: float, seconds: float, platform_name: str):
    import jax

    from amaps_mj.engines import mjx

    dev = jax.devices(platform_name)[0]
    with jax.default_device(dev):
        return mjx.simulate(cfg, "full", dt_s=dt, t_end_s=seconds)


def run_warp(cfg, dt: float, seconds: float, device: str):
    from amaps_mj.engines import warp

    return warp.simulate(cfg, "full", dt_s=dt, t_end_s=seconds, device=device)


def row(label: str, device: str, run, ref) -> dict:
    c, rc = run.columns, ref.columns
    return {"engine": label, "device": device, "status": "ran",
            "precision": run.extra_summary.get("precision", "float64"),
            "compile_s": run.extra_summary.get("compile_s"),
            "wall_s_per_simulated_s": run.wall_s / float(c["t_s"][-1]),
            "steps": run.steps,
            "theta_vs_c_max_rad": float(np.max(np.abs(c["theta_rad"] - rc["theta_rad"]))),
            "energy_lost_vs_c_rel": float(abs(c["e_diss_J"][-1] / rc["e_diss_J"][-1] - 1.0))}


def skipped(label: str, device: str, reason: str) -> dict:
    return {"engine": label, "device": device, "status": f"skipped: {reason}"}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    a = ap.parse_args()
    cfg = case_config("K")
    jdev, jwhy = jax_devices()
    wdev, wwhy = warp_devices()
    ref = mujoco_c.simulate(cfg, "full", t_end_s=a.seconds)
    dt = ref.dt_s
    rows = [row("mujoco (C)", "cpu", ref, ref)]
    # MJX: the GPU, then the CPU (float64 in both).
    jax_gpu = [d for d in jdev if d.split(":")[0] in ("gpu", "cuda", "rocm")]
    for plat, have in (("gpu", bool(jax_gpu)), ("cpu", bool(jdev))):
        if jwhy:
            rows.append(skipped("mjx", plat, jwhy))
        elif not have:
            rows.append(skipped("mjx", plat, "JAX finds no GPU (CPU-only jaxlib or no "
                                "CUDA driver)"))
        else:
            rows.append(row("mjx", plat, run_mjx(cfg, dt, a.seconds, plat), ref))
    # Warp: the CUDA GPU, then the CPU (float32 in both).
    for dev, have in (("cuda", any(d.startswith("cuda") for d in wdev)),
                      ("cpu", "cpu" in wdev)):
        if wwhy:
            rows.append(skipped("warp", dev, wwhy))
        elif not have:
            rows.append(skipped("warp", dev, "Warp finds no CUDA device (no GPU or no "
                                "driver)"))
        else:
            with contextlib.redirect_stdout(io.StringIO()):
                r = run_warp(cfg, dt, a.seconds, dev)
            rows.append(row("warp", dev, r, ref))
    out = {"case": "K", "model": "full", "integrator": "RK4", "dt_s": dt,
           "simulated_s": a.seconds, "date": time.strftime("%Y-%m-%d"),
           "machine": platform.machine(), "python": platform.python_version(),
           "devices": {"jax": jdev or jwhy, "warp": wdev or wwhy},
           "versions": {**registry["mjx"].versions(), **registry["warp"].versions()},
           "rows": rows}
    if a.json:
        print(json.dumps(out, indent=1))
        return
    print(f"GPU check: case K, full, RK4 at dt = {dt:.4g} s, {a.seconds:g} s of motion")
    print(f"JAX devices:  {', '.join(jdev) if jdev else jwhy}")
    print(f"Warp devices: {', '.join(wdev) if wdev else wwhy}")
    print(f"{'engine':<11} {'device':<6} {'precision':<9} {'compile s':>9} "
          f"{'wall s/sim s':>12} {'theta vs C rad':>14} {'E lost vs C':>11}")
    for r in rows:
        if r["status"] != "ran":
            print(f"{r['engine']:<11} {r['device']:<6} {r['status']}")
            continue
        comp = "-" if r["compile_s"] is None else f"{r['compile_s']:.3g}"
        print(f"{r['engine']:<11} {r['device']:<6} {r['precision']:<9} {comp:>9} "
              f"{r['wall_s_per_simulated_s']:>12.3g} {r['theta_vs_c_max_rad']:>14.2e} "
              f"{r['energy_lost_vs_c_rel']:>11.2e}")


if __name__ == "__main__":
    main()
