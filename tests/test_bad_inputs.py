"""Bad command-line values: each is answered with one ``amaps-mj: error:`` line on
stderr and exit status 2, before anything is created.

The table runs in process (:func:`amaps_mj.cli.main`) in an empty folder; a few rows run
again as real processes, where a traceback would show. The expected text is a part of
the message naming the option or the limit, so that a row passes only for its own reason.
"""

import subprocess
import sys

import pytest

from amaps_mj.cli import main
from amaps_mj.engines import available_engines

MUJOCO = pytest.mark.skipif("mujoco" not in available_engines(), reason="needs MuJoCo")
SIM = ["simulate", "--case", "K", "--no-progress"]
MJ = [*SIM, "--engine", "mujoco"]
# The messages of the stated domains (analytic/domain.py): Python name, then the flag.
SDT = r"sample_dt_s \(--sample-dt\) must be positive"
UN = r"until_nutation_deg \(--until-nutation\) must lie in \(0, 180\)"
RTOL = r"rtol \(--rtol\) must (be finite|lie in \[1e-15, 0.01\))"
DT = r"dt_s \(--dt\) must (be finite|lie in \(0, 10000\] s)"
ODT = r"omega_dt_rad \(--omega-dt\) must (be finite|lie in \(0, 1\] rad)"

