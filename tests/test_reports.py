"""The two public reports (``amaps-mj reproduce`` and ``amaps-mj validate``) in --quick mode.

One run of each (module fixtures, both cores): the report's structure (sections, figures,
JSON), that the Markdown is exactly what rendering the JSON gives, and that every number
in the Markdown's tables and discussion is a value of the JSON rounded to the printed
precision (numbers are never typed into the report).
"""

from __future__ import annotations

import json
import time

import pytest

from amaps_mj.reports import common
from amaps_mj.reports import reproduce as rp
from amaps_mj.reports import validate as va

QUICK_BUDGET_S = 120.0
"""The brief: --quick runs in under 2 minutes (measured here: about 10 s each)."""


@pytest.fixture(scope="module")
def reproduce_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    t0 = time.perf_counter()
    res = rp.compute(quick=True, progress=False)
    files = rp.write_report(res, out)
    return out, files, time.perf_counter() - t0


@pytest.fixture(scope="module")
def validate_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("validation")
    t0 = time.perf_counter()
    res = va.compute(quick=True, progress=False)
    files = va.write_report(res, out)
    return out, files, time.perf_counter() - t0


def _check_provenance(out, render):
    md = (out / "README.md").read_text(encoding="utf-8")
    res = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert render(res) == md  # the Markdown is a pure function of the JSON
    values = common.json_numbers(res)
    tokens = common.numbers_in_markdown(md, common.json_texts(res))
    assert len(tokens) > 100
    bad = [t for t in tokens if not common.token_matches(t, values)]
    assert not bad, f"numbers in the report that are not JSON values: {bad[:20]}"
    for name in ("amaps-mj", "Regenerate", "Versions", res["versions"]["mujoco"]):
        assert name in md
    return md, res


def test_reproduce_quick_report(reproduce_out):
    out, files, wall = reproduce_out
    assert wall < QUICK_BUDGET_S
    md, res = _check_provenance(out, rp.render)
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
    _, _, _ = reproduce_out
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
    assert 30.0 < k["theta_mean_end_deg"] < 40.0


def test_validate_quick_report(validate_out):
    out, files, wall = validate_out
    assert wall < QUICK_BUDGET_S
    md, res = _check_provenance(out, va.render)
    for section in ("## Rigid bus against the exact torque-free solution",
                    "## Damped model against the analytic full model", "## Pass / fail",
                    "## Cost per accuracy", "## Findings about the engine"):
        assert section in md
    for f in files["figures"]:
        assert f.read_bytes()[:4] == b"\x89PNG" and f"]({f.name})" in md
    # Every threshold used by a check has a reason.
    for c in res["derived"]["checks"]:
        if c["threshold"]:
            assert res["thresholds"][c["threshold"]]["reason"]
    f = res["runs"]["findings"]
    assert f["mjdata_has_M"] and not f["mjdata_has_qM"]
    assert all(res["derived"]["same"]["damped"]["implicitfast_eq_euler"])
