"""``amaps-mj validate``: engine plans, exit status, ``--json``, ``--engine`` and
``--baseline``.

No simulation runs here: ``compute`` is replaced by the committed full results
(re-derived), doctored where a test needs a check to fail or a metric to move, so these
tests check the command and the comparison, not the engines (tests/test_reports.py runs
a quick validation).
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
import json
from pathlib import Path
from typing import ClassVar

import pytest

from amaps_mj.cli import main
from amaps_mj.engines import registry
from amaps_mj.reports import baseline as bl
from amaps_mj.reports import validate as va

REPO = Path(__file__).resolve().parents[1]
COMMITTED = REPO / "reports/validation/results.json"


def committed() -> dict:
    res = json.loads(COMMITTED.read_text(encoding="utf-8"))
    res["derived"] = va.derive(res)
    return res


def _key(res, suffix: str) -> str:
    """The run key ending in suffix (with or without the engine in front)."""
    (k,) = [k for k in res["runs"] if va.run_key(k) == f"mujoco/{suffix}"]
    return k


@pytest.fixture
def stub(monkeypatch):
    """compute() returns ``stub.res`` (default: the committed results); figures are a
    placeholder; ``stub.calls`` records each compute call."""

    class S:
        res = committed()
        calls: ClassVar[list] = []

    def compute(quick=False, workers=None, progress=True, console=None, engines=None):
        S.calls.append((quick, engines))
        r = copy.deepcopy(S.res)
        r["mode"] = "quick" if quick else "full"
        r["derived"] = va.derive(r)
        return r

    def figures(res, out_dir):
        (out_dir / "stub.png").write_bytes(b"")
        return ["stub.png"]

    monkeypatch.setattr(va, "compute", compute)
    monkeypatch.setattr(va, "figures", figures)
    return S


def _validate(tmp_path, *extra):
    return main(["validate", "--quick", "--out", str(tmp_path / "v"), "--no-progress",
                 *extra])


# ------------------------------------------------------------------------ the plans
def test_every_engine_declares_what_validate_may_run():
    from amaps_mj import physics
    from amaps_mj.engines import mjx

    assert registry["analytic"].validation is None  # the reference
    assert registry["mujoco"].validation.integrator_names == physics.INTEGRATORS
    assert registry["mjx"].validation.integrator_names == mjx.INTEGRATORS
    for e in registry.values():
        p = e.validation
        if p is None:
            continue
        fields = {f.name for f in dataclasses.fields(e.options)}
        assert {p.integrator_option, p.step_option} <= fields, e.name
        for m in (p.rigid_model, p.damped_model):
            assert m is None or m in e.models, (e.name, m)
        # RK4 always; any other integrator of an order validate's grid has steps for (the
        # first-order ones by the engine's own names: Drake's Euler is semi_explicit_euler;
        # Pinocchio declares RK4 alone, its DOP853 has no step grid)
        assert p.order("RK4") == 4, e.name
        assert set(dict(p.integrators).values()) <= set(va.FULL["rigid_steps"]), e.name


def test_the_quick_grid_is_the_finest_part_of_the_full_grid():
    """Same windows; every quick step pair is a full step pair (so a quick run's orders
    and errors are a subset of a full baseline's, measured the same way)."""
    for k in ("rigid_periods", "damped_case", "damped_window_s"):
        assert va.QUICK[k] == va.FULL[k]
    for kind in ("rigid_steps", "damped_steps"):
        for order, steps in va.QUICK[kind].items():
            full = va.FULL[kind][order]
            assert set(itertools.pairwise(steps)) <= set(itertools.pairwise(full))
    for order, steps in va.QUICK["damped_steps"].items():  # where agreement is checked
        assert steps[-1] == va.FULL["damped_steps"][order][-1]


def test_the_committed_results_pass_in_quick_mode_on_the_quick_grid():
    """The quick grid's checks (each engine's), evaluated on the committed full runs
    restricted to it, all pass: the coarse damped first-order pair that failed before is
    not in it. Every order is assessed, except on an engine with float32 floors (Warp:
    RK4's damped orders lie at its floor)."""
    d = _quick_subset(committed())["derived"]  # derive does not read the mode
    assert d["n_fail"] == 0 and d["n_pass"] > 40
    for name, e in d["engines"].items():
        assert e["n_na"] == 0 or registry[name].validation.error_floors, name
    # The coarse pair of the damped first-order grid does fail (so the test can fail).
    coarse = va.orders(committed(), "mujoco", "damped", "implicit", "h_drift", 1e-13)
    assert coarse["pairs"][0]["dt"] == [4e-3, 2e-3] and coarse["pairs"][0]["order"] < 0.9


# ------------------------------------------------------------------------ exit status
def test_validate_passes_with_exit_0_and_json_per_engine_per_check(tmp_path, stub, capsys):
    assert _validate(tmp_path, "--json") == 0
    out = json.loads(capsys.readouterr().out)
    engines = out["results"]["engines"]
    assert sum(e["pass"] for e in engines.values()) == out["results"]["checks"]["pass"]
    eng = engines["mujoco"]
    assert eng["fail"] == 0 and eng["pass"] == len(eng["checks"])
    c = eng["checks"]["damped/implicit/order/h_drift"]
    assert c["pass"] is True and c["threshold"] == "first_order"
    assert c["band"][0] <= c["value"] <= c["band"][1]


def test_a_failed_check_exits_1_naming_it(tmp_path, stub, capsys):
    # Halving the finest implicit |h| drift error raises the measured order by 1 (to
    # about 2): outside the first-order band.
    k = _key(stub.res, "damped/implicit/0.0005")
    stub.res["runs"][k]["errors"]["h_drift"] *= 0.5
    assert _validate(tmp_path, "--json") == 1
    cap = capsys.readouterr()
    lines = [ln for ln in cap.err.splitlines() if ln.startswith("amaps-mj: validate:")]
    assert len(lines) == 1 and "mujoco/damped/implicit/order/h_drift" in lines[0]
    summary = json.loads(cap.out)  # the JSON summary is still printed
    assert summary["results"]["checks"]["failed"] == ["mujoco/damped/implicit/order/h_drift"]
    assert summary["results"]["engines"]["mujoco"]["checks"][
        "damped/implicit/order/h_drift"]["pass"] is False


@pytest.mark.parametrize(("args", "text"), [
    (["--engine", "analytic"], "is a reference, not an engine under test"),
    (["--engine", "nosuch"], "unknown engine 'nosuch'"),
])
def test_an_engine_validate_cannot_run_is_one_error_line(tmp_path, stub, capsys, args, text):
    assert _validate(tmp_path, *args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and text in err
    assert stub.calls == [] and not (tmp_path / "v").exists()


def test_engine_restricts_the_run(tmp_path, stub):
    assert _validate(tmp_path, "--engine", "mujoco", "--engine", "mujoco") == 0
    assert stub.calls == [(True, ["mujoco", "mujoco"])]
    assert va.engines_under_test(["mujoco", "mujoco"]) == ["mujoco"]


# ----------------------------------------------------------------------- the folder
def test_an_out_that_is_a_file_or_unwritable_is_refused_before_the_run(tmp_path, stub,
                                                                       capsys, monkeypatch):
    """Before, the whole validation ran first and its results were lost."""
    import os

    afile = tmp_path / "v"
    afile.write_text("x", encoding="utf-8")
    assert _validate(tmp_path) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"--out {afile} is a file, not a folder" in err[0]
    afile.unlink()
    locked = tmp_path / "ro"
    locked.mkdir()
    real = os.access  # the tests may run as root, for whom every folder is writable
    monkeypatch.setattr(os, "access", lambda p, m: False if Path(p) == locked
                        else real(p, m))
    assert main(["validate", "--quick", "--out", str(locked / "v"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{locked} is not writable" in err[0]
    assert stub.calls == [] and list(locked.iterdir()) == []


def test_a_second_run_into_one_folder_needs_force(tmp_path, stub, capsys):
    assert _validate(tmp_path) == 0
    first = (tmp_path / "v" / "results.json").read_bytes()
    capsys.readouterr()
    assert _validate(tmp_path) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "holds a report (README.md, results.json); give --force" \
        in err[0]
    assert len(stub.calls) == 1  # refused before the run
    stub.res["date"] = "a later run"
    assert _validate(tmp_path, "--force") == 0
    assert (tmp_path / "v" / "results.json").read_bytes() != first
    assert sorted(p.name for p in (tmp_path / "v").iterdir()) == [
        "README.md", "results.json", "stub.png"]  # no temporary or lock file left


def test_a_full_disk_while_writing_the_report_is_one_line(tmp_path, stub, capsys,
                                                          monkeypatch):
    """The disk fills while results.json is written (a fake write that stops after 4096
    bytes with ENOSPC): one line, exit 2, no fragment and no temporary file left."""
    import errno

    real = Path.write_bytes

    def full(self, data):
        if self.name.startswith(".results.json."):
            real(self, data[:4096])
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(self, data)

    monkeypatch.setattr(Path, "write_bytes", full)
    assert _validate(tmp_path) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == (f"amaps-mj: error: cannot write {tmp_path / 'v' / 'results.json'}: "
                       "the disk is full; the partial file was removed")
    assert sorted(p.name for p in (tmp_path / "v").iterdir()) == ["stub.png"]


# ------------------------------------------------------------------------- baseline
def _write(tmp_path, res, name="base.json") -> Path:
    p = tmp_path / name
    p.write_text(json.dumps(res), encoding="utf-8")
    return p


def test_the_baseline_against_itself_moves_nothing(tmp_path, stub, capsys):
    assert _validate(tmp_path, "--json", "--baseline", str(COMMITTED)) == 0
    b = json.loads(capsys.readouterr().out)["results"]["baseline"]
    assert b["moved"] == [] and b["regressions"] == [] and b["compared"] > 100
    assert b["digests"]["changed"] == 0
    assert b["engines_compared"] == sorted(va.engine_names(stub.res))


def test_a_doctored_baseline_is_a_regression_named_in_one_line(tmp_path, stub, capsys):
    """The baseline's rigid RK4 w error at 0.1 s made 30 % smaller: now is 43 % larger,
    beyond the 10 % tolerance (a regression); the order of that pair moves by
    log2(1/0.7) = 0.51 and of the next by -0.51, beyond 0.2 (regressions too). The
    Euler T error of the baseline made 12 % larger: now is 10.7 % smaller (moved, no
    regression), its orders move by log2(1.12) = 0.16, within 0.2."""
    base = committed()
    k = _key(base, "rigid/RK4/0.1")
    base["runs"][k]["w"] *= 0.7
    e = _key(base, "damped/Euler/0.001")
    base["runs"][e]["errors"]["T"] *= 1.12
    path = _write(tmp_path, base)
    assert _validate(tmp_path, "--json", "--baseline", str(path)) == 1
    cap = capsys.readouterr()
    b = json.loads(cap.out)["results"]["baseline"]
    moved = {m["metric"]: m for m in b["moved"]}
    assert moved["mujoco/rigid/RK4/0.1/w"]["regression"]
    assert moved["mujoco/rigid/RK4/0.1/w"]["change"] == f"{100 * (1 / 0.7 - 1):+.1f} %"
    assert moved["mujoco/rigid/RK4/order/w/0.2-0.1"]["regression"]
    assert moved["mujoco/rigid/RK4/order/w/0.1-0.05"]["regression"]
    assert not moved["mujoco/damped/Euler/0.001/T"]["regression"]
    assert "mujoco/damped/Euler/0.001/T" not in b["regressions"]
    assert set(b["regressions"]) == {"mujoco/rigid/RK4/0.1/w",
                                     "mujoco/rigid/RK4/order/w/0.2-0.1",
                                     "mujoco/rigid/RK4/order/w/0.1-0.05"}
    verdict = [ln for ln in cap.err.splitlines() if ln.startswith("amaps-mj: validate:")]
    assert len(verdict) == 1 and "3 regression(s)" in verdict[0]
    assert "REGRESSION mujoco/rigid/RK4/0.1/w" in cap.err  # the human lines


def test_a_wall_time_or_digest_change_is_not_a_regression(tmp_path, stub, capsys):
    base = committed()
    for r in base["runs"].values():
        if "wall_s" in r:
            r["wall_s"] *= 0.1
            r["state_digest"] = "0" * 16
    assert _validate(tmp_path, "--json", "--baseline", str(_write(tmp_path, base))) == 0
    b = json.loads(capsys.readouterr().out)["results"]["baseline"]
    assert b["regressions"] == [] and b["digests"]["same"] == 0
    assert b["wall_ratio_median"] == pytest.approx(10.0)


def test_errors_at_the_floor_are_not_compared():
    res = committed()
    base = copy.deepcopy(res)
    k = _key(base, "rigid/RK4/0.025")  # T drift at 0.025 s lies at the rounding floor
    floor = res["thresholds"]["floor_factor"]["value"] * res["thresholds"][
        "rounding_floor"]["value"]
    assert 2.0 * res["runs"][k]["T_drift"] < floor
    base["runs"][k]["T_drift"] *= 2.0  # still under the floor
    assert bl.compare(res, base)["moved"] == []


def _quick_subset(res: dict) -> dict:
    """A quick result made of the committed full runs on the quick grid (each quick run
    is a full run at the same step: the quick grid is the finest part of the full one)."""
    q = copy.deepcopy(res)
    q["mode"] = "quick"
    keep = {}
    for k, r in q["runs"].items():
        parts = va.run_key(k).split("/")
        if len(parts) == 4:
            order = 4 if parts[2] == "RK4" else 1
            if r["dt_s"] not in va.grid(True, parts[0])[f"{parts[1]}_steps"][order]:
                continue
        keep[k] = r
    q["runs"] = keep
    q["derived"] = va.derive(q)
    return q


def _verdict(err: str) -> list[str]:
    return [ln for ln in err.splitlines() if ln.startswith("amaps-mj: validate:")]


def _n_metrics(res: dict) -> int:
    """The metrics of a result counted by hand: per run its errors and digest, per
    engine, kind, integrator and error key one order per adjacent step pair, one per
    check."""
    rows: dict[tuple, int] = {}
    for k in res["runs"]:
        parts = va.run_key(k).split("/")
        if len(parts) == 4:
            rows[tuple(parts[:3])] = rows.get(tuple(parts[:3]), 0) + 1
    n = 0
    for (_, kind, _), m in rows.items():
        keys = len(va.RIGID_KEYS if kind == "rigid" else va.DAMPED_KEYS)
        n += m * (keys + 1) + (m - 1) * keys
    return n + len(va.derive(res)["checks"])


def test_the_baseline_line_says_how_many_of_each_side_were_compared(tmp_path, stub, capsys):
    """A quick run against the full committed baseline: every metric of the run has its
    partner; the baseline's metrics of steps outside the quick grid are counted as left
    out, not as unmatched."""
    stub.res = _quick_subset(committed())
    assert _validate(tmp_path, "--json", "--baseline", str(COMMITTED)) == 0
    cap = capsys.readouterr()
    b = json.loads(cap.out)["results"]["baseline"]
    n_run, n_base = _n_metrics(stub.res), _n_metrics(committed())
    assert n_run < n_base
    assert b["counts"]["run"] == n_run and b["counts"]["baseline"] == n_base
    assert b["counts"]["paired"] == n_run
    assert b["counts"]["left_out_by_quick"] == n_base - n_run
    assert b["unmatched"] == {"run": [], "baseline": []} and b["cannot_compare"] == []
    assert f"metrics compared of {n_run} in the run and {n_base} in the baseline" in cap.err
    assert f"left out: {n_base - n_run} metrics of steps outside the quick grid" in cap.err


def _scaled(x):
    """Every float x -> 1.5 x + 1e-3 (steps included): a baseline that shares no run."""
    if isinstance(x, dict):
        return {k: _scaled(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_scaled(v) for v in x]
    if isinstance(x, float):
        return 1.5 * x + 1e-3
    return x


def test_a_baseline_that_shares_no_run_exits_1_with_the_counts(tmp_path, stub, capsys):
    stub.res = _quick_subset(committed())
    path = _write(tmp_path, _scaled(committed()))
    assert _validate(tmp_path, "--json", "--baseline", str(path)) == 1
    cap = capsys.readouterr()
    b = json.loads(cap.out)["results"]["baseline"]
    # A run of the quick grid pairs only where a full step maps onto it (2 ms -> 4 ms);
    # every other run's digest has no partner (the checks of no one step still pair).
    scaled = {(*va.run_key(k).split("/")[:3], 1.5 * r["dt_s"] + 1e-3)
              for k, r in committed()["runs"].items() if "dt_s" in r}
    lone = [va.run_key(k) for k, r in stub.res["runs"].items() if "dt_s" in r
            and (*va.run_key(k).split("/")[:3], r["dt_s"]) not in scaled]
    assert len(lone) > 30
    assert all(f"{k}/digest" in b["unmatched"]["run"] for k in lone)
    assert len([m for m in b["unmatched"]["run"] if m.endswith("/digest")]) == len(lone)
    verdict = _verdict(cap.err)
    assert len(verdict) == 1 and "cannot be compared" in verdict[0]
    assert f"{len(b['unmatched']['run'])} of the {_n_metrics(stub.res)} metrics of the run " \
           "have no partner in the baseline" in verdict[0]


def test_a_baseline_from_another_grid_exits_1(tmp_path, stub, capsys):
    """The committed runs at twice their steps (keys and dt_s): a full result of another
    grid, against a full run: nothing shared but the checks of no one step."""
    base = committed()
    runs = {}
    for k, r in base["runs"].items():
        parts = k.split("/")
        if len(parts) == 4 or (len(parts) == 3 and parts[0] in ("rigid", "damped")):
            r = {**r, "dt_s": 2 * r["dt_s"]}
            k = "/".join([*parts[:-1], f"{r['dt_s']:g}"])
        runs[k] = r
    base["runs"] = runs
    assert main(["validate", "--out", str(tmp_path / "v"), "--no-progress", "--json",
                 "--baseline", str(_write(tmp_path, base))]) == 1
    cap = capsys.readouterr()
    b = json.loads(cap.out)["results"]["baseline"]
    assert b["unmatched"]["run"] and b["unmatched"]["baseline"]
    verdict = _verdict(cap.err)
    assert len(verdict) == 1 and "have no partner in the run" in verdict[0]


@pytest.mark.parametrize("bad", [float("nan"), None, float("inf")])
def test_a_non_finite_baseline_exits_1(tmp_path, stub, capsys, bad):
    """Every error of the baseline NaN (or null, as a results.json records a NaN, or
    infinite): no error can move beyond a tolerance, so the comparison fails."""
    base = committed()
    n = 0
    for key, r in base["runs"].items():
        if "dt_s" not in r:
            continue
        errs = r.get("errors", r)
        for k in va.RIGID_KEYS if "/rigid/" in va.run_key(key) else va.DAMPED_KEYS:
            errs[k] = bad
            n += 1
    assert _validate(tmp_path, "--json", "--baseline", str(_write(tmp_path, base))) == 1
    cap = capsys.readouterr()
    b = json.loads(cap.out)["results"]["baseline"]
    errors = [m for m in b["non_finite"] if m["class"] == "error"]
    assert len(errors) == n and all(m["in"] == ["baseline"] for m in errors)
    # inf / inf makes an order NaN too: those count beside the errors
    verdict = _verdict(cap.err)
    assert len(verdict) == 1 and f"{len(b['non_finite'])} error(s) or order(s) are not " \
        "finite" in verdict[0] and "cannot be compared" in verdict[0]


def test_a_nan_error_of_the_run_exits_1(tmp_path, stub, capsys):
    """A NaN error in the run itself: |nan - b| / b > 10 % is false, so before it passed
    as 'within tolerance'."""
    k = _key(stub.res, "rigid/RK4/0.1")
    stub.res["runs"][k]["w"] = float("nan")
    assert _validate(tmp_path, "--json", "--baseline", str(COMMITTED)) == 1
    cap = capsys.readouterr()
    b = json.loads(cap.out)["results"]["baseline"]
    # The orders of its two step pairs are then not assessed (NaN is not above the
    # floor): the error alone is non-finite.
    assert {m["metric"]: m["in"] for m in b["non_finite"]} == {
        "mujoco/rigid/RK4/0.1/w": ["run"]}
    assert "1 error(s) or order(s) are not finite numbers (e.g. mujoco/rigid/RK4/0.1/w in " \
        "the run)" in _verdict(cap.err)[0]


def test_errors_divided_by_10_are_regressions(tmp_path, stub, capsys):
    """A baseline ten times more accurate: each error above the floor now is 900 % larger
    (beyond 10 %): every one a regression, and the comparison itself stands."""
    base = committed()
    for key, r in base["runs"].items():
        if "dt_s" in r:
            errs = r.get("errors", r)
            for k in va.RIGID_KEYS if "/rigid/" in va.run_key(key) else va.DAMPED_KEYS:
                errs[k] /= 10
    assert _validate(tmp_path, "--json", "--baseline", str(_write(tmp_path, base))) == 1
    cap = capsys.readouterr()
    b = json.loads(cap.out)["results"]["baseline"]
    assert b["cannot_compare"] == [] and len(b["regressions"]) > 100
    assert all(m["change"] == "+900.0 %" for m in b["moved"] if m["class"] == "error")
    assert "regression(s)" in _verdict(cap.err)[0]


@pytest.mark.parametrize("content", [None, "{not json", '{"report": "reproduce"}',
                                     b'{"report": "\xff\xfe validate"}',
                                     '{"report": "validate", "runs": {"reference_floor": '
                                     '{}}, "thresholds": {}}'])
def test_an_unreadable_or_malformed_baseline_is_one_line_exit_2(tmp_path, stub, capsys,
                                                                 content):
    path = tmp_path / "b.json"
    if isinstance(content, bytes):  # not UTF-8
        path.write_bytes(content)
    elif content is not None:
        path.write_text(content, encoding="utf-8")
    assert _validate(tmp_path, "--baseline", str(path)) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith(f"amaps-mj: error: --baseline {path}")
    assert stub.calls == []  # checked before any run


# ------------------------------------------------------------------------------ MJX
def test_the_mjx_rigid_model_matches_the_c_engine_through_the_seam():
    """validate's rigid task on MJX (Euler at 2 ms, one period: 4500 steps; Euler compiles
    in a few seconds, RK4 in half a minute) against the C engine's: the same method in
    float64, so the errors against the exact solution (about 1e-3) agree to rounding
    (1e-16 per step over 4500 steps: 1e-9 relative is 1e3 times that), far under the
    10 % baseline tolerance."""
    if not registry["mjx"].available():
        pytest.skip(f"the mjx engine is not installed ({registry['mjx'].install_hint})")
    c = va.rigid_task("mujoco", "Euler", (2e-3,), 1)[0]
    j = va.rigid_task("mjx", "Euler", (2e-3,), 1)[0]
    assert j["steps"] == c["steps"] and j["t_end_s"] == c["t_end_s"]
    for k in ("w", "attitude", "T_drift", "h_drift"):
        assert j[k] == pytest.approx(c[k], rel=1e-9), k
    assert c["w"] > 1e-5  # above the floor: a real error is compared


# -------------------------------------------------------------------------- releases
def test_the_releases_table_has_a_row_per_release_and_each_moved_metric(tmp_path, stub,
                                                                         capsys):
    """Records as releases.py writes them: one from a real (stubbed) validate summary
    with a doctored baseline, one of a release that does not import (in the earlier form,
    ``mujoco`` only), one of a port beside its MuJoCo release."""
    from amaps_mj.reports import releases

    base = committed()
    base["runs"][_key(base, "rigid/RK4/0.1")]["attitude"] *= 0.5
    assert _validate(tmp_path, "--json", "--baseline", str(_write(tmp_path, base))) == 1
    summary = json.loads(capsys.readouterr().out)
    recs = tmp_path / "rec"
    recs.mkdir()
    for v, code, s, err in (("9.1.0", 1, summary, None),
                            ("9.0.0", 1, None, "ImportError: no mj_fancy")):
        (recs / f"mujoco-{v}.json").write_text(json.dumps(
            {"mujoco": v, "command": "x", "exit_status": code, "wall_s": 1.0, "summary": s,
             "error": err, "verdict_line": "amaps-mj: validate: 3 regression(s)"}))
    (recs / "mujoco-mjx-9.1.0.json").write_text(json.dumps(
        {"package": "mujoco-mjx", "version": "9.1.0", "mujoco": "9.0.0",
         "installed": {"mujoco": "9.0.0", "mujoco-mjx": "9.1.0"}, "command": "x",
         "exit_status": 0, "wall_s": 2.0, "summary": summary, "error": None,
         "verdict_line": None}))
    (recs / "earlier.md").write_text("| 8.0.0 | 0 | kept as it was |\n")
    md = releases.table(recs)
    assert md.rstrip().endswith("## Earlier runs without records\n\n| 8.0.0 | 0 | kept as "
                                "it was |")
    rows = [ln for ln in md.splitlines() if ln.startswith("| mujoco")]
    # C releases first, newest first, then the port, with the MuJoCo it ran beside
    assert [r.split(" | ")[:3] for r in rows] == [["| mujoco", "9.1.0", "9.1.0"],
                                                  ["| mujoco", "9.0.0", "9.0.0"],
                                                  ["| mujoco-mjx", "9.1.0", "9.0.0"]]
    assert "does not run: `ImportError: no mj_fancy`" in rows[1]
    assert "| `mujoco/rigid/RK4/0.1/attitude` |" in md and "| yes |" in md
    assert "## mujoco-mjx 9.1.0" in md and "Installed: mujoco 9.0.0, mujoco-mjx 9.1.0" in md
    assert releases.main(["table", str(tmp_path / "none"), str(tmp_path / "r.md")]) == 2


def test_releases_newest_reads_the_version_from_pips_report(tmp_path):
    """``newest`` takes the version pip's dry-run report names for the package (a stand-in
    for pip prints a report as pip 23+ writes it), and a report without it is one error."""
    import sys

    from amaps_mj.reports import releases

    report = {"install": [{"metadata": {"name": "mujoco-warp", "version": "9.2.1"}}]}
    fake = tmp_path / "fakepy"
    fake.write_text(f"#!{sys.executable}\nimport sys\nprint({json.dumps(json.dumps(report))})\n")
    fake.chmod(0o755)
    assert releases.newest("mujoco-warp", python=str(fake)) == "9.2.1"
    with pytest.raises(RuntimeError, match="no release of mujoco-mjx"):
        releases.newest("mujoco-mjx", python=str(fake))


def test_validate_newest_pairs_a_ports_newest_release_with_mujocos_newest():
    """The nox session of `make releases-newest` on a stand-in session: it asks
    releases.py for the newest release of the port and of MuJoCo, installs the project with
    the port's extra, then both wheels, and records the port's release."""
    pytest.importorskip("nox")
    import importlib.util

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location("noxfile_under_test", root / "noxfile.py")
    noxfile = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(noxfile)
    newest = {"mujoco": "9.3.0", "mujoco-warp": "9.2.1"}

    class Session:
        def __init__(self):
            self.installs, self.runs = [], []

        def run(self, *args, silent=False):
            self.runs.append(args)
            return newest[args[-1]] + "\n" if args[2] == "newest" else None

        def install(self, *args):
            self.installs.append(args)

        def log(self, *args):
            pass

    s = Session()
    noxfile.validate_newest.func(s, package="mujoco-warp")
    assert s.installs == [("-e", ".[warp]"), ("mujoco==9.3.0", "mujoco-warp==9.2.1")]
    assert s.runs[-1] == ("python", noxfile.SCRIPT, "run", "--package", "mujoco-warp",
                          "--version", "9.2.1", "--out", noxfile.OUT, "--baseline",
                          noxfile.BASELINE)
