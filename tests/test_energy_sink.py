"""The energy-sink approximation (analytic.energy_sink): polhode, closures, integration,
and the comparison with the full discrete-parameter model on case K.

References used here are independent of the code under test: scipy's DOP853 on
Euler's equations, finite differences of atan2(hx, hy), the small-nutation
linearization of psi-dot done in closed form below, and the discrete model
integrated by analytic.integrate.
"""

import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from analytic import energy_sink as es
from analytic.config import ConfigError, case_config
from analytic.discrete_model import IDX_ALPHA, IDX_E
from analytic.integrate import integrate

RATE_FACTOR = 2.0**2.75
"""A factor 2 in the slug rate alpha-dot is a factor 2^(11/4) = 6.7 in the Blasius
dissipation K |alpha-dot|^(11/4). A one-way-coupled slug (or a' = psi-dot) can at
best claim its rate within a factor 2 for a slug whose moments are 8-16 % of the
bus's (case K: Iz/A = 0.084, Iz/(2C) = 0.16) and whose pendulum frequency on the
minor-axis spin (~0.38 rad/s) lies near the nutation frequency (~0.58 rad/s), where
the neglected reaction on the body changes the response by O(1). So 6.7 is the
band a closure has to stay in to count as right in order of magnitude."""


def euler_rhs(J):
    def f(t, w):
        h = J * w
        return np.cross(h, w) / J
    return f


def energies(cfg):
    J = es.polhode_inertia(cfg)
    return J, es.energy_levels(J, cfg.h_mag)


def minor_T(levels, x):
    t_final, t_sep, t_max = levels
    return t_max - x * (t_max - t_sep)


def major_T(levels, x):
    t_final, t_sep, t_max = levels
    return t_final + x * (t_sep - t_final)


@pytest.fixture(scope="module")
def case_k():
    return case_config("K")


# ------------------------------------------------------------------ polhode
@pytest.mark.parametrize("side,x", [("major", 0.3), ("major", 1 - 1e-4), ("minor", 0.5),
                                    ("minor", 1e-3)])
def test_polhode_is_the_euler_solution(case_k, side, x):
    """The elliptic-function polhode equals DOP853 on Euler's equations over one period,
    and returns to its start after P = 4 K(m)/omega_p."""
    J, lv = energies(case_k)
    T = major_T(lv, x) if side == "major" else minor_T(lv, x)
    pol = es.polhode(J, case_k.h_mag, T)
    assert pol.family == side
    P = pol.period_s
    ts = np.linspace(0.0, P, 41)
    sol = solve_ivp(euler_rhs(J), (0.0, P), pol.rates(0.0), t_eval=ts, method="DOP853",
                    rtol=1e-12, atol=1e-14)
    w_ref = sol.y.T
    w_max = np.abs(w_ref).max()
    # 1e-7 of the largest rate: DOP853 at rtol 1e-12 over one period (up to ~150 s near
    # the separatrix, where the saddle amplifies errors by e^(lambda P/2) ~ 1e4) stays
    # below 1e-8; the elliptic functions are good to ~1e-15.
    assert np.abs(pol.rates(ts) - w_ref).max() < 1e-7 * w_max
    assert np.allclose(pol.rates(P), pol.rates(0.0), rtol=0, atol=1e-10 * w_max)
    # Energy and |h| of the polhode: rounding only.
    w0 = pol.rates(0.0)
    assert 0.5 * np.sum(J * w0 * w0) == pytest.approx(T, rel=1e-12)
    assert np.linalg.norm(J * w0) == pytest.approx(case_k.h_mag, rel=1e-12)


@pytest.mark.parametrize("side,x", [("major", 0.05), ("major", 0.6), ("major", 1 - 1e-4),
                                    ("minor", 0.4)])
