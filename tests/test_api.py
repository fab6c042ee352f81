"""The Python API: the lazy top-level names of ``analytic`` and ``amaps_mj``, ``amaps_mj.run``
over the engine registry, the file helpers, and the example notebook executed.

The notebook is executed by running its code cells in order in one namespace, in a fresh
Python subprocess with matplotlib's Agg backend (not through a Jupyter kernel: nbclient and
ipykernel would add some 30 packages to the test extra, pyzmq and IPython among them, and
a kernel start on every run of the suite). So that this is the notebook's own execution,
the test refuses cells that need IPython (magics, shell escapes, ``display``), except the
cells tagged ``needs-notebook-extra`` (the inline Rerun viewer), which it leaves out. The
notebook is committed with its outputs (``make notebook``): they are checked to be whole
and in order; with the ``notebook`` extra installed it is also executed in a kernel.
"""

from __future__ import annotations

import json
import math
import os
import pkgutil
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

import amaps_mj
import analytic
from amaps_mj.engines import available_engines, get_engine
from analytic.errors import AmapsError
from analytic.run import expected_columns

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK = ROOT / "examples" / "theta_two_engines.ipynb"
HEAVY = ("mujoco", "numba", "rerun", "matplotlib", "pandas", "pyarrow", "scipy", "sympy",
         "CyRK")


def _python(code: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, **kw)


# ------------------------------------------------------------------ lazy imports
def test_import_loads_no_heavy_package():
    code = f"""
import json, sys
heavy = {HEAVY!r}
loaded = lambda: [m for m in heavy if m in sys.modules]
import amaps_mj, analytic
out = {{"import": loaded()}}
amaps_mj.available_engines(); amaps_mj.run; amaps_mj.write_recording; amaps_mj.load_series
analytic.AmapsConfig; analytic.Run; analytic.COLUMNS; analytic.case_config("K")
out["names"] = loaded()
analytic.energy_sink_model  # this one imports numba: the check must see it
out["sink"] = loaded()
print(json.dumps(out))
"""
    p = _python(code)
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out["import"] == []
    # Reaching the registry, the API functions and the configuration loads none either.
    assert [m for m in out["names"] if m in ("mujoco", "numba", "rerun", "matplotlib",
                                             "pandas", "pyarrow", "sympy", "CyRK")] == []
    assert "numba" in out["sink"]  # the detection works


CLI_HEAVY = (*HEAVY, "dask", "jax", "concurrent.futures.process")


def _cli_loads(args: list[str]) -> tuple[int, str, list[str]]:
    """Exit status, stdout and the heavy modules loaded by ``amaps-mj ARGS`` in a fresh
    process (main registers every sub-command first)."""
    code = f"""
import contextlib, io, json, sys
from amaps_mj.cli import main
with contextlib.redirect_stdout(io.StringIO()) as text:
    status = main({args!r})
print(json.dumps([status, text.getvalue(), [m for m in {CLI_HEAVY!r} if m in sys.modules]]))
"""
    p = _python(code)
    assert p.returncode == 0, p.stderr
    return tuple(json.loads(p.stdout))


def test_the_command_line_help_loads_no_heavy_package():
    status, text, loaded = _cli_loads(["simulate", "--help"])
    assert status == 0 and "--engine" in text
    assert loaded == []


def test_an_analytic_run_loads_only_what_it_uses(tmp_path):
    # The cold-start path: CyRK's solver and the right-hand side from the native cache
    # (analytic._native: no numba, and so no scipy, which numba's BLAS check imports),
    # pyarrow for the file; never pandas (pa.array imports it to look for a DataFrame)
    # nor a heavy package of another engine or command.
    from analytic import discrete_model

    discrete_model.compiled()  # the native entries exist, as after any earlier run
    out = tmp_path / "x.parquet"
    status, _, loaded = _cli_loads(["simulate", "--engine", "analytic", "--case", "K",
                                    "--minutes", "0.1", "--no-progress", "--out", str(out)])
    assert status == 0 and out.is_file()
    assert sorted(loaded) == ["CyRK", "pyarrow"]  # the detection works


@pytest.mark.parametrize("pkg", [analytic, amaps_mj], ids=lambda m: m.__name__)
def test_every_public_name_resolves(pkg):
    assert pkg.__all__ == sorted(set(pkg.__all__))
    for name in pkg.__all__:
        assert getattr(pkg, name) is not None, name
    assert set(pkg.__all__) <= set(dir(pkg))
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        pkg.nope  # noqa: B018


