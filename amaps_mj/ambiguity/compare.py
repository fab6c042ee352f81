"""Analytic against MuJoCo on the same initial conditions, and step/tolerance sensitivity."""

from __future__ import annotations

import math
from dataclasses import dataclass

from amaps_mj.ambiguity.execution import Execution, sweep_with_progress
from amaps_mj.ambiguity.runner import default_step_s
from amaps_mj.ambiguity.spec import CAP_S_DEFAULT, SweepSpec, parse_vary
from amaps_mj.ambiguity.stats import agreement, intervals_overlap, summarize
from amaps_mj.ambiguity.store import check_out_dir
from analytic.config import AmapsConfig
from analytic.errors import AmapsError


@dataclass(frozen=True)
class CompareOptions:
    """The comparison: ``n`` draws of ``vary`` from ``seed``, the time cap (s); analytic
    at ``rtol`` and ``rtol2``; MuJoCo (if ``with_mujoco``, on the first ``mujoco_n``
    draws, default n) at step ``dt_s`` (None: the engine's default) and
    ``dt_s * dt_factor``."""

    n: int = 50
    seed: int = 0
    vary: str = "tilt-direction"
    cap_s: float = CAP_S_DEFAULT
    rtol: float = 1e-10
    rtol2: float = 1e-11
    dt_s: float | None = None
    dt_factor: float = 0.5
    with_mujoco: bool = True
    mujoco_n: int | None = None

    def check(self) -> None:
        for name, k in (("--n", self.n), ("the MuJoCo n", self.mujoco_n)):
            if k is not None and (isinstance(k, bool) or not isinstance(k, int) or k < 1):
                raise AmapsError(f"{name} must be at least 1, got {k!r}")
        from analytic import domain

        domain.check("rtol", self.rtol, "rtol (--rtol)", AmapsError)
        domain.check("rtol", self.rtol2, "rtol2 (--rtol2)", AmapsError)
        if not (domain.is_number(self.dt_factor) and math.isfinite(self.dt_factor)
                and self.dt_factor > 0.0):
            raise AmapsError(f"--dt-factor must be positive, got {self.dt_factor!r}")

    def spec(self, cfg: AmapsConfig, engine: str, rtol: float = 1e-10,
             dt_s: float | None = None) -> SweepSpec:
        return SweepSpec(cfg=cfg, engine=engine, model="full",
                         vary=parse_vary(self.vary) if self.vary else (), seed=self.seed,
                         rotor_fraction=0.0, cap_s=self.cap_s, decide_cycles=10, rtol=rtol,
                         integrator="RK4", dt_s=dt_s)


def strip(r: dict) -> dict:
    """A sweep's result without its records and spec (for reports)."""
    return {k: v for k, v in r.items() if k not in ("records", "spec")}


def compare(cfg: AmapsConfig, opts: CompareOptions, run: Execution) -> dict:
    """Sweeps on the same draws: analytic rtol, rtol2; MuJoCo dt, dt * dt_factor.

    Every sweep's spec is checked before the first runs."""
    opts.check()
    specs = {"a1": opts.spec(cfg, "analytic", rtol=opts.rtol),
             "a2": opts.spec(cfg, "analytic", rtol=opts.rtol2)}
    m_n = opts.mujoco_n or opts.n
    if opts.with_mujoco:
        specs["m1"] = opts.spec(cfg, "mujoco", dt_s=opts.dt_s)
        specs["m1"].validate()
        # The sweep's step (the sweep step rule) for its sampling, made explicit to halve it.
        dt1 = default_step_s(cfg, specs["m1"]) if opts.dt_s is None else opts.dt_s
        specs["m1"] = opts.spec(cfg, "mujoco", dt_s=dt1)
        specs["m2"] = opts.spec(cfg, "mujoco", dt_s=dt1 * opts.dt_factor)
    for s in specs.values():
        s.validate()
    if run.out_dir is not None:
        check_out_dir(run.out_dir)

    def sweep(key, n_runs, label):
        return sweep_with_progress(specs[key], n_runs, run, label)

    a1 = sweep("a1", opts.n, f"analytic rtol={opts.rtol:g}")
    a2 = sweep("a2", opts.n, f"analytic rtol={opts.rtol2:g}")
    res = {"n": opts.n, "case": cfg.name, "analytic": strip(a1), "analytic_rtol2": strip(a2),
           "sensitivity_rtol": {"rtol": [opts.rtol, opts.rtol2],
                                **agreement(a1["records"], a2["records"])}}
    if opts.with_mujoco:
        m1 = sweep("m1", m_n, f"mujoco dt={dt1:g}")
        m2 = sweep("m2", m_n, f"mujoco dt={dt1 * opts.dt_factor:g}")
        a_sub = [r for r in a1["records"] if r["i"] < m_n]
        sa = summarize(a_sub)
        res.update({
            "mujoco": strip(m1), "mujoco_dt2": strip(m2),
            "mujoco_dt_s": [dt1, dt1 * opts.dt_factor],
            "sensitivity_dt": agreement(m1["records"], m2["records"]),
            "engines": {"n": m_n, "analytic_ci95": sa["ci95"], "analytic_p_plus": sa["p_plus"],
                        "mujoco_ci95": m1["ci95"], "mujoco_p_plus": m1["p_plus"],
                        "intervals_overlap": intervals_overlap(sa, m1),
                        **agreement(a_sub, m1["records"])},
        })
    return res
