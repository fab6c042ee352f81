"""Diagnostics on synthetic series whose answers are known in closed form."""

import math

import numpy as np
import pytest

from analytic import diagnostics as dg


def test_zero_crossings_of_a_sine_are_its_roots():
    t = np.linspace(0, 10, 2001)
    z = dg.zero_crossings(t, np.sin(t))
    # Linear interpolation of sin near a root: error O(dt^2 * curvature) ~ 0 at the root
    # itself (sin'' = 0 there), so 1e-6 of dt is generous.
    np.testing.assert_allclose(z, [math.pi, 2 * math.pi, 3 * math.pi], atol=1e-6)


def polhode_like(t, t_sep, sense):
    """hy keeps its sign before t_sep, hz after; a crude but exact-sign model."""
    h = np.zeros((t.size, 3))
    before = t < t_sep
    h[before, 1] = 1.0
    h[before, 2] = np.sin(t[before])
    h[~before, 1] = np.sin(t[~before] - t_sep)
    h[~before, 2] = sense * 1.0
    h[:, 0] = 0.1
    return h


@pytest.mark.parametrize("sense", [1.0, -1.0])
def test_separatrix_and_final_sense(sense):
    t = np.linspace(0, 120, 12001)
    h = polhode_like(t, 30.0 + 0.5, sense)
    t_sep = dg.separatrix_time(t, h)
    assert t_sep == pytest.approx(30.5 + math.pi, abs=1e-3)  # first hy zero after t_sep
    # (120 - 30.5) / pi = 28 zeros of hy on one side: more than the 20 (10 cycles) needed.
    assert dg.final_sense(t, h) == ("+z" if sense > 0 else "-z")


def test_final_sense_needs_ten_cycles_on_one_side():
    t = np.linspace(0, 120, 12001)
    h = polhode_like(t, 30.5, 1.0)
    # 28 zeros of hy since the crossing: decided for up to 14 cycles, undecided for 15.
    assert dg.final_sense(t, h, cycles=14) == "+z"
    assert dg.final_sense(t, h, cycles=15) is None
    # A zero of hz late in the run (the momentum back over the separatrix) resets the count.
    h2 = h.copy()
    late = t > 100.0
    h2[late, 2] = -1.0
    assert dg.final_sense(t, h2, cycles=10) is None
    assert dg.final_sense(t, h2, cycles=3) == "-z"  # (120 - 100) / pi = 6 zeros since


def test_streaming_decider_agrees_with_the_batch_rule():
    t = np.linspace(0, 120, 12001)
    h = polhode_like(t, 30.5, -1.0)
    dec = dg.SenseDecider(decide_cycles=10)
    cols = {"t_s": t, "hy_kg_m2_s": h[:, 1], "hz_kg_m2_s": h[:, 2]}
    for a in range(0, t.size, 700):
        if dec.update({k: v[a:a + 700] for k, v in cols.items()}):
            break
    assert dec.sense == dg.final_sense(t, h) == "-z"
    # Decided at the 20th zero of hy (counting the first, at t_sep).
    assert dec.t_decided == pytest.approx(30.5 + 20 * math.pi, abs=0.02)


def test_final_sense_undecided_with_less_than_ten_cycles_past_the_crossing():
    t = np.linspace(0, 60, 6001)
    h = polhode_like(t, 35.0, 1.0)  # (60 - 35) / pi = 7 zeros of hy only
    assert dg.separatrix_time(t, h) is not None
    assert dg.final_sense(t, h) is None


def test_no_crossing():
    t = np.linspace(0, 20, 2001)
    h = polhode_like(t, 100.0, 1.0)
    assert dg.separatrix_time(t, h) is None
    assert dg.final_sense(t, h) is None


def test_cycle_mean_of_an_offset_sine_is_its_offset():
    t = np.linspace(0, 100, 100001)
    theta = 1.0 + 0.2 * np.sin(2 * np.pi * t / 7.0)
    tm, means = dg.cycle_mean_nutation(t, theta)
    assert means.size >= 12
    # Trapezoidal mean over one sampled period of a sine: error O(dt^2) ~ 1e-8.
    np.testing.assert_allclose(means, 1.0, atol=1e-6)
    np.testing.assert_allclose(np.diff(tm), 7.0, atol=2e-3)  # minima located to one sample


