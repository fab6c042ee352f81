"""amaps_mj.output_size: the size bound against files really written, the disk check with
a faked free space."""

import shutil
from collections import namedtuple

import pytest

from amaps_mj import output_size as osz
from amaps_mj.output import SeriesWriter
from analytic import integrate
from analytic.config import case_config
from analytic.errors import AmapsError

Usage = namedtuple("Usage", "total used free")


@pytest.mark.parametrize("fmt", ["parquet", "csv"])
def test_estimate_bounds_a_real_file(tmp_path, fmt):
    cfg = case_config("K")
    path = tmp_path / f"run.{fmt}"
    with SeriesWriter(path, {"config_toml": cfg.to_toml()}) as w:
        tr = integrate.integrate(cfg, "full", t_end_s=1200.0, chunk_s=300.0, on_chunk=w.write)
    n, ncol = tr.t.size, len(tr.columns)
    est = osz.estimated_output_bytes(n, ncol, fmt)
    size = path.stat().st_size
    assert size <= est
    # Not uselessly loose: the per-value part is within 30 % of the measured size
    # (Parquet 10 vs about 9.3 bytes a value; CSV 25 vs about 20).
    assert est - osz.METADATA_ALLOWANCE_BYTES <= 1.3 * size


def test_estimate_takes_a_file_name_and_refuses_other_formats():
    assert osz.estimated_output_bytes(10, 3, "x/run.CSV") == osz.estimated_output_bytes(
        10, 3, "csv")
    with pytest.raises(AmapsError, match=r"must end in \.parquet or \.csv"):
        osz.estimated_output_bytes(10, 3, "run.txt")


def test_disk_check_refuses_with_one_line(tmp_path, monkeypatch):
    seen = []

    def fake_usage(p):
        seen.append(p)
        return Usage(10**12, 10**12 - 2 * 10**9, 2 * 10**9)

    monkeypatch.setattr(shutil, "disk_usage", fake_usage)
    target = tmp_path / "not" / "yet" / "made" / "run.parquet"
    assert osz.check_disk_space(target, 10**9) == 2 * 10**9
    assert seen[-1] == tmp_path.resolve()  # the nearest folder that exists
    with pytest.raises(AmapsError) as err:
        osz.check_disk_space(target, 5 * 10**9)
    msg = str(err.value)
    assert "\n" not in msg
    assert msg == f"the output would take about 5 GB; only 2 GB free on {tmp_path.resolve()}"
    assert not (tmp_path / "not").exists()  # nothing created


def test_human_bytes():
    assert osz.human_bytes(1.7e9) == "1.7 GB"
    assert osz.human_bytes(456e6) == "456 MB"
    assert osz.human_bytes(999) == "999 B"


def test_recording_estimate_bounds_a_real_recording(tmp_path):
    """A 20 min recording of case K: under the bound, and the per-sample part of the
    bound (400 bytes) within 1.6 times the measured per-sample size (292 bytes at 10
    and 40 min), so the check does not refuse runs that would fit."""
    from amaps_mj import rerun_log

    run = integrate.integrate(case_config("K"), "full", t_end_s=1200.0)
    path = rerun_log.write_recording(run, tmp_path / "k.rrd",
                                     {"engine": "analytic", "model": "full", "case": "K"})
    n, size = run.t.size, path.stat().st_size
    assert size <= osz.estimated_recording_bytes(n)
    assert n * osz.RRD_BYTES_PER_SAMPLE <= 1.6 * (size - 225_000)


def test_the_recording_counts_in_the_disk_check(tmp_path, monkeypatch, capsys):
    """Free space for the series file alone but not for the series and the recording:
    refused before anything is written (before, the series was committed and the
    recording raised a traceback)."""
    from amaps_mj.cli import main
    from analytic.run import expected_columns
    from analytic.streaming import SampleGrid

    cfg = case_config("K")
    n = SampleGrid(600.0, integrate.default_sample_dt(cfg)).n
    series = osz.estimated_output_bytes(n, len(expected_columns(())), "parquet")
    free = series + 10_000  # the recording's own bound is over 1 MiB
    monkeypatch.setattr(shutil, "disk_usage", lambda p: Usage(10**12, 10**12 - free, free))
    args = ["simulate", "--case", "K", "--minutes", "10", "--no-progress",
            "--out", str(tmp_path / "k.parquet")]
    assert main(args) == 0  # the series alone fits
    (tmp_path / "k.parquet").unlink()
    assert main([*args, "--rrd", str(tmp_path / "k.rrd")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("amaps-mj: error: the 2 outputs together would take about")
    assert list(tmp_path.iterdir()) == []
