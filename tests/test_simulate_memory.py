"""simulate in bounded memory: engines run with keep=False unless a Rerun recording needs
the whole run, and a run whose output would not fit on the disk is refused up front."""

from __future__ import annotations

import json
import shutil
from collections import namedtuple

import pyarrow.parquet as pq
import pytest

from amaps_mj.cli import main
from amaps_mj.engines import registry
from amaps_mj.simulation import SimulationOptions, run_simulation
from analytic.config import case_config
from analytic.errors import AmapsError

CFG = case_config("K")


class Spy:
    """The analytic engine, recording the keep flag it was run with."""

    def __init__(self, engine):
        self.engine, self.keeps = engine, []

    def __getattr__(self, name):
        return getattr(self.engine, name)

    def run(self, *args, keep=True, **kw):
        self.keeps.append(keep)
        return self.engine.run(*args, keep=keep, **kw)


def test_simulate_does_not_keep_the_run(monkeypatch, tmp_path):
    spy = Spy(registry["analytic"])
    monkeypatch.setitem(registry, "analytic", spy)
    out = tmp_path / "a.parquet"
    res = run_simulation(CFG, SimulationOptions(minutes=1.0, out=out))
    assert spy.keeps == [False]
    # The streamed summary covers the whole run, which the file holds.
    assert res["t_end_s"] == 60.0
    assert res["samples"] == pq.read_metadata(out).num_rows > 1


def test_a_run_that_would_not_fit_on_the_disk_is_refused_before_anything(
        monkeypatch, tmp_path, capsys):
    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda p: usage(10**9, 10**9 - 10**6, 10**6))
    out = tmp_path / "sub" / "k.parquet"
    with pytest.raises(AmapsError, match=r"would take about .* only 1 MB free"):
        run_simulation(CFG, SimulationOptions(minutes=60.0, out=out))
    assert main(["simulate", "--case", "K", "--minutes", "60", "--no-progress", "--out",
                 str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("amaps-mj: error: the output would take about")
    assert len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []  # nothing created


def test_a_short_run_fits_and_says_its_samples(tmp_path, capsys):
    out = tmp_path / "k.csv"
    assert main(["simulate", "--case", "K", "--minutes", "0.5", "--no-progress", "--json",
                 "--out", str(out)]) == 0
    res = json.loads(capsys.readouterr().out)
    rows = [ln for ln in out.read_text().splitlines() if ln and not ln.startswith("#")]
    assert res["samples"] == len(rows) - 1  # the header line
