"""The free-flight effect: MuJoCo's ``free`` model against its ``full`` (ball) model.

An experiment on the MuJoCo engine (benchmarks/bench_mujoco.py reports it; a test holds
its size): both runs from the same initial state and step, compared sample by sample.
"""

from __future__ import annotations

import math

import numpy as np

from analytic.config import AmapsConfig


def free_vs_ball(cfg: AmapsConfig, t_end_s: float, dt_s: float | None = None,
                 sample_dt_s: float | None = None, integrator: str = "RK4",
                 free_initial: str = "momentum",
                 checkpoints_s: tuple[float, ...] = (60.0, 300.0, 600.0, 900.0)) -> dict:
    """Run ``full`` and ``free`` side by side and report how much they differ.

    Returns maxima of |T_free - T_ball| / T0, |theta_free - theta_ball| (deg) and
    |alpha_free - alpha_ball| (rad) over the whole run and before the earlier of the two
    first separatrix crossings (after it the phases part), the energy lost fraction of
    each at the end, the first separatrix crossing of each, and the free model's
    mass-centre excursion and bus translation. A physical effect the paper ignores:
    reported, not asserted away. Both runs use the same step (the ball model's default
    unless dt_s is given). ``at_checkpoints``: T_free - T_ball (relative to T0) and
    theta_free - theta_ball (deg) at the sample nearest each checkpoint time.

    Conditioning (case K, RK4): the free model's first crossing time is ill-conditioned.
    Step halving leaves theta converged to 5e-10 rad up to 600 s, but the differences grow
    to 2e-3 rad by 900 s, and the crossing time moves between 1069 and 1100 s as dt goes
    from 6.25 to 1.56 ms (the ball model: 1124.04 to 1124.09 s). Compare the checkpoints
    and end statistics, not the free model's crossing time.
    """
    from amaps_mj.engines.mujoco_c import simulate
    from analytic.integrate import default_sample_dt

    sample_dt = default_sample_dt(cfg) if sample_dt_s is None else sample_dt_s
    ball = simulate(cfg, "full", integrator, dt_s, t_end_s=t_end_s, sample_dt_s=sample_dt)
    free = simulate(cfg, "free", integrator, ball.dt_s if dt_s is None else dt_s,
                    t_end_s=t_end_s, sample_dt_s=sample_dt, free_initial=free_initial)
    cb, cf = ball.columns, free.columns
    n = min(cb["t_s"].size, cf["t_s"].size)
    sb, sf = ball.summary(), free.summary()
    t0 = float(cb["T_J"][0])
    seps = [x for x in (sb["separatrix_time_s"], sf["separatrix_time_s"]) if x is not None]
    t_cut = min(seps) if seps else math.inf
    pre = cb["t_s"][:n] < t_cut

    def diffs(mask):
        return {
            "T_diff_max_rel": float(np.max(np.abs(cf["T_J"][:n][mask] - cb["T_J"][:n][mask]))
                                    / t0),
            "theta_diff_max_deg": float(np.degrees(np.max(np.abs(
                cf["theta_rad"][:n][mask] - cb["theta_rad"][:n][mask])))),
            "alpha_diff_max_rad": float(np.max(np.abs(cf["alpha_rad"][:n][mask]
                                                      - cb["alpha_rad"][:n][mask]))),
        }

    return {
        "t_end_s": float(cb["t_s"][n - 1]),
        "dt_s": ball.dt_s,
        "free_initial": free_initial,
        "T0_ball_J": t0,
        "T0_free_J": float(cf["T_J"][0]),
        "at_checkpoints": {
            f"{tc:g}": {"T_diff_rel": float((cf["T_J"][i] - cb["T_J"][i]) / t0),
                        "theta_diff_deg": float(np.degrees(cf["theta_rad"][i]
                                                           - cb["theta_rad"][i]))}
            for tc in checkpoints_s if tc <= cb["t_s"][n - 1]
            for i in [int(np.argmin(np.abs(cb["t_s"][:n] - tc)))]},
        "whole_run": diffs(np.ones(n, bool)),
        "before_first_crossing": diffs(pre),
        "energy_lost_fraction_ball": sb["energy_lost_fraction"],
        "energy_lost_fraction_free": sf["energy_lost_fraction"],
        "separatrix_time_ball_s": sb["separatrix_time_s"],
        "separatrix_time_free_s": sf["separatrix_time_s"],
        "h_drift_rel_free": sf["h_drift_rel"],
        "energy_balance_rel_free": sf["energy_balance_rel"],
        "com_excursion_max_m": free.extra_summary["com_excursion_max_m"],
        "bus_translation_max_m": free.extra_summary["bus_translation_max_m"],
        "bus_offset_max_m": free.extra_summary["bus_offset_max_m"],
    }
