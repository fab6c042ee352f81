"""The final-spin ambiguity sweeps: reproducibility, statistics, resume, Dask, errors."""

import json

import numpy as np
import pytest

from amaps_mj import ambiguity as amb
from amaps_mj.cli import main
from analytic import discrete_model, integrate
from analytic.config import case_config
from analytic.errors import AmapsError

# Case K runs cross the separatrix at about 20 min and are decided by about 40 min
# (10 cycles after the crossing): about 0.02-0.05 s of wall each.
N = 8
SPEC = amb.SweepSpec(cfg=case_config("K"), vary=amb.parse_vary("tilt-direction,alpha0"),
                     seed=7)


def counts(res):
    return res["plus_z"], res["minus_z"], res["undecided"]


def senses(res):
    return [(r["i"], r["sense"], r["t_sep_s"]) for r in res["records"]]


@pytest.fixture(scope="module")
def inline():
    """The reference: N runs in this process (1 worker)."""
    return amb.run_sweep(SPEC, N, workers=1)


def test_same_seed_same_counts_with_one_and_two_workers(inline):
    again = amb.run_sweep(SPEC, N, workers=2)
    assert counts(again) == counts(inline)
    # Run by run, exactly: each run is deterministic and seeded by its index alone.
    assert senses(again) == senses(inline)
    assert inline["plus_z"] + inline["minus_z"] + inline["undecided"] == N
    assert inline["undecided"] == 0  # 5 h cap: every K run decides (at about 40 min)
    # Another seed draws other initial conditions.
    other = amb.SweepSpec(cfg=SPEC.cfg, vary=SPEC.vary, seed=8)
    assert other.params(0) != SPEC.params(0)


def test_draws_are_the_seed_sequence_children():
    """Run i's generator is the i-th child of SeedSequence(seed).spawn, so N and the order
    do not matter."""
    child = np.random.SeedSequence(7).spawn(5)[3]
    rng = np.random.default_rng(child)
    expected = {"tilt-direction": rng.uniform(0, 360), "alpha0": rng.uniform(0, 360)}
    assert SPEC.params(3) == expected


def test_wilson_interval_against_newcombe_1998():
    """Newcombe (1998, Stat. Med. 17: 857), Table I, method 3 (Wilson score), to the
    table's 4 decimals (tolerance 6e-5: half a unit of the last printed digit plus
    rounding)."""
    table = {(81, 263): (0.2553, 0.3662), (15, 148): (0.0624, 0.1605),
             (0, 20): (0.0, 0.1611), (1, 29): (0.0061, 0.1718)}
    for (k, n), (lo, hi) in table.items():
        got = amb.wilson_interval(k, n)
        assert got[0] == pytest.approx(lo, abs=6e-5)
        assert got[1] == pytest.approx(hi, abs=6e-5)


def test_wilson_closed_form_all_successes_and_runs_needed():
    """With k = n the lower bound is n / (n + z^2) (computed here independently); so
    P(+z) >= 0.999 at 95 % needs 3838 runs without a failure."""
    z2 = 1.959963984540054**2
    for n in (1, 10, 3838):
        assert amb.wilson_interval(n, n)[0] == pytest.approx(n / (n + z2), rel=1e-12)
        assert amb.wilson_interval(n, n)[1] == 1.0
    need = amb.runs_needed_for(0.999)
    assert need == 3838
    assert amb.wilson_interval(need, need)[0] >= 0.999 > amb.wilson_interval(need - 1,
                                                                             need - 1)[0]


def test_undecided_runs_are_counted_not_dropped():
    """A 10 min cap ends every K run before its first separatrix crossing (about 18 min)."""
    spec = amb.SweepSpec(cfg=SPEC.cfg, vary=SPEC.vary, seed=7, cap_s=600.0)
    res = amb.run_sweep(spec, 4, workers=1)
    assert res["n"] == 4 and res["undecided"] == 4 and res["plus_z"] == 0
    assert res["p_plus"] == 0.0 and res["undecided_fraction"] == 1.0
    assert res["ci95"] == list(amb.wilson_interval(0, 4))
    assert res["no_crossing"] == 4 and res["t_sep_median_s"] is None