def test_mean_theta_equals_time_average_of_euler_integration(case_k, side, x):
    """theta_stats' mean equals the time average of arccos(hz/|h|) of an Euler integration
    over one period (dense output on 20001 points, trapezoid)."""
    J, lv = energies(case_k)
    T = major_T(lv, x) if side == "major" else minor_T(lv, x)
    pol = es.polhode(J, case_k.h_mag, T)
    P = pol.period_s
    sol = solve_ivp(euler_rhs(J), (0.0, P), pol.rates(0.0), method="DOP853", rtol=1e-12,
                    atol=1e-14, dense_output=True)
    ts = np.linspace(0.0, P, 20001)
    hz = J[2] * sol.sol(ts)[2]
    theta = np.arccos(np.clip(hz / case_k.h_mag, -1.0, 1.0))
    direct = np.trapezoid(theta, ts) / P
    mean, lo, hi = es.theta_stats(pol)
    # 1e-6 rad: both averages are of a smooth periodic function over its exact period
    # (trapezoid rule spectrally accurate; 20001 points resolve even the narrow excursions
    # of the near-separatrix cycle), the integration error is ~1e-9; 1e-6 rad leaves
    # three orders of margin and is still 1e-4 deg.
    assert mean == pytest.approx(direct, abs=1e-6)
    assert lo == pytest.approx(theta.min(), abs=1e-4)  # sampled extremes: O(dt^2) error
    assert hi == pytest.approx(theta.max(), abs=1e-4)
    if side == "minor":
        assert mean == pytest.approx(math.pi / 2, abs=1e-9)  # symmetry hz -> -hz


def test_psi_dot_is_the_derivative_of_the_spin_angle(case_k):
    """Equation (2) equals the central difference of psi = atan2(hx, hy) along the polhode."""
    J, lv = energies(case_k)
    for T in (major_T(lv, 0.4), minor_T(lv, 0.3)):
        pol = es.polhode(J, case_k.h_mag, T)
        ts = np.linspace(0.0, pol.period_s, 37)[1:-1]
        dt = 1e-4
        hp, hm = pol.momenta(ts + dt), pol.momenta(ts - dt)
        fd = (np.unwrap(np.arctan2(hp[:, 0], hp[:, 1]) - np.arctan2(hm[:, 0], hm[:, 1]))
              / (2 * dt))
        # Central differences: error O(dt^2 psi''') ~ 1e-8 rad/s at dt = 1e-4 s.
        assert np.allclose(es.psi_dot(J, pol.rates(ts)), fd, rtol=0, atol=1e-6)


# ------------------------------------------------------------------ closures
def test_rates_are_non_negative_and_vanish_at_the_ends(case_k):
    """Both closures give rates >= 0; both vanish at pure spin about the minor axis;
    the driven one also at pure spin about the major axis."""
    J, lv = energies(case_k)
    for closure in es.CLOSURES:
        table = es.rate_table(case_k, closure, n_nodes=16)
        assert np.all(table.rate_W >= 0.0)
        assert np.all(np.diff(table.T_J) < 0.0)  # nodes in order of descending T
    slug = es.SlugParams.from_config(case_k)
    peak = es.paper_cycle(es.polhode(J, case_k.h_mag, minor_T(lv, 0.7)), case_k.blasius_K)
    near_minor = es.polhode(J, case_k.h_mag, minor_T(lv, 1e-8))
    near_major = es.polhode(J, case_k.h_mag, major_T(lv, 1e-8))
    # Near the minor axis the slug rates are O(amplitude) ~ sqrt(x) ~ 1e-4 of the peak
    # nutation's, the rate O(x^(11/8)) ~ 1e-11 of the peak: 1e-8 of the peak is generous.
    assert es.paper_cycle(near_minor, case_k.blasius_K).rate_W < 1e-8 * peak.rate_W
    # The driven slug is started at rest at its centrifugal equilibrium on the
    # minor-axis spin (gap of the slug centred on body y) so no free swing remains.
    alpha_eq = 0.5 * (math.pi - case_k.slug_angle_rad)
    st = np.array([[alpha_eq, 0.0]])
    assert es.driven_cycle(near_minor, slug, st).rate_W < 1e-8 * peak.rate_W
    # Near the major axis the slug rides with the ring: the forcing is O(sqrt(x)), the
    # rate O(x^(11/8)); from rest at alpha = 0 (no centrifugal potential to swing in as
    # the transverse rate vanishes) it stays below 1e-8 of the peak.
    st = np.array([[0.0, 0.0]])
    assert es.driven_cycle(near_major, slug, st).rate_W < 1e-8 * peak.rate_W


