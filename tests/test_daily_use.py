"""Daily use of the command line: what a file, a pipe and ``--help`` show.

The integration keys in the Parquet schema metadata, ``-h``, stdout carrying only the
result (progress and notes on stderr), tables whole when piped, help texts generated from
the engine registry, the demo's cycle-mean nutation, and a failed native replay's message.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from amaps_mj.cli import main
from amaps_mj.output import SeriesWriter, read_metadata, read_series

ROOT = Path(__file__).resolve().parents[1]
CLI = [sys.executable, "-m", "amaps_mj"]


def cli(*args: str, env: dict | None = None, timeout: float = 240) -> subprocess.CompletedProcess:
    """The console script in a subprocess, stdout and stderr pipes (not a terminal)."""
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=timeout,
                          env={**os.environ, **(env or {})})


# ------------------------------------------------------------ Parquet schema metadata
@pytest.mark.parametrize(("engine", "keys"), [
    ("analytic", {"rtol"}),
    ("mujoco", {"integrator", "dt_s", "inertia"}),
])
def test_integration_keys_are_in_the_schema_read_schema_shows(tmp_path, capsys, engine, keys):
    import pyarrow.parquet as pq

    out = tmp_path / f"{engine}.parquet"
    assert main(["simulate", "--engine", engine, "--case", "K", "--minutes", "0.2",
                 "--out", str(out), "--json", "--no-progress"]) == 0
    res = json.loads(capsys.readouterr().out)
    schema = {k.decode(): v.decode() for k, v in pq.read_schema(out).metadata.items()}
    # Keys known only when the run has ended (steps, interrupted) are there too.
    assert {"engine", "model", "case", "steps", "interrupted", *keys} <= set(schema)
    assert schema["engine"] == engine
    assert schema["steps"] == str(res["steps"]) and schema["interrupted"] == "False"
    for k in keys:  # the values the run used (defaults resolved), as the summary gives them
        assert schema[k] == (repr(res[k]) if isinstance(res[k], float) else str(res[k]))
    assert read_metadata(out) == schema  # one set of metadata, read either way


def test_a_file_with_a_stored_arrow_schema_reads_back_the_same(tmp_path):
    # The earlier layout: an Arrow schema (with the metadata known at open) stored in the
    # file, the keys of the run's end added to the key-value metadata at close.
    import pyarrow as pa
    import pyarrow.parquet as pq

    old = tmp_path / "old.parquet"
    t = pa.table({"t_s": np.arange(4.0), "theta_rad": np.linspace(1.0, 0.5, 4)})
    w = pq.ParquetWriter(old, t.schema.with_metadata({"engine": "mujoco", "dt_s": "0.005"}))
    w.write_table(t)
    w.add_key_value_metadata({"steps": "40", "interrupted": "False"})
    w.close()
    assert b"ARROW:schema" in pq.read_metadata(old).metadata  # really the old layout
    assert read_metadata(old) == {"engine": "mujoco", "dt_s": "0.005", "steps": "40",
                                  "interrupted": "False"}
    assert np.array_equal(read_series(old)["theta_rad"], t.column("theta_rad").to_numpy())


def test_series_writer_types_survive_without_a_stored_arrow_schema(tmp_path):
    # Without the stored Arrow schema the column types come from Parquet's own types.
    import pyarrow.parquet as pq

    cols = {"t_s": np.arange(3.0), "n": np.arange(3, dtype=np.int32),
            "u": np.arange(3, dtype=np.uint8), "flag": np.array([True, False, True]),
            "f4": np.arange(3, dtype=np.float32)}
    path = tmp_path / "types.parquet"
    with SeriesWriter(path, metadata={"engine": "x"}) as w:
        w.write(cols)
        w.update_metadata({"steps": 7})
    back = read_series(path)
    for k, v in cols.items():
        assert back[k].dtype == v.dtype and np.array_equal(back[k], v), k
    assert pq.read_schema(path).metadata == {b"engine": b"x", b"steps": b"7"}


# ------------------------------------------------------------ -h, completion, help texts
def help_text(capsys, *args: str) -> str:
    """``amaps-mj ARGS --help`` as one line of words (the panel borders and the wrapping
    of rich's help removed)."""
    assert main([*args, "--help"]) == 0
    out = capsys.readouterr().out
    return " ".join(out.replace("│", " ").replace("╭", " ").replace("╰", " ").split())


@pytest.mark.parametrize("command", [[], ["simulate"], ["engines"], ["replay"]])
def test_dash_h_is_help(capsys, command):
    long = help_text(capsys, *command)
    assert main([*command, "-h"]) == 0
    short = " ".join(capsys.readouterr().out.replace("│", " ").replace("╭", " ")
                     .replace("╰", " ").split())
    assert short == long and "Usage: amaps-mj" in short


def test_shell_completion_script_and_answers():
    # typer detects the calling shell from the process tree (none under pytest-xdist or a
    # CI runner); its test switch makes --show-completion take the shell's name instead.
    p = cli("--show-completion", "bash",
            env={"_TYPER_COMPLETE_TEST_DISABLE_SHELL_DETECTION": "1"})
    assert p.returncode == 0 and "_AMAPS_MJ_COMPLETE=complete_bash" in p.stdout
    # What the installed bash script asks when TAB is pressed after `amaps-mj sim`.
    p = cli(env={"_AMAPS_MJ_COMPLETE": "complete_bash", "COMP_WORDS": "amaps-mj sim",
                 "COMP_CWORD": "1"})
    assert p.returncode == 0 and p.stdout.split() == ["simulate"], p.stderr
    p = cli(env={"_AMAPS_MJ_COMPLETE": "complete_bash",
                 "COMP_WORDS": "amaps-mj simulate --unti", "COMP_CWORD": "2"})
    assert p.stdout.split() == ["--until-nutation"], p.stderr



@pytest.mark.parametrize(("words", "engine", "prefix"), [
    ("amaps-mj simulate --engine m", None, "m"),
    ("amaps-mj simulate --engine basilisk --model ", "basilisk", ""),
    ("amaps-mj simulate --engine warp --model f", "warp", "f"),
])
def test_engine_and_model_values_complete_from_the_registry(words, engine, prefix):
    from amaps_mj.engines import registry

    names = registry if engine is None else registry[engine].models
    expected = [n for n in names if n.startswith(prefix)]
    assert expected  # the case completes something
    p = cli(env={"_AMAPS_MJ_COMPLETE": "complete_bash", "COMP_WORDS": words,
                 "COMP_CWORD": str(len(words.split()) - (0 if words.endswith(" ") else 1))})
    assert p.returncode == 0, p.stderr
    assert p.stdout.split() == expected


# ------------------------------------------------------------ stdout is only the result
# FORCE_COLOR makes rich draw as on a terminal, so that the progress bar is drawn although
# the streams are pipes (without it rich draws no bar into a pipe, and nothing is tested).
TERMINAL = {"FORCE_COLOR": "1"}


def test_simulate_json_stdout_is_the_json_object_alone_and_the_bar_on_stderr(tmp_path):
    out = tmp_path / "k.parquet"
    p = cli("simulate", "--case", "K", "--minutes", "0.5", "--out", str(out), "--json",
            env=TERMINAL)
    assert p.returncode == 0, p.stderr
    res = json.loads(p.stdout)  # the whole of stdout is one JSON document
    assert res["engine"] == "analytic" and res["out"] == str(out)
    assert "s of motion" in p.stderr  # the progress bar was drawn, on stderr


def test_simulate_summary_on_stdout_progress_and_notes_on_stderr(tmp_path):
    out = tmp_path / "k.parquet"
    out.write_bytes(b"")  # replaced with --force: a note on stderr
    p = cli("simulate", "--case", "K", "--minutes", "0.5", "--out", str(out), "--force",
            env=TERMINAL)
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith("analytic engine, model full, case K:")
    assert "s of motion" not in p.stdout and "\x1b" not in p.stdout  # no bar, no controls
    assert "s of motion" in p.stderr and "replac" in p.stderr


@pytest.mark.parametrize("command", [["cases"], ["cases", "--case", "K"], ["engines"],
                                     ["stability", "--case", "K"], ["inertia", "--case", "K"]])
def test_json_commands_print_the_json_object_alone(capsys, command):
    assert main([*command, "--json"]) == 0
    assert isinstance(json.loads(capsys.readouterr().out), dict)


def test_a_bar_is_never_drawn_on_stdout():
    from rich.console import Console

    from amaps_mj.cli_common import console, err_console
    from amaps_mj.progress import bar_console

    assert bar_console(console).file is sys.stderr
    assert bar_console(None).file is sys.stderr
    assert bar_console(err_console) is err_console
    assert bar_console(Console(file=sys.stdout)).file is sys.stderr


# ------------------------------------------------------------ tables whole when piped
def table_lines(text: str) -> list[str]:
    return [ln for ln in text.splitlines() if ln.startswith(("┃", "│"))]


def test_cases_tables_are_whole_when_piped(capsys, monkeypatch):
    monkeypatch.delenv("COLUMNS", raising=False)
    assert main(["cases"]) == 0
    out = capsys.readouterr().out  # captured: not a terminal, as in a pipe
    lines = table_lines(out)
    headers = [ln for ln in lines if ln.startswith("┃")]
    # One header line per table, every column name whole on it (cut to 80 columns,
    # rich squeezes the SI table's ten columns and wraps their names over lines).
    assert len(headers) == 2, headers
    for name in ("Rn at a'=w0", "K lb ft s^7/4", "|h| kg m2/s", "Blasius a' rad/s"):
        assert sum(name in h for h in headers) == 1, name
    assert len(headers[1]) > 80
    rows = [ln for ln in lines if ln.startswith("│")]
    assert len(rows) == 22  # 11 cases, 2 tables, one line each


def test_a_pipe_with_columns_set_keeps_that_width(capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "80")
    assert main(["cases"]) == 0
    lines = table_lines(capsys.readouterr().out)
    assert lines and max(len(ln) for ln in lines) <= 80  # an explicit width is obeyed


def test_cases_through_a_real_pipe_are_whole():
    env = {k: v for k, v in os.environ.items() if k != "COLUMNS"}
    p = subprocess.run([*CLI, "cases"], capture_output=True, text=True, timeout=60, env=env)
    assert p.returncode == 0, p.stderr
    assert any("Blasius a' rad/s" in ln for ln in table_lines(p.stdout))


# ------------------------------------------------------------ a failed native replay
@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    from amaps_mj import rerun_log
    from analytic.config import case_config
    from analytic.integrate import integrate

    run = integrate(case_config("K"), "paper", t_end_s=10.0)
    path = tmp_path_factory.mktemp("rrd") / "K.rrd"
    rerun_log.write_recording(run, path, {"engine": "analytic", "model": "paper", "case": "K"})
    return path


# Stand-ins for the viewer: one that fails before it listens, one that listens, then fails
# (as the native viewer does without a display: its gRPC server is up before the window).
FAILS_AT_ONCE = ("import sys; print('INFO starting'); "
                 "print('\\x1b[31mError:\\x1b[0m no GPU adapter found'); sys.exit(3)")
FAILS_LATER = ("import socket, sys, time; a = sys.argv; s = socket.socket(); "
               "s.bind(('127.0.0.1', int(a[a.index('--port') + 1]))); s.listen(); "
               "time.sleep(1.0); print('2026-01-01T00:00:00.000000Z \\x1b[31mERROR\\x1b[0m "
               "re_viewer: the window could not open', flush=True); "
               "print('bye'); sys.exit(1)")


@pytest.mark.parametrize(("script", "said", "status"), [
    (FAILS_AT_ONCE, "Error: no GPU adapter found", 3),
    (FAILS_LATER, "ERROR re_viewer: the window could not open", 1),
], ids=["before-it-listens", "after-it-listens"])
def test_a_failed_native_replay_says_the_viewers_error_in_one_line(
        recording, capsys, monkeypatch, script, said, status):
    from amaps_mj import replay

    monkeypatch.setattr(replay, "rerun_cli", lambda: [sys.executable, "-c", script])
    assert main(["replay", str(recording)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1, err
    assert err[0].startswith(f"amaps-mj: error: the Rerun viewer exited with status {status}")
    assert said in err[0] and "\x1b" not in err[0]


def test_last_error_picks_the_last_error_line():
    from amaps_mj.replay import last_error

    assert last_error("INFO a\nWARN b\n") is None
    assert last_error("ERROR x\nINFO y\nError: z\n") == "Error: z"
    assert last_error("thread 'main' panicked at src/x.rs:1:2:\n") == (
        "thread 'main' panicked at src/x.rs:1:2:")
    assert len(last_error("Error: " + "x" * 1000)) == 400  # one line, bounded


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="X11/Wayland: Linux only")
def test_the_native_viewer_without_a_display_says_why(recording):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY",
                                                               "WAYLAND_SOCKET")}
    p = subprocess.run([*CLI, "replay", str(recording)], capture_output=True, text=True,
                       timeout=120, env=env)
    assert p.returncode == 2
    err = p.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("amaps-mj: error: the Rerun viewer exited")
    assert "DISPLAY" in err[0], err[0]  # the viewer's own reason (winit: no display set)
