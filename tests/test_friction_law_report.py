"""The friction-law report (amaps_mj/reports/friction_law.py): its two measures on
synthetic series with known answers, and the committed report (reports/paper/
friction-law.md) as its JSON rendered, every number traced to a JSON value."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import report_trace as rt

from amaps_mj.reports import common
from amaps_mj.reports import friction_law as fl
from analytic import slug

ROOT = Path(__file__).resolve().parents[1]
FOLDER = ROOT / "reports" / "paper"


def test_regime_shares_count_each_interval_by_its_mean_reynolds_number():
    # Ten 1-s intervals whose mean Rn lies in: laminar x2, transitional x3, band x4,
    # above x1; the energy grows by 1 J per interval except 5 J in the last one.
    rn_c = slug.LAMINAR_TURBULENT_RN
    mids = [0.5 * rn_c] * 2 + [1500.0] * 3 + [5e4] * 4 + [2e5]
    rn = [mids[0]]
    for m in mids:
        rn.append(2 * m - rn[-1])  # so that (rn[i] + rn[i+1]) / 2 = m
    rn = np.array(rn)
    t = np.arange(11.0)
    e = np.concatenate([[0.0], np.cumsum([1.0] * 9 + [5.0])])
    g = fl.regime_shares(t, rn, e, 0.0, 10.0)
    assert [g[f"{n}_time_pct"] for n in fl.REGIMES] == pytest.approx([20, 30, 40, 10])
    assert [g[f"{n}_diss_pct"] for n in fl.REGIMES] == pytest.approx(
        [200 / 14, 300 / 14, 400 / 14, 500 / 14])
    assert g["rn_min"] == rn.min() and g["rn_max"] == rn.max()
    half = fl.regime_shares(t, rn, e, 5.0, 10.0)  # the window: intervals 5..9
    assert [half[f"{n}_time_pct"] for n in fl.REGIMES] == pytest.approx([0, 0, 80, 20])


def test_theta_envelope_of_the_cycle_holding_the_time():
    # theta = 1 + 0.5 sin(2 pi t / 7) rad, sampled finely: minima every 7 s; the cycle
    # around t = 30 s runs from its minimum at 26.25 s to the next at 33.25 s.
    t = np.linspace(0.0, 60.0, 60001)
    theta = 1.0 + 0.5 * np.sin(2 * math.pi * t / 7.0)
    env = fl.theta_envelope(t, theta, 30.0)
    # Sample spacing 1e-3 s: the extremes to (2 pi 1e-3 / 7)^2 / 2 * 0.5 rad ~ 2e-7 rad,
    # the cycle to one sample, the trapezoid mean to 1e-6 rad; in deg, 1e-4 is ample.
    assert env["max_deg"] == pytest.approx(math.degrees(1.5), abs=1e-4)
    assert env["min_deg"] == pytest.approx(math.degrees(0.5), abs=1e-4)
    assert env["mean_deg"] == pytest.approx(math.degrees(1.0), abs=1e-4)
    assert env["cycle_s"] == pytest.approx(7.0, abs=2e-3)
    assert fl.theta_envelope(t, theta, 1.0) == {}  # before the first full cycle


UNTRACED = [
    (r"f = 64/Rn", "the Hagen-Poiseuille law's constant, part of its name"),
    (r"0\.316 Rn\^\(-1/4\)", "the Blasius law's constant, part of its name"),
    (r"30[- ]min|at 30 min|first 30 min", "the Table 2 time, settings.check_times_min "
     "of the reproduce report"),
    (r"\(a_c/\|a'\|\)\^\(3/4\)", "the ratio of the two torques, a formula"),
    (r"at least 1 %", "the threshold of the findings' list, typed into render"),
]


def _check(res: dict, stale_entries_fail: bool, min_traced: int = 100) -> None:
    traced, untraced, problems = rt.check_trace(fl.render, res, (common, fl))
    assert not problems, problems[:10]
    assert len(traced) > min_traced  # the tables: a report without them lost its numbers
    loose, unused = rt.unexplained(untraced, UNTRACED)
    assert not loose, f"numbers not traced to a JSON value: {loose[:10]}"
    if stale_entries_fail:
        stale = [UNTRACED[i][0] for i in unused]
        assert not stale, f"UNTRACED entries that match nothing any more: {stale}"


@pytest.mark.skipif(not (FOLDER / fl.JSON).is_file(), reason="friction-law report not run")
def test_committed_report_is_its_json_rendered_with_every_number_traced():
    res = json.loads((FOLDER / fl.JSON).read_text(encoding="utf-8"))
    assert fl.render(res) == (FOLDER / fl.MARKDOWN).read_text(encoding="utf-8")
    _check(res, stale_entries_fail=False)
    # Every run used balances its energy (the analytic at its tolerance, MuJoCo at RK4's
    # error): 1e-6, the reproduce report's bar.
    for key, r in res["runs"].items():
        assert r["energy_balance_rel"] < 1e-6, key


def test_quick_command_runs_end_to_end_and_says_what_it_cannot_determine(tmp_path):
    """``amaps-mj friction-law --quick`` (case K, 2 h, one MuJoCo step): both files whole,
    the Markdown its JSON rendered with every number traced; the stall window (from 6 h)
    lies beyond the 2-h run, so its regime shares are reported as not determined, and the
    single MuJoCo step as having no spread (not a spread of 0)."""
    from amaps_mj.cli import main

    out = tmp_path / "fl"
    assert main(["friction-law", "--quick", "--out", str(out), "--no-progress"]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted([fl.JSON, fl.MARKDOWN])
    res = json.loads((out / fl.JSON).read_text(encoding="utf-8"))
    md = (out / fl.MARKDOWN).read_text(encoding="utf-8")
    assert res["mode"] == "quick" and fl.render(res) == md
    _check(res, stale_entries_fail=False, min_traced=50)  # one case: 69 numbers
    s = res["settings"]
    assert s["analytic_t_end_h"] < s["stall_from_h"]  # the case the report must state
    lt = res["runs"][f"analytic/K/laminar-turbulent/{s['rtols'][-1]:g}"]
    assert lt["regimes"]["stall"] is None
    assert "| K | stall | not determined: the run ends at 2 h, before the window starts " \
           "at 6 h |" in md
    assert "whether the stall is turbulent is not determined here" in md
    assert "(one step: no spread)" in md
    mj = res["derived"]["K"]["drop_30min_pct"]["mujoco"]["blasius"]
    assert mj["n"] == 1 and mj["spread"] is None


def test_a_render_that_fails_writes_no_file(tmp_path, monkeypatch):
    """Nothing half-written: the Markdown is rendered before either file is written."""
    res = json.loads((FOLDER / fl.JSON).read_text(encoding="utf-8"))

    def broken(_res):
        raise KeyError("stall")

    monkeypatch.setattr(fl, "render", broken)
    with pytest.raises(KeyError):
        fl.write_report(res, tmp_path / "out")
    assert not (tmp_path / "out").exists()