def test_monitor_follows_a_decaying_mean():
    t = np.linspace(0, 200, 20001)
    theta = (1.0 - 0.004 * t) + 0.1 * np.sin(2 * np.pi * t / 5.0)
    mon = dg.CycleMeanMonitor(keep_s=30.0)
    for a in range(0, t.size - 1, 1000):
        latest = mon.update(t[a:a + 1000], theta[a:a + 1000])
    # The last complete cycle ends within one period of t = 200: mean = 1 - 0.004 t_mid.
    assert latest == pytest.approx(1.0 - 0.004 * 195.0, abs=0.004 * 5.0)


def test_summary_fractions_and_blasius_band():
    t = np.array([0.0, 1.0, 2.0, 3.0])
    h = np.tile([0.0, 1.0, 0.0], (4, 1))
    energy = np.array([10.0, 8.0, 6.0, 4.0])
    e_diss = 10.0 - energy
    rn = np.array([1000.0, 5000.0, 5e4, 2e5])
    s = dg.summarize(t, h, energy, e_diss, np.zeros(4), rn, energy_final_J=2.0)
    assert s["energy_drop_fraction"] == pytest.approx(0.6)
    assert s["energy_lost_fraction"] == pytest.approx(0.75)
    assert s["energy_balance_rel"] == 0.0
    assert s["blasius_band_time_s"] == {"below_s": 0.0, "inside_s": 2.0, "above_s": 1.0}


def _streamed_run(sense: str):
    """A synthetic run streamed in 50 s blocks: until t_c = 1000 s the momentum circles
    the minor axis (hy = 1 > 0, theta = 90 +- 30 deg, period P = 20 s); from t_c on it
    circles the +z or -z end (hy = cos(2 pi (t - t_c) / P), first zero at t_c + P/4) with
    nu = 80 deg - 76 deg (t - t_c) / 3000 s + 2 deg sin(2 pi t / P) and theta = nu (+z) or
    180 deg - nu (-z). The cycle mean of nu reaches 10 deg at t_c + 70/76 x 3000 s."""
    P, t_c = 20.0, 1000.0
    t = np.arange(0.0, 4000.0 + 1e-9, 0.05)
    nu = np.radians(80.0 - 76.0 * (t - t_c) / 3000.0 + 2.0 * np.sin(2 * np.pi * t / P))
    before = t < t_c
    theta = np.where(before, np.radians(90.0 + 30.0 * np.sin(2 * np.pi * t / P)),
                     nu if sense == "+z" else np.pi - nu)
    hy = np.where(before, 1.0, np.cos(2 * np.pi * (t - t_c) / P))
    return t, theta, hy, P, t_c


def _first_stop(monitor_update, t, threshold_rad, block=1000):
    for a in range(0, t.size, block):
        mean = monitor_update(slice(a, a + block))
        if mean is not None and mean < threshold_rad:
            return float(t[min(a + block, t.size) - 1])
    return None


def test_nu_monitor_stops_a_minus_z_run_that_theta_never_stops():
    """A run ending on -z: theta stays above 100 deg, so the old cycle-mean-of-theta stop
    never fires; nu (180 deg - theta after the crossing) reaches 10 deg at t_c + 2763 s.
    The stop comes at the end of the block holding the first complete cycle under 10 deg:
    the cycle's mid time lies within one period of the crossing of the trend, the block
    adds at most 50 s and the cycle's second half P/2."""
    t, theta, hy, P, t_c = _streamed_run("-z")
    nu_mon = dg.NuMonitor(keep_s=200.0)
    th_mon = dg.CycleMeanMonitor(keep_s=200.0)
    nu_stop = _first_stop(lambda s: nu_mon.update(t[s], theta[s], hy[s]), t, math.radians(10))
    th_stop = _first_stop(lambda s: th_mon.update(t[s], theta[s]), t, math.radians(10))
    assert th_stop is None
    assert nu_mon.t_sep == pytest.approx(t_c + P / 4, abs=1e-6)
    t10 = t_c + 70.0 / 76.0 * 3000.0
    assert t10 - P <= nu_stop <= t10 + P + 50.0