def test_paper_closure_does_not_vanish_at_the_major_axis(case_k):
    """a' = psi-dot keeps the slug circulating at the polhode rate as the nutation
    vanishes: the rate tends to K <|psi-dot|^(11/4)> of the linearized small polhode,
    computed here in closed form (a defect of the closure, documented in the module)."""
    J, lv = energies(case_k)
    jx, jy, jz = J
    omega = case_k.h_mag / jz
    nu = omega * math.sqrt((jz - jx) * (jz - jy) / (jx * jy))
    r = math.sqrt(jx * (jz - jx) / (jy * (jz - jy)))  # wy amplitude / wx amplitude

    def pd(phi):  # psi-dot of wx = a cos(phi), wy = r a sin(phi), independent of a
        return -nu * jx * jy * r / (jx**2 * math.cos(phi) ** 2
                                    + (jy * r) ** 2 * math.sin(phi) ** 2)

    limit = case_k.blasius_K * quad(lambda p: abs(pd(p)) ** 2.75, 0, 2 * math.pi,
                                    limit=200)[0] / (2 * math.pi)
    got = es.paper_cycle(es.polhode(J, case_k.h_mag, major_T(lv, 1e-8)), case_k.blasius_K)
    # Relative 1e-5: the linearization error is O(x) = 1e-8 and the periodic-trapezoid
    # average on 1024 samples of this smooth function is spectrally accurate.
    assert got.rate_W == pytest.approx(limit, rel=1e-5)
    assert limit > 0.5  # W: a finite rate where the physical one must vanish


def test_paper_closure_across_the_separatrix(case_k):
    """The period diverges at the separatrix, the energy lost per cycle does not: it is
    continuous across T_sep (each family's cycle follows two of the four equivalent
    separatrix arcs), so the cycle-averaged rate stays finite and the crossing takes a
    finite time."""
    J, lv = energies(case_k)
    below = es.paper_cycle(es.polhode(J, case_k.h_mag, major_T(lv, 1 - 1e-6)),
                           case_k.blasius_K)
    above = es.paper_cycle(es.polhode(J, case_k.h_mag, minor_T(lv, 1 - 1e-6)),
                           case_k.blasius_K)
    far = es.paper_cycle(es.polhode(J, case_k.h_mag, minor_T(lv, 0.5)), case_k.blasius_K)
    assert below.period_s > 5 * far.period_s and above.period_s > 5 * far.period_s
    # 2 %: the per-cycle energies approach the same separatrix value with corrections
    # O(|T - T_sep| ln|T - T_sep|) ~ 1e-5 here; the dwell near the saddle contributes
    # psi-dot -> 0; the 1024+ samples resolve the excursions to better than 1e-3.
    assert below.energy_per_cycle_J == pytest.approx(above.energy_per_cycle_J, rel=0.02)
    res = es.energy_sink(case_k, "paper", 3000.0, n_out=300, T_start_J=minor_T(lv, 0.9))
    assert res.t_separatrix_s is not None
    assert res.T_J[-1] < lv[1]


def test_driven_kernel_is_the_tiny_slug_limit_of_the_discrete_model(case_k):
    """Equation (3) with the rigid polhode is the exact limit of the full discrete model as
    the slug's mass -> 0 (its reaction on the body vanishes, the slug's own equation is
    invariant under scaling the density): compare three polhode periods from the same
    state (h(0) of docs/model.md §6 is the polhode's t = 0 point hx = 0, hy > 0, hz > 0)."""
    fac = 1e-5
    cfg = case_k.replace(density_kg_m3=case_k.density_kg_m3 * fac,
                         theta0_rad=math.radians(60.0), alpha0_rad=0.3)
    J = es.polhode_inertia(cfg)
    pol = es.polhode(J, cfg.h_mag, es.start_energy(cfg, J))
    n_cycles = 3
    state = np.array([[cfg.alpha0_rad, 0.0]])
    e, _ = es.drive_slug(pol, es.SlugParams.from_config(cfg), state, n_cycles)
    traj = integrate(cfg, "full", t_end_s=n_cycles * pol.period_s,
                     sample_dt_s=pol.period_s / 4)
    # The neglected reaction is O(fac) = 1e-5 relative to an O(1) coupling; RK4 at
    # >= 256 steps per period adds ~1e-7. Angles and rates within 1e-4 (rad, rad/s).
    assert state[0, 0] == pytest.approx(traj.y[-1, IDX_ALPHA], abs=1e-4)
    assert state[0, 1] == pytest.approx(traj.columns["alpha_dot_rad_s"][-1], abs=1e-4)
    # Energy: also the discrete run's absolute tolerance on e_diss, 1e-10 T0 ~ 1e-7 J,
    # is 1e-4 of the ~1e-3 J dissipated: 1e-3 relative.
    assert e.sum() == pytest.approx(traj.y[-1, IDX_E], rel=1e-3)


