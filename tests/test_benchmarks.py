"""The closed-form benchmark problems (analytic/benchmarks.py) and the report that runs the
engines over them (amaps_mj/reports/benchmarks.py): the measurements on signals with known
answers, the closed forms against each other, the classification of ladders, a quick
subset through the engines, and the command end to end."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import report_trace as rt
from typer.testing import CliRunner

from amaps_mj.cli import register_commands
from amaps_mj.reports import benchmarks as rb
from amaps_mj.reports import common
from analytic import benchmarks as bm
from analytic import discrete_model as dm
from analytic import stability as st
from analytic.config import case_config


# ------------------------------------------------------------------ measurements
def test_refined_zero_crossings_of_a_coarsely_sampled_sine():
    # sin(t + 0.3) sampled 20 times a period: linear interpolation errs by ~(h^3/6)
    # ~ 5e-3 s; the degree-5 polynomial through 6 samples by ~h^6/720 ~ 1e-7 s at most.
    t = np.arange(0.0, 40.0, 2 * math.pi / 20)
    z = bm.refined_zero_crossings(t, np.sin(t + 0.3))
    exact = np.arange(1, z.size + 1) * math.pi - 0.3
    assert z.size >= 10
    assert np.max(np.abs(z - exact[: z.size])) < 1e-6


def test_crossing_interval_needs_three_crossings():
    t = np.linspace(0.0, 1.0, 50)
    with pytest.raises(bm.BenchmarkError, match="zero crossings"):
        bm.crossing_interval(t, np.sin(3.0 * t))


@pytest.mark.parametrize("sigma", [2.3e-4, -5.5e-4, 0.0])
def test_damped_sinusoid_fit_recovers_rate_and_frequency(sigma):
    # An exact damped sinusoid, 1 s samples over 2000 s: the fit is a least-squares
    # problem with zero residual at the answer, so it returns it to rounding (1e-9
    # relative on sigma leaves room for lstsq's conditioning over e^(0.5) of growth).
    t = np.arange(0.0, 2000.0, 1.0)
    x = np.exp(sigma * t) * (0.7 * np.cos(0.5034 * t) - 0.2 * np.sin(0.5034 * t))
    s, w = bm.damped_sinusoid_fit(t, x)
    assert s == pytest.approx(sigma, abs=1e-12)
    assert w == pytest.approx(0.5034, rel=1e-12)


# ---------------------------------------------------------------- closed forms
@pytest.mark.parametrize("case", ["K", "D", "H", "A"])
def test_characteristic_polynomial_roots_are_the_jacobian_eigenvalues(case):
    # Two derivations of the same linearization: the hand-derived quartic (docs/model.md
    # §17.3) and the sympy Jacobian. Roots of a well-separated quartic and LAPACK's
    # eigenvalues are both backward stable: 1e-9 of |lambda| covers their conditioning.
    cfg = case_config(case, friction_law="laminar-turbulent")
    modes = st.linear_modes(cfg, "y", "laminar-turbulent")
    c = -cfg.friction.slope(0.0, cfg.friction_coefficient, cfg.friction_crossover_rate_rad_s)
    roots = np.roots(st.minor_axis_characteristic_polynomial(cfg, c))
    eigs = modes.eigenvalues
    scale = np.max(np.abs(eigs))
    for lam in eigs:
        assert np.min(np.abs(roots - lam)) < 1e-9 * scale
    # The growth rate itself (the smallest part) to 1e-9 relative as well.
    k = np.argmax(eigs.real)
    r = roots[np.argmin(np.abs(roots - eigs[k]))]
    assert r.real == pytest.approx(eigs[k].real, rel=1e-9)


def test_characteristic_polynomial_without_damping_is_even():
    # c = 0: a3 = a1 = 0, the roots come in +-i omega pairs (marginal, as the frictionless
    # linearization says).
    cfg = case_config("K")
    a = st.minor_axis_characteristic_polynomial(cfg, 0.0)
    assert a[1] == 0.0 and a[3] == 0.0
    assert np.max(np.abs(np.roots(a).real)) < 1e-12 * np.max(np.abs(np.roots(a)))


def test_spin_stability_reads_its_verdict_from_the_modes():
    cfg = case_config("K")
    s = st.spin_stability(cfg, "y", "laminar-turbulent")
    m = st.linear_modes(cfg, "y", "laminar-turbulent")
    assert np.array_equal(s.eigenvalues, m.eigenvalues)
    assert s.verdict == "linearly unstable"


def test_eigenvector_start_is_the_perturbed_equilibrium():
    # The configuration written from the eigenvector (theta0, tilt, alpha0, alpha-dot0)
    # must give back, through the model's own initial state, the state it was made from:
    # the mapping is exact, so to rounding of |h| (1e-12 relative).
    cfg, lam = bm.eigenvector_start(case_config("K"), "laminar-turbulent", eps=1e-4)
    modes = st.linear_modes(cfg, "y", "laminar-turbulent")
    y = dm.initial_state(cfg, "full")
    dz = y[:5] - modes.equilibrium
    h = cfg.h_mag
    assert np.linalg.norm(dz[[0, 2]]) == pytest.approx(1e-4 * h, rel=1e-9)
    # dz lies along Re(v e^{i phi}) for some phi: the projection onto the span of Re(v)
    # and Im(v) leaves nothing.
    v = modes.growing_mode()[1]
    basis = np.column_stack([v.real, v.imag])
    coords = list(modes.coords)
    scale = np.abs(dz[coords]) + 1e-300
    coef, *_ = np.linalg.lstsq(basis / scale[:, None], dz[coords] / scale, rcond=None)
    rest = dz[coords] - basis @ coef
    assert np.max(np.abs(rest / scale)) < 1e-6
    assert lam.real > 0


@pytest.mark.parametrize("make", [lambda: bm.polhode_period("minor"),
                                  lambda: bm.polhode_period("major"),
                                  bm.near_separatrix_period, bm.flip_interval])
def test_rigid_problems_measure_the_exact_solution_to_its_rounding(make):
    # The measurement on samples of the exact solution (200 a period): O(h^6) with
    # h = 2 pi / 200 is 1e-12; 1e-10 leaves room for the separatrix's steep sn.
    p = make()
    assert p.method_floor() < 1e-10
    assert p.crosscheck_value() == pytest.approx(p.reference, rel=1e-12)


@pytest.mark.parametrize("make", [bm.near_separatrix_period, bm.flip_interval,
                                  lambda: bm.polhode_period("minor")])
def test_energy_conditioning_is_independent_of_the_direction_of_the_move(make):
    # P depends on (T, |h|) alone: moving the start by theta0 (or, at theta0 = 0, by the
    # tilt direction: another direction on the sphere |h| = H) must give the same
    # d ln P / d ln T. Central differences of 1e-9 rad, well inside the separatrix's
    # distance (the ratio is flat there to 1e-5), and 1e-4 for rounding of the logs.
    p = make()
    cfg = p.cfg
    key = "theta0_rad" if cfg.theta0_rad > 0 else "tilt_direction_rad"
    d = 1e-9
    sols = [bm.bus_rigid_solution(cfg.replace(**{key: getattr(cfg, key) + s}))
            for s in (d, -d)]
    kappa = abs(math.log(sols[0].period / sols[1].period)
                / math.log(sols[0].energy / sols[1].energy))
    assert bm.energy_conditioning(cfg) == pytest.approx(kappa, rel=1e-4)
    assert p.rounding_gain == pytest.approx(max(1.0, kappa), rel=1e-4)


def test_near_separatrix_start_has_the_asked_parameter():
    from analytic.rigid_exact import RigidSolution

    theta = bm.separatrix_theta0_deg(1e-6)
    cfg = bm.rigid_config(theta)
    y = dm.initial_state(cfg, "full")
    moments = np.array([cfg.B_kg_m2, cfg.C_kg_m2, cfg.A_kg_m2])
    sol = RigidSolution(list(moments), y[dm.IDX_H] / moments)
    assert sol.family == "minor"
    assert sol.m1 == pytest.approx(1e-6, rel=1e-6)


# ---------------------------------------------------------------- classification
def test_classify_truncation_floor_and_disagreement():
    steps = [0.1, 0.05, 0.025]
    fourth = [1e-5 * (s / 0.1) ** 4 for s in steps]
    c = rb.classify(fourth, steps, 4, 1e-13, 1e-7)
    assert c["regime"] == "truncation" and c["orders"][-1] == pytest.approx(4.0)
    stalled = [1e-8, 1.1e-12, 1.0e-12]
    assert rb.classify(stalled, steps, 4, 1e-13, 1e-7)["regime"] == "floor"
    assert rb.classify(stalled, steps, 4, 1e-15, 1e-7)["regime"] == "disagrees"
    first_order = [4.6, 2.3]
    c = rb.classify(first_order, [0.005, 0.0025], 1, 1e-13, 1e-6)
    assert c["regime"] == "truncation" and not c["within_tolerance"]


# --------------------------------------------------------------- through the engines
def test_mujoco_rk4_holds_the_polhode_period():
    # RK4 at 0.025 s (Omega dt 0.025 rad): the phase bound (Omega dt)^4 / 120 = 3e-9 per
    # radian; the period to the problem's tolerance (1e-7) with that margin.
    p = bm.polhode_period("minor")
    out = rb.measure_task([p], "mujoco", {"integrator": "RK4", "dt_s": 0.025},
                          rb._sample_for(p, "step", 0.025))[p.name]
    assert out["error"] < p.tolerance


def test_analytic_engine_holds_the_growth_rate_and_refuses_the_rigid_model():
    p = bm.nutation_growth("K", t_end_s=1000.0)
    out = rb.measure_task([p], "analytic", {"rtol": 1e-13}, p.sample_dt_s)[p.name]
    assert out["error"] < p.tolerance
    rigid = bm.polhode_period("minor")
    res = {"problems": [{"name": rigid.name, "family": rigid.family, "model": rigid.model,
                         "reference": rigid.reference, "tolerance": rigid.tolerance,
                         "sign_matters": False, "run_of": rigid.name, "ladders": {},
                         "rounding_gain": rigid.rounding_gain}],
           "engines": ["analytic"],
           "runs": {f"floor/{rigid.name}": {"floor": 0.0, "crosscheck": None}}}
    der = rb.derive(res)
    assert "no model 'rigid'" in der["problems"][rigid.name]["analytic"]["unsupported"]
    assert der["counts"]["unsupported"] == 1


def test_a_run_that_compared_nothing_fails():
    # Every engine refused every problem: no ladder reached a verdict, and that is a
    # failure, not a pass with no findings.
    counts = {"truncation": 0, "floor": 0, "disagrees": 0, "unsupported": 5, "not run": 0}
    assert rb.failures({"derived": {"counts": counts, "findings": []}}) == [
        "nothing compared (no engine ran a ladder on any problem)"]
    counts["floor"] = 1
    assert rb.failures({"derived": {"counts": counts, "findings": []}}) == []


def test_slug_spin_down_is_exponential_at_the_closed_form_rate():
    # The decay is exact (docs/model.md §17): the analytic engine at rtol 1e-12 holds the
    # rate to its tolerance (measured 1.6e-12), far inside the problem's 1e-8.
    p = bm.slug_spin_down("K", t_end_s=1000.0)
    assert p.reference < 0
    out = rb.measure_task([p], "analytic", {"rtol": 1e-12}, p.sample_dt_s)[p.name]
    assert out["error"] < p.tolerance
    cfg = p.cfg
    assert cfg.alpha_dot0_rad_s < cfg.friction_crossover_rate_rad_s  # the laminar branch


ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "reports" / "benchmarks"
UNTRACED = [
    (r"§\d+(\.\d+)?", "section numbers of docs/model.md"),
    (r"-log10", "the definition of digits"),
    (r"\(1 = at tolerance\)", "the meaning of a normalized error of one"),
]


def _traced(res: dict) -> None:
    traced, untraced, problems = rt.check_trace(rb.render, res, (common, rb))
    assert not problems, problems[:10]
    loose, _ = rt.unexplained(untraced, UNTRACED)
    assert not loose, loose[:10]
    assert len(traced) > 40


@pytest.mark.skipif(not (COMMITTED / "results.json").is_file(),
                    reason="benchmarks report not run")
def test_committed_report_is_its_json_rendered_with_every_number_traced():
    res = json.loads((COMMITTED / "results.json").read_text(encoding="utf-8"))
    assert res["mode"] == "full"
    assert (COMMITTED / "README.md").read_text(encoding="utf-8") == rb.render(res)
    _traced(res)
    assert not res["derived"]["findings"]


def test_benchmarks_quick_end_to_end(tmp_path):
    out = tmp_path / "bench"
    result = CliRunner().invoke(register_commands(), ["benchmarks", "--quick", "--out", str(out),
                                      "--no-progress", "--json"])
    assert result.exit_code == 0, result.output
    res = json.loads((out / "results.json").read_text(encoding="utf-8"))
    der = res["derived"]
    assert der["counts"]["truncation"] + der["counts"]["floor"] >= 4
    assert not der["findings"]
    # MuJoCo's RK4 converges on both quick problems; the analytic engine has no rigid model.
    for name in ("polhode_period_minor", "nutation_growth_K", "slug_spin_down_K"):
        rk4 = next(lad for lad in der["problems"][name]["mujoco"]["ladders"]
                   if lad["label"] == "RK4")
        assert rk4["regime"] in ("truncation", "floor")
        assert rk4["within_tolerance"]
    _traced(res)
    assert (out / "README.md").read_text(encoding="utf-8") == rb.render(res)
