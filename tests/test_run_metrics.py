"""analytic.run_metrics on a synthetic run whose numbers are known by hand.

The run: 3 h sampled every 1 s; the energy falls linearly from T0 to T_final over 4 h
(so the lost fraction at time t is t / 4 h), the dissipated energy is exactly T0 - T;
|h| = Hm constant with theta(t) = 80 deg - 76 deg t / 3 h + 2 deg sin(2 pi t / 402 s)
and hy = Hm sin(theta) cos(2 pi t / 402 s) (first zero at 100.5 s, hz > 0 always);
Rn = 1000 (below the Blasius band) for t < 600 s, 5e4 (inside) after; the slug angle
alpha = 0.1 sin(t / 10 s) rad.
"""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from analytic.run_metrics import H, run_metrics

T0, TF, HM, W0 = 100.0, 60.0, 50.0, 0.5
T_END = 3 * H
P = 402.0


def synthetic_run(mirrored: bool = False):
    """(cfg, columns) of the synthetic 3 h run; ``mirrored``: theta -> pi - theta (the same
    run ending at -z)."""
    t = np.arange(0.0, T_END + 0.5, 1.0)
    energy = T0 - (T0 - TF) * t / (4 * H)
    theta = np.radians(80.0 - 76.0 * t / T_END + 2.0 * np.sin(2 * np.pi * t / P))
    if mirrored:
        theta = np.pi - theta
    phi = 2 * np.pi * t / P
    cols = {"t_s": t, "T_J": energy, "e_diss_J": T0 - energy, "theta_rad": theta,
            "hx_kg_m2_s": HM * np.sin(theta) * np.sin(phi),
            "hy_kg_m2_s": HM * np.sin(theta) * np.cos(phi),
            "hz_kg_m2_s": HM * np.cos(theta),
            "alpha_rad": 0.1 * np.sin(t / 10.0), "alpha_dot_rad_s": 0.01 * np.cos(t / 10.0),
            "reynolds": np.where(t < 600.0, 1000.0, 5e4)}
    return SimpleNamespace(energy_final_J=TF, spin_rate_rad_s=W0), cols


@pytest.fixture(scope="module")
def run():
    return run_metrics(*synthetic_run(), "cycles")


def test_energy_fractions(run):
    """Linear energy: lost = t / 4 h, drop = (T0 - TF) t / (4 h T0); exact up to rounding
    (1e-9: float sums of numbers of order 100)."""
    for tm in (30.0, 80.0, 82.0):
        frac = tm * 60.0 / (4 * H)
        assert run[f"lost_{tm:g}min_pct"] == pytest.approx(100 * frac, abs=1e-9)
        assert run[f"drop_{tm:g}min_pct"] == pytest.approx(100 * frac * (T0 - TF) / T0,
                                                           abs=1e-9)
    assert run["lost_end_pct"] == pytest.approx(75.0, abs=1e-9)
    assert "lost_6h_pct" not in run  # the run is 3 h long
    assert run["t_end_h"] == 3.0 and run["T0_J"] == T0 and run["T_final_J"] == TF
    assert run["energy_balance_rel"] == pytest.approx(0.0, abs=1e-15)
    assert run["h_drift_rel"] == pytest.approx(0.0, abs=1e-14)
    assert run["theta0_deg"] == pytest.approx(80.0, abs=1e-12)


def test_crossing_and_sense(run):
    """hy = Hm sin(theta) cos(2 pi t / P): first zero at P/4 = 100.5 s, midway between
    samples; linear interpolation of a zero of a smooth signal errs by O(dt^2 |x''/x'|),
    here below 1e-3 s. hz > 0 throughout and hy keeps changing sign: '+z'."""
    assert run["t_sep_s"] == pytest.approx(P / 4, abs=1e-3)
    assert run["t_sep_h"] == pytest.approx(P / 4 / H, abs=1e-6)
    assert run["final_sense"] == "+z"


def test_cycle_mean_nutation(run):
    """The cycle mean of (linear trend + 2 deg sine) over one period is the trend at the
    cycle's middle: 10 deg is reached at t = 70/76 x 3 h = 2.763 h; the first mean below
    10 deg lies within one cycle (402 s) of it. Over the last cycle the trend is 4 deg
    plus at most one cycle of slope (76 deg / 3 h x 402 s = 2.8 deg)."""
    assert run["nu_sense"] == "+z" and run["nu_sense_decided"] is True
    assert run["t_nu10_h"] == pytest.approx(70.0 / 76.0 * 3.0, abs=P / H)
    assert 4.0 <= run["nu_mean_end_deg"] <= 4.0 + 76.0 / T_END * 2 * P
    assert run["nu_mean_min_deg"] == pytest.approx(run["nu_mean_end_deg"], abs=1e-12)


