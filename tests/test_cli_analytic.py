"""The command line for the analytic engine: JSON contract and one-line errors."""

import json
import math
import subprocess
import sys

import pytest

from amaps_mj.cli import main
from amaps_mj.output import read_series

SIMULATE_KEYS = {
    "engine", "model", "case", "minutes", "theta0_deg", "energy_drop_fraction",
    "energy_lost_fraction", "theta_end_deg", "separatrix_time_s", "final_sense",
    "h_drift_rel", "energy_balance_rel", "reynolds_min", "reynolds_max", "wall_s",
}


def run_json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_simulate_json_has_the_contract_keys_and_consistent_numbers(capsys, tmp_path):
    out = tmp_path / "k.parquet"
    res = run_json(capsys, ["simulate", "--engine", "analytic", "--model", "full", "--case",
                            "K", "--minutes", "2", "--theta0", "80", "--out", str(out),
                            "--json", "--no-progress"])
    assert SIMULATE_KEYS <= set(res)
    assert res["theta0_deg"] == pytest.approx(80.0)
    series = read_series(out)
    assert series["t_s"][-1] == pytest.approx(120.0)
    t0, t_end = series["T_J"][0], series["T_J"][-1]
    # The summary is computed from the very samples in the file.
    assert res["energy_drop_fraction"] == pytest.approx((t0 - t_end) / t0, rel=1e-12)
    assert res["theta_end_deg"] == pytest.approx(math.degrees(series["theta_rad"][-1]))
    assert res["reynolds_max"] == pytest.approx(series["reynolds"].max())


def test_simulate_from_a_toml_config_matches_the_case(capsys, tmp_path):
    assert main(["cases", "--case", "H", "--toml"]) == 0
    cfg_file = tmp_path / "h.toml"
    cfg_file.write_text(capsys.readouterr().out)
    common = ["simulate", "--minutes", "1", "--json", "--no-progress", "--out"]
    a = run_json(capsys, [*common, str(tmp_path / "a.csv"), "--case", "H"])
    b = run_json(capsys, [*common, str(tmp_path / "b.csv"), "--config", str(cfg_file)])
    assert a["energy_drop_fraction"] == b["energy_drop_fraction"]  # same numbers, bitwise
    assert b["case"] == "H"  # the printed TOML carries the case name


def test_cases_json_lists_all_eleven(capsys):
    res = run_json(capsys, ["cases", "--json"])
    assert [c["case"] for c in res["cases"]] == list("ABCDEFGHIJK")
    k = res["cases"][-1]
    assert k["paper_units"]["w0_rad_min"] == pytest.approx(60.0)
    assert k["si"]["slug_mass_kg"] > 0


@pytest.mark.parametrize(("argv", "message"), [
    (["simulate", "--case", "Q"], "unknown case 'Q'"),
    (["simulate", "--case", "K", "--theta0", "200"], "theta0_rad must lie in [0, 180] deg"),
    (["simulate", "--case", "K", "--model", "free"], "not a model of the analytic engine"),
    (["simulate", "--case", "K", "--minutes", "0"], "minutes (--minutes) must be positive"),
    (["simulate", "--config", "/nonexistent.toml"], "cannot read config file"),
    (["simulate", "--case", "K", "--config", "x.toml"], "either --case or --config"),
    (["simulate", "--case", "K", "--out", "/tmp/x.txt"], "must end in .parquet or .csv"),
    (["simulate", "--case", "K", "--rtol", "2"], "rtol (--rtol) must lie in"),
])
def test_bad_input_gives_one_line_and_exit_2(capsys, argv, message, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # without --out simulate writes under ./out
    assert main([*argv, "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err
    assert len(err.splitlines()) == 1


def test_console_script_runs_and_fails_cleanly():
    """The installed entry point: no traceback for a bad case, exit status 2."""
    proc = subprocess.run([sys.executable, "-m", "amaps_mj.cli", "simulate", "--case", "Z"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip() == ("amaps-mj: error: unknown case 'Z'; Table 1 has cases "
                                   "A, B, C, D, E, F, G, H, I, J, K")


def test_stability_json_intermediate_axis_unstable_for_every_model(capsys):
    """Spin about the intermediate axis (x, B) is unstable whatever the damper: the rigid
    body's real eigenvalue pair survives the slug (Landau-Lifshitz sec. 37)."""
    res = run_json(capsys, ["stability", "--case", "K", "--json"])
    verdicts = {(r["model"], r["axis"]) for r in res["axes"] if r["verdict"] ==
                "linearly unstable"}
    for model in ("rigid", "frictionless", "blasius", "viscous"):
        assert (model, "x") in verdicts
    # The Blasius slug linearizes exactly like the frictionless one (zero slope at a' = 0).
    fr = [r["eigenvalues"] for r in res["axes"] if r["model"] == "frictionless"]
    bl = [r["eigenvalues"] for r in res["axes"] if r["model"] == "blasius"]
    assert fr == bl


def test_until_nutation_stops_once_the_cycle_mean_is_under_the_threshold(capsys, tmp_path):
    """Case K crosses the separatrix near 19 min; the cycle-mean of nu (min(theta,
    180 deg - theta) after the crossing, docs/model.md §9.2) then falls below 60 deg well
    within the 60 min cap. The stop is checked against the samples."""
    import numpy as np

    from analytic.diagnostics import cycle_mean_nutation, side_nu_angle

    out = tmp_path / "k.parquet"
    res = run_json(capsys, ["simulate", "--case", "K", "--minutes", "60", "--until-nutation",
                            "60", "--out", str(out), "--json", "--no-progress"])
    assert res["stopped_at_nutation"] is True
    assert res["minutes_run"] < 60.0
    s = read_series(out)
    assert res["separatrix_time_s"] is not None
    after = np.asarray(s["t_s"]) >= res["separatrix_time_s"]
    _, means = cycle_mean_nutation(np.asarray(s["t_s"])[after],
                                   side_nu_angle(np.asarray(s["theta_rad"])[after]))
    assert math.degrees(means[-1]) < 60.0


@pytest.mark.parametrize(("argv", "message"), [
    (["simulate", "--minutes", "abc"], "Invalid value for '--minutes'"),
    (["simulate", "--bogus"], "No such option: --bogus"),
    (["simulat"], "No such command 'simulat'"),
])
def test_usage_errors_give_one_line_and_exit_2(capsys, argv, message):
    """Typer's own usage errors (it bundles its own click) also end in one line."""
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err
    assert len(err.splitlines()) == 1
    assert "Traceback" not in err