@pytest.mark.parametrize("pkg", [analytic, amaps_mj], ids=lambda m: m.__name__)
def test_no_public_name_is_a_submodule(pkg):
    # A submodule, once imported, becomes the package attribute of its name and would
    # shadow a function exported under that name (analytic.integrate is the module).
    subs = {m.name for m in pkgutil.iter_modules(pkg.__path__)}
    assert subs, "the check must see the submodules"
    assert not set(pkg.__all__) & subs


def test_exports_are_the_library_objects():
    from analytic.energy_sink import energy_sink
    from analytic.integrate import integrate

    assert analytic.integrate_model is integrate
    assert analytic.energy_sink_model is energy_sink
    assert amaps_mj.Run is analytic.Run
    assert amaps_mj.available_engines() == available_engines()


# ------------------------------------------------------------------ amaps_mj.run
ENGINES = ("analytic", "mujoco")


@pytest.mark.parametrize("engine", ENGINES)
def test_run_gives_what_the_engine_gives(engine):
    cfg = analytic.case_config("K")
    via_api = amaps_mj.run("K", engine=engine, model="full", minutes=0.5)
    direct = get_engine(engine).run(cfg, "full", t_end_s=30.0)
    names = [c.name for c in expected_columns(get_engine(engine).optional_columns("full"))]
    assert list(via_api.columns) == list(direct.columns) == names
    for k in names:  # both engines are deterministic: the same numbers, bit for bit
        np.testing.assert_array_equal(via_api.columns[k], direct.columns[k], err_msg=k)
    assert via_api.engine == engine and via_api.model == "full"
    assert via_api.options == direct.options


@pytest.mark.parametrize("engine", ENGINES)
def test_a_replaced_parameter_shows_in_the_run(engine):
    base = analytic.case_config("K")
    cfg = base.replace(theta0_rad=0.3)
    r = amaps_mj.run(cfg, engine=engine, minutes=0.05)
    assert r.cfg.theta0_rad == 0.3
    # theta(0) is theta0 by the definition of the initial state (docs/model.md); the
    # tolerance is float64 rounding of arccos near 0.3 rad.
    assert r.columns["theta_rad"][0] == pytest.approx(0.3, abs=1e-12)
    assert abs(base.theta0_rad - 0.3) > 1.0  # the default differs, so the change is seen


def test_run_takes_a_toml_file(tmp_path):
    path = tmp_path / "k.toml"
    path.write_text(analytic.case_config("K").replace(theta0_rad=0.4).to_toml())
    for given in (path, str(path)):
        assert amaps_mj.config_of(given).theta0_rad == 0.4
    r = amaps_mj.run(path, minutes=0.05)
    assert r.columns["theta_rad"][0] == pytest.approx(0.4, abs=1e-12)


def test_unknown_engine_is_the_registrys_one_line_error():
    with pytest.raises(AmapsError) as registry_error:
        get_engine("nope")
    with pytest.raises(AmapsError) as api_error:
        amaps_mj.run("K", engine="nope")
    assert str(api_error.value) == str(registry_error.value)
    assert "\n" not in str(api_error.value) and "analytic" in str(api_error.value)


@pytest.mark.parametrize(("kwargs", "says"), [
    ({"model": "nope"}, "is not a model of the analytic engine"),
    ({"integrator": "RK4"}, "does not apply to the analytic engine"),
    ({"minutes": 0}, "minutes must be a positive number"),
    ({"minutes": "five"}, "minutes must be a positive number"),
    ({"minutes": math.inf}, "minutes must be a positive number"),
])
def test_bad_input_is_one_line(kwargs, says):
    with pytest.raises(AmapsError, match=says) as err:
        amaps_mj.run("K", **kwargs)
    assert "\n" not in str(err.value)


def test_bad_configuration_is_one_line():
    with pytest.raises(AmapsError, match="unknown case 'Z'"):
        amaps_mj.run("Z")
    with pytest.raises(AmapsError, match="expected an AmapsConfig"):
        amaps_mj.run(3.0)


# ------------------------------------------------------------------ DataFrame, files
@pytest.fixture(scope="module")
def short_run():
    return amaps_mj.run("K", engine="mujoco", minutes=0.2)


