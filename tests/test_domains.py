"""The stated domain of every input (analytic/domain.py, docs/domains.md): each input
that once crashed, aborted, hung or was silently accepted is refused in one line naming
its argument, before anything is created; the Python API raises ValueError (AmapsError)
naming the Python argument.

Each CLI row runs in process (:func:`amaps_mj.cli.main`) in an empty working folder
(configuration files live in another folder), so "nothing created" is checked by listing
that folder; a few rows run again as real processes, where an abort or a traceback would
show.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import amaps_mj
from amaps_mj.cli import main
from amaps_mj.engines import available_engines
from analytic import domain
from analytic.config import ConfigError, RingDamper, case_config
from analytic.errors import AmapsError

ROOT = Path(__file__).resolve().parents[1]
MUJOCO = pytest.mark.skipif("mujoco" not in available_engines(), reason="needs MuJoCo")
SIM = ["simulate", "--case", "K", "--no-progress", "--minutes", "1"]


def test_docs_domains_md_is_the_table():
    assert (ROOT / "docs" / "domains.md").read_text() == domain.markdown()


def test_every_configuration_field_has_a_domain():
    import dataclasses

    from analytic.config import AmapsConfig

    numbers = [f.name for f in dataclasses.fields(AmapsConfig)
               if f.name not in ("name", "friction_law", "dampers")]
    assert numbers and all(n in domain.DOMAINS for n in numbers)
    ring = [f.name for f in dataclasses.fields(RingDamper) if f.name != "axis"]
    assert all(n in domain.DOMAINS for n in ring)


# ------------------------------------------------------------------ configurations
def _one_line(exc: BaseException, *needles: str) -> None:
    text = str(exc)
    assert "\n" not in text, text
    for n in needles:
        assert re.search(n, text), text


CONFIG_BAD = [
    # slug inertia underflow to 0 (the compiled right-hand side once aborted the process)
    (dict(ring_radius_m=1e-300), r"ring_radius_m must lie in \[0.01, 100\] m"),
    (dict(tube_diameter_ratio=1e-300), r"tube_diameter_ratio must lie in \[0.001, 1\)"),
    # a minute in one solver call, then a traceback
    (dict(viscosity_m2_s=1e300), r"viscosity_m2_s must lie in \[1e-09, 1000\]"),
    (dict(viscosity_m2_s=1.0, friction_law="laminar-turbulent"), "too stiff"),
    (dict(A_kg_m2=1e300), r"A_kg_m2 must lie in \[1e-06, 1e\+12\]"),
    (dict(C_kg_m2=1e-300), r"C_kg_m2 must lie in"),
    (dict(density_kg_m3=1e300), r"density_kg_m3 must lie in"),
    (dict(slug_angle_rad=1e-300), r"slug_angle_rad must lie in \[0.001, 6.28319\) rad"),
    (dict(alpha_dot0_rad_s=1e300), r"alpha_dot0_rad_s must lie in"),
    (dict(alpha_dot0_rad_s=20.0), r"above 10 w0"),
    (dict(spin_rate_rad_s=1e300), r"spin_rate_rad_s must lie in"),
    (dict(rotor_momentum_kg_m2_s=1e9), r"above 10 \|h\|"),
    (dict(tilt_direction_rad=1e300), r"tilt_direction_rad must lie in"),
    (dict(spin_rate_rad_s=True), "spin_rate_rad_s must be a number"),
    (dict(A_kg_m2=1e12, B_kg_m2=9e11, C_kg_m2=5e11, density_kg_m3=1e-9),
     r"the slug inertia is .* of C .* outside \[1e-16, 1000\]"),
    (dict(A_kg_m2=3e-6, B_kg_m2=2e-6, C_kg_m2=1.5e-6), r"outside \[1e-16, 1000\]"),
]


@pytest.mark.parametrize(("change", "pattern"), CONFIG_BAD, ids=[str(c) for c, _ in CONFIG_BAD])
def test_configuration_outside_its_domain_is_one_line(change, pattern):
    with pytest.raises(ConfigError) as exc:
        case_config("K", **change)
    _one_line(exc.value, pattern)


def test_numpy_numbers_are_numbers():
    cfg = case_config("K", spin_rate_rad_s=np.int64(1), theta0_rad=np.float32(1.5))
    assert cfg.spin_rate_rad_s == 1.0 and isinstance(cfg.spin_rate_rad_s, float)
    assert domain.check("n", np.int64(5)) == 5
    with pytest.raises(AmapsError, match="n must be an integer"):
        domain.check("n", 5.0)


def _ring(**kw):
    base = dict(axis=(1.0, 0.0, 0.0), centre_m=(0.0, 2.0, 0.0), ring_radius_m=0.5,
                tube_diameter_m=0.03, slug_angle_rad=3.0)
    return {**base, **kw}


@pytest.mark.parametrize(("ring", "pattern"), [
    (_ring(centre_m=(1e300, 0.0, 0.0)), r"centre_m must lie in \[-1000, 1000\] m"),
    (_ring(tube_diameter_m=1e-300), r"tube_diameter_m must lie in"),
])
def test_a_damper_outside_its_domain_is_one_line(ring, pattern):
    cfg = case_config("K")
    with pytest.raises(ConfigError) as exc:
        cfg.replace(dampers=[cfg.rings[0].to_mapping(), ring])
    _one_line(exc.value, r"dampers\[1\]: " + pattern)


@pytest.mark.parametrize("size", [1e300, 5e-324, 1.0])
def test_a_damper_axis_of_any_size_is_normalized(size):
    """[1e300, 1e300, 0] once normalized to zero (its norm overflowed); a subnormal axis
    keeps its direction. Tolerance: two roundings of 1/sqrt(2) (2 ulp)."""
    d = RingDamper(axis=(size, size, 0.0))
    assert d.axis == pytest.approx((math.sqrt(0.5), math.sqrt(0.5), 0.0), rel=5e-16)


@pytest.mark.parametrize("count", [17, 65, 1000])
def test_too_many_dampers_are_refused_at_once(count):
    """65 (MuJoCo) and 1000 rings once ran minutes of Nelder-Mead before the 64-hinge limit
    was checked; the count is refused before any ring is built (well under a second)."""
    cfg = case_config("K")
    t0 = time.perf_counter()
    with pytest.raises(ConfigError) as exc:
        cfg.replace(dampers=[cfg.rings[0].to_mapping()] * count)
    assert time.perf_counter() - t0 < 1.0  # no search ran: far below one Nelder-Mead
    _one_line(exc.value, rf"the number of dampers must lie in \[0, 16\] rings, got {count}")


def test_config_from_a_device_is_not_read_whole(tmp_path):
    from analytic.config import MAX_TOML_BYTES, load_toml

    t0 = time.perf_counter()
    with pytest.raises(ConfigError, match="over 1024 KiB"):
        load_toml("/dev/zero")
    assert time.perf_counter() - t0 < 5.0  # 1 MiB read, not the endless device
    big = tmp_path / "big.toml"
    big.write_bytes(b"#" * (MAX_TOML_BYTES + 1))
    with pytest.raises(ConfigError, match="over 1024 KiB"):
        load_toml(big)


# ------------------------------------------------------------------ the command line
def _write(folder: Path, name: str, **changes) -> str:
    cfg = case_config("K", **changes)
    p = folder / name
    p.write_text(cfg.to_toml())
    return str(p)


def _toml_with(folder: Path, name: str, text_changes: dict) -> str:
    """Case K's TOML with some lines replaced as text (values no AmapsConfig accepts)."""
    lines = case_config("K").to_toml().splitlines()
    out = []
    for ln in lines:
        key = ln.split("=")[0].strip()
        out.append(f"{key} = {text_changes[key]}" if key in text_changes else ln)
    p = folder / name
    p.write_text("\n".join(out) + "\n")
    return str(p)


