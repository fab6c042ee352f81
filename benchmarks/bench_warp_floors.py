"""The float32 floors of the Warp engine's validation: Warp and the C engine on Warp's grid.

Run:  .venv/bin/python benchmarks/bench_warp_floors.py   (needs the warp extra; ~4 min)

``amaps-mj validate`` measures an order only on step pairs whose finer error is 10 times
above the error floor. The Warp engine runs in float32, so its floor is float32 rounding,
which depends on the error and on the number of steps. This script runs validate's own
rigid and damped tasks (:mod:`amaps_mj.reports.validate`) on the Warp plan's grid
(:data:`amaps_mj.engines.warp.VALIDATION_GRID`) with the Warp engine and with the C
engine: the same MuJoCo integrator at the same step, the C engine in float64 (rounding
1e-13), so |Warp error - C error| is Warp's float32 part of each error. The floor of an
error is twice the largest such difference over the grid's steps (at least float32's
eps), rounded up to one digit; the script prints them in the form of
``VALIDATION_FLOORS`` beside the declared ones, with the errors and the orders they let
validate measure, and writes benchmarks/results/warp_floors.json and .md.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

from amaps_mj.engines import get_engine
from amaps_mj.engines import warp as we
from amaps_mj.reports import validate as va

OUT = Path(__file__).resolve().parent / "results"
MARGIN = 2.0
"""The floor is MARGIN times the largest measured difference (a difference of two
errors can be smaller than the rounding in either, where the two partly cancel)."""
EPS32 = 1.1920929e-07
"""float32's machine epsilon: no floor lies below it (a float32 state carries that
relative rounding from its first step)."""


def round_up(x: float) -> float:
    """x rounded up to one significant digit (0 stays 0)."""
    if x <= 0:
        return 0.0
    e = math.floor(math.log10(x))
    return float(f"{math.ceil(x / 10 ** e - 1e-9)}e{e}")


def runs(engine: str) -> dict:
    g = we.VALIDATION_GRID
    out = {}
    for integ, order in get_engine("warp").validation.integrators:
        o = 4 if order >= 4 else 1
        t0 = time.perf_counter()
        out[f"rigid/{integ}"] = va.rigid_task(engine, integ, g["rigid_steps"][o],
                                              va.per_order(g["rigid_periods"], order))
        out[f"damped/{integ}"] = va.damped_task(engine, "K", integ, g["damped_steps"][o],
                                                va.per_order(g["damped_window_s"], order))
        print(f"{engine} {integ}: {time.perf_counter() - t0:.1f} s", flush=True)
    return out


def main() -> None:
    w, c = runs("warp"), runs("mujoco")
    declared = dict(we.VALIDATION_FLOORS)
    rows, floors = [], []
    for kc, wrows in w.items():
        kind, integ = kc.split("/")
        keys = va.RIGID_KEYS if kind == "rigid" else va.DAMPED_KEYS
        for k in keys:
            diff = max(abs(va._err(a, k) - va._err(b, k)) for a, b in zip(wrows, c[kc],
                                                                           strict=True))
            floor = round_up(max(MARGIN * diff, EPS32))
            name = f"{kind}/{integ}/{k}"
            floors.append((name, floor))
            errs = [va._err(a, k) for a in wrows]
            dts = [a["dt_s"] for a in wrows]
            orders = [math.log(e1 / e2) / math.log(d1 / d2) if e2 >= 10 * floor else None
                      for e1, e2, d1, d2 in zip(errs, errs[1:], dts, dts[1:], strict=False)]
            rows.append({"error": name, "max_abs_diff": diff, "floor": floor,
                         "declared": declared.get(name), "dt_s": dts, "warp": errs,
                         "c": [va._err(b, k) for b in c[kc]], "orders": orders,
                         "steps": [a["steps"] for a in wrows],
                         "warp_wall_s": [a["wall_s"] for a in wrows]})
    print("VALIDATION_FLOORS = (")
    for name, f in floors:
        print(f"    ({name!r}, {f:.0e}),")
    print(")")
    lines = ["# The Warp engine's float32 floors on its validation grid", "",
             "`python benchmarks/bench_warp_floors.py`: validate's rigid and damped tasks on "
             "the Warp plan's grid, Warp (float32) and the C engine (float64) at the same "
             "integrator and step. Floor = 2 x max |Warp error - C error| (at least "
             "float32's eps 1.2e-7), rounded up to one digit; an order is measured where the "
             "finer error is 10 times above it.",
             f"Versions: {json.dumps(get_engine('warp').versions())}.", "",
             "| error | steps | dt s | Warp | C | max abs diff | floor | declared | orders |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append("| {} | {} | {} | {} | {} | {:.2e} | {:.0e} | {} | {} |".format(
            r["error"], ", ".join(str(s) for s in r["steps"]),
            ", ".join(f"{d:g}" for d in r["dt_s"]),
            ", ".join(f"{e:.2e}" for e in r["warp"]), ", ".join(f"{e:.2e}" for e in r["c"]),
            r["max_abs_diff"], r["floor"],
            "-" if r["declared"] is None else f"{r['declared']:.0e}",
            ", ".join("-" if o is None else f"{o:.2f}" for o in r["orders"])))
    OUT.mkdir(exist_ok=True)
    (OUT / "warp_floors.json").write_text(json.dumps(rows, indent=1) + "\n", encoding="utf-8")
    (OUT / "warp_floors.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {OUT / 'warp_floors.md'}")


if __name__ == "__main__":
    main()