def test_a_run_ending_on_minus_z_stabilizes_by_nu(run):
    """The same run mirrored through the body x-y plane (theta -> 180 deg - theta, hz ->
    -hz): it ends on -z, theta stays above 100 deg, yet nu = 180 deg - theta is the +z
    run's theta, so the time to stabilize and the final nutation are those of the +z run
    (the same samples, the mean of pi - theta is pi - the mean: equal to 1e-9 deg, float
    sums of 1e4 samples)."""
    neg = run_metrics(*synthetic_run(mirrored=True), False)
    assert neg["final_sense"] == "-z" and neg["nu_sense"] == "-z"
    assert neg["t_nu10_h"] is not None
    assert neg["t_nu10_h"] == pytest.approx(run["t_nu10_h"], abs=1e-12)
    for key in ("nu_mean_end_deg", "nu_mean_min_deg"):
        assert neg[key] == pytest.approx(run[key], abs=1e-9)


def test_blasius_band_and_dissipation_shares(run):
    """Rn < 2000 on the intervals between samples 0..599 (599 s; the interval 599-600 s has
    a mid Rn inside the band): 599 s of the 10800 s run and of the first 1800 s; the
    dissipation is uniform in time, so its share below the band is the same 599/10800."""
    assert run["rn_below_run_pct"] == pytest.approx(100 * 599 / T_END, abs=1e-9)
    assert run["rn_below_30min_pct"] == pytest.approx(100 * 599 / 1800, abs=1e-9)
    assert run["rn_above_run_pct"] == 0.0
    assert run["diss_below_rn_pct"] == pytest.approx(100 * 599 / T_END, abs=1e-9)
    assert run["diss_above_rn_pct"] == 0.0
    assert run["diss_first10_of_30min_pct"] == pytest.approx(100 / 3, abs=1e-9)
    assert run["reynolds_min"] == 1000.0 and run["reynolds_max"] == 5e4


def test_start_up_swing_and_late_stall(run):
    """alpha = 0.1 sin(t/10): the swing in the first 120 s is 0.1 rad (reached near
    t = 15.7 s; the 1 s sampling misses the peak by at most 0.1 (1 - cos 0.05) < 2e-4
    rad), the largest |alpha'| 0.01 rad/s (at t = 0). Linear energy: every mean power is
    (T0 - TF) / 4 h, so the last hour over the peak is 1 and the remaining energy (T(3 h)
    - TF = 10 J) lasts 1 h more. The rms of 0.01 cos(t/10) over the last hour (57 periods
    of 62.8 s) is 0.01/sqrt(2) to 1 % (the unfinished period)."""
    assert run["startup_alpha_swing_deg"] == pytest.approx(math.degrees(0.1),
                                                           abs=math.degrees(2e-4))
    assert run["startup_adot_max_rad_s"] == pytest.approx(0.01, rel=1e-12)
    rate = (T0 - TF) / (4 * H)
    assert run["power_last_hour_W"] == pytest.approx(rate, rel=1e-9)
    assert run["power_peak_10min_W"] == pytest.approx(rate, rel=1e-9)
    assert run["power_last_over_peak"] == pytest.approx(1.0, rel=1e-9)
    assert run["remaining_time_at_last_rate_h"] == pytest.approx(1.0, rel=1e-9)
    assert run["adot_rms_last_hour_rad_s"] == pytest.approx(0.01 / math.sqrt(2), rel=1e-2)
    assert run["adot_rms_last_hour_over_w0"] == pytest.approx(
        run["adot_rms_last_hour_rad_s"] / W0, rel=1e-15)


def test_series(run):
    """Energy curves on a 1 min grid to 82 min, rounded to 5 significant digits; the early
    cycle means follow the trend for the first 3 h: the mean of the sine over a full period
    is 0, and the trend moves the minima that delimit a cycle by well under a sample, so
    0.1 deg (1/20 of the swing) is ample."""
    s = run["series"]
    assert list(s["energy_t_s"]) == [60.0 * k for k in range(83)]
    assert s["energy_lost_pct"][30] == pytest.approx(12.5, abs=1e-9)
    assert all(ts <= 3 * H for ts in s["early_t_s"]) and len(s["early_t_s"]) > 20
    trend = 80.0 - 76.0 * np.asarray(s["early_t_s"]) / T_END
    assert np.max(np.abs(np.asarray(s["early_mean_deg"]) - trend)) < 0.1
    assert np.all(np.asarray(s["early_max_deg"]) >= np.asarray(s["early_min_deg"]))