def _dampers_toml(folder: Path, count: int) -> str:
    cfg = case_config("K")
    ring = cfg.rings[0].to_mapping()
    text = cfg.to_toml() + "".join(
        "\n[[dampers]]\n" + "".join(f"{k} = {json.dumps(v)}\n" for k, v in ring.items())
        for _ in range(count))
    p = folder / f"d{count}.toml"
    p.write_text(text)
    return str(p)


@pytest.fixture(scope="module")
def configs(tmp_path_factory):
    d = tmp_path_factory.mktemp("configs")
    return {
        "tiny_radius": _toml_with(d, "r.toml", {"ring_radius_m": "1e-300"}),
        "tiny_tube": _toml_with(d, "t.toml", {"tube_diameter_ratio": "1e-300"}),
        "viscous": _toml_with(d, "v.toml", {"viscosity_m2_s": "1e300"}),
        "heavy": _toml_with(d, "m.toml", {"A_kg_m2": "1e300", "B_kg_m2": "9e299",
                                          "C_kg_m2": "5e299"}),
        "light": _toml_with(d, "l.toml", {"A_kg_m2": "3e-300", "B_kg_m2": "2e-300",
                                          "C_kg_m2": "1.5e-300"}),
        "fast": _toml_with(d, "w.toml", {"spin_rate_rad_s": "1e300"}),
        "d65": _dampers_toml(d, 65),
        "d1000": _dampers_toml(d, 1000),
        "k": _write(d, "k.toml"),
        "dampers2": str(ROOT / "configs" / "dampers" / "tilted_30deg.toml"),
        "rrd": str(amaps_mj.write_recording(amaps_mj.run("K", minutes=0.05), d / "r.rrd")),
        "latin1": _bytes(d / "b.json", "{\"report\": \"v\u00e9\"}".encode("latin-1")),
    }


