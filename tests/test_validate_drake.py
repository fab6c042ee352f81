"""``amaps-mj validate`` on the Drake engine: its plan, its own order band, one small run.

The plan and band tests need no Drake (the plan is a declaration on the engine object and
the band acts in validate's derivation): they run in the default suite too. The run test
needs the drake extra and is skipped without it (`make test-drake` installs it); it runs a
reduced grid (one nutation period, seconds of damped motion).
"""

from __future__ import annotations

import dataclasses
import json

import pytest

from amaps_mj.engines import drake as de
from amaps_mj.engines import registry
from amaps_mj.reports import validate as va

PLAN = registry["drake"].validation


def test_the_drake_plan_is_declared_and_consistent():
    assert PLAN.integrators == (("RK4", 4), ("semi_explicit_euler", 1))
    assert set(PLAN.integrator_names) <= set(de.INTEGRATORS)
    assert {PLAN.integrator_option, PLAN.step_option} <= {
        f.name for f in dataclasses.fields(registry["drake"].options)}
    assert PLAN.rigid_model in de.MODELS and PLAN.damped_model in de.MODELS
    assert de.MODEL_SLUG[PLAN.damped_model] and not de.MODEL_SLUG[PLAN.rigid_model]
    # A float64 engine: validate's floors; one own threshold, an order band with its
    # reason, no looser at the bottom than 3 (a fourth-order method still) and no
    # higher at the top than validate's.
    assert PLAN.rounding_floor.value == va.THRESHOLDS["rounding_floor"]["value"]
    assert PLAN.error_floors == ()
    own = dict(PLAN.thresholds)
    assert set(own) == {"rk4_order_invariant"}
    band = own["rk4_order_invariant"]
    assert band.reason and 3.0 <= band.band[0] < va.THRESHOLDS["rk4_order_invariant"][
        "band"][0]
    assert band.band[1] == va.THRESHOLDS["rk4_order_invariant"]["band"][1]
    assert PLAN.note


def _res(h_coarse: float, h_fine: float) -> dict:
    """A doctored validate result: the C engine and Drake with the same rigid RK4 runs at
    dt 0.2 and 0.1 s, |h| drifts h_coarse and h_fine (nothing else run)."""

    def row(engine, dt, h):
        return {"engine": engine, "integrator": "RK4", "dt_s": dt, "omega_dt_rad": dt,
                "rate_bound_rad_s": 1.0, "period_s": 9.0, "family": "minor", "t_end_s": 180.0,
                "steps": round(180.0 / dt), "wall_s": 1.0, "w": 1e-6 * dt ** 4,
                "attitude": 3e-6 * dt ** 4, "T_drift": 1e-6 * dt ** 5, "h_drift": h,
                "T_signed_end": 1e-6 * dt ** 5, "h_signed_end": h, "phase_bound": 1.0,
                "state_digest": "0" * 16}

    runs = {"reference_floor": {"errors": {}, "t_sep_s": 1127.0, "window_s": 300.0,
                                "window_over_t_sep": 0.27}}
    for eng in ("mujoco", "drake"):
        for dt, h in ((0.2, h_coarse), (0.1, h_fine)):
            runs[f"{eng}/rigid/RK4/{dt:g}"] = row(eng, dt, h)
    return {"report": "validate", "mode": "quick", "thresholds": va.THRESHOLDS,
            "settings": {"damped_window_s": 300.0, "rigid_periods": 20},
            "engines": {n: {"plan": dataclasses.asdict(registry[n].validation)}
                        for n in ("mujoco", "drake")},
            "runs": runs}


def test_drakes_invariant_band_is_its_own_and_not_the_c_engines():
    """An |h| drift falling by 2^3.4 per halving: under validate's band (3.5) for the C
    engine, inside Drake's (3.0); an order 2.5 fails both. Either engine given the other's
    band would fail one of the asserts."""
    check = {x["id"]: x["result"] for x in va.derive(_res(1e-8, 1e-8 / 2 ** 3.4))["checks"]}
    assert check["mujoco/rigid/RK4/order/h_drift"] == "FAIL"
    assert check["drake/rigid/RK4/order/h_drift"] == "pass"
    check = {x["id"]: x["result"] for x in va.derive(_res(1e-8, 1e-8 / 2 ** 2.5))["checks"]}
    assert check["drake/rigid/RK4/order/h_drift"] == "FAIL"


# ------------------------------------------------------------------------------ run
TINY = {"rigid_periods": 2, "rigid_steps": {4: (0.2, 0.1), 1: (2e-3, 1e-3)},
        "damped_window_s": {4: 20.0, 1: 2.0}, "damped_steps": {4: (0.2, 0.1),
                                                               1: (4e-3, 2e-3)}}
"""validate's grid cut to two nutation periods and seconds of damped motion (about 8000
Drake steps in all): the same code path as the quick run."""


def test_validate_engine_drake_runs_and_writes_its_section(tmp_path, monkeypatch, capsys):
    e = registry["drake"]
    if not e.available():
        pytest.skip(f"the drake engine is not installed ({e.install_hint})")
    from amaps_mj.cli import main

    monkeypatch.setattr(e, "validation", dataclasses.replace(PLAN, quick_grid=TINY))
    out = tmp_path / "v"
    main(["validate", "--quick", "--engine", "drake", "--out", str(out), "--workers", "1",
          "--no-progress", "--json"])
    summary = json.loads(capsys.readouterr().out)
    res = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert list(res["engines"]) == ["drake"]
    assert res["engines"]["drake"]["plan"]["damped_model"] == "heavy-hub"
    md = (out / "README.md").read_text(encoding="utf-8")
    for section in ("## Engine `drake`", "### `drake`: rigid bus against the exact",
                    "### `drake`: damped model against the analytic full model",
                    "### `drake`: pass / fail", "The `drake` engine's own thresholds"):
        assert section in md
    checks = summary["results"]["engines"]["drake"]["checks"]
    # The rigid RK4 orders at 0.2 / 0.1 s lie in the asymptotic range (the quick grid's
    # pair; 4.0 measured there on 20 periods), and the finest damped RK4 run agrees with
    # the analytic full model within validate's bound.
    for key in ("w", "attitude"):
        assert checks[f"rigid/RK4/order/{key}"]["pass"] is True, key
    assert checks["damped/RK4/T_agreement"]["pass"] is True
    rk4 = [r for k, r in res["runs"].items() if k.startswith("drake/damped/RK4/")]
    assert {r["t_end_s"] for r in rk4} == {20.0} and len(rk4) == 2
