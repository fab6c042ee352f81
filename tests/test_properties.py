"""Property-based tests of the stated domains (analytic/domain.py, docs/domains.md).

Random configurations, damper lists, option sets and output paths, drawn inside each
domain and just outside it (the bounds nudged by 1e-9, zero, negatives, 1e300, 1e-300,
NaN, infinities, values of the wrong type), go through the Python API and the command
line. Every case must either run to finite summaries or be refused with one line
(ConfigError/AmapsError in Python; ``amaps-mj: error:`` and exit status 2 in the CLI) with
nothing created; never another exception, an abort, a hang or a traceback.

Budget: each test's ``max_examples`` is chosen so that the module runs in about half a
minute on 2 shared cores (runs are a few spin periods long: seconds of motion); examples
are drawn deterministically (``derandomize``), so the suite is reproducible, and there is
no per-example deadline because the first example of a test may compile or import (the
numba right-hand side, MuJoCo). ``pytest --hypothesis-show-statistics`` prints how many
inputs each test tried.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import amaps_mj
from amaps_mj.cli import main
from amaps_mj.engines import available_engines
from analytic import domain
from analytic.config import AmapsConfig, ConfigError, case_config
from analytic.errors import AmapsError

MUJOCO = pytest.mark.skipif("mujoco" not in available_engines(), reason="needs MuJoCo")


def budget(n: int):
    """Settings of a property: n examples (the reason is the module's time budget),
    deterministic draws, no deadline (first-example compile and import)."""
    return settings(max_examples=n, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow,
                                           HealthCheck.function_scoped_fixture])


# ---------------------------------------------------------------- value strategies
def inside(key: str) -> st.SearchStrategy[float]:
    """Values in DOMAINS[key]: log-uniform over a positive range, uniform otherwise, and
    the bounds themselves (for a closed end)."""
    d = domain.DOMAINS[key]
    if d.lo > 0.0:
        body = st.floats(math.log10(d.lo), math.log10(d.hi)).map(lambda e: 10.0 ** e)
    else:
        body = st.floats(d.lo, d.hi)
    ends = [x for x, open_ in ((d.lo, d.lo_open), (d.hi, d.hi_open)) if not open_]
    return st.one_of(body, st.sampled_from(ends)) if ends else body


def outside(key: str):
    """Values just outside DOMAINS[key], and ones no number domain holds."""
    d = domain.DOMAINS[key]
    near = [d.lo - 1e-9 * max(abs(d.lo), 1e-300), d.hi + 1e-9 * max(abs(d.hi), 1e-300),
            0.0, -1.0, 1e300, -1e300, 1e-300, 5e-324]
    near = [x for x in near if not d.contains(x)]
    return st.sampled_from([*near, math.nan, math.inf, -math.inf, "1", None, True])


@st.composite
def rarely(draw, rare, common, p: int = 10):
    """``common`` mostly, ``rare`` about once in p + 1 draws (explicit weights: one_of
    alone favours its simpler branch; the rare value is an interior one, since the
    integer strategy favours the ends of its range)."""
    return draw(rare) if draw(st.integers(0, p)) == p // 2 + 1 else draw(common)


def maybe_outside(key: str, p_inside: int = 9):
    """Mostly inside (about p_inside in p_inside + 1), sometimes just outside."""
    return rarely(outside(key), inside(key), p_inside)


def _finite_summary(summary: dict) -> None:
    for k, v in summary.items():
        if isinstance(v, dict):
            _finite_summary(v)
        elif isinstance(v, float):
            assert math.isfinite(v), (k, v)


def _one_line(exc: BaseException) -> None:
    text = str(exc)
    assert text and "\n" not in text, text


# ---------------------------------------------------------------- configurations
@st.composite
def moments(draw, outside_ok: bool = True):
    """(A, B, C) with A > B > C and A <= B + C, or (sometimes) any three values."""
    if outside_ok and draw(rarely(st.just(True), st.just(False), 19)):
        return tuple(draw(maybe_outside("A_kg_m2", 1)) for _ in range(3))
    c = draw(st.floats(math.log10(2e-6), math.log10(4e11)).map(lambda e: 10.0 ** e))
    b = c * draw(st.floats(1.01, 2.0))
    a = b + c * draw(st.floats(0.01, 0.99))
    return a, b, c


FIELDS = ("spin_rate_rad_s", "ring_radius_m", "tube_diameter_ratio", "slug_angle_rad",
          "density_kg_m3", "viscosity_m2_s", "theta0_rad", "tilt_direction_rad",
          "alpha0_rad", "alpha_dot0_rad_s")


@st.composite
def config_changes(draw, p_inside: int = 9):
    """A mapping of configuration fields, each drawn inside its domain or just outside."""
    a, b, c = draw(moments(outside_ok=p_inside < 100))
    out = {"A_kg_m2": a, "B_kg_m2": b, "C_kg_m2": c}
    for key in draw(st.sets(st.sampled_from(FIELDS), max_size=len(FIELDS))):
        out[key] = draw(maybe_outside(key, p_inside) if p_inside < 100 else inside(key))
    if "alpha_dot0_rad_s" in out and domain.is_number(out["alpha_dot0_rad_s"]) \
            and math.isfinite(out["alpha_dot0_rad_s"]) and draw(st.booleans()):
        # keep it mostly within the 10 w0 relation (a draw over the whole field's range
        # is refused by it almost always)
        out["alpha_dot0_rad_s"] *= 1e-3
    out["friction_law"] = draw(st.sampled_from(["blasius", "laminar-turbulent"]))
    return out


def build(changes: dict) -> AmapsConfig | None:
    """The configuration, or None when it is refused in one ConfigError line (the
    statistics count both: ``--hypothesis-show-statistics``)."""
    try:
        cfg = case_config("K", **changes)
    except ConfigError as exc:
        _one_line(exc)
        event("configuration refused")
        return None
    event("configuration accepted")
    return cfg


@budget(200)
@given(config_changes())
def test_a_configuration_is_valid_with_finite_quantities_or_refused_in_one_line(changes):
    cfg = build(changes)
    if cfg is None:
        return
    for x in (cfg.slug_Iz_kg_m2, cfg.friction_coefficient, cfg.friction_crossover_rate_rad_s,
              cfg.energy_final_J, cfg.h_mag, *cfg.h0_body()):
        assert math.isfinite(x)
    assert cfg.slug_Iz_kg_m2 > 0.0 and cfg.energy_final_J > 0.0
    assert cfg.replace() == cfg  # validated again: its own values stay in the domain


def short_minutes(cfg: AmapsConfig, periods: float = 3.0) -> float:
    """A few spin periods of motion, min."""
    return periods * 2.0 * math.pi / cfg.spin_rate_rad_s / 60.0


@budget(40)
@given(config_changes(p_inside=100), st.sampled_from(["full", "paper"]))
def test_the_analytic_engine_gives_finite_summaries_inside_the_domain(changes, model):
    cfg = build(changes)
    if cfg is None:  # a relation of the domain (slug inertia, stiffness) refused it
        return
    run = amaps_mj.run(cfg, "analytic", model, minutes=short_minutes(cfg))
    assert not run.interrupted
    _finite_summary(run.summary())
    assert np.isfinite(run.states).all()


# ---------------------------------------------------------------- damper lists
@st.composite
def damper(draw, index: int):
    """One ring damper: mostly inside every domain, on its own side of the bus (rings
    k = 0, 1, 2 sit 3 k m apart along body x, so that in-domain draws rarely overlap)."""
    radius = draw(st.floats(0.05, 1.2))
    return {
        "axis": draw(rarely(
            st.sampled_from([(1e300, 1e300, 0.0), (5e-324, 0.0, 0.0), (0.0, 0.0, 0.0)]),
            st.tuples(st.floats(0.1, 1.0), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)))),
        "centre_m": draw(rarely(
            st.tuples(outside("centre_m"), st.just(0.0), st.just(0.0)),
            st.just((3.0 * index, 0.0, 0.0)))),
        "ring_radius_m": draw(rarely(outside("ring_radius_m"), st.just(radius))),
        "tube_diameter_m": radius * draw(rarely(st.sampled_from([1e-300, 2.0, 5.0]),
                                                st.floats(0.01, 0.2))),
        "slug_angle_rad": draw(rarely(outside("slug_angle_rad"), st.floats(0.3, 6.0))),
        "density_kg_m3": draw(maybe_outside("density_kg_m3", 20)),
        "viscosity_m2_s": draw(rarely(outside("viscosity_m2_s"), st.floats(1e-8, 1e-5))),
    }


@st.composite
def damper_lists(draw):
    n = draw(st.sampled_from([1, 2, 3, 3, 17]))
    if n > 3:  # over the count's domain: a copy of one ring (refused before any is built)
        return [draw(damper(0))] * n
    return [draw(damper(k)) for k in range(n)]


@budget(15)
@given(damper_lists())
def test_a_damper_list_runs_finite_or_is_refused_in_one_line(rings):
    cfg = build({"dampers": rings})
    if cfg is None:
        return
    run = amaps_mj.run(cfg, "analytic", minutes=short_minutes(cfg, 2.0))
    _finite_summary(run.summary())


# ---------------------------------------------------------------- the command line
def _cli(argv: list[str], folder: Path) -> tuple[int, str, str]:
    """main(argv) with the working folder ``folder``, returning (code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.chdir(folder), contextlib.redirect_stdout(out), \
            contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def _check_cli(code: int, out: str, err: str, folder: Path, made: list[str]) -> dict | None:
    """The property of a command: exit 0 with a finite JSON summary and its files, or
    exit 2 with one ``amaps-mj: error:`` line and nothing in ``folder``."""
    assert "Traceback" not in out + err
    event(f"exit {code}")
    if code == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("amaps-mj: error: "), err
        assert list(folder.iterdir()) == []
        return None
    assert code == 0, err
    res = json.loads(out)
    for name in made:
        assert (folder / name).is_file(), name
    return res


FAULTS = {
    "analytic": {
        "--minutes": [["--minutes", x] for x in ("0", "-1", "nan", "inf", "1e300")],
        "--theta0": [["--theta0", x] for x in ("-1e-09", "180.000001", "nan")],
        "--sample-dt": [["--sample-dt", x] for x in ("0", "-1", "1e-300", "1e300", "inf")],
        "--until-nutation": [["--until-nutation", x] for x in ("0", "180", "nan")],
        "--rtol": [["--rtol", x] for x in ("1e-300", "0", "0.01", "nan", "abc")],
        "-O chunk_s": [["-O", f"chunk_s={x}"] for x in ("1e-300", "1e300", "0", "x")],
        "conflict": [["--rtol", "1e-10", "-O", "rtol=1e-10"],
                     ["-O", "chunk_s=10", "-O", "chunk_s=20"]],
        "foreign": [["--dt", "0.01"], ["-O", "nosuch=1"]],
        "--out": [["--out", x] for x in ("run.txt", "run", "r" * 300 + ".csv",
                                         "x" * 240 + ".parquet")],
    },
    "mujoco": {
        "--minutes": [["--minutes", x] for x in ("0", "nan", "1e300")],
        "--omega-dt": [["--omega-dt", x] for x in ("0", "1.5", "nan", "1e-300")],
        "--integrator": [["--integrator", "RK5"]],
        "foreign": [["--rtol", "1e-10"]],
        "--out": [["--out", "run.txt"]],
    },
}
"""Per engine: option -> values just outside its domain (or a conflict)."""


@st.composite
def simulate_argv(draw, engine: str, bad: bool):
    """A simulate command line with every option inside its domain; ``bad``: then one
    option (drawn from :data:`FAULTS`) replaced by a value just outside it."""
    from amaps_mj.step_size import DT_LIMIT_RAD

    argv = ["simulate", "--case", draw(st.sampled_from("AFK")), "--no-progress", "--json",
            "--engine", engine]
    opts: dict[str, list[str]] = {
        # at least the default sampling interval of case A (2.5 s, 1/20 spin period)
        "--minutes": ["--minutes", repr(draw(st.floats(0.05, 0.3 if engine == "analytic"
                                                       else 0.06)))]}
    if draw(st.booleans()):
        opts["--theta0"] = ["--theta0", repr(draw(st.floats(0.0, 180.0)))]
    if draw(st.booleans()):
        opts["--sample-dt"] = ["--sample-dt", repr(draw(st.floats(0.05, 0.5)))]
    if draw(st.booleans()):
        opts["--until-nutation"] = ["--until-nutation", repr(draw(st.floats(1.0, 179.0)))]
    if engine == "analytic":
        if draw(st.booleans()):
            opts["--rtol"] = ["--rtol", repr(draw(inside("rtol")))]
        if draw(st.booleans()):
            opts["-O chunk_s"] = ["-O", f"chunk_s={draw(inside('chunk_s'))!r}"]
    else:
        integrator = draw(st.sampled_from(["RK4", "Euler"]))
        opts["--integrator"] = ["--integrator", integrator]
        if draw(st.booleans()):
            lo = 0.5 * DT_LIMIT_RAD[integrator]
            opts["--omega-dt"] = ["--omega-dt", repr(draw(st.floats(lo, DT_LIMIT_RAD[
                integrator])))]
    stem = draw(st.sampled_from(["run", "sub/dir/run", "a b", "y" * 220]))  # sidecar fits
    opts["--out"] = ["--out", stem + draw(st.sampled_from([".parquet", ".csv"]))]
    if bad:
        which = draw(st.sampled_from(sorted(FAULTS[engine])))
        opts[which] = draw(st.sampled_from(FAULTS[engine][which]))
    made = [opts["--out"][1]]
    return argv + [a for v in opts.values() for a in v], made


def _simulate_property(argv, made, bad: bool, folder: Path) -> dict | None:
    code, out, err = _cli(argv, folder)
    assert code == (2 if bad else 0), (argv, err)  # inside: runs; just outside: refused
    return _check_cli(code, out, err, folder, made)


@budget(20)
@given(simulate_argv("analytic", bad=False))
def test_simulate_analytic_inside_the_domain_runs_finite(case):
    argv, made = case
    with tempfile.TemporaryDirectory() as tmp:
        res = _simulate_property(argv, made, False, Path(tmp))
        assert res["samples"] >= 2 and not res["interrupted"]
        for k in ("T0_J", "T_end_J", "energy_balance_rel", "h_drift_rel", "theta_end_deg"):
            assert math.isfinite(res[k]), k


@budget(40)
@given(simulate_argv("analytic", bad=True))
def test_simulate_analytic_just_outside_is_refused_in_one_line(case):
    argv, made = case
    with tempfile.TemporaryDirectory() as tmp:
        _simulate_property(argv, made, True, Path(tmp))


@MUJOCO
@budget(10)
@given(simulate_argv("mujoco", bad=False))
def test_simulate_mujoco_inside_the_domain_runs_finite(case):
    from amaps_mj.output import companions

    argv, made = case
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        res = _simulate_property(argv, made, False, folder)
        for k in ("T0_J", "T_end_J", "energy_balance_rel", "h_drift_rel"):
            assert math.isfinite(res[k]), k
        expected = {q.name for m in made for q in companions(Path(m))}
        # no MUJOCO_LOG.TXT (nor anything else) beside the output and its sidecar
        assert {p.name for p in folder.rglob("*") if p.is_file()} == expected


@MUJOCO
@budget(15)
@given(simulate_argv("mujoco", bad=True))
def test_simulate_mujoco_just_outside_is_refused_in_one_line(case):
    argv, made = case
    with tempfile.TemporaryDirectory() as tmp:
        _simulate_property(argv, made, True, Path(tmp))


@budget(20)
@given(changes=config_changes(), command=st.sampled_from(["simulate", "stability", "cases"]))
def test_a_toml_configuration_through_the_cli(changes, command, tmp_path_factory):
    """Any configuration file: the command runs (finite JSON) or refuses in one line."""
    toml_dir = tmp_path_factory.mktemp("toml")
    lines = case_config("K").to_toml().splitlines()
    keyed = {ln.split("=")[0].strip(): i for i, ln in enumerate(lines) if "=" in ln}
    for k, v in changes.items():
        text = json.dumps(v) if isinstance(v, str) else (
            "nan" if isinstance(v, float) and math.isnan(v) else
            ("inf" if v == math.inf else "-inf" if v == -math.inf else
             ('"none"' if v is None else str(v).lower() if isinstance(v, bool) else repr(v))))
        lines[keyed[k]] = f"{k} = {text}"
    path = toml_dir / "c.toml"
    path.write_text("\n".join(lines) + "\n")
    argv = [command, "--config", str(path), "--json"]
    if command == "simulate":
        argv += ["--no-progress", "--minutes", "0.05", "--out", "s.parquet"]
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        made = ["s.parquet"] if command == "simulate" else []
        _check_cli(*_cli(argv, folder), folder, made)


# ---------------------------------------------------------------- output paths (API)
@pytest.fixture(scope="module")
def short_run():
    return amaps_mj.run("K", minutes=0.05)


@budget(40)
@given(suffix=st.sampled_from([".parquet", ".csv", ".rrd", ".txt", "", ".PARQUET"]),
       stem=st.sampled_from(["s", "a/b/s", "x" * 230, "y" * 250, ".hidden", "sp ace"]),
       kind=st.sampled_from(["series", "recording"]))
def test_an_output_path_is_written_whole_or_refused_with_nothing_created(
        suffix, stem, kind, short_run):
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        path = folder / (stem + suffix)
        write = amaps_mj.write_series if kind == "series" else amaps_mj.write_recording
        try:
            p = write(short_run, path)
        except AmapsError as exc:
            _one_line(exc)
            assert list(folder.iterdir()) == []
            event("refused")
            return
        event("written")
        assert p.is_file() and p.stat().st_size > 0
        if kind == "series":
            t = amaps_mj.load_series(p)["t_s"]
            assert np.array_equal(t, short_run.columns["t_s"])  # the whole series


# ---------------------------------------------------------------- API arguments
@budget(40)
@given(minutes=rarely(outside("t_end_s"), st.floats(0.02, 20.0 / 60.0), 4),
       sample_dt=rarely(outside("sample_dt_s"), st.one_of(st.none(), st.floats(0.05, 1.0)),
                        6),
       rtol=rarely(outside("rtol"), st.one_of(st.none(), inside("rtol")), 6),
       chunk=rarely(outside("chunk_s"), st.one_of(st.none(), inside("chunk_s")), 6),
       foreign=rarely(st.sampled_from([{"dt_s": 0.01}, {"nosuch": 1}]), st.just({}), 6))
def test_api_run_arguments(minutes, sample_dt, rtol, chunk, foreign):
    """amaps_mj.run with random arguments: a finite run or one AmapsError line (runs of at
    most 20 s of motion inside the domain, so that an accepted draw stays short)."""
    options = {k: v for k, v in (("rtol", rtol), ("chunk_s", chunk)) if v is not None}
    try:
        run = amaps_mj.run("K", minutes=minutes, sample_dt_s=sample_dt, **options, **foreign)
    except AmapsError as exc:
        _one_line(exc)
        event("refused")
        return
    event("ran")
    _finite_summary(run.summary())


# ---------------------------------------------------------------- sweeps
@budget(20)
@given(n=rarely(st.sampled_from([0, -1, 10**8, 2.0]), st.integers(1, 3)),
       cap_minutes=rarely(st.sampled_from([0.0, 1e300, math.nan]), st.floats(1.0, 3.0)),
       vary=rarely(st.sampled_from(["theta0=170:200", "alpha-dot0=-100:100", "nosuch", ""]),
                   st.sampled_from(["tilt-direction", "theta0=85:89",
                                    "alpha-dot0=-0.05:0.05"]), 6),
       workers=rarely(st.sampled_from([0, 5000]), st.sampled_from([None, 1])),
       rtol=rarely(outside("rtol"), st.just(1e-10)))
def test_a_sweep_runs_or_is_refused_before_its_folder_exists(n, cap_minutes, vary, workers,
                                                             rtol):
    from amaps_mj import ambiguity as amb

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "sweep"
        try:
            spec = amb.SweepSpec(cfg=case_config("K"), vary=amb.parse_vary(vary),
                                 cap_s=amb.cap_s_from_minutes(cap_minutes), rtol=rtol)
            run = amb.Execution(workers=workers, out_dir=out, progress=False)
            res = amb.run_sweep(spec, n, workers=run.workers, out_dir=out)
        except AmapsError as exc:
            _one_line(exc)
            assert not out.exists()
            event("refused")
            return
        event("ran")
        assert res["plus_z"] + res["minus_z"] + res["undecided"] == n
        assert len(list(out.glob("runs-*.jsonl"))) == 1
