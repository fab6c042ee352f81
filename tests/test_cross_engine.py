"""The cross-engine table (reports/validation/cross-engine.md, amaps_mj/reports/cross_engine.py).

The quick mode on the engines of the base install (analytic, mujoco); the committed report
is its JSON rendered, every number of it traced by key to the JSON (tests/report_trace.py);
every engine's peer-run declaration names its own models and options.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
from pathlib import Path

import pytest
import report_trace as rt

from amaps_mj.engines import registry
from amaps_mj.reports import common
from amaps_mj.reports import cross_engine as xe

ROOT = Path(__file__).resolve().parents[1]
MODULES = (common, xe)  # where ``fmt`` is bound
FOLDER = ROOT / "reports" / "validation"

# Numbers printed but not traced to a JSON value, each with its reason (pattern over the
# printed line that covers the number, reason).
UNTRACED = [
    (r"15/16|to the fourth", "RK4: 1 - 2^-4 of the error at half the step; its order"),
    (r"\(2 cores\)", "the machine's core count, prose"),
    (r"1-minute load", "the window of the load average"),
    (r"T\(0\)", "the notation of the initial energy, not a value"),
    (r"tighter-N", "the name pattern of the tighter runs"),
    (r"tighter-\d", "the run label (tighter-1, tighter-2)"),
    (r"1 / mass", "the form of the heavy-hub limit, the engine's declaration"),
]


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    """The quick table on the base install's engines, written and read back."""
    res = xe.compute(quick=True, engines=["analytic", "mujoco"], workers=1, progress=False)
    out = tmp_path_factory.mktemp("xe")
    files = xe.write_report(res, out)
    return json.loads(files["json"].read_text(encoding="utf-8")), files


def _kind(res, system, slug):
    return next(k for k in res["kinds"] if (k["system"], k["slug"]) == (system, slug))


def _row(kind, engine, run):
    return next(r for r in kind["rows"] if (r["engine"], r["run"]) == (engine, run))


def test_the_quick_table_is_its_json_rendered_and_every_number_traced(quick):
    res, files = quick
    assert xe.render(res) == files["markdown"].read_text(encoding="utf-8")
    _check_trace(res)


def test_the_committed_report_is_its_json_rendered_and_traced():
    path = FOLDER / "cross-engine.json"
    if not path.is_file():
        pytest.skip("no committed cross-engine table yet")
    res = json.loads(path.read_text(encoding="utf-8"))
    assert xe.render(res) == (FOLDER / "cross-engine.md").read_text(encoding="utf-8")
    _check_trace(res)


def _check_trace(res):
    traced, untraced, problems = rt.check_trace(xe.render, res, MODULES)
    assert not problems, problems[:10]
    assert len(traced) > 30
    loose, _ = rt.unexplained(untraced, UNTRACED, width=120)
    assert not loose, f"numbers not traced to a JSON value: {loose[:10]}"
    _, calls = rt.traced_render(xe.render, res, MODULES)
    paths = sorted({calls[t.call].path for t in traced}, key=str)
    confirmed, bad, _ = rt.check_causal(xe.render, res, MODULES, paths[::7])
    assert not bad, bad[:10]
    assert len(confirmed) >= 0.8 * len(paths[::7])


def test_the_quick_runs_compare_what_the_base_install_has(quick):
    res, _ = quick
    for k in res["kinds"]:
        # The reference is chosen by declared facts: the C engine (float64, fixed-step RK4,
        # friction at every stage, a frictionless option); the analytic engine has no
        # fixed step.
        assert k["reference_engine"] == "mujoco"
        assert k["rows"], k["label"]
    missing = {(k["system"], k["slug"]): {m["engine"]: m["reason"] for m in k["missing"]}
               for k in res["kinds"]}
    assert missing == {("free", "none"): {"analytic": "no free model"},
                       ("free", "damped"): {"analytic": "no free model"},
                       ("pinned", "none"): {"analytic": "no frictionless option"},
                       ("pinned", "damped"): {}}
    for system in ("free", "pinned"):
        # Frictionless, the energy stays: RK4 at 5 ms keeps T to about 1e-13 of T0 over
        # 600 s of case K (amaps_mj/step_size.py), so 1e-10 of T0 over 20 s is loose.
        for r in _kind(res, system, "none")["rows"]:
            assert abs(r["e_lost_J"]) < 1e-10 * r["T0_J"], r
    # Every run of these engines ends on a sample at exactly t_end (5 ms and the default
    # steps divide the 1 s sampling).
    assert all(r["at_end"] for k in res["kinds"] for r in k["rows"])


def test_the_reference_runs_below_what_it_checks(quick):
    res, _ = quick
    k = _kind(res, "pinned", "damped")
    err = abs(k["reference_error"]["e_minus_J"])
    eq = _row(k, "mujoco", "equal")["vs_reference"]
    # RK4 at 5 ms against 1.25 ms: the error falls as dt^4, so the 5 ms run's distance from
    # the reference is about 256 times the reference's own error (its distance from the
    # tighter run at 0.625 ms); a factor 4 leaves room for higher-order terms, an error
    # that is not yet asymptotic, and float64 rounding.
    assert abs(eq["e_minus_J"]) > 4 * err
    assert eq["e_determined"]
    # The analytic engine's tighter runs converge on the reference: each decade of rtol
    # closer (DOP853's error falls with rtol), down to the reference's own error or the
    # rounding of T0 (float64: 1e-13 relative over the run).
    runs = ["default"] + [f"tighter-{i + 1}"
                          for i in range(len(registry["analytic"].peers.tighter))]
    gaps = [abs(_row(k, "analytic", run)["vs_reference"]["e_minus_J"]) for run in runs]
    floor = max(err, 1e-13 * k["reference"]["T0_J"])
    assert len(gaps) >= 2
    for coarse, fine in itertools.pairwise(gaps):
        assert fine < max(coarse, 10 * floor)


def test_every_engine_declares_its_own_models_and_options():
    for name, e in registry.items():
        p = e.peers
        fields = {f.name for f in dataclasses.fields(e.options)}
        for m in (p.free_model, p.pinned_model):
            assert m is None or m in e.models, (name, m)
        for opts in (p.frictionless or {}, p.fixed_step or {}, *p.tighter):
            assert set(opts) <= fields, (name, opts)
        if p.fixed_step is not None:
            assert p.step_option in fields, name
        assert p.precision in ("float64", "float32"), name


def test_an_unknown_engine_is_refused_in_one_line():
    with pytest.raises(xe.AmapsError, match="unknown engine"):
        xe.compute(quick=True, engines=["nope"], workers=1, progress=False)


def test_the_command_refuses_bad_input(capsys):
    assert xe.main(["--quick", "--workers", "0"]) == 2
    assert "--workers" in capsys.readouterr().err


def test_the_table_is_replaced_only_with_force_and_beside_other_reports(tmp_path, capsys):
    # reports/validation holds validate's README.md and results.json: the table's own
    # files decide (a folder holding only another report is no refusal), and its own
    # table is replaced only with --force, refused before any run.
    from amaps_mj.reports.common import report_out_dir

    (tmp_path / "README.md").write_text("validate's report\n")
    assert report_out_dir(tmp_path, False, "reports/validation", [], False,
                          xe.STEMS) == tmp_path
    (tmp_path / xe.STEMS[1]).write_text("{}\n")
    assert xe.main(["--out", str(tmp_path), "--engines", "analytic"]) == 2
    assert "--force" in capsys.readouterr().err
    assert (tmp_path / xe.STEMS[1]).read_text() == "{}\n"
