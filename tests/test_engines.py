"""The engine registry and the column contract (amaps_mj.engines, analytic.run).

Every registered engine writes exactly the contract's columns; an unavailable engine is
listed with its install hint and refused in one line; an option of another engine is
refused; and a third engine needs only its module, a registry entry and its tests (here a
test-only stub, registered by the test).
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from amaps_mj import engines
from amaps_mj.cli import main
from amaps_mj.engines import check_model, get_engine, make_options, registry
from analytic import discrete_model
from analytic.config import case_config
from analytic.errors import AmapsError
from analytic.run import COLUMNS, OPTIONAL_COLUMNS, Run, expected_columns

ROOT = Path(__file__).resolve().parents[1]
CFG = case_config("K")

ENGINE_MODELS = [(name, model) for name, e in registry.items() for model in e.models]


def run_json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


# ------------------------------------------------------------------------ the contract
def check_contract(engine, model, run: Run, sample_dt_s: float, t_end_s: float):
    want = expected_columns(engine.optional_columns(model))
    assert list(run.columns) == [c.name for c in want]
    for c in want:
        assert run.columns[c.name].dtype == np.dtype(c.dtype), c.name
        assert run.columns[c.name].shape == run.columns["t_s"].shape, c.name
    n = round(t_end_s / sample_dt_s) + 1
    np.testing.assert_allclose(run.columns["t_s"], sample_dt_s * np.arange(n), atol=1e-9)
    assert run.engine == engine.name and run.model == model
    assert set(run.summary()) >= {"energy_balance_rel", "h_drift_rel", "separatrix_time_s"}


@pytest.mark.parametrize(("name", "model"), ENGINE_MODELS)
def test_every_registered_engine_writes_exactly_the_contract(name, model):
    if not registry[name].available():
        pytest.skip(f"the {name} engine is not installed ({registry[name].install_hint})")
    engine = get_engine(name)
    seen = []
    run = engine.run(CFG, model, t_end_s=2.0, sample_dt_s=0.5,
                     on_chunk=lambda cols: seen.append(list(cols)))
    check_contract(engine, model, run, 0.5, 2.0)
    assert all(cols == list(run.columns) for cols in seen)  # the streamed blocks too


def _doc_tables(text: str) -> list[tuple[str, str, str, str]]:
    rows = []
    for line in text.splitlines():
        m = re.fullmatch(r"\| `([^`]+)` \| ([^|]+) \| ([^|]+) \| ([^|]+) \|", line.strip())
        if m:
            rows.append(tuple(x.strip() for x in m.groups()))
    return rows


def test_the_docs_table_is_the_contract():
    text = (ROOT / "docs" / "columns.md").read_text(encoding="utf-8")
    want = [tuple(c) for c in COLUMNS] + [tuple(c) for g in OPTIONAL_COLUMNS
                                          for c in g.columns]
    assert _doc_tables(text) == want
    for g in OPTIONAL_COLUMNS:  # each group names who adds it
        assert f"### `{g.name}`\n\nAdded by {g.description}." in text


def test_optional_groups_an_engine_names_exist():
    names = {g.name for g in OPTIONAL_COLUMNS}
    for e in registry.values():
        for m in e.models:
            assert set(e.optional_columns(m)) <= names


def test_the_analytic_engines_default_is_the_integrators():
    from amaps_mj.engines import analytic_engine
    from analytic import integrate

    assert analytic_engine.DEFAULT_RTOL == integrate.DEFAULT_RTOL
    assert analytic_engine.DEFAULT_CHUNK_S == integrate.DEFAULT_CHUNK_S


# ------------------------------------------------------------------------- options
def test_an_option_of_another_engine_is_refused():
    with pytest.raises(AmapsError, match=r"--rtol does not apply to the mujoco engine"):
        make_options(get_engine("mujoco"), rtol=1e-10)
    with pytest.raises(AmapsError, match=r"--dt does not apply to the analytic engine"):
        make_options(get_engine("analytic"), dt_s=0.01)
    with pytest.raises(AmapsError, match="not a model of the analytic engine"):
        check_model(get_engine("analytic"), "free")
    assert make_options(get_engine("mujoco"), integrator="Euler", dt_s=None).dt_s is None


@pytest.mark.parametrize(("engine", "flag", "value"), [
    ("mujoco", "--rtol", "1e-10"), ("analytic", "--dt", "0.01"),
    ("analytic", "--integrator", "Euler"), ("analytic", "--inertia", "geometry")])
def test_simulate_refuses_a_foreign_option_before_writing(capsys, tmp_path, engine, flag,
                                                          value):
    out = tmp_path / "x.parquet"
    assert main(["simulate", "--engine", engine, "--case", "K", "--minutes", "1", flag, value,
                 "--no-progress", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{flag} does not apply to the {engine}" in err
    assert not out.exists()


# ------------------------------------------------------------------ availability
@dataclass(frozen=True)
class _NoOptions:
    pass


class MissingEngine:
    """An engine whose dependency is not installed."""

    name = "missing"
    description = "needs a package that is not installed"
    models = {"full": "the full model"}  # noqa: RUF012 - a test double
    options = _NoOptions
    install_hint = "pip install no-such-package-amaps"

    def available(self) -> bool:
        return engines.base.modules_available("no_such_package_amaps")

    def optional_columns(self, model):
        return ()

    def versions(self):
        return {}

    def run(self, cfg, model, *, t_end_s, sample_dt_s=None, on_chunk=None, keep=True,
            **options):  # keeps everything whatever keep says (the protocol allows it)
        raise AssertionError("an unavailable engine must not run")


def test_an_unavailable_engine_is_listed_and_refused_in_one_line(capsys, monkeypatch,
                                                                 tmp_path):
    monkeypatch.setitem(registry, "missing", MissingEngine())
    assert "missing" not in engines.available_engines()
    listing = run_json(capsys, ["engines", "--json"])["engines"]
    row = next(r for r in listing if r["name"] == "missing")
    assert row["available"] is False and row["install_hint"] == MissingEngine.install_hint
    out = tmp_path / "x.parquet"
    assert main(["simulate", "--engine", "missing", "--case", "K", "--minutes", "1",
                 "--no-progress", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "missing engine is not available" in err and MissingEngine.install_hint in err
    assert not out.exists()
    assert main(["simulate", "--engine", "nope", "--case", "K"]) == 2
    assert "unknown engine 'nope'" in capsys.readouterr().err


def test_engines_command_lists_every_engine(capsys):
    listing = run_json(capsys, ["engines", "--json"])["engines"]
    assert [r["name"] for r in listing] == list(registry)
    for r in listing:
        e = registry[r["name"]]
        assert list(r["models"]) == list(e.models)
        assert [o["name"] for o in r["options"]] == [f.name for f in
                                                     dataclasses.fields(e.options)]
    assert main(["engines"]) == 0
    text = capsys.readouterr().out
    assert all(f"{n}:" in text for n in registry) and "--integrator" in text


def test_simulate_json_names_the_engine_versions_and_step(capsys, tmp_path):
    import mujoco

    res = run_json(capsys, ["simulate", "--engine", "mujoco", "--case", "K", "--minutes",
                            "0.05", "--json", "--no-progress", "--out",
                            str(tmp_path / "m.parquet")])
    assert res["versions"]["mujoco"] == mujoco.__version__
    assert res["integrator"] == "RK4" and res["dt_s"] == res["dt"] > 0.0
    res = run_json(capsys, ["simulate", "--engine", "analytic", "--case", "K", "--minutes",
                            "0.05", "--json", "--no-progress", "--out",
                            str(tmp_path / "a.parquet")])
    # The documented default (docs/model.md §12.3: fit for reference use).
    assert res["rtol"] == 1e-14 and "numba" in res["versions"]


# ------------------------------------------------------------- a third engine (stub)
@dataclass(frozen=True)
class StubOptions:
    n_per_sample: int = engines.base.option(1, None, "an option without a flag of its own")


class RigidStubEngine:
    """A test-only third engine: the bus alone, torque-free, from the exact solution
    (analytic.rigid_exact), the slug frozen at alpha0 and without friction."""

    name = "rigid-stub"
    description = "test stub: the rigid bus, torque-free, exact"
    models = {"rigid": "the bus alone"}  # noqa: RUF012 - a test double
    options = StubOptions
    install_hint = "nothing to install"

    def available(self) -> bool:
        return True

    def optional_columns(self, model):
        return ()

    def versions(self):
        return {}

    def run(self, cfg, model, *, t_end_s, sample_dt_s=None, on_chunk=None, keep=True,
            **options):  # keeps everything whatever keep says (the protocol allows it)
        from analytic.integrate import default_sample_dt
        from analytic.rigid_exact import RigidSolution

        check_model(self, model)
        opts = make_options(self, **options)
        assert isinstance(opts.n_per_sample, int)
        y0 = discrete_model.initial_state(cfg, "full")
        inertia = np.array([cfg.B_kg_m2, cfg.C_kg_m2, cfg.A_kg_m2])
        sol = RigidSolution(inertia, y0[:3] / inertia, y0[6:10])
        dt = default_sample_dt(cfg) if sample_dt_s is None else sample_dt_s
        t = dt * np.arange(math.floor(t_end_s / dt + 1e-9) + 1)
        w, q = sol.omega(t), sol.quat(t)
        h = w * inertia
        zero = np.zeros_like(t)
        cols = {"t_s": t, "theta_rad": np.arccos(h[:, 2] / np.linalg.norm(h, axis=1)),
                "T_J": 0.5 * np.einsum("ij,ij->i", w, h), "e_diss_J": zero.copy(),
                "alpha_rad": zero + cfg.alpha0_rad, "alpha_dot_rad_s": zero.copy(),
                "wx_rad_s": w[:, 0], "wy_rad_s": w[:, 1], "wz_rad_s": w[:, 2],
                "hx_kg_m2_s": h[:, 0], "hy_kg_m2_s": h[:, 1], "hz_kg_m2_s": h[:, 2],
                "h_mag_kg_m2_s": np.linalg.norm(h, axis=1), "reynolds": zero.copy(),
                "qw": q[:, 0], "qx": q[:, 1], "qy": q[:, 2], "qz": q[:, 3]}
        if on_chunk is not None:
            on_chunk(cols)
        return Run(engine=self.name, model=model, cfg=cfg, columns=cols, steps=0,
                   wall_s=0.0, options=dataclasses.asdict(opts))


def test_a_third_engine_is_one_object_and_one_registry_entry(capsys, monkeypatch, tmp_path):
    """The stub touches no file of the package: registering it is enough for the contract,
    the listing and ``simulate`` (its run, its file, its summary)."""
    stub = RigidStubEngine()
    monkeypatch.setitem(registry, stub.name, stub)
    check_contract(stub, "rigid", stub.run(CFG, "rigid", t_end_s=2.0, sample_dt_s=0.5),
                   0.5, 2.0)
    assert stub.name in [r["name"] for r in run_json(capsys, ["engines", "--json"])["engines"]]
    out = tmp_path / "stub.parquet"
    res = run_json(capsys, ["simulate", "--engine", stub.name, "--model", "rigid", "--case",
                            "K", "--minutes", "1", "--json", "--no-progress", "--out",
                            str(out), "-O", "n_per_sample=3"])
    assert res["engine"] == stub.name and out.is_file() and res["n_per_sample"] == 3
    # Torque-free and rigid: |h| and T are constant to the exact solution's rounding.
    assert res["h_drift_rel"] < 1e-12 and res["energy_drop_fraction"] < 1e-12
    assert main(["simulate", "--engine", stub.name, "--model", "rigid", "--case", "K",
                 "--rtol", "1e-9", "--no-progress", "--out", str(out)]) == 2
    assert "(its options: -O n_per_sample=VALUE)" in capsys.readouterr().err
    assert main(["simulate", "--engine", stub.name, "--model", "rigid", "--case", "K",
                 "-O", "n_per_sample=many", "--no-progress", "--out", str(out)]) == 2
    assert "takes a value of type int, got 'many'" in capsys.readouterr().err


# ------------------------------------------------------------------------ no branching
def test_commands_and_reports_never_branch_on_an_engine_name():
    """The registry is the only place that knows engine names (the ambiguity command is
    switched by another change and not checked here)."""
    files = [p for p in (ROOT / "amaps_mj" / "commands").glob("*.py")
             if p.name != "ambiguity.py"]
    files += list((ROOT / "amaps_mj" / "reports").glob("*.py"))
    files.append(ROOT / "amaps_mj" / "simulation.py")
    pattern = re.compile(r"""(==|!=)\s*["'](analytic|mujoco)["']|mujoco_engine|"""
                         r"""^\s*(ENGINES|ANALYTIC_MODELS|MUJOCO_MODELS)\s*=\s*\(\s*["']""",
                         re.M)
    hits = [f"{p.name}: {m.group(0)}" for p in files
            for m in pattern.finditer(p.read_text(encoding="utf-8"))]
    assert hits == []