def test_decider_rule_on_synthetic_momenta():
    """hy zeros after the last hz zero count; an hz zero resets; 2 cycles (4 zeros) decide.

    Samples t = 0..11: the first hy zero at t = 1.5 (t_sep); hy zeros at 2.5 (1), 3.5 (2);
    the hz zero at 3.5 (same interval, counted first) resets, then hy zeros at 3.5 (1),
    5.5 (2), 6.5 (3), 7.5 (4): decided at the sample t = 8. The hz zero at t = 0.5 comes
    before t_sep and does not count.
    """
    d = amb.SenseDecider(decide_cycles=2)
    t = np.arange(12.0)
    hy = np.array([1, 1, -1, 1, -1, -1, 1, -1, 1, -1, 1, 1], float)
    hz = np.array([1, -1, -1, -1, 1, 1, 1, 1, 1, 1, 1, 1], float)
    assert not d.update({"t_s": t[:5], "hy_kg_m2_s": hy[:5], "hz_kg_m2_s": hz[:5]})
    assert d.t_sep == pytest.approx(1.5)
    assert d.update({"t_s": t[5:], "hy_kg_m2_s": hy[5:], "hz_kg_m2_s": hz[5:]})
    assert d.sense == "+z" and d.t_decided == 8.0
    assert d.hz_crossings_after_sep == 1


def test_resume_after_interruption_gives_the_same_counts(tmp_path, inline):
    first = amb.run_sweep(SPEC, N, workers=1, out_dir=tmp_path, stop_after=3)
    assert first["new_runs"] == 3 and not first["complete"]
    path = tmp_path / f"runs-{SPEC.key()}.jsonl"
    with path.open("a") as fh:  # a record cut off by the interruption
        fh.write('{"i": 5, "sense": "+')
    second = amb.run_sweep(SPEC, N, workers=2, out_dir=tmp_path)
    assert second["resumed_runs"] == 3 and second["new_runs"] == N - 3
    assert counts(second) == counts(inline) and senses(second) == senses(inline)
    # The cut-off line is dropped from the file (said in a note): every line is whole.
    assert any("cut-off last line" in note for note in second["notes"])
    lines = [json.loads(x) for x in path.read_text().splitlines()]
    assert sorted(r["i"] for r in lines) == list(range(N))
    third = amb.run_sweep(SPEC, N, workers=1, out_dir=tmp_path)
    assert third["new_runs"] == 0 and "notes" not in third


def test_cli_says_a_dropped_line_in_one_note(tmp_path, capsys):
    argv = ["ambiguity", "--case", "K", "--n", "2", "--seed", "7", "--workers", "1",
            "--out", str(tmp_path), "--no-progress", "--json"]
    assert main(argv) == 0
    store = next(tmp_path.glob("runs-*.jsonl"))
    whole = store.read_bytes()
    store.write_bytes(whole[:-20])  # a kill in the middle of the second record
    capsys.readouterr()
    assert main(argv) == 0
    cap = capsys.readouterr()
    assert json.loads(cap.out)["resumed_runs"] == 1
    assert cap.err.count("\n") == 1 and "note: dropped a cut-off last line" in cap.err
    assert store.read_bytes().split(b"\n")[0] == whole.split(b"\n")[0]  # kept as it was
    assert [json.loads(x)["i"] for x in store.read_text().splitlines()] == [0, 1]


def test_a_second_sweep_on_the_same_store_is_refused(tmp_path):
    first = amb.RunStore(tmp_path, SPEC)
    try:
        with pytest.raises(AmapsError, match="another sweep is writing"):
            amb.RunStore(tmp_path, SPEC)
    finally:
        first.close()
    amb.RunStore(tmp_path, SPEC).close()  # free again once the first is closed


def test_dask_local_cluster_gives_the_local_pool_counts(inline):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  protocol="tcp", host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        res = amb.run_sweep(SPEC, N, scheduler=cluster.scheduler_address)
    assert res["workers"].startswith("dask:")
    assert counts(res) == counts(inline) and senses(res) == senses(inline)