def test_nu_monitor_on_a_plus_z_run_gives_the_theta_stop():
    """On a +z run nu = theta after the crossing, so the stop is the one of the cycle
    mean of theta (the behaviour before nu), at the same block, with the same mean: the
    last cycles lie well inside both monitors' windows, so their minima and sums are the
    same samples (equal to float rounding, 1e-12 rad)."""
    t, theta, hy, _, _ = _streamed_run("+z")
    nu_mon = dg.NuMonitor(keep_s=200.0)
    th_mon = dg.CycleMeanMonitor(keep_s=200.0)
    nu_stop = _first_stop(lambda s: nu_mon.update(t[s], theta[s], hy[s]), t, math.radians(10))
    th_stop = _first_stop(lambda s: th_mon.update(t[s], theta[s]), t, math.radians(10))
    assert nu_stop is not None and nu_stop == th_stop
    assert nu_mon.latest == pytest.approx(th_mon.latest, abs=1e-12)


def test_nu_monitor_says_nothing_before_the_crossing():
    """Before the first zero of hy nu is not evaluated: theta = 90 +- 30 deg folds to
    min(theta, 180 - theta) as low as 60 deg, and a 70 deg threshold must not fire."""
    t, theta, hy, _, t_c = _streamed_run("-z")
    mon = dg.NuMonitor(keep_s=200.0)
    pre = t < t_c
    for a in range(0, int(pre.sum()), 1000):
        assert mon.update(t[pre][a:a + 1000], theta[pre][a:a + 1000],
                          hy[pre][a:a + 1000]) is None
    assert mon.t_sep is None


def test_nu_angle_and_side_nu():
    theta = np.radians([10.0, 90.0, 170.0])
    np.testing.assert_allclose(np.degrees(dg.nu_angle(theta, "+z")), [10.0, 90.0, 170.0])
    np.testing.assert_allclose(np.degrees(dg.nu_angle(theta, "-z")), [170.0, 90.0, 10.0])
    np.testing.assert_allclose(np.degrees(dg.side_nu_angle(theta)), [10.0, 90.0, 10.0])
    with pytest.raises(ValueError):
        dg.nu_angle(theta, None)


@pytest.mark.parametrize("sense", [1.0, -1.0])
def test_summary_gives_the_final_nutation_in_nu(sense):
    """The run summary states the final nutation in nu (docs/model.md §9.2): a run ending
    on -z with theta near 180 deg - x has nu = x, the same as its +z mirror image; theta
    stays in the summary as data. Exact: nu = pi - theta is one subtraction."""
    t = np.linspace(0, 120, 12001)
    h = polhode_like(t, 30.5, sense)
    h[:, 0] = 0.3  # a tilt of atan(0.3) = 16.7 deg from the end of body z after t_sep
    z = np.zeros(t.size)
    s = dg.summarize(t, h, 1.0 + z, z, z, 1e4 + z, energy_final_J=0.5)
    theta_end = math.degrees(math.atan2(math.hypot(0.3, h[-1, 1]), sense))
    assert s["theta_end_deg"] == pytest.approx(theta_end, abs=1e-12)
    assert s["nu_sense"] == s["final_sense"] == ("+z" if sense > 0 else "-z")
    nu_end = math.degrees(math.atan2(math.hypot(0.3, h[-1, 1]), 1.0))
    assert s["nu_end_deg"] == pytest.approx(nu_end, abs=1e-12)
    assert s["nu_mean_end_deg"] < 90.0
    # Undecided: measured to the side of hz at the last sample.
    short = t < 40.0
    u = dg.summarize(t[short], h[short], 1.0 + z[short], z[short], z[short],
                     1e4 + z[short], energy_final_J=0.5)
    assert u["final_sense"] is None and u["nu_sense"] == ("+z" if sense > 0 else "-z")
    assert u["nu_end_deg"] < 90.0