def test_to_dataframe(short_run):
    pytest.importorskip("pandas")
    df = short_run.to_dataframe()
    assert list(df.columns) == list(short_run.columns)
    for k, v in short_run.columns.items():
        np.testing.assert_array_equal(df[k].to_numpy(), v)


def test_to_dataframe_without_pandas(short_run, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)  # import pandas raises ImportError
    with pytest.raises(AmapsError, match=r"needs pandas: pip install 'amaps-mj\[pandas\]'"):
        short_run.to_dataframe()


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_series_round_trip(short_run, tmp_path, suffix):
    path = amaps_mj.write_series(short_run, tmp_path / f"run{suffix}")
    back = amaps_mj.load_series(path)
    assert list(back) == list(short_run.columns)
    for k, v in short_run.columns.items():
        # Parquet keeps float64 exactly; CSV writes repr-exact decimals as well.
        np.testing.assert_array_equal(back[k], v, err_msg=k)
    meta = amaps_mj.load_metadata(path)
    assert meta["engine"] == "mujoco" and meta["model"] == "full" and meta["case"] == "K"
    assert analytic.from_mapping(tomllib.loads(meta["config_toml"])) == short_run.cfg
    with pytest.raises(AmapsError, match="exists; give --force") as err:
        amaps_mj.write_series(short_run, path)
    assert "\n" not in str(err.value)


def test_write_recording(short_run, tmp_path):
    path = tmp_path / "sub" / "run.rrd"
    assert amaps_mj.write_recording(short_run, path) == path
    size = path.stat().st_size
    assert size > 10_000  # geometry, the per-sample transforms and the plots
    with pytest.raises(AmapsError, match="exists; give --force"):
        amaps_mj.write_recording(short_run, path)
    amaps_mj.write_recording(short_run, path, force=True)
    assert path.is_file()
    with pytest.raises(AmapsError, match=r"must end in \.rrd"):
        amaps_mj.write_recording(short_run, tmp_path / "run.txt")
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["run.rrd", "sub"]


# ------------------------------------------------------------------ the notebook
EXTRA = "needs-notebook-extra"
"""The tag of the notebook's cells that need the notebook extra (a Jupyter kernel, and
rerun-notebook for the inline viewer)."""

RUNNER = r"""
import json, sys
EXTRA = "needs-notebook-extra"
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
nb = json.load(open(sys.argv[1], encoding="utf-8"))
ns = {"__name__": "__main__"}
for i, cell in enumerate(nb["cells"]):
    if cell["cell_type"] == "code" and EXTRA not in cell["metadata"].get("tags", []):
        exec(compile("".join(cell["source"]), f"<cell {i}>", "exec"), ns)
figs = []
for num in plt.get_fignums():
    fig = plt.figure(num)
    figs.append([{"lines": [ln.get_label() for ln in ax.get_lines()],
                  "legend": [t.get_text() for t in ax.get_legend().get_texts()]
                  if ax.get_legend() else [],
                  "ylabel": ax.get_ylabel(), "xlabel": ax.get_xlabel()} for ax in fig.axes])
print("FIGURES " + json.dumps(figs))
"""


def _code_cells() -> list[dict]:
    nb = json.loads(NOTEBOOK.read_text(encoding="utf-8"))
    assert nb["nbformat"] == 4
    return [c for c in nb["cells"] if c["cell_type"] == "code"]


def test_notebook_is_plain_python():
    code = _code_cells()
    assert code
    for c in code:
        src = "".join(c["source"])
        lines = [ln.lstrip() for ln in src.splitlines()]
        assert not any(ln.startswith(("%", "!")) for ln in lines), src  # IPython only
        assert "display(" not in src, src
        # Only the tagged cells show the recording inline (the plain run leaves them out).
        assert ("notebook_show" in src) == (EXTRA in c["metadata"].get("tags", [])), src