# ------------------------------------------------------------------- bounded memory
# Several chunks each (the analytic engine's chunk_s option; MuJoCo's chunks are 120 s).
_KEEP_RUNS = {"analytic": (900.0, {"chunk_s": 200.0}), "mujoco": (250.0, {}),
              "warp": (250.0, {"omega_dt_rad": 0.8}),  # Warp: ~10 ms a CPU step
              "drake": (250.0, {"dt_s": 0.05})}  # Drake: ~0.4 ms an RK4 step from Python


@pytest.mark.parametrize(("name", "model"), ENGINE_MODELS)
def test_keep_false_gives_the_summary_of_keeping_everything(name, model):
    """The streamed summary (keep=False) against diagnostics.summarize on the kept run."""
    if not registry[name].available():
        pytest.skip(f"the {name} engine is not installed ({registry[name].install_hint})")
    engine = get_engine(name)
    t_end, opts = _KEEP_RUNS.get(name, (250.0, {}))
    kept, streamed = [], []
    full = engine.run(CFG, model, t_end_s=t_end, on_chunk=kept.append, keep=True, **opts)
    lean = engine.run(CFG, model, t_end_s=t_end, on_chunk=streamed.append, keep=False,
                      **opts)
    assert len(streamed) == len(kept) >= 3
    for a, b in zip(kept, streamed, strict=True):  # the same samples streamed
        assert a.keys() == b.keys()
        assert all(np.array_equal(a[k], b[k]) for k in a)
    ref, got = full.summary(), lean.summary()
    assert ref["samples"] == len(full.columns["t_s"]) == sum(len(c["t_s"]) for c in kept)
    assert {k: v for k, v in got.items() if k != "blasius_band_time_s"} == \
        {k: v for k, v in ref.items() if k != "blasius_band_time_s"}
    # Band times: the same steps in each band, summed in another order (pairwise in
    # summarize, compensated in the stream): at most (log2 N + 2) eps of the total apart.
    tol = (math.log2(ref["samples"]) + 4) * np.finfo(float).eps * ref["t_end_s"]
    for key, val in ref["blasius_band_time_s"].items():
        assert got["blasius_band_time_s"][key] == pytest.approx(val, rel=0, abs=tol), key
    # The MuJoCo-side (or other engine) entries: running maxima, bit for bit.
    skip = {"steps_per_wall_s", "compile_s"}  # wall-clock rate and time
    assert {k: v for k, v in lean.extra_summary.items() if k not in skip} == \
        {k: v for k, v in full.extra_summary.items() if k not in skip}
    # Not keeping: the run holds the last block only, the tail of the kept run.
    assert full.kept and not lean.kept
    last = streamed[-1]
    for k, v in lean.columns.items():
        np.testing.assert_array_equal(v, full.columns[k][-len(last["t_s"]):], err_msg=k)
