"""analytic.stall: power-law fits of the stall after capture (docs/model.md §16).

A synthetic run with known laws (exact exponents recovered), the closed-form
extrapolation against a quadrature, bad input, and the exponents of a short real run.
"""

import math

import numpy as np
import pytest

from analytic import stall

H = 3600.0


def test_power_law_fit_exact():
    """Data on an exact power law: exponent and prefactor to rounding (1e-12: logs of
    numbers of order 1e-3..1e3 summed over 40 points), zero standard error, and every
    bootstrap resample on the same line (interval of zero width)."""
    x = np.linspace(10.0, 40.0, 40)
    law = stall.power_law_fit(x, 3.7e-4 * x ** 5.5)
    assert law.exponent == pytest.approx(5.5, abs=1e-12)
    assert law.prefactor == pytest.approx(3.7e-4, rel=1e-10)
    assert law.se == pytest.approx(0.0, abs=1e-10)
    assert law.lo == pytest.approx(5.5, abs=1e-10) and law.hi == pytest.approx(5.5, abs=1e-10)
    assert law(20.0) == pytest.approx(3.7e-4 * 20.0 ** 5.5, rel=1e-10)


def test_power_law_fit_noise_interval():
    """Log-normal scatter of 5 % about y = x^2: the fitted exponent lies within four
    standard errors of 2, the standard error matches the textbook sigma / sqrt(Sxx) to
    30 % (60 points: the residual variance's own scatter is about 1/sqrt(2 * 58) = 9 %),
    and the 95 % bootstrap interval contains the fit and is about 2 x 1.96 se wide (within
    a factor 1.5: a percentile interval of 2000 resamples of 60 points)."""
    rng = np.random.default_rng(7)
    x = np.linspace(5.0, 50.0, 60)
    y = x ** 2 * np.exp(rng.normal(0.0, 0.05, x.size))
    law = stall.power_law_fit(x, y)
    lx = np.log(x)
    se_expected = 0.05 / math.sqrt(float(((lx - lx.mean()) ** 2).sum()))
    assert abs(law.exponent - 2.0) < 4 * law.se
    assert law.se == pytest.approx(se_expected, rel=0.3)
    assert law.lo < law.exponent < law.hi
    assert (law.hi - law.lo) == pytest.approx(2 * 1.96 * law.se, rel=0.5)


def test_time_to_nu_against_quadrature():
    """t = integral from nu_target to nu_now of dnu / (k nu^c), by scipy's quad (an
    independent computation), to 1e-9 relative (quad's default tolerance is 1.5e-8 of an
    integrand smooth on the interval); c = 1 takes the logarithmic form."""
    from scipy.integrate import quad

    for c in (4.5, 1.0, 0.5):
        law = stall.PowerLaw(c, 2e-6, 0.0, c, c, 1, 0.95, np.array([c]), np.array([2e-6]))
        t, lo, hi = stall.time_to_nu_h(law, 25.0, 10.0)
        ref, _ = quad(lambda n, c=c: 1.0 / (2e-6 * n ** c), 10.0, 25.0, epsabs=0.0,
                      epsrel=1e-12)
        assert t == pytest.approx(ref, rel=1e-9)
        assert lo == pytest.approx(ref, rel=1e-9) and hi == pytest.approx(ref, rel=1e-9)


@pytest.mark.parametrize("x, y, what", [
    ([1.0, 2.0], [1.0, 2.0], "at least 3 points"),
    ([1.0, 2.0, 3.0], [1.0, -2.0, 3.0], "positive"),
    ([2.0, 2.0, 2.0], [1.0, 2.0, 3.0], "distinct"),
])
def test_power_law_fit_refuses(x, y, what):
    with pytest.raises(stall.StallError, match=what):
        stall.power_law_fit(x, y)


def test_time_to_nu_refuses_rising_target():
    law = stall.power_law_fit([1.0, 2.0, 3.0], [1.0, 2.0, 3.0])
    with pytest.raises(stall.StallError, match="nu_now > nu_target"):
        stall.time_to_nu_h(law, 10.0, 20.0)


# ---------------------------------------------------------------- synthetic stall run
C_DNU, K_DNU, NU0 = 4.5, 2.0e-6, 32.0   # -dnu/dt = K nu^C (deg/h), nu(0) = NU0 deg
A_RMS = 1.4e-5                          # alpha'_rms = A nu^2 (rad/s, nu in deg)
Q_E = 0.8                               # T - T_final = Q nu^2 (J, nu in deg)
PERIOD_S, AMP_DEG = 16.0, 2.0           # nutation: nu = nu_s(t) + AMP cos(2 pi t / PERIOD)


def nu_slow_deg(t_h):
    """The exact solution of dnu/dt = -K nu^C from NU0, deg."""
    return (NU0 ** (1 - C_DNU) + K_DNU * (C_DNU - 1) * t_h) ** (1 / (1 - C_DNU))