def test_mujoco_runs_on_threaded_dask_workers_dissipate_as_alone():
    """Two threads of one Dask worker run MuJoCo sweeps at once: the damping callback is
    process-global, so before its installation was reference-counted a run that ended
    first switched damping off for the other. Every record (crossing time, sense) must be
    bitwise the inline run's. Step 0.05 s (Omega dt about 0.09 rad, inside RK4's limit) and
    2 decision cycles keep four runs to a few seconds; t_sep is about 19-24 min, so an
    undamped run (no crossing) would differ."""
    distributed = pytest.importorskip("distributed")
    spec = amb.SweepSpec(cfg=case_config("K"), engine="mujoco",
                         vary=amb.parse_vary("tilt-direction,alpha0"), seed=7,
                         cap_s=2400.0, decide_cycles=2, dt_s=0.05)
    alone = amb.run_sweep(spec, 4, workers=1)
    assert all(r["t_sep_s"] is not None for r in alone["records"])
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  protocol="tcp", host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        res = amb.run_sweep(spec, 4, scheduler=cluster.scheduler_address)
    assert senses(res) == senses(alone)


def test_a_small_rotor_in_a_sweep_run_converges_to_the_plain_run():
    """A sweep's rotor (rotor_fraction s) changes run i's configuration by h_r = s |H|
    only, the rotor enters the rates as wz = (hz - p_alpha - h_r) / A, and the run's
    trajectory tends to the plain run at first order in s (300 s of case K, before the
    separatrix crossing: past it a change of 1e-9 |H|, or halving rtol, flips final
    senses, so a longer run has no limit to test). Bound on the second difference as in
    test_discrete_model's rotor test: 1e-2 of the first (measured 1.3e-3)."""
    s = 1e-4
    spec = [amb.SweepSpec(cfg=SPEC.cfg, vary=SPEC.vary, seed=7, rotor_fraction=f)
            for f in (0.0, s, 2 * s)]
    cfgs = [sp.run_config(2) for sp in spec]
    assert cfgs[0] == SPEC.run_config(2)
    assert cfgs[1] == cfgs[0].replace(rotor_momentum_kg_m2_s=s * SPEC.cfg.h_mag)
    y = discrete_model.initial_state(cfgs[0], "full")
    w0, _ = discrete_model.body_rates(y, discrete_model.params_vector(cfgs[0], "full"))
    w1, _ = discrete_model.body_rates(y, discrete_model.params_vector(cfgs[1], "full"))
    assert w1[2] - w0[2] == pytest.approx(-s * SPEC.cfg.h_mag / cfgs[0].A_kg_m2, rel=1e-9)
    assert np.array_equal(w1[:2], w0[:2])
    runs = [integrate.integrate(c, "full", t_end_s=300.0, rtol=1e-12).y[:, :5] for c in cfgs]
    runs = [r / np.array([SPEC.cfg.h_mag] * 3 + [1.0, SPEC.cfg.h_mag]) for r in runs]
    first = np.max(np.abs(runs[1] - runs[0]))
    assert first > 1e-2 * s
    assert np.max(np.abs(runs[2] - 2 * runs[1] + runs[0])) < 1e-2 * first


def test_a_large_rotor_makes_plus_z_likely():
    """h_r/|H| = 0.5 (beyond the energy-sink threshold 0.35-0.38): every run ends +z."""
    spec = amb.SweepSpec(cfg=SPEC.cfg, vary=SPEC.vary, seed=7, rotor_fraction=0.5)
    res = amb.run_sweep(spec, 6, workers=2)
    assert res["plus_z"] == 6


