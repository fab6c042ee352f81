"""``amaps-mj validate`` on the Warp engine: its plan, its float32 floors, one small run.

The plan and floor tests need no Warp (the plan is a declaration on the engine object and
the floors act in validate's derivation): they run in the default suite too. The run test
needs the warp extra and is skipped without it (`make test-warp` installs it); it runs a
further-reduced grid (one nutation period, seconds of damped motion) so it takes seconds
once Warp's kernels are cached.
"""

from __future__ import annotations

import dataclasses
import itertools
import json

import pytest

from amaps_mj.engines import registry
from amaps_mj.engines import warp as we
from amaps_mj.reports import baseline as bl
from amaps_mj.reports import validate as va
from amaps_mj.step_size import DT_LIMIT_RAD

PLAN = registry["warp"].validation
C_PLAN = registry["mujoco"].validation


# ------------------------------------------------------------------------------ plan
def test_the_warp_plan_is_declared_and_consistent():
    assert PLAN.integrators == (("RK4", 4), ("Euler", 1))
    assert set(PLAN.integrator_names) == set(we.INTEGRATORS)
    assert {PLAN.integrator_option, PLAN.step_option} <= {
        f.name for f in dataclasses.fields(registry["warp"].options)}
    # Quick and full: the same windows, every quick step pair a full pair, the same
    # finest damped step (where the agreement checks are read).
    q, f = PLAN.quick_grid, PLAN.full_grid
    for k in ("rigid_periods", "damped_window_s"):
        assert q[k] == f[k]
    for kind in ("rigid_steps", "damped_steps"):
        for order, steps in q[kind].items():
            assert set(itertools.pairwise(steps)) <= set(itertools.pairwise(f[kind][order]))
            assert len(steps) >= 2
    for order, steps in q["damped_steps"].items():
        assert steps[-1] == f["damped_steps"][order][-1]
        # The damped runs share validate's sampling: each step divides it.
        for dt in steps:
            assert va.SAMPLE_DT_S / dt == pytest.approx(round(va.SAMPLE_DT_S / dt), abs=1e-9)
    # Every step within the step-size rule's limit (rate bounds of the two models: the
    # rigid bus at w0 = 1 rad/s, case K; the runs would be refused otherwise).
    rate = {"rigid": 1.0, "damped": 1.706}
    for kind in ("rigid", "damped"):
        for order, steps in f[f"{kind}_steps"].items():
            lim = DT_LIMIT_RAD["RK4" if order == 4 else "Euler"] / rate[kind]
            assert max(steps) <= lim * 1.001, (kind, order)
    # A float32 floor for every error of every check and integrator, none of them below
    # float32's eps (1.2e-7) and the scalar floor their largest; float64 is 1e-13.
    floors = dict(PLAN.error_floors)
    want = {f"{k}/{i}/{e}" for k, keys in (("rigid", va.RIGID_KEYS), ("damped", va.DAMPED_KEYS))
            for i in PLAN.integrator_names for e in keys}
    assert set(floors) == want
    assert min(floors.values()) >= 1.19e-7
    assert PLAN.rounding_floor.value == max(floors.values())
    assert PLAN.rounding_floor.reason and PLAN.note
    # Its own thresholds replace validate's by name or add the energy-balance bound; each
    # has a reason and none is tighter than float32 allows or looser than 1e-4.
    own = dict(PLAN.thresholds)
    assert set(own) <= set(va.THRESHOLDS) | {"damped_energy_balance"}
    for t in own.values():
        assert t.reason and 1e-6 <= t.value <= 1e-4


def test_a_float64_engine_keeps_validates_thresholds():
    """Warp's float32 thresholds never loosen the C engine's (nor MJX's or Basilisk's)."""
    for name in ("mujoco", "mjx", "basilisk"):
        p = registry[name].validation
        assert p.rounding_floor.value == va.THRESHOLDS["rounding_floor"]["value"] == 1e-13
        assert p.error_floors == () and p.thresholds == ()
        assert p.full_grid is None and p.quick_grid is None


# --------------------------------------------------------------------------- floors
def _res(w_coarse: float, w_fine: float) -> dict:
    """A doctored validate result: the C engine and Warp with the same rigid RK4 runs at
    dt 1.0 and 0.5 s, w errors w_coarse and w_fine (nothing else run)."""

    def row(engine, dt, w):
        return {"engine": engine, "integrator": "RK4", "dt_s": dt, "omega_dt_rad": dt,
                "rate_bound_rad_s": 1.0, "period_s": 9.0, "family": "minor", "t_end_s": 180.0,
                "steps": round(180.0 / dt), "wall_s": 1.0, "w": w, "attitude": 3.0 * w,
                "T_drift": 1e-2 * w, "h_drift": 1e-2 * w, "T_signed_end": 1e-2 * w,
                "h_signed_end": 1e-2 * w, "phase_bound": 1.0, "state_digest": "0" * 16}

    runs = {"reference_floor": {"errors": {}, "t_sep_s": 1127.0, "window_s": 300.0,
                                "window_over_t_sep": 0.27}}
    for eng in ("mujoco", "warp"):
        for dt, w in ((1.0, w_coarse), (0.5, w_fine)):
            runs[f"{eng}/rigid/RK4/{dt:g}"] = row(eng, dt, w)
    return {"report": "validate", "mode": "quick", "thresholds": va.THRESHOLDS,
            "settings": {"damped_window_s": 300.0, "rigid_periods": 20},
            "engines": {n: {"plan": dataclasses.asdict(registry[n].validation)}
                        for n in ("mujoco", "warp")},
            "runs": runs}