def synthetic_columns():
    """24 h sampled every 0.5 s (32 samples per nutation cycle): nu oscillates about the
    exact slow solution; the slug rate is A nu_s^2 sqrt(2) sin(phase) (rms A nu_s^2 over
    whole cycles); T - T_final = Q nu_s^2 and E_diss its fall, so the power is
    2 Q K nu_s^(C+1) exactly (energy identity). hz > 0 throughout, hy changes sign at
    the first quarter cycle (the crossing)."""
    t = np.arange(0.0, 24 * H + 0.25, 0.5)
    ph = 2 * np.pi * t / PERIOD_S
    ns = nu_slow_deg(t / H)
    nu = np.radians(ns + AMP_DEG * np.cos(ph))
    hm = 100.0
    h = hm * np.column_stack([np.sin(nu) * np.sin(ph), np.sin(nu) * np.cos(ph), np.cos(nu)])
    g = Q_E * ns ** 2
    return t, h, nu, A_RMS * ns ** 2 * math.sqrt(2) * np.sin(ph), g[0] - g, 50.0 + g, 50.0


@pytest.fixture(scope="module")
def synthetic():
    return synthetic_columns()


def test_stall_fit_recovers_synthetic_laws(synthetic):
    """Exponents 2 (slug rms rate), C + 1 (power), C (-dnu/dt) and 1 (d(T - T_f)/dnu)
    recovered to 3e-3, and the extrapolated time to 10 deg matches the exact solution to
    1 %. Reason: the mean of a law nu^b over a block in which nu changes by dnu errs by
    about b (b - 1) / 24 (dnu / nu)^2, up to 2e-4 here (b = 5.5, dnu / nu = 1.3 %), and
    that error changes with nu as (dnu / nu)^2 does, fivefold over the window: an exponent
    error up to about 1e-3 (measured: 9e-4 for the power); 3e-3 leaves a factor three.
    The central differences between blocks err at the same order."""
    t, h, nu, adot, ediss, energy, tf = synthetic
    r = stall.stall_fit(t, h, nu, adot, ediss, energy, tf)
    assert r["fitted"] and r["sense"] == "+z" and r["window_h"] == [6.0, 24.0]
    assert r["n_blocks"] == 36
    assert r["adot_rms"]["exponent"] == pytest.approx(2.0, abs=3e-3)
    assert r["power"]["exponent"] == pytest.approx(C_DNU + 1, abs=3e-3)
    assert r["dnu_dt"]["exponent"] == pytest.approx(C_DNU, abs=3e-3)
    assert r["energy_slope"]["exponent"] == pytest.approx(1.0, abs=3e-3)
    # An exponent error d moves the prefactor by about d ln(nu) = 3.4 d: 1 % at d = 3e-3.
    assert r["dnu_dt"]["prefactor"] == pytest.approx(K_DNU, rel=0.02)
    # Exact time from nu at the last block to 10 deg, plus that block's mid time.
    nu_end = r["nu_end_deg"]
    exact = r["t_end_h"] + (10.0 ** (1 - C_DNU) - nu_end ** (1 - C_DNU)) / (
        K_DNU * (C_DNU - 1))
    assert r["t_to_target_h"] == pytest.approx(exact, rel=0.01)
    assert r["t_to_target_small_nu_h"] == pytest.approx(exact, rel=0.01)
    assert r["t_to_target_lo_h"] <= r["t_to_target_h"] <= r["t_to_target_hi_h"]


def test_stall_fit_needs_a_crossing_and_a_window(synthetic):
    t, h, nu, adot, ediss, energy, tf = synthetic
    h_none = h.copy()
    h_none[:, 1] = np.abs(h_none[:, 1]) + 1.0  # hy never changes sign
    assert stall.stall_fit(t, h_none, nu, adot, ediss, energy, tf)["fitted"] is False
    short = stall.stall_fit(t, h, nu, adot, ediss, energy, tf, window_h=(20.0, 24.0))
    assert short["fitted"] is False and "shorter" in short["reason"]


# ---------------------------------------------------------------- a short real run
def test_stall_exponents_short_run_case_k():
    """Case K, analytic full, 3 h (captured at about 0.31 h, the window 1 to 3 h after
    the crossing's hour of settling): the slug's rms rate grows as nu^a with |a - 2| < 0.1
    and the dissipated power as nu^b with |b - 11/4 a| < 0.05. Reason: the drive of a
    slug in a ring about the final spin axis is of second order in nu (docs/model.md
    §16): a first-order drive would give a = 1 and b = 2.75; the bound 0.1 allows the
    finite-angle corrections measured over hours 6 to 24 of the reports' runs (a = 1.98)
    and still separates 2 from 1 tenfold. b = 11/4 a holds for Blasius friction whatever
    the shape of the slug's motion as long as it keeps its shape from block to block;
    0.05 allows that shape's slow change."""
    from analytic.config import case_config
    from analytic.integrate import integrate

    cfg = case_config("K", theta0_rad=math.radians(89.0))
    c = integrate(cfg, "full", t_end_s=3 * H).columns
    h = np.column_stack([c["hx_kg_m2_s"], c["hy_kg_m2_s"], c["hz_kg_m2_s"]])
    r = stall.stall_fit(c["t_s"], h, c["theta_rad"], c["alpha_dot_rad_s"], c["e_diss_J"],
                        c["T_J"], cfg.energy_final_J, window_h=(1.0, 3.0), min_window_h=1.0)
    assert r["fitted"], r
    a, b = r["adot_rms"]["exponent"], r["power"]["exponent"]
    assert abs(a - 2.0) < 0.1
    assert abs(b - 11 / 4 * a) < 0.05
    assert r["adot_rms"]["lo"] < a < r["adot_rms"]["hi"]
