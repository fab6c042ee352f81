"""The two public reports (``amaps-mj reproduce`` and ``amaps-mj validate``).

One run of each command in quick mode (``amaps-mj reproduce --quick``, ``amaps-mj validate
--quick --engine mujoco``; module fixtures, both cores) for the structure (sections,
figures, JSON) and the facts the report states; for both the quick runs and the
committed reports (reports/paper, reports/validation), every number printed in the
Markdown is traced by key to the JSON value it renders (tests/report_trace.py), and the
committed Markdown is what rendering the committed JSON gives today.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import report_trace as rt

from amaps_mj.cli import main
from amaps_mj.reports import common, spreads
from amaps_mj.reports import reproduce as rp
from amaps_mj.reports import stall as stall_report
from amaps_mj.reports import validate as va

ROOT = Path(__file__).resolve().parents[1]
MODULES = (common, rp, va, spreads, stall_report)  # where ``fmt`` is bound
CAUSAL_SAMPLE = 30
"""Traced values re-rendered with that one JSON value perturbed (each ~10 ms)."""

# Numbers printed but not traced to a JSON value, each with its reason: (pattern over
# the printed line that covers the number, reason). A number not covered fails; with
# the committed reports an entry that covers nothing fails too (remove it).
TYPED = "typed into render although the JSON has it (a defect: print the JSON value)"
UNTRACED = {
    "paper": [
        (r"'mean value of theta to about 10 deg'", "a quotation of the paper"),
        (r"w0 = 60 rad/min", "the paper's name of the spin rate of cases H and K"),
        (r"R = (3\.26|4\.35) ft", "the ring radii of Table 1, naming the case groups"),
        (r"\d+ of \d+", "counts of the items the sentence lists, computed by render"),
        (r"\*\*At \d+ min\*\*", "settings.check_times_min " + TYPED),
        (r"\b30[- ]min\b|\(30 min\)|in 30 min|first 30 min",
         "settings.check_times_min[0] " + TYPED),
        (r"lost 6 h %", "the 6-h check time " + TYPED),
        (r"Rn ?[<>] ?(2000|1e5)", "settings.blasius_rn " + TYPED),
        (r"alpha0 = 0 lies", "settings.alpha0_deg " + TYPED),
    ],
    "validation": [
        (r"\d+ of \d+", "counts of the sampled steps, computed by render"),
        (r"C\^1", "a smoothness class, not a number"),
    ],
}


def _check_numbers(name, render, res, stale_entries_fail):
    traced, untraced, problems = rt.check_trace(render, res, MODULES)
    assert not problems, problems[:10]
    assert len(traced) > 300  # the tables: a report without them has lost its numbers
    allowed = UNTRACED[name]
    loose, unused = rt.unexplained(untraced, allowed)
    assert not loose, f"numbers not traced to a JSON value: {loose[:10]}"
    if stale_entries_fail:
        stale = [allowed[i][0] for i in unused]
        assert not stale, f"UNTRACED entries that match nothing any more: {stale}"
    # Causal check on a spread sample: that one JSON value perturbed, the report prints it.
    _, calls = rt.traced_render(render, res, MODULES)
    paths = sorted({calls[t.call].path for t in traced}, key=str)
    sample = paths[::max(1, len(paths) // CAUSAL_SAMPLE)]
    confirmed, bad, _ = rt.check_causal(render, res, MODULES, sample)
    assert not bad, bad[:10]
    assert len(confirmed) >= 0.8 * len(sample)


def test_the_trace_finds_a_typed_number_and_a_wrong_key():
    """The oracle can fail: a number typed into the text, a value computed in render
    and a value printed from a key other than the one traced are all caught."""
    res = {"a": 1.25, "b": [2.5, 3.75], "s": {"n": 4}}

    def good(r):
        return (f"| x | {common.fmt(r['a'], 3)} | {common.fmt(max(r['b']), 3)} |\n"
                f"n = {r['s']['n']}\n")

    traced, untraced, problems = rt.check_trace(good, res, MODULES)
    assert not problems and not untraced
    assert [t.text for t in traced] == ["1.25", "3.75", "4"]
    _, calls = rt.traced_render(good, res, MODULES)
    assert [calls[t.call].path for t in traced] == [("a",), ("b", 1), ("s", "n")]
    assert rt.check_causal(good, res, MODULES, [("a",), ("b", 1)])[1] == []

    def typed(r):
        return f"| x | {common.fmt(r['a'], 3)} | 3.75 | {common.fmt(2 * r['a'], 3)} |\n"

    _, untraced, _ = rt.check_trace(typed, res, MODULES)
    assert [t.text for t in untraced] == ["3.75", "2.5"]

    def stale(r):  # prints a cached copy, not the value at the key
        return f"| x | {common.fmt(res['a'], 3)} |\n"

    _, untraced, _ = rt.check_trace(stale, res, MODULES)
    assert [t.text for t in untraced] == ["1.25"]


def _run_quick(out: Path, *args: str) -> dict:
    """The real command in quick mode (``amaps-mj ... --quick --out OUT``), exit 0; its
    files as write_report names them."""
    assert main([*args, "--quick", "--out", str(out), "--no-progress"]) == 0
    return {"markdown": out / "README.md", "json": out / "results.json",
            "figures": sorted(out.glob("*.png"))}


@pytest.fixture(scope="module")
def reproduce_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    return out, _run_quick(out, "reproduce")


@pytest.fixture(scope="module")
def validate_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("validation")
    return out, _run_quick(out, "validate", "--engine", "mujoco")


def _check_provenance(out, name, render):
    md = (out / "README.md").read_text(encoding="utf-8")
    res = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert render(res) == md  # whole, and of this JSON
    assert all(rt.whole_png(f) for f in out.glob("*.png"))
    _check_numbers(name, render, res, stale_entries_fail=False)
    for word in ("amaps-mj", "Regenerate", "Versions", res["versions"]["mujoco"]):
        assert word in md
    return md, res


@pytest.mark.parametrize("name, render", [("paper", rp.render), ("validation", va.render)])
def test_committed_report_is_its_json_rendered_with_every_number_traced(name, render):
    """reports/<name>/README.md is what render gives for reports/<name>/results.json (a
    change of render without regenerating the report fails here), and its numbers are
    traced by key."""
    folder = ROOT / "reports" / name
    res = json.loads((folder / "results.json").read_text(encoding="utf-8"))
    assert render(res) == (folder / "README.md").read_text(encoding="utf-8")
    _check_numbers(name, render, res, stale_entries_fail=True)


def test_reproduce_quick_report(reproduce_out):
    out, files = reproduce_out
    md, res = _check_provenance(out, "paper", rp.render)
    for section in ("## Table 2 and Fig. 7 side by side", "## The full transition",
                    "## Sensitivity to the initial tilt theta0",
                    "## The paper's model assumptions",
                    "## The energy-sink approximation against the discrete model",
                    "## Conservation of every run used", "## Discussion"):
        assert section in md
    for f in files["figures"]:
        assert f.stat().st_size > 5000 and f.read_bytes()[:4] == b"\x89PNG"
        assert f"]({f.name})" in md
    assert (out / "results.json").stat().st_size < 2_000_000  # small: no time series
    # Every run used conserves energy to the report's threshold.
    for key, r in res["runs"].items():
        if key.startswith(("analytic/", "mujoco/")):
            assert r["energy_balance_rel"] < res["settings"]["energy_balance_max"], key


def test_reproduce_quick_known_facts(reproduce_out):
    """Facts of the model the report states (from earlier runs, verified here)."""
    res = json.loads((reproduce_out[0] / "results.json").read_text(encoding="utf-8"))
    runs = res["runs"]
    # alpha0 = 0 is 53 deg from the slug's centrifugal equilibrium for beta = 5 rad:
    # Iy is maximal at alpha = (pi - beta)/2 = -0.929 rad = -53.2 deg.
    assert runs["equilibrium/A"]["alpha0_from_eq_deg"] == pytest.approx(53.24, abs=0.02)
    # R = 3.26 ft, theta0 = 89 deg: about 1 % of T0 in 30 min, no crossing in the run.
    a = runs["analytic/full/A/89"]
    assert 0.5 < a["drop_30min_pct"] < 2.0 and a["t_sep_s"] is None
    # Case K crosses, ends on +z (full) and stalls with a cycle mean of 30-40 deg at 2 h.
    k = runs["analytic/full/K/89"]
    assert k["t_sep_s"] is not None and k["final_sense"] == "+z"
    assert 30.0 < k["nu_mean_end_deg"] < 40.0


def test_validate_quick_report(validate_out):
    out, files = validate_out
    md, res = _check_provenance(out, "validation", va.render)
    for section in ("## Summary per engine", "## Engine `mujoco`",
                    "### `mujoco`: rigid bus against the exact torque-free solution",
                    "### `mujoco`: damped model against the analytic full model",
                    "### `mujoco`: pass / fail", "### `mujoco`: cost per accuracy",
                    "## Thresholds and their reasons", "## Findings about the C engine"):
        assert section in md
    # The quick run passes every check (the same thresholds as the full run).
    assert res["derived"]["n_fail"] == 0 and res["derived"]["n_na"] == 0
    for f in files["figures"]:
        assert f.read_bytes()[:4] == b"\x89PNG" and f"]({f.name})" in md
    # Every threshold used by a check has a reason.
    for c in res["derived"]["checks"]:
        if c["threshold"]:
            assert res["thresholds"][c["threshold"]]["reason"]
    f = res["runs"]["findings"]
    assert f["mjdata_has_M"] and not f["mjdata_has_qM"]
    assert all(res["derived"]["engines"]["mujoco"]["same"]["damped"]["implicitfast_eq_euler"])


def test_tilts_giving_interpolates_between_the_tilts_run():
    """Linear interpolation by hand: 58 between 67.2 (80 deg) and 51.84 (85 deg) lies at
    80 + 5 x 9.2 / 15.36 deg; a figure met twice gives both tilts; one out of range none."""
    from amaps_mj.reports.reproduce import tilts_giving

    ths, vals = [80.0, 85.0, 89.0, 89.9], [67.2, 51.84, 4.77, 4.17]
    assert tilts_giving(ths, vals, 58.0) == [pytest.approx(80.0 + 5.0 * 9.2 / 15.36)]
    assert tilts_giving(ths, vals, 90.0) == []
    assert tilts_giving([0.0, 1.0, 2.0], [0.0, 2.0, 0.0], 1.0) == [0.5, 1.5]


def _claims_res(table2, values):
    """A results dict with analytic runs whose 30-min drop/lost per case and tilt are
    values[case][tilt] (both measures and fidelities alike)."""
    ths = sorted({t for v in values.values() for t in v})
    runs = {}
    for case, per in values.items():
        for th, v in per.items():
            for fid in ("paper", "full"):
                runs[f"analytic/{fid}/{case}/{th:g}"] = {"drop_30min_pct": v,
                                                        "lost_30min_pct": v}
    return {"settings": {"theta0_deg": ths, "theta0_default_deg": ths[-1]},
            "paper": {"table2_30min_pct": table2,
                      "fig7": {"B_80min_lost_percent": 1.0, "C_80min_lost_percent": 1.0,
                               "A_30min_percent": 1.0, "A_82min_percent_extrapolated": 1.0}},
            "runs": runs}


def test_one_tilt_for_all_of_table2_or_none():
    """Two figures met by one tilt (each falls by 2 pp per deg from 80 deg: X = 50 at
    85 deg, Y = 40 at 85 deg) are reproduced there, to +-0.5 pp, i.e. 84.75..85.25 deg
    (found on the 0.01 deg grid: tolerance one grid step); moving Y's figure to 31
    (needing 89.5 deg) leaves no common tilt and nothing reproduced."""
    from amaps_mj.reports.reproduce import assumption_sets, claims

    values = {"X": {80.0: 60.0, 90.0: 40.0}, "Y": {80.0: 50.0, 90.0: 30.0}}
    res = _claims_res({"X": 50.0, "Y": 40.0}, values)
    sets = assumption_sets(res)
    assert len(sets) == 4
    for a in sets:
        assert a["n_table2_reached"] == 2
        lo, hi = a["common_tilt_deg"]
        assert lo == pytest.approx(84.75, abs=0.011) and hi == pytest.approx(85.25, abs=0.011)
    rows = claims(res)
    assert all(r["reproduced_by"] for r in rows)
    assert rows[0]["drop_tilt_deg"] == [pytest.approx(85.0)]
    res = _claims_res({"X": 50.0, "Y": 31.0}, values)
    assert all(a["common_tilt_deg"] is None for a in assumption_sets(res))
    assert not any(r["reproduced_by"] for r in claims(res))