# ------------------------------------------------------------------ integration
@pytest.mark.parametrize("closure", es.CLOSURES)
def test_no_energy_change_without_friction(case_k, closure):
    """Density 1e-9 of mercury: K and the slug inertia scale with rho, the slug rates do
    not (equation (3) is homogeneous in rho), so every rate is 1e-9 of case K's."""
    cfg = case_k.replace(density_kg_m3=case_k.density_kg_m3 * 1e-9)
    res = es.energy_sink(cfg, closure, 1800.0, n_out=50, n_nodes=12)
    # Case K's rates are below ~3 W, so the loss is below 3e-9 W * 1800 s = 5e-6 J,
    # i.e. 5e-9 of T0 ~ 1e3 J; 1e-7 relative keeps a factor 20.
    assert np.abs(res.T_J - res.T_start_J).max() < 1e-7 * res.T_start_J


@pytest.mark.parametrize("closure", es.CLOSURES)
def test_energy_decreases_monotonically(case_k, closure):
    """T(t) never increases, stays above T_final, and the outputs are consistent."""
    _, lv = energies(case_k)
    res = es.energy_sink(case_k, closure, 2400.0, n_out=240, T_start_J=minor_T(lv, 0.1),
                         n_nodes=24)
    assert np.all(np.diff(res.T_J) <= 0.0)
    assert res.T_J[-1] < res.T_J[0]  # something is dissipated from x = 0.1
    assert np.all(res.T_J >= res.T_final_J)
    assert np.allclose(res.energy_lost_J, res.T_start_J - res.T_J)
    assert np.all(res.rate_W >= 0.0)
    assert np.all((res.theta_mean_rad >= 0) & (res.theta_mean_rad <= math.pi / 2 + 1e-12))


def test_bad_arguments_raise(case_k):
    with pytest.raises(ConfigError):
        es.energy_sink(case_k, "nonsense", 10.0)
    with pytest.raises(ConfigError):
        es.energy_sink(case_k, "driven", 10.0, branch="nonsense")
    with pytest.raises(ConfigError):
        es.energy_sink(case_k, "paper", -1.0)
    with pytest.raises(ConfigError):
        es.energy_sink(case_k, "paper", 10.0, T_start_J=1e9)


# ------------------------------------------------------------------ against the full model
def test_case_k_against_the_discrete_model(case_k):
    """Both closures against the full discrete model on case K (numbers printed).

    27 min so that the discrete run (which crosses the separatrix after ~19 min) has five
    minutes on the major-axis side for the second matched window.
    """
    res = es.compare_with_discrete(case_k, t_end_s=1600.0)
    print()
    print(es.format_comparison(res))
    d = res["discrete"]
    assert d["t_separatrix_s"] is not None and len(d["matched"]) == 2, (
        "precondition: the discrete run reaches the major-axis side within the window")
    minor_w, major_w = d["matched"]
    for key in ("paper", "driven-follow"):
        v = res["variants"][key]
        # From the default initial state (docs/model.md §6, theta0 = 89 deg) the sink starts
        # at 3.5e-4 of the way to the separatrix, where the cycle-averaged rate is ~1e-4 W
        # and grows only like x^(11/8): it cannot lose more than a few J in 27 min. The
        # discrete model is thrown off the minor axis within minutes by the slug's start-up
        # swing (released 53 deg from its centrifugal equilibrium, ~50 J of pendulum
        # energy) and its two-way coupling, and is past the separatrix. Less than 1 % of the
        # discrete loss: a loose bound that only a qualitative change of either model would
        # break.
        assert v["from_start_ratio"] < 0.01
        # Minor-axis side, started at the discrete model's own polhode energy after the
        # start-up transient: within the RATE_FACTOR band (see its docstring).
        assert 1 / RATE_FACTOR < v["matched"][0]["ratio"] < RATE_FACTOR
        assert 1 / RATE_FACTOR < v["rate_ratio_minor"]["median"] < RATE_FACTOR
    # Major-axis side: the discrete slug locks to the ring and the spin transfer stalls
    # (less than 10 % of the remaining energy to be lost goes in 5 min). The driven
    # closure stalls as well (the forced slug settles on its non-slipping response);
    # a' = psi-dot does not: psi-dot stays O(Omega (1 - Jz/Jx)) ~ 0.3 rad/s, several
    # watts, and the paper closure takes more than half of the remaining energy.
    remaining = major_w["T_p_J"][0] - res["T_final_J"]
    assert major_w["T_p_decrease_J"] < 0.1 * remaining
    assert res["variants"]["driven-follow"]["matched"][1]["decrease_J"] < 0.1 * remaining
    assert res["variants"]["paper"]["matched"][1]["decrease_J"] > 0.5 * remaining
    assert res["variants"]["paper"]["rate_ratio_major"]["median"] > RATE_FACTOR
