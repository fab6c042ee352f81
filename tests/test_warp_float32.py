"""The float32 study's error measures (amaps_mj.reports.warp_float32) on synthetic runs
whose errors are known by construction (no Warp needed)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from amaps_mj.reports import warp_float32 as study


def runs(n: int = 101, dt: float = 0.5):
    t = dt * np.arange(n)
    ref = {"t_s": t, "T_J": 100.0 - t, "e_diss_J": t.copy(), "h_mag_kg_m2_s": np.full(n, 3.0),
           "theta_rad": np.full(n, 1.0)}
    # The run: energy balance off by 1e-6 T0 from t = 10 s on, |h| drifting linearly
    # to 3e-5 relative, theta off by t * 1e-6 rad; the last sample off the grid (a run
    # that ends at the first step after t_end).
    cols = {k: v.copy() for k, v in ref.items()}
    cols["T_J"][t >= 10.0] += 1e-4
    cols["h_mag_kg_m2_s"] = 3.0 * (1.0 + 3e-5 * t / t[-1])
    cols["theta_rad"] = 1.0 + 1e-6 * t
    cols["t_s"] = t.copy()
    cols["t_s"][-1] += 0.1
    return cols, ref


def test_errors_at_checkpoints_are_running_maxima_on_the_common_grid():
    cols, ref = runs()
    e = study.errors_at(cols, ref, (5.0, 20.0, 1000.0))
    # Checkpoints within the run at their last sample, then the last common sample (49.5 s:
    # the off-grid last sample is left out); 1000 s is past the run.
    assert [x["t_s"] for x in e] == [5.0, 20.0, 49.5]
    assert e[0]["energy_balance_rel"] == 0.0
    assert e[1]["energy_balance_rel"] == pytest.approx(1e-6, rel=1e-9)
    assert e[2]["theta_err_rad"] == pytest.approx(49.5e-6, rel=1e-9)
    # 1 + x rounded and x recovered: eps / x = 1e-11 relative, within 1e-9.
    assert e[1]["h_drift_rel"] == pytest.approx(3e-5 * 20.0 / 50.0, rel=1e-9)


def test_fit_length_is_the_first_sample_beyond_the_bounds():
    cols, ref = runs()
    # theta error t * 1e-6 rad passes 0.01 deg (1.745e-4 rad) at t = 174.5 s, past the
    # run; the energy balance (1e-6) stays within 1e-4: fit for the whole common grid.
    assert study.fit_length(cols, ref) == 49.5
    cols["theta_rad"] = 1.0 + 1e-5 * cols["t_s"]  # passes 0.01 deg at 17.45 s
    assert study.fit_length(cols, ref) == 17.5
    assert math.radians(0.01) == study.THETA_FIT_RAD