def test_the_float32_floor_is_warps_and_not_the_c_engines():
    """Errors 1.6e-5 and 1e-6 (order 4): above the float64 floor (10 x 1e-13), so the C
    engine measures the order; under Warp's w floor (10 x 3e-7 = 3e-6: float32 rounding
    over a few hundred steps), so Warp does not. Either engine given the other's floor
    would fail one of the two asserts."""
    w_floor = dict(PLAN.error_floors)["rigid/RK4/w"]
    assert 1e-6 < 10 * w_floor < 1.6e-5  # the doctored errors straddle Warp's floor only
    res = _res(1.6e-5, 1e-6)
    d = va.derive(res)["engines"]
    c, w = d["mujoco"]["orders"]["rigid/RK4/w"], d["warp"]["orders"]["rigid/RK4/w"]
    assert c["order"] == pytest.approx(4.0) and c["pairs"][0]["assessed"]
    assert w["order"] is None and not w["pairs"][0]["assessed"]
    check = {x["id"]: x["result"] for x in va.derive(res)["checks"]}
    assert check["mujoco/rigid/RK4/order/w"] == "pass"
    assert check["warp/rigid/RK4/order/w"] == "n/a (at floor)"
    # Ten times larger errors lie above Warp's floor too: Warp measures the order.
    assert va.derive(_res(1.6e-4, 1e-5))["engines"]["warp"]["orders"]["rigid/RK4/w"][
        "order"] == pytest.approx(4.0)
    # The baseline comparison uses the same floors: the finer w error doubled is a move
    # for the C engine and, at Warp's floor, not compared for Warp.
    base = _res(1.6e-5, 1e-6)
    for eng in ("mujoco", "warp"):
        base["runs"][f"{eng}/rigid/RK4/0.5"]["w"] = 2e-6
    moved = {m["metric"] for m in bl.compare(res, base)["moved"]}
    assert "mujoco/rigid/RK4/0.5/w" in moved and "warp/rigid/RK4/0.5/w" not in moved


# ------------------------------------------------------------------------------ run
TINY = {"rigid_periods": 1, "rigid_steps": {4: (1.0, 0.5), 1: (8e-3, 4e-3)},
        "damped_window_s": {4: 4.0, 1: 0.8}, "damped_steps": {4: (0.4, 0.2), 1: (4e-3, 2e-3)}}
"""Warp's grid cut to one nutation period and seconds of damped motion (about 1000 Warp
steps in all): the same code path as the quick run, in seconds."""


def test_validate_engine_warp_quick_passes_and_writes_its_section(tmp_path, monkeypatch,
                                                                   capsys):
    e = registry["warp"]
    if not e.available():
        pytest.skip(f"the warp engine is not installed ({e.install_hint})")
    from amaps_mj.cli import main

    monkeypatch.setattr(e, "validation", dataclasses.replace(PLAN, quick_grid=TINY))
    out = tmp_path / "v"
    code = main(["validate", "--quick", "--engine", "warp", "--out", str(out), "--workers",
                 "1", "--no-progress", "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0, summary["results"]["checks"]["failed"]
    res = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert list(res["engines"]) == ["warp"]
    assert res["engines"]["warp"]["grid"] == "the engine's own quick"
    assert res["engines"]["warp"]["plan"]["error_floors"]
    md = (out / "README.md").read_text(encoding="utf-8")
    for section in ("## Engine `warp`", "### `warp`: rigid bus against the exact",
                    "### `warp`: damped model against the analytic full model",
                    "### `warp`: pass / fail", "The `warp` engine's own thresholds"):
        assert section in md
    for name in ("warp_rigid_errors.png", "warp_damped_errors.png"):
        assert (out / name).read_bytes()[:4] == b"\x89PNG"
    checks = summary["results"]["engines"]["warp"]["checks"]
    assert checks["damped/RK4/energy_balance_bound"]["pass"] is True
    assert checks["damped/RK4/T_agreement"]["threshold"] == "damped_T_agreement"
    rk4 = [r for k, r in res["runs"].items() if k.startswith("warp/damped/RK4/")]
    assert {r["t_end_s"] for r in rk4} == {4.0} and len(rk4) == 2