def _bytes(path: Path, data: bytes) -> str:
    path.write_bytes(data)
    return str(path)


def cli_rows():
    c = "{%s}"
    rows = [
        (["simulate", "--config", c % "tiny_radius", "--no-progress"], "ring_radius_m must lie"),
        (["simulate", "--config", c % "tiny_tube", "--no-progress"],
         "tube_diameter_ratio must lie"),
        (["simulate", "--config", c % "viscous", "--no-progress"], "viscosity_m2_s must lie"),
        (["simulate", "--config", c % "heavy", "--no-progress"], "A_kg_m2 must lie"),
        (["simulate", "--config", c % "light", "--no-progress"], "A_kg_m2 must lie"),
        (["simulate", "--config", c % "d1000", "--no-progress"],
         "the number of dampers must lie in"),
        (["stability", "--config", c % "heavy"], "A_kg_m2 must lie"),
        (["stability", "--config", c % "fast"], "spin_rate_rad_s must lie"),
        (["simulate", "--config", "/dev/zero", "--no-progress"], "over 1024 KiB"),
        (["inertia", "--geometry", "/dev/zero"], "geometry file /dev/zero is over 1024 KiB"),
        ([*SIM, "--rtol", "1e-300"], r"rtol \(--rtol\) must lie in \[1e-15, 0.01\)"),
        ([*SIM, "-O", "chunk_s=1e-300"], r"chunk_s must lie in \[0.001, 600\] s"),
        ([*SIM, "-O", "chunk_s=1e300"], r"chunk_s must lie in \[0.001, 600\] s"),
        ([*SIM, "--rtol", "1e-10", "-O", "rtol=1e-11"], "--rtol and -O rtol= both set rtol"),
        ([*SIM, "-O", "chunk_s=60", "-O", "chunk_s=30"], "-O chunk_s is given twice"),
        ([*SIM, "--rrd", "x.txt"], r"--rrd x.txt must end in .rrd"),
        ([*SIM, "--out", "x" * 250 + ".csv"], "a file name of 254 bytes"),
        (["cases", "--case", "K", "--config", c % "k"], "either --case or --config"),
        (["cases", "--case", "K", "--toml", "--json"], "either --toml or --json"),
        (["replay", c % "rrd", "--screenshot", "s.txt"], "must end in .png"),
        (["validate", "--quick", "--out", c % "k"], "is a file, not a folder"),
        (["validate", "--quick", "--baseline", c % "latin1"], "not UTF-8 text"),
        # the sweeps: checked before the results folder or store file is made
        (["ambiguity", "--case", "K", "--n", "2", "--vary", "theta0=170:200", "--out", "o",
          "--no-progress"], r"--vary theta0=170:200 draws configurations outside"),
        (["ambiguity", "--case", "K", "--n", "2", "--cap-minutes", "1e300", "--out", "o",
          "--no-progress"], r"cap_s \(--cap-minutes x 60\) must lie in"),
        (["ambiguity", "--case", "K", "--n", "2", "--workers", "0", "--out", "o",
          "--no-progress"], r"workers \(--workers\) must lie in \[1, 1024\]"),
        (["ambiguity", "--case", "K", "--n", str(10**11), "--out", "o", "--no-progress"],
         r"n \(--n\) must lie in \[1, 1e\+07\]"),
        (["ambiguity", "--case", "K", "--n", "2", "--batch-width", "4", "--out", "o",
          "--no-progress"], "--batch-width applies to an engine with a batch path"),
        (["ambiguity-map", "--case", "K", "--nx", "2", "--ny", "2", "--y-range", "170:200",
          "--out", "o"], "draws configurations outside"),
        (["ambiguity-map", "--case", "K", "--nx", "100000", "--ny", "100000", "--out", "o"],
         r"nx x ny \(--nx x --ny\) must lie in"),
        (["ambiguity-compare", "--case", "K", "--n", "2", "--rtol2", "0", "--out", "o"],
         r"rtol2 \(--rtol2\) must lie in"),
        (["ambiguity-report", "--out", "o", "--quick", "--workers", "0"],
         r"workers \(--workers\) must lie in"),
    ]
    mj = [
        (["simulate", "--config", c % "d65", "--no-progress", "--engine", "mujoco"],
         "the number of dampers must lie in"),
        (["simulate", "--config", c % "heavy", "--no-progress", "--engine", "mujoco"],
         "A_kg_m2 must lie"),
        (["ambiguity", "--case", "K", "--n", "2", "--engine", "mujoco", "--dt", "1e-300",
          "--out", "o", "--no-progress"], "each run would take up to 1.8e\\+304 MuJoCo steps"),
        (["ambiguity", "--config", c % "dampers2", "--engine", "mujoco", "--model", "free",
          "--n", "2", "--out", "o", "--no-progress"], "a damper list is built on the ball"),
    ]
    return rows + [pytest.param(*r, marks=MUJOCO) for r in mj]