def test_notebook_is_committed_with_its_outputs():
    code = _code_cells()
    # Executed whole, in order, in one kernel session, without an error.
    assert [c["execution_count"] for c in code] == list(range(1, len(code) + 1))
    outputs = [o for c in code for o in c["outputs"]]
    assert not [o for o in outputs if o["output_type"] == "error"]
    assert not [o for o in outputs if o.get("name") == "stderr"]
    kinds = {k for o in outputs for k in o.get("data", {})}
    assert "image/png" in kinds  # the figure
    shown = [o for c in code if EXTRA in c["metadata"].get("tags", []) for o in c["outputs"]]
    # The inline viewer: rerun-notebook's widget in the output of the notebook_show cell.
    assert any("application/vnd.jupyter.widget-view+json" in o.get("data", {}) for o in shown)
    text = "".join("".join(o["text"]) for o in outputs if o["output_type"] == "stream")
    assert "K_mujoco.parquet 956 rows; mujoco" in text  # 5 min at 1/20 spin period, + t = 0
    # Small: one figure and a short run (the recording itself is not in the notebook).
    assert NOTEBOOK.stat().st_size < 400_000


def test_notebook_runs_in_a_kernel(tmp_path):
    # Only with the notebook extra (make notebook); the plain run below covers the rest.
    for module in ("nbclient", "nbformat", "ipykernel", "rerun_notebook"):
        pytest.importorskip(module)
    import nbclient
    import nbformat

    nb = nbformat.read(NOTEBOOK, as_version=4)
    env_tmp = tmp_path / "tmp"
    env_tmp.mkdir()
    client = nbclient.NotebookClient(nb, timeout=300, kernel_name="python3",
                                     resources={"metadata": {"path": str(tmp_path)}})
    old = os.environ.get("TMPDIR")
    os.environ["TMPDIR"] = str(env_tmp)  # the kernel inherits it: its files land here
    try:
        client.execute()
    finally:
        if old is None:
            del os.environ["TMPDIR"]
        else:
            os.environ["TMPDIR"] = old
    shown = [o for c in nb.cells if EXTRA in c.metadata.get("tags", []) for o in c.outputs]
    assert any("application/vnd.jupyter.widget-view+json" in o.get("data", {}) for o in shown)
    assert list(env_tmp.iterdir()) == []  # the last cell removed the temporary folder


def _listing() -> tuple[list[str], list[str]]:
    return (sorted(p.name for p in ROOT.iterdir()),
            sorted(p.name for p in NOTEBOOK.parent.iterdir()))


def test_notebook_runs(tmp_path):
    work, tmp = tmp_path / "cwd", tmp_path / "tmp"
    work.mkdir()
    tmp.mkdir()
    before = _listing()
    env = {**os.environ, "MPLBACKEND": "Agg", "TMPDIR": str(tmp),
           "MPLCONFIGDIR": str(tmp_path / "mpl")}
    p = subprocess.run([sys.executable, "-c", RUNNER, str(NOTEBOOK)], cwd=work, env=env,
                       capture_output=True, text=True, timeout=180)
    assert p.returncode == 0, p.stderr[-3000:]
    figs = json.loads(p.stdout.split("FIGURES ", 1)[1])
    # One figure: theta(t) of both engines with a legend, and their difference.
    assert len(figs) == 1
    top, bottom = figs[0]
    assert top["legend"] == ["analytic (full)", "mujoco (full)"]
    assert "theta" in top["ylabel"] and "(deg)" in top["ylabel"]
    assert "time (min)" in bottom["xlabel"]
    assert "samples at the same time" in p.stdout and "K_mujoco.rrd" in p.stdout
    # Nothing written outside the temporary folder, and that folder removed again.
    assert list(work.iterdir()) == [] and list(tmp.iterdir()) == []
    assert _listing() == before


def test_readme_example_runs(tmp_path):
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("\n## Python API\n", 1)[1].split("\n## ", 1)[0]
    code = section.split("```python\n", 1)[1].split("```", 1)[0]
    assert "amaps_mj.run(" in code and "replace(" in code
    runner = (RUNNER.split("nb = json.load", 1)[0]
              + "exec(compile(open(sys.argv[1]).read(), 'README', 'exec'), {})\n"
              + "ax = plt.gca()\n"
              + "print(json.dumps([t.get_text() for t in ax.get_legend().get_texts()]))\n")
    script = tmp_path / "readme_example.py"
    script.write_text(code, encoding="utf-8")
    p = subprocess.run([sys.executable, "-c", runner, str(script)], cwd=tmp_path,
                       env={**os.environ, "MPLBACKEND": "Agg"}, capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 0, p.stderr[-3000:]
    assert json.loads(p.stdout.strip().splitlines()[-1]) == ["analytic", "mujoco"]
    assert sorted(q.name for q in tmp_path.iterdir()) == ["readme_example.py"]