def test_cli_json_contract(capsys, tmp_path):
    assert main(["ambiguity", "--case", "K", "--n", "3", "--seed", "7", "--vary",
                 "tilt-direction,alpha0", "--workers", "1", "--out", str(tmp_path),
                 "--no-progress", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    for key in ("n", "plus_z", "minus_z", "undecided", "p_plus", "ci95", "t_sep_median_s",
                "wall_s"):
        assert key in res
    assert res["n"] == 3 and len(res["ci95"]) == 2
    assert len((tmp_path / f"runs-{res['key']}.jsonl").read_text().splitlines()) == 3


@pytest.mark.parametrize("argv, fragment", [
    (["--n", "0"], "n (--n) must lie in [1, 1e+07] runs, got 0"),
    (["--n", "2", "--vary", "tilt-direction,spin"], "unknown parameter to vary 'spin'"),
    (["--n", "2", "--vary", ""], "nothing varies: give --vary"),
    (["--n", "2", "--scheduler", "tcp://127.0.0.1:9"], "cannot reach the Dask scheduler"),
    (["--n", "2", "--rotor-fraction", "1.5"], "--rotor-fraction must lie in [0, 1)"),
    (["--n", "2", "--seed", "-1"], "--seed must be a non-negative integer, got -1"),
    (["--n", "2", "--rtol", "0"], "rtol (--rtol) must lie in [1e-15, 0.01), got 0.0"),
    (["--n", "2", "--rtol", "nan"], "rtol (--rtol) must be finite, got nan"),
    (["--n", "2", "--cap-minutes", "0"], "--cap-minutes must be positive"),
    (["--n", "2", "--cap-minutes", "inf"], "--cap-minutes must be positive"),
    (["--n", "2", "--decide-cycles", "0"], "decide_cycles (--decide-cycles) must lie in"),
    (["--n", "2", "--workers", "0"], "workers (--workers) must lie in [1, 1024]"),
    (["--n", "2", "--model", "free"], "is not a model of the analytic engine"),
    (["--n", "2", "--engine", "mujoco", "--integrator", "Bogus"], "unknown integrator"),
    (["--n", "2", "--engine", "mujoco", "--dt", "0"], "dt_s (--dt) must lie in (0, 10000] s"),
    (["--n", "2", "--engine", "mujoco", "--dt", "10"], "too large"),
])
def test_bad_arguments_exit_2_with_one_line_and_create_nothing(capsys, tmp_path, argv,
                                                                  fragment):
    out = tmp_path / "d"
    assert main(["ambiguity", "--case", "K", "--no-progress", "--out", str(out), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and fragment in err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_an_output_path_that_is_a_file_is_refused(capsys, tmp_path):
    f = tmp_path / "f"
    f.write_text("x")
    assert main(["ambiguity", "--case", "K", "--n", "2", "--no-progress", "--out",
                 str(f)]) == 2
    assert "is not a directory" in capsys.readouterr().err
    assert f.read_text() == "x" and list(tmp_path.iterdir()) == [f]


@pytest.mark.parametrize("argv, fragment", [
    (["ambiguity-map", "--nx", "1"], "--nx and --ny must be at least 2"),
    (["ambiguity-map", "--x", "theta0", "--y", "theta0"], "two different parameters"),
    (["ambiguity-map", "--x-range", "5:1"], "must be LOW < HIGH"),
    (["ambiguity-map", "--cap-minutes", "-1"], "--cap-minutes must be positive"),
    (["ambiguity-compare", "--rtol2", "0"], "rtol2 (--rtol2) must lie in [1e-15, 0.01)"),
    (["ambiguity-compare", "--dt-factor", "0"], "--dt-factor must be positive"),
    (["ambiguity-compare", "--n", "0"], "--n must be at least 1"),
    (["ambiguity-compare", "--seed", "-3"], "--seed must be a non-negative integer"),
])
def test_map_and_compare_refuse_bad_input_before_any_file(capsys, tmp_path, argv, fragment):
    out = tmp_path / "d"
    assert main([*argv, "--case", "K", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and fragment in err
    assert list(tmp_path.iterdir()) == []


def test_map_png(tmp_path):
    opts = amb.MapOptions(x="tilt-direction", y="theta0", nx=3, ny=2)
    res = amb.make_map(case_config("K"), opts,
                       amb.Execution(workers=2, out_dir=tmp_path, progress=False))
    assert res["n"] == 6
    png = tmp_path / res["png"].split("/")[-1]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_mujoco_rotor_body_matches_the_analytic_gyrostat():
    """The rotor hinge body (h_r/|H| = 0.3) against the analytic h_r-in-hz model, 60 s of
    case K: |h| components agree to 1e-7 of |H| (measured 4.4e-9: RK4 at the default
    step; the plain model meets 7e-11), MuJoCo's own momentum equals the formula's to
    1e-12 (measured 1e-14, rounding), and the rotor's axial momentum stays h_r."""
    mj = pytest.importorskip("amaps_mj.mujoco_engine")
    base = case_config("K", tilt_direction_rad=1.0)
    cfg = base.replace(rotor_momentum_kg_m2_s=0.3 * base.h_mag)
    run = mj.simulate(cfg, model="full", t_end_s=60.0, sample_dt_s=1.0)
    ref = integrate.integrate(cfg, "full", t_end_s=60.0, sample_dt_s=1.0, rtol=1e-12)
    h = np.column_stack([run.columns[k] for k in ("hx_kg_m2_s", "hy_kg_m2_s",
                                                  "hz_kg_m2_s")])
    assert np.max(np.abs(h - ref.h_body())) / cfg.h_mag < 1e-7
    assert run.extra_summary["mj_h_vs_formula_max_rel"] < 1e-12
    phys = mj.AmapsPhysics(cfg)
    jr = phys.rotor_axial_kg_m2
    rotor_h = jr * (phys.bus_omega[2] + phys.data.qvel[phys._rotor_dof])
    assert rotor_h == pytest.approx(cfg.rotor_momentum_kg_m2_s, rel=1e-12)


def test_mujoco_rotor_body_with_zero_momentum_is_the_plain_model():
    """The rotor body on its hinge, with an axial momentum of 1e-300 kg m^2/s (the rotor
    path runs; the rotor is at rest in inertial space up to rounding), against the
    plain model, 20 s of case K at the same step: the assembly's equations are the same
    (the rotor's transverse moments moved from the bus into the rotor, its axial
    momentum zero), so they agree to rounding. Bound 1e-12 of |H| for h (measured 4e-16:
    rounding over 3400 RK4 steps, each about 1e-16) and 1e-12 rad for alpha (measured
    1e-15)."""
    mj = pytest.importorskip("amaps_mj.mujoco_engine")
    cfg = case_config("K", tilt_direction_rad=1.0)
    zero = cfg.replace(rotor_momentum_kg_m2_s=1e-300)
    plain_phys, zero_phys = mj.AmapsPhysics(cfg), mj.AmapsPhysics(zero)
    assert zero_phys.has_rotor and not plain_phys.has_rotor
    assert (zero_phys.model.nbody, zero_phys.model.nv) == (plain_phys.model.nbody + 1,
                                                           plain_phys.model.nv + 1)
    # The hinge rate cancels the bus spin: the rotor does not turn in inertial space.
    assert zero_phys.data.qvel[zero_phys._rotor_dof] == -zero_phys.bus_omega[2]
    dt = plain_phys.default_dt(1.0)
    runs = [mj.simulate(c, model="full", t_end_s=20.0, sample_dt_s=1.0, dt_s=dt)
            for c in (cfg, zero)]
    for k in ("hx_kg_m2_s", "hy_kg_m2_s", "hz_kg_m2_s"):
        assert np.max(np.abs(runs[1].columns[k] - runs[0].columns[k])) < 1e-12 * cfg.h_mag
    assert np.max(np.abs(runs[1].columns["alpha_rad"] - runs[0].columns["alpha_rad"])) < 1e-12
    assert runs[0].columns["e_diss_J"][-1] > 0.0


def test_ambiguity_compare_smoke(capsys, tmp_path):
    """Both engines on 2 draws with a 5 min cap (before any crossing, about 18 min: every
    run undecided, so the comparison's counts are known without running it): the JSON
    has each section, and the four sweeps are in the store."""
    assert main(["ambiguity-compare", "--case", "K", "--n", "2", "--cap-minutes", "5",
                 "--workers", "1", "--out", str(tmp_path), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    for key in ("analytic", "analytic_rtol2", "mujoco", "mujoco_dt2"):
        assert res[key]["n"] == 2 and res[key]["undecided"] == 2
    assert res["sensitivity_rtol"]["pairs"] == 2 and res["sensitivity_rtol"]["both_decided"] == 0
    assert res["mujoco_dt_s"][1] == pytest.approx(0.5 * res["mujoco_dt_s"][0], rel=1e-15)
    assert res["engines"]["n"] == 2 and res["engines"]["intervals_overlap"] is True
    assert len(list(tmp_path.glob("runs-*.jsonl"))) == 4


# Numbers the ambiguity README prints that are not a JSON value, each with its reason:
# (pattern over the printed line that covers the number, reason); tests/report_trace.py.
AMB_TYPED = ("typed into render although a constant of the code has it (a defect: put it "
             "in the JSON)")
AMB_UNTRACED = [
    (r"\(2 x \d+ hy zeros\)", "two zeros of hy per nutation cycle, a definition"),
    (r"on 500 runs of J and K followed to 5 h.*?393 hy zeros\)",
     "measurements of an earlier study behind the decision rule, quoted in prose"),
    (r"Time cap: \d+ h", "cap_s / 3600: the JSON's cap in hours, computed in render"),
    (r"95 %", "the intervals' confidence level (Z95), " + AMB_TYPED),
    (r"theta0 = 89 deg", "paper.DEFAULT_THETA0_DEG, " + AMB_TYPED),
    (r"\[0, 360\) deg", "the range of the drawn angles, " + AMB_TYPED),
    (r"rtol 1e-10(, restart every 150 s)?", "the sweep's tolerance and restart interval, "
     + AMB_TYPED),
    (r"t_sep 5-95 %", "percentiles named in a header"),
    (r"\| [\d.]+ \| [\d.]+-[\d.]+ \| ([\d.]+|-) \|$",
     "t_sep in minutes (the JSON's seconds / 60, computed in render)"),
    (r"\b1/2\b", "one half: the fair coin"),
    (r"alpha0 = 0 unless|covers 5 deg x 0\.5 deg|72 and 19 times finer",
     "the zoom map's geometry, " + AMB_TYPED),
    (r"near 1 for smooth", "the limit of a fraction, prose"),
    (r">= 0\.999", "CERTIFY_P, " + AMB_TYPED),
    (r"at least \d+ runs|it needs \d+\)", "runs_needed_for(CERTIFY_P), computed in render"),
    (r"\((1967|1976)", "years of the papers cited"),
    (r"\(\|H\| -\+ h_r\)\^2 / \(2\(A\+Iz\)\)|\(A\+Iz\)/J_max - 1|A/B - 1|J_r = 0\.8 \(B \+ C - A\)"
     r"|\(B - J_r/2, C - J_r/2, A\)|h_r > 0", "formulas"),
    (r"from about 0\.1, steeply from 0\.2.*?known to 0\.02\)",
     "the full study's reading of its rotor curve, typed prose (a quick run's curve is "
     "coarser)"),
    (r"\([\d.]+ %\)", "a fraction of the JSON in percent, computed in render"),
    (r"Over 60 s it follows the analytic gyrostat to 4e-9",
     "a measurement of tests/test_ambiguity.py, quoted"),
    (r"took [\d.]+ min", "the sum of the timings in minutes, computed in render"),
    (r"Targets: 1000 analytic runs of case K in under 2 min, 200 MuJoCo runs in under 10 min",
     "the speed targets, prose"),
    (r"^- [^:]+: ", "the name of a timed sweep (a JSON key: its label with n)"),
    (r"on local:\d+$", "the worker string recorded with a timing (a JSON string)"),
]


def _check_ambiguity_numbers(res: dict, stale_entries_fail: bool) -> None:
    """Every number of the README traced by key to its JSON value (through fmt or str of
    the value), or covered by AMB_UNTRACED; a sample re-rendered with that one value
    perturbed prints the perturbed value."""
    import report_trace as rt

    from amaps_mj.ambiguity import report
    from amaps_mj.reports import common

    modules = (common, report)
    traced, untraced, problems = rt.check_trace(report.render, res, modules)
    assert not problems, problems[:10]
    assert len(traced) > 100
    loose, unused = rt.unexplained(untraced, AMB_UNTRACED)
    assert not loose, f"numbers not traced to a JSON value: {loose[:10]}"
    if stale_entries_fail:
        stale = [AMB_UNTRACED[i][0] for i in unused]
        assert not stale, f"AMB_UNTRACED entries that match nothing any more: {stale}"
    _, calls = rt.traced_render(report.render, res, modules)
    paths = sorted({calls[t.call].path for t in traced}, key=str)
    sample = paths[::max(1, len(paths) // 30)]
    confirmed, bad, _ = rt.check_causal(report.render, res, modules, sample)
    assert not bad, bad[:10]
    assert len(confirmed) >= 0.8 * len(sample)


def test_committed_ambiguity_report_is_its_json_rendered_with_every_number_traced():
    from pathlib import Path

    from amaps_mj.ambiguity import report

    folder = Path(__file__).resolve().parents[1] / "reports" / "ambiguity"
    res = json.loads((folder / "ambiguity.json").read_text())
    assert report.render(res) == (folder / "README.md").read_text()
    _check_ambiguity_numbers(res, stale_entries_fail=True)


def test_ambiguity_report_quick_runs_end_to_end(tmp_path, capsys):
    """``amaps-mj ambiguity-report --quick`` as a user runs it: the whole report path
    (baselines, four maps, the rotor curve, the tolerance and MuJoCo comparisons, the
    MuJoCo rotor, README and figures) at the quick sizes. Its files are whole, the README
    is its JSON rendered with every number traced (AMB_UNTRACED aside), and the printed
    baseline rows are the JSON's counts. The quick
    certification sample cannot reach the 0.999 bound, so it is not run and the README
    says the size is not determined."""
    import report_trace as rt

    from amaps_mj.ambiguity import report

    q = report.QUICK_SIZES
    out = tmp_path / "rep"
    assert main(["ambiguity-report", "--quick", "--out", str(out)]) == 0
    assert "report written to" in capsys.readouterr().out
    res = json.loads((out / "ambiguity.json").read_text())
    readme = (out / "README.md").read_text()
    assert report.render(res) == readme  # whole, and of this JSON
    _check_ambiguity_numbers(res, stale_entries_fail=False)
    assert json.loads((out / "timings.json").read_text()) == res["timings"]
    assert res["quick"] is True and res["baseline"]["K"]["n"] == q["n_base"]
    nx, ny = q["grid"]
    assert len(res["maps"]) == 4 and all(m["n"] == nx * ny for m in res["maps"].values())
    assert [p["rotor_fraction"] for p in res["rotor"]["K"]] == list(q["fractions"])
    # 200 runs cannot certify 0.999 (3838 needed: the Wilson bound of 200/200 is 0.981).
    for case in ("K", "J"):
        cert = res["certification"][case]
        assert cert["attempted"] is False and cert["tried"] == []
        assert cert["smallest_certified_fraction"] is None
        assert f"- case {case}: not attempted: a sample of {q['n_cert']} runs" in readme
    assert res["compare"]["mujoco"]["n"] == q["mujoco_n"]
    assert res["mujoco_rotor"]["mujoco"]["n"] == q["mujoco_rotor_n"]
    for case, b in res["baseline"].items():  # the table row: the JSON's numbers
        assert (f"| {case} | {b['n']} | {b['plus_z']} | {b['minus_z']} | {b['undecided']} | "
                f"{b['p_plus']:.4f} [{b['ci95'][0]:.4f}, {b['ci95'][1]:.4f}] |") in readme
        assert b["plus_z"] + b["minus_z"] + b["undecided"] == b["n"]
    assert readme.startswith("# The final-spin ambiguity") and "--quick" in readme
    for png in ("t_sep_hist.png", "rotor_p_plus.png", *res["maps"]):
        assert rt.whole_png(out / png)
