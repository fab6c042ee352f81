"""The report commands' CLI contract (``--json``, where ``--quick`` may write), the
progress bar's ETA, and the figures' labels.

The reports' numbers are tested in tests/test_reports.py; here ``compute`` is replaced by
the committed full results (read-only) so that no simulation runs: these tests check the
command around the computation, not the computation.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from amaps_mj.cli import main
from amaps_mj.reports import common
from amaps_mj.reports import reproduce as rp
from amaps_mj.reports import validate as va

REPO = Path(__file__).resolve().parents[1]
COMMITTED = {"reproduce": REPO / "reports/paper", "validate": REPO / "reports/validation"}
MODULES = {"reproduce": rp, "validate": va}


def _committed(name: str) -> dict:
    res = json.loads((COMMITTED[name] / "results.json").read_text(encoding="utf-8"))
    if name == "validate":  # derived anew (a result from before engines were named too)
        res["derived"] = va.derive(res)
    return res


@pytest.fixture
def stub_compute(monkeypatch):
    """Replace each report's compute by the committed results (marked with the mode
    asked for) and its figures by a placeholder file; record the compute calls."""
    calls = []

    def make(name):
        def compute(quick=False, workers=None, progress=True, console=None, engines=None):
            calls.append((name, quick))
            res = copy.deepcopy(_committed(name))
            res["mode"] = "quick" if quick else "full"
            return res
        return compute

    def figures(res, out_dir):  # the figures are tested below, once per report
        (out_dir / "stub.png").write_bytes(b"")
        return ["stub.png"]

    for name, mod in MODULES.items():
        monkeypatch.setattr(mod, "compute", make(name))
        monkeypatch.setattr(mod, "figures", figures)
    return calls


def _mtimes(folder: Path) -> dict:
    return {p.name: p.stat().st_mtime_ns for p in folder.iterdir()}


@pytest.mark.parametrize("name", ["reproduce", "validate"])
@pytest.mark.parametrize("where", ["absolute", "inside", "relative"])
def test_quick_refuses_the_committed_report_folder(name, where, stub_compute, capsys,
                                                   monkeypatch):
    folder = COMMITTED[name]
    before = _mtimes(folder)
    if where == "absolute":
        out = str(folder)
    elif where == "inside":
        out = str(folder / "sub")
    else:
        monkeypatch.chdir(REPO)
        out = str(folder.relative_to(REPO))
    assert main([name, "--quick", "--out", out, "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("amaps-mj: error:") and err.count("\n") == 1, err
    assert "--quick" in err
    assert stub_compute == []  # refused before the first run
    assert _mtimes(folder) == before
    assert not (folder / "sub").exists()


def test_quick_refuses_a_folder_holding_a_full_report(tmp_path, stub_compute, capsys):
    (tmp_path / "results.json").write_text(json.dumps({"mode": "full"}), encoding="utf-8")
    assert main(["validate", "--quick", "--out", str(tmp_path), "--no-progress"]) == 2
    assert "full" in capsys.readouterr().err
    assert stub_compute == []


@pytest.mark.parametrize("name", ["reproduce", "validate"])
def test_quick_defaults_to_out_reports_quick(name, tmp_path, stub_compute, monkeypatch,
                                             capsys):
    monkeypatch.chdir(tmp_path)
    assert main([name, "--quick", "--no-progress"]) == 0
    folder = tmp_path / "out" / "reports-quick" / COMMITTED[name].name
    assert (folder / "README.md").is_file() and (folder / "results.json").is_file()
    assert json.loads((folder / "results.json").read_text())["mode"] == "quick"
    assert stub_compute == [(name, True)]
    # The regenerate line of a quick report is a command that is not refused.
    md = (folder / "README.md").read_text(encoding="utf-8")
    assert f"`amaps-mj {name} --quick`" in md


def test_validate_json_is_one_object_with_the_check_counts(tmp_path, stub_compute, capsys):
    out = tmp_path / "v"
    assert main(["validate", "--quick", "--out", str(out), "--json", "--no-progress"]) == 0
    cap = capsys.readouterr()
    summary = json.loads(cap.out)  # the whole of stdout is one JSON object
    written = json.loads((out / "results.json").read_text(encoding="utf-8"))
    results = [c["result"] for c in written["derived"]["checks"]]
    assert summary["report"] == "validate" and summary["mode"] == "quick"
    assert summary["results"]["checks"]["pass"] == results.count("pass")
    assert summary["results"]["checks"]["fail"] == results.count("FAIL")
    assert summary["files"]["json"] == str(out / "results.json")
    assert [Path(f).name for f in summary["files"]["figures"]] == ["stub.png"]
    assert all(Path(f).is_file() for f in summary["files"]["figures"])
    assert summary["runs"]["total"] == len(written["runs"])
    assert "validate (quick)" in cap.err  # the human line goes to stderr


def test_reproduce_json_key_results(tmp_path, stub_compute, capsys):
    out = tmp_path / "p"
    assert main(["reproduce", "--quick", "--out", str(out), "--json", "--no-progress"]) == 0
    cap = capsys.readouterr()
    summary = json.loads(cap.out)
    written = json.loads((out / "results.json").read_text(encoding="utf-8"))
    k = written["runs"]["analytic/full/K/89"]
    assert summary["results"]["analytic_full"]["K"]["t_sep_h"] == k["t_sep_h"]
    assert summary["results"]["analytic_full"]["K"]["final_sense"] == k["final_sense"]
    bal = max(r["energy_balance_rel"] for key, r in written["runs"].items()
              if key.startswith(("analytic/", "mujoco/")))
    assert summary["results"]["energy_balance_max_rel"] == bal
    assert summary["results"]["paper_figures"]["n"] == len(written["derived"]["claims"])
    assert "reproduce (quick)" in cap.err and "reproduce (quick)" not in cap.out


def _square(x):
    return x * x


def test_progress_bar_shows_an_eta():
    from rich.console import Console

    con = Console(record=True, force_terminal=True, width=160, stderr=True)  # bars: stderr
    tasks = [common.Task(f"t{i}", _square, {"x": i}, 1.0) for i in range(3)]
    out = common.run_tasks(tasks, workers=1, progress=True, description="demo", console=con)
    assert out == {"t0": 0, "t1": 1, "t2": 4}
    text = con.export_text()
    assert "ETA" in text and "3/3 runs" in text


# ----------------------------------------------------------------------------- figures
def _collect_figures(monkeypatch, module) -> list:
    """Run the module's figures() and keep each figure's text; the figures are closed
    without being drawn (the look is checked by eye, the text here)."""
    import matplotlib.pyplot as plt

    seen = []

    def keep(fig, path, *a, **kw):
        axes = []
        # Legends anywhere on the figure (an axes' own, a figure legend, a spare cell's).
        legends = [ax.get_legend() for ax in fig.axes] + list(fig.legends)
        legend_text = {t.get_text() for lg in legends if lg for t in lg.get_texts()}
        for ax in fig.axes:
            if not ax.axison:
                continue
            lines = [ln for ln in ax.get_lines() if len(ln.get_xdata()) > 0]
            axes.append({"x": ax.get_xlabel(), "y": ax.get_ylabel(), "lines": lines,
                         "legend": legend_text, "has_legend": bool(legend_text)})
        seen.append((Path(path).name, axes))
        plt.close(fig)

    monkeypatch.setattr(module, "savefig", keep)
    return seen


@pytest.mark.parametrize("name", ["reproduce", "validate"])
def test_every_figure_axis_has_a_quantity_and_unit_and_a_legend(name, tmp_path,
                                                                monkeypatch):
    mod = MODULES[name]
    res = _committed(name)
    if name == "reproduce":
        res["derived"] = rp.derive(res)
    seen = _collect_figures(monkeypatch, mod)
    names = mod.figures(res, tmp_path)
    assert [n for n, _ in seen] == names
    for fname, axes in seen:
        assert axes, fname
        for ax in axes:
            for label in (ax["x"], ax["y"]):
                # a quantity and a unit in parentheses, e.g. 'time t (h)', '... (-)'
                assert "(" in label and label.rstrip().endswith(")"), (fname, label)
            if len(ax["lines"]) > 1:
                assert ax["has_legend"], fname
            # Every straight reference line (axhline/axvline: 2 points in axes
            # coordinates) carries a name that the legend shows.
            for ln in ax["lines"]:
                if len(ln.get_xdata()) == 2 and ln.get_transform() is not ln.axes.transData:
                    assert not ln.get_label().startswith("_"), (fname, "unnamed line")
                    assert ln.get_label() in ax["legend"], (fname, ln.get_label())


def _drawn_figure(monkeypatch, module, res, tmp_path, name):
    """The figure ``name`` of the module's figures(res), laid out as saved (savefig
    replaced by tight_layout and a draw; nothing written; the others closed undrawn)."""
    import matplotlib.pyplot as plt

    figs = {}

    def keep(fig, path, *a, tight=True, **kw):
        if Path(path).name != name:
            plt.close(fig)
            return
        if tight:
            fig.tight_layout()
        fig.canvas.draw()
        figs[name] = fig

    monkeypatch.setattr(module, "savefig", keep)
    (module.cost_figure if name == "cost.png" else module.figures)(res, tmp_path)
    return figs[name]


def _line_look(ln) -> tuple:
    return (str(ln.get_linestyle()), str(ln.get_marker()), ln.get_fillstyle(),
            ln.get_markerfacecolor() == "none", str(ln.get_color()))


def test_figures_say_what_they_show(monkeypatch, tmp_path):
    """cost.png: each engine's series its own look (MJX and Warp shared one); the
    transition figure's title inside the figure (it was cut on the left); nu_mean.png:
    the legend beside the curves, not over them, and its three reference lines unlike
    one another (all three were dotted black)."""
    import matplotlib.pyplot as plt

    from amaps_mj.reports import dampers as dr

    res = _committed("validate")
    fig = _drawn_figure(monkeypatch, va, res, tmp_path, "cost.png")
    series = [ln for ln in fig.axes[0].get_lines() if len(ln.get_xdata()) > 2
              and not ln.get_label().startswith("target")]
    engines = {ln.get_label().split()[0] for ln in series}
    assert len(engines) >= 2  # the committed validation has several engines
    looks = {}
    for ln in series:
        looks.setdefault(ln.get_label().split()[0], set()).add(
            (str(ln.get_linestyle()), str(ln.get_marker()), ln.get_markerfacecolor() == "none"))
    for a in engines:  # no look of one engine is a look of another
        for b in engines - {a}:
            assert not looks[a] & looks[b], (a, b, looks[a] & looks[b])
    plt.close("all")

    res = _committed("reproduce")
    res["derived"] = rp.derive(res)
    fig = _drawn_figure(monkeypatch, rp, res, tmp_path, "transition.png")
    box = fig.axes[0].title.get_window_extent()
    frame = fig.bbox
    assert frame.x0 <= box.x0 and box.x1 <= frame.x1 and box.y1 <= frame.y1, (box, frame)
    plt.close("all")

    res = json.loads((REPO / "reports/dampers/results.json").read_text(encoding="utf-8"))
    fig = _drawn_figure(monkeypatch, dr, res, tmp_path, "nu_mean.png")
    ax = fig.axes[0]
    legend = ax.get_legend().get_window_extent()
    assert not legend.overlaps(ax.get_window_extent())  # beside the axes
    refs = [ln for ln in ax.get_lines() if len(ln.get_xdata()) == 2]
    assert len(refs) == 3 and len({_line_look(ln) for ln in refs}) == 3
    plt.close("all")