CLI = cli_rows()


@pytest.mark.parametrize(("argv", "pattern"), CLI,
                         ids=[" ".join(r.values[0] if hasattr(r, "values") else r[0])[:80]
                              for r in CLI])
def test_cli_refuses_in_one_line_and_creates_nothing(argv, pattern, configs, tmp_path,
                                                     monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    argv = [a.format(**configs) if a.startswith("{") else a for a in argv]
    t0 = time.perf_counter()
    assert main(argv) == 2
    assert time.perf_counter() - t0 < 30.0  # refused before any long work (slow CI margin)
    cap = capsys.readouterr()
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("amaps-mj: error: "), cap.err
    assert re.search(pattern, lines[0]), lines[0]
    assert "Traceback" not in cap.err + cap.out
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("key", ["tiny_radius", "viscous", "heavy"])
def test_once_aborting_configurations_in_a_real_process(key, configs, tmp_path):
    proc = subprocess.run([sys.executable, "-m", "amaps_mj", "simulate", "--config",
                           configs[key], "--no-progress"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("amaps-mj: error: "), proc.stderr
    assert list(tmp_path.iterdir()) == []  # nor MUJOCO_LOG.TXT nor an output


# ------------------------------------------------------------------ the Python API
def test_api_run_names_the_python_argument():
    with pytest.raises(AmapsError, match=r"^rtol \(--rtol\) must lie in \[1e-15, 0.01\)"):
        amaps_mj.run("K", minutes=0.1, rtol=1e-300)
    with pytest.raises(AmapsError, match=r"^chunk_s must lie in"):
        amaps_mj.run("K", minutes=0.1, chunk_s=1e-300)
    with pytest.raises(AmapsError, match=r"^sample_dt_s 60 s is longer than the run"):
        amaps_mj.run("K", minutes=0.5, sample_dt_s=60.0)
    with pytest.raises(AmapsError, match=r"^minutes must be a positive number"):
        amaps_mj.run("K", minutes="ten")
    with pytest.raises(AmapsError, match=r"^on_chunk must be callable"):
        amaps_mj.run("K", minutes=0.1, on_chunk=3)


@MUJOCO
def test_api_mujoco_option_names_the_python_argument():
    with pytest.raises(AmapsError, match=r"^dt_s \(--dt\) must lie in \(0, 10000\] s"):
        amaps_mj.run("K", engine="mujoco", minutes=0.1, dt_s=-1.0)


def test_api_writers_refuse_what_is_not_a_run(tmp_path):
    with pytest.raises(AmapsError, match=r"^run must be an analytic\.Run"):
        amaps_mj.write_series(None, tmp_path / "x.parquet")
    with pytest.raises(AmapsError, match=r"^run must be an analytic\.Run"):
        amaps_mj.write_recording(None, tmp_path / "x.rrd")
    assert list(tmp_path.iterdir()) == []


def test_run_simulation_refuses_a_case_letter(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(AmapsError, match=r"^cfg must be an AmapsConfig"):
        amaps_mj.run_simulation("K", amaps_mj.SimulationOptions())
    with pytest.raises(AmapsError, match=r"^opts must be a SimulationOptions"):
        amaps_mj.run_simulation(case_config("K"), {"minutes": 1})
    assert list(tmp_path.iterdir()) == []


def test_integrate_model_checks_y0_and_its_arguments():
    import analytic

    cfg = case_config("K")
    with pytest.raises(ConfigError, match=r"^y0 must be 10 finite numbers"):
        analytic.integrate_model(cfg, "full", t_end_s=1.0, y0=[1.0, 2.0])
    with pytest.raises(ConfigError, match=r"^cfg must be an AmapsConfig"):
        analytic.integrate_model("K", "full", t_end_s=1.0)
    with pytest.raises(ConfigError, match=r"^t_end_s .* spin periods"):
        analytic.integrate_model(cfg, "full", t_end_s=9e9)


def test_separatrix_time_refuses_mismatched_arrays():
    from analytic.diagnostics import separatrix_time

    with pytest.raises(ValueError, match="h_body must be"):
        separatrix_time(np.arange(5.0), np.zeros((4, 3)))
    with pytest.raises(ValueError, match="h_body must be"):
        separatrix_time(np.arange(5.0), np.zeros(5))
    h = np.zeros((3, 3))
    h[:, 1] = [1.0, -1.0, -2.0]
    assert separatrix_time(np.arange(3.0), h) == 0.5  # the zero of hy, interpolated


# ------------------------------------------------------------------ the sweep store
def test_malformed_store_records_are_not_counted(tmp_path):
    """A record with "sense": "sideways" was counted as undecided; a record missing a key
    stopped a resumed sweep with a traceback. Both are now ignored with a note, and their
    runs redone."""
    from amaps_mj import ambiguity as amb
    from amaps_mj.ambiguity.store import well_formed

    spec = amb.SweepSpec(cfg=case_config("K"), vary=amb.parse_vary("tilt-direction"),
                         cap_s=40 * 60.0)
    good = {"i": 0, "params": {"tilt-direction": 10.0}, "sense": "+z", "t_sep_s": 1200.0,
            "t_decided_s": 2000.0, "t_run_s": 2000.0, "hz_recrossings": 0, "wall_s": 0.1}
    assert well_formed(good)
    for bad in ({**good, "sense": "sideways"}, {k: v for k, v in good.items() if k != "wall_s"},
                {**good, "i": -1}, {**good, "t_sep_s": "soon"}, {**good, "params": [1]}):
        assert not well_formed(bad)
    store = tmp_path / f"runs-{spec.key()}.jsonl"
    store.write_text(json.dumps({**good, "sense": "sideways"}) + "\n"
                     + json.dumps({"i": 1, "sense": "+z"}) + "\n")
    res = amb.run_sweep(spec, 2, workers=1, out_dir=tmp_path)
    assert res["resumed_runs"] == 0  # neither malformed record was taken
    assert res["plus_z"] + res["minus_z"] + res["undecided"] == 2
    assert any("malformed" in n for n in res["notes"])


# ------------------------------------------------------------------ bounded chunks
@MUJOCO
def test_a_mujoco_chunk_is_at_most_max_chunk_steps(monkeypatch):
    """The cap on a chunk's steps (and the mj_step calls split into pieces of at most that
    many) leave the trajectory bitwise as it was; only the chunking changes. A cap of 25
    steps stands in for 1e6 (the same code path, affordable)."""
    from amaps_mj.engines import mujoco_c

    cfg = case_config("K")
    ref = mujoco_c.simulate(cfg, "full", t_end_s=20.0, sample_dt_s=1.0, chunk_s=10.0)
    k = round(1.0 / ref.options["dt_s"])  # steps per sample (172 at case K's default)
    monkeypatch.setattr(mujoco_c, "MAX_CHUNK_STEPS", 25)
    sizes = []
    capped = mujoco_c.simulate(cfg, "full", t_end_s=20.0, sample_dt_s=1.0, chunk_s=10.0,
                               on_chunk=lambda c: sizes.append(len(c["t_s"])))
    assert k > 25  # each sample then takes several mj_step pieces
    assert sizes[0] == 1 and set(sizes[1:]) == {1}  # one sample a chunk: k > the cap
    for name in ("t_s", "theta_rad", "T_J", "e_diss_J", "hx_kg_m2_s", "qw"):
        assert np.array_equal(capped.columns[name], ref.columns[name]), name


def test_a_sampling_interval_over_600_s_is_refused(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", "--case", "K", "--no-progress", "--minutes", "20",
                 "--sample-dt", "700"]) == 2
    err = capsys.readouterr().err
    assert re.search(r"sample_dt_s \(--sample-dt\) must lie in \(0, 600\] s", err), err
    assert list(tmp_path.iterdir()) == []


def test_a_solver_failure_is_one_line_naming_the_interval(monkeypatch):
    """A failure of DOP853 inside the domain (here made to happen) becomes one
    IntegrationError line with the time interval and the likely cause, not a
    RuntimeError from the adapter."""
    import analytic._cyrk as cyrk
    from analytic.integrate import IntegrationError, integrate

    def failing(address, t_a, t_b, *args, **kw):
        raise RuntimeError(f"DOP853 failed between t = {t_a:g} and {t_b:g} s: step too small")

    monkeypatch.setattr(cyrk, "solve_segment", failing)
    with pytest.raises(IntegrationError) as exc:
        integrate(case_config("K"), "full", t_end_s=30.0, chunk_s=10.0, rtol=1e-12)
    # the first chunk ends on its last sample (9.74 s: case K samples every 0.314 s)
    _one_line(exc.value, r"between t = 0 and 9.7\d* s", "rtol 1e-12 too tight or too loose")
    assert isinstance(exc.value, AmapsError)  # the CLI prints it in one line, exit 2


@pytest.mark.parametrize(("engine", "option", "value", "pattern"), [
    ("drake", "accuracy", 1e-300, r"accuracy must lie in \[1e-15, 0.1\]"),
    ("drake", "accuracy", 0.5, r"accuracy must lie in \[1e-15, 0.1\]"),
    ("drake", "hub_mass_kg", 1e300, r"hub_mass_kg must lie in \[1, 1e\+24\] kg"),
    ("basilisk", "hub_mass_kg", 1e300, r"hub_mass_kg must lie in \[1, 1e\+24\] kg"),
    ("basilisk", "hub_mass_kg", 0.0, r"hub_mass_kg must lie in \[1, 1e\+24\] kg"),
])
def test_engine_specific_numeric_options_have_their_domain(engine, option, value, pattern):
    # The options dataclass alone (no engine install needed): make_options checks the
    # stated domain of every option it knows (Drake's accuracy at 1e-300 made its
    # integrator raise from deep inside; a hub of 1e300 kg ran).
    from amaps_mj.engines import EngineError, make_options, registry

    with pytest.raises(EngineError, match=pattern):
        make_options(registry[engine], **{option: value})
    assert make_options(registry[engine], **{option: 1e-12 if option == "accuracy"
                                             else 1e12})
