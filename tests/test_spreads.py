"""amaps_mj/reports/spreads.py: the spread rules on hand-made runs, and the plan's reuse
of the reproduce report's own runs (no engine is run here)."""

import pytest

from amaps_mj.reports import reproduce as rp
from amaps_mj.reports import spreads as sp


def test_time_spread_rules():
    """Within the bound (0.5 % < 1 %): determined; beyond (2 %): not; a run long enough
    to see the earliest crossing that does not cross contradicts the others; a run
    shorter than the earliest crossing does not."""
    ok = sp._time_spread([4.00, 4.01, 4.02], [24.0, 24.0, 24.0], 0.01)
    assert ok["determined"] and ok["n"] == 3 and ok["spread"] == pytest.approx(0.02)
    wide = sp._time_spread([4.60, 4.95, 4.70], [24.0, 24.0, 24.0], 0.01)
    assert wide["determined"] is False and wide["rel"] == pytest.approx(0.35 / 4.60)
    contra = sp._time_spread([4.00, None], [24.0, 6.0], 0.01)
    assert contra["contradicted"] and contra["determined"] is False
    short = sp._time_spread([13.0, 13.05, None], [24.0, 24.0, 6.0], 0.01)
    assert short["determined"] and not short["contradicted"] and short["n"] == 2
    none = sp._time_spread([None, None], [24.0, 6.0], 0.01)
    assert none["determined"] and none["min"] is None and none["within_h"] == 6.0


def test_sense_and_value_spreads():
    """Sense: determined when every run that decides agrees (undecided runs do not
    count against it), not when two decide differently, '-' (None) when none decides.
    Energy: the absolute bound in percentage points; nu: the relative bound."""
    assert sp._sense_spread(["+z", "+z", None])["determined"] is True
    both = sp._sense_spread(["+z", "-z", "+z"])
    assert both["determined"] is False and (both["n_plus"], both["n_minus"]) == (2, 1)
    assert sp._sense_spread([None, None])["determined"] is None
    assert sp._value_spread([50.0, 50.4], "energy")["determined"] is True
    assert sp._value_spread([50.0, 50.6], "energy")["determined"] is False
    assert sp._value_spread([30.0, 30.2], "nu")["determined"] is True
    assert sp._value_spread([30.0, 30.4], "nu")["determined"] is False
    assert sp._value_spread([None], "nu")["determined"] is None


def test_mujoco_spread_starts_at_the_reports_step():
    """The C engine's first spread setting is the report's own MuJoCo run, so that run is
    reused and not made twice; the analytic engine's middle one is its default."""
    from amaps_mj.engines import make_options, registry

    mj = registry["mujoco"]
    assert make_options(mj, **mj.spread_options[0]) == make_options(mj, **rp.RUNS["mujoco"][0])
    an = registry["analytic"]
    assert make_options(an, **an.spread_options[1]) == make_options(an)
    assert len(an.spread_options) >= 3 and len(mj.spread_options) >= 2


def test_plan_reuses_the_reports_runs_and_defers_the_short_ones():
    """Quick plan: per model and case the group lists the report's own run under its own
    key, the other tolerances as new analytic tasks, and the MuJoCo half step deferred
    with an early stop at the decision; no key is planned twice."""
    s, tasks = rp.plan(quick=True)
    deferred = s.pop("_deferred")
    keys = [t.key for t in tasks]
    assert len(keys) == len(set(keys))
    full_k = {r["label"]: r["key"] for r in s["spreads"]["full"]["K"]}
    assert full_k["rtol=1e-14"] == "analytic/full/K/89"  # the engine's default
    assert full_k["integrator=RK4 omega_dt_rad=0.1"] == "mujoco/full/K/89"
    assert "spread/analytic/full/K/rtol=1e-13" in keys
    half = [t for m, c, r, t in deferred if (m, c) == ("full", "K")]
    assert [t.key for t in half] == ["spread/mujoco/full/K/integrator=RK4 omega_dt_rad=0.05"]
    assert half[0].kwargs["stop_when_decided"] is True
    assert all(not t.kwargs.get("stop_when_decided") for t in tasks)
    # The long analytic full runs carry the stall fit.
    assert tasks[keys.index("spread/analytic/full/K/rtol=1e-13")].kwargs["stall"]
    assert tasks[keys.index("analytic/full/K/89")].kwargs["stall"]


def test_second_phase_only_where_a_run_crosses_in_time():
    """A deferred run is made only where a run of its model already crossed within its
    length; elsewhere it leaves the group and is listed as skipped."""
    groups = {"full": {"A": [{"key": "a1", "t_end_h": 24.0}],
                       "K": [{"key": "k1", "t_end_h": 24.0}]}}
    rows = {c: {"key": f"{c}2", "t_end_h": 6.0, "engine": "mujoco", "label": "dt=0.05"}
            for c in "AK"}
    for c in "AK":
        groups["full"][c].append(rows[c])
    runs = {"a1": {"t_sep_h": 13.0}, "k1": {"t_sep_h": 0.31}}
    deferred = [("full", c, rows[c], f"task-{c}") for c in "AK"]
    made, skipped = sp.second_phase(groups, deferred, runs)
    assert made == ["task-K"]
    assert skipped == {"full": {"A": ["mujoco dt=0.05"]}}
    assert [r["key"] for r in groups["full"]["A"]] == ["a1"]