BAD = [
    # run length: finite, positive, at most 1e9 samples
    ([*SIM, "--minutes", "1e300"], r"would write 1.91e\+302 samples .* at most 1e\+09"),
    ([*SIM, "--minutes", "1e9"], r"would write 1.91e\+11 samples"),
    ([*SIM, "--minutes", "nan"], r"minutes \(--minutes\) must be positive and finite, got nan"),
    ([*SIM, "--minutes", "inf"], r"minutes \(--minutes\) must be positive and finite, got inf"),
    ([*SIM, "--minutes", "-1"], r"minutes \(--minutes\) must be positive"),
    ([*SIM, "--minutes", "0"], r"minutes \(--minutes\) must be positive"),
    # sampling interval: finite, positive, at most the run
    ([*SIM, "--sample-dt", "inf"], SDT + r" and finite, got inf"),
    ([*SIM, "--sample-dt", "nan"], SDT + r" and finite, got nan"),
    ([*SIM, "--sample-dt", "0"], SDT),
    ([*SIM, "--sample-dt", "-1"], SDT),
    ([*SIM, "--sample-dt", "1e-300"], r"would write 1.8e\+303 samples"),
    ([*SIM, "--minutes", "1", "--sample-dt", "61"], "--sample-dt 61 s is longer than the run"),
    # the early stop: an angle in (0, 180) deg
    ([*SIM, "--until-nutation", "nan"], UN + r" deg"),
    ([*SIM, "--until-nutation", "-5"], UN + r" deg, got -5"),
    ([*SIM, "--until-nutation", "0"], UN),
    ([*SIM, "--until-nutation", "180"], UN),
    ([*SIM, "--until-nutation", "inf"], UN),
    # the initial tilt: [0, 180] deg
    ([*SIM, "--theta0", "-1"], r"theta0_rad must lie in \[0, 180\] deg, got -1 deg"),
    ([*SIM, "--theta0", "181"], r"theta0_rad must lie in \[0, 180\] deg, got 181 deg"),
    ([*SIM, "--theta0", "nan"], "theta0_rad must be finite"),
    ([*SIM, "--theta0", "inf"], "theta0_rad must be finite"),
    # the analytic tolerance
    ([*SIM, "--rtol", "nan"], RTOL),
    ([*SIM, "--rtol", "inf"], RTOL),
    ([*SIM, "--rtol", "-1"], RTOL),
    # names
    (["simulate", "--case", "Z", "--no-progress"], "unknown case 'Z'"),
    (["simulate", "--case", "nan", "--no-progress"], "unknown case 'nan'"),
    ([*SIM, "--engine", "nosuch"], "unknown engine 'nosuch'"),
    ([*SIM, "--model", "nosuch"], "--model 'nosuch' is not a model of the analytic engine"),
    ([*SIM, "--out", "x.txt"], "--out x.txt must end in .parquet or .csv"),
    (["simulate", "--config", "nofile.toml", "--no-progress"], "cannot read config file"),
    # MuJoCo: the step (finite, positive, at most 1e9 steps a run)
    pytest.param([*MJ, "--dt", "1e-300"], r"would take 1.8e\+303 MuJoCo steps .* at most "
                 r"1e\+09", marks=MUJOCO),
    pytest.param([*MJ, "--omega-dt", "1e-300"], r"MuJoCo steps", marks=MUJOCO),
    pytest.param([*MJ, "--minutes", "2e5", "--sample-dt", "600"],
                 r"would take 2.05e\+09 MuJoCo steps", marks=MUJOCO),
    pytest.param([*MJ, "--minutes", "1e9"], r"would write 1.91e\+11 samples", marks=MUJOCO),
    pytest.param([*MJ, "--minutes", "1", "--sample-dt", "61"], "longer than the run",
                 marks=MUJOCO),
    pytest.param([*MJ, "--dt", "nan"], DT, marks=MUJOCO),
    pytest.param([*MJ, "--dt", "inf"], DT, marks=MUJOCO),
    pytest.param([*MJ, "--dt", "-1"], DT, marks=MUJOCO),
    pytest.param([*MJ, "--omega-dt", "nan"], ODT, marks=MUJOCO),
    pytest.param([*MJ, "--omega-dt", "inf"], ODT, marks=MUJOCO),
    pytest.param([*MJ, "-O", "dt_s=nan"], DT, marks=MUJOCO),
    pytest.param([*MJ, "--omega-dt", "1e300"], ODT, marks=MUJOCO),
    pytest.param([*MJ, "--integrator", "Euler", "--omega-dt", "0.02"],
                 "Euler needs Omega dt <= 0.01 rad", marks=MUJOCO),
    pytest.param([*MJ, "-O", "dt_s=abc"], "--dt of the mujoco engine takes a value of type",
                 marks=MUJOCO),
    pytest.param([*MJ, "--integrator", "nan"], "unknown integrator 'nan'", marks=MUJOCO),
    # the other commands
    (["cases", "--case", "Z"], "unknown case 'Z'"),
    (["inertia", "--case", "Z"], "unknown case 'Z'"),
    (["inertia", "--geometry", "nofile.toml"], "cannot read geometry file"),
    (["stability", "--case", "Z"], "unknown case 'Z'"),
    (["stability", "--case", "K", "--fidelity", "nan"], "unknown fidelity 'nan'"),
    (["demo", "--minutes", "nan"], r"minutes \(--minutes\) must be positive and finite, got nan"),
    (["demo", "--minutes", "-1"], r"minutes \(--minutes\) must be positive"),
    (["demo", "--minutes", "inf"], r"minutes \(--minutes\) must be positive"),
    (["demo", "--minutes", "0"], r"minutes \(--minutes\) must be positive"),
    (["demo", "--minutes", "1e300"], r"would write 1.91e\+302 samples"),
    (["demo", "--case", "Z"], "unknown case 'Z'"),
    (["reproduce", "--quick", "--workers", "-1"], "--workers must be at least 1, got -1"),
    (["reproduce", "--quick", "--workers", "0"], "--workers must be at least 1, got 0"),
    (["validate", "--quick", "--workers", "-1"], "--workers must be at least 1, got -1"),
    (["validate", "--quick", "--workers", "0"], "--workers must be at least 1, got 0"),
    (["replay", "nofile.rrd"], "no such recording: nofile.rrd"),
]


@pytest.mark.parametrize("argv, expected", BAD, ids=[
    " ".join(b.values[0] if hasattr(b, "values") else b[0]) for b in BAD])
def test_bad_value_one_line_exit_2_nothing_created(argv, expected, tmp_path, monkeypatch,
                                                  capsys):
    import re

    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    cap = capsys.readouterr()
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1, cap.err
    assert lines[0].startswith("amaps-mj: error: "), lines[0]
    assert re.search(expected, lines[0]), lines[0]
    assert "Traceback" not in cap.err + cap.out
    assert list(tmp_path.iterdir()) == []  # nothing created before the refusal


@pytest.mark.parametrize("argv", [
    [*SIM, "--minutes", "1e300"],
    [*SIM, "--sample-dt", "inf"],
    [*SIM, "--until-nutation", "nan"],
    pytest.param([*MJ, "--dt", "1e-300"], marks=MUJOCO),
])
def test_bad_value_in_a_real_process(argv, tmp_path):
    proc = subprocess.run([sys.executable, "-m", "amaps_mj", *argv], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("amaps-mj: error: "), proc.stderr
    assert proc.stdout == ""
    assert list(tmp_path.iterdir()) == []
