"""The Basilisk report (reports/validation/basilisk.md, amaps_mj/reports/basilisk.py).

Needs no Basilisk: the committed Markdown must be what rendering the committed JSON gives
today, and every number it prints must trace by key to the JSON value it renders
(tests/report_trace.py), as for the two public reports.
"""

from __future__ import annotations

import json
from pathlib import Path

import report_trace as rt

from amaps_mj.reports import basilisk as br
from amaps_mj.reports import common

ROOT = Path(__file__).resolve().parents[1]
MODULES = (common, br)  # where ``fmt`` is bound
FOLDER = ROOT / "reports" / "validation"

# Numbers printed but not traced to a JSON value, each with its reason (pattern over the
# printed line that covers the number, reason); an entry that covers nothing fails too.
UNTRACED = [
    (r"1 / M", "the form of the convergence law, not a measurement"),
    (r"\(-1 is", "the slope the law predicts, not a measurement"),
    (r"\^\(7/4\)", "the Blasius exponent (docs/model.md §3)"),
    (r"order 1 \(pairs\)|orders 1 and 2", "the orders the Richardson steps assume"),
    (r"1-minute load", "the window of the load average"),
]


def committed() -> dict:
    return json.loads((FOLDER / "basilisk.json").read_text(encoding="utf-8"))


def test_the_committed_report_is_its_json_rendered():
    assert br.render(committed()) == (FOLDER / "basilisk.md").read_text(encoding="utf-8")


def test_every_number_of_the_report_is_traced_to_the_json():
    res = committed()
    traced, untraced, problems = rt.check_trace(br.render, res, MODULES)
    assert not problems, problems[:10]
    assert len(traced) > 60
    loose, unused = rt.unexplained(untraced, UNTRACED, width=120)
    assert not loose, f"numbers not traced to a JSON value: {loose[:10]}"
    assert [UNTRACED[i][0] for i in unused] == []
    _, calls = rt.traced_render(br.render, res, MODULES)
    paths = sorted({calls[t.call].path for t in traced}, key=str)
    confirmed, bad, _ = rt.check_causal(br.render, res, MODULES, paths[::3])
    assert not bad, bad[:10]
    assert len(confirmed) >= 0.8 * len(paths[::3])


def test_the_report_states_its_findings():
    # The facts the report rests on, from its JSON: agreement to rounding, 1/M, first order.
    res = committed()
    assert res["frictionless"]["w_diff_max_rad_s"] < 1e-11
    assert all(abs(s + 1.0) < 0.02 for s in res["heavy_hub"]["log_slopes"])
    assert all(abs(p - 1.0) < 0.05 for p in res["held_blasius"]["observed_orders"])
    assert abs(res["held_blasius"]["extrapolation_minus_mujoco_J"]) < 1e-5
