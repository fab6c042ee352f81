"""The numbers of one sampled run: energy fractions, crossing, cycle-mean nu, bands.

Shared by the reports (``amaps_mj.reports.reproduce``) for the analytic and the MuJoCo
engines: the input is the common column contract of a run (SI), the output a flat,
JSON-ready dict whose keys carry their units (``_s``, ``_h``, ``_min``, ``_pct``,
``_deg``, ``_W``, ``_rad_s``). Definitions of theta, nu, the separatrix crossing, the final
sense and both energy measures: docs/model.md; the diagnostics themselves are
:mod:`analytic.diagnostics`.
"""

from __future__ import annotations

import math

import numpy as np

from analytic import diagnostics, paper

H = 3600.0
"""One hour, s."""
NU_MEAN_DONE_DEG = 10.0
"""Stabilization criterion: cycle-mean of nu (the angle between body z and its final
direction, docs/model.md §9.2) below 10 deg. The paper: 'the major portion of time for
spin axis transformation is required to reduce the mean value of theta to about 10 deg'
(its runs end on +z, where nu = theta); below it the slug model no longer holds
(docs/model.md), so later times are not claimed."""
EARLY_H = 3.0
"""Length of the detailed theta-envelope series (Fig. 8 analogue), h."""
CHECK_TIMES_MIN = (30.0, 80.0, 82.0)
"""Times of the paper's energy figures: Table 2 (30 min), Fig. 7 (80 min), case A's
extrapolation (82 min)."""


def _downsample(x: np.ndarray, n: int) -> np.ndarray:
    if x.size <= n:
        return x
    return x[np.linspace(0, x.size - 1, n).round().astype(int)]


def _r(x: np.ndarray, sig: int = 5) -> list[float]:
    """Figure data rounded to sig significant digits (keeps the JSON small)."""
    return [float(f"{v:.{sig}g}") for v in np.asarray(x, float)]


def run_metrics(cfg, c: dict, series: bool | str) -> dict:
    """The numbers of one run from its sampled columns (SI in, units as keyed out).

    ``cfg`` needs ``energy_final_J`` (T_final, J) and ``spin_rate_rad_s`` (w0, rad/s);
    ``c`` holds the engines' columns (``t_s``, ``T_J``, ``e_diss_J``, ``theta_rad``,
    ``hx/hy/hz_kg_m2_s``, ``alpha_rad``, ``alpha_dot_rad_s``, ``reynolds``), the samples
    in time order. Energy measures (docs/model.md): drop = (T0 - T)/T0 and lost =
    (T0 - T)/(T0 - T_final), in percent. The Blasius-band shares are time shares and,
    for the dissipation, shares of the energy dissipated between samples whose mean
    Rn lies outside the band. The late-stall numbers need 2 h of motion: mean power
    over the last hour against the largest 10-min mean power (on a 60 s grid), W.

    series: False, True (energy curves for the figures) or "cycles" (also the per-cycle
    theta envelope and mean)."""
    from scipy.signal import find_peaks

    t, energy, e_diss = c["t_s"], c["T_J"], c["e_diss_J"]
    theta = c["theta_rad"]
    h = np.column_stack([c["hx_kg_m2_s"], c["hy_kg_m2_s"], c["hz_kg_m2_s"]])
    adot, rn = c["alpha_dot_rad_s"], c["reynolds"]
    t0e, tf = float(energy[0]), float(cfg.energy_final_J)
    summ = diagnostics.summarize(t, h, energy, e_diss, adot, rn, tf)
    out = {"t_end_s": float(t[-1]), "t_end_h": float(t[-1]) / H, "T0_J": t0e, "T_final_J": tf,
           "theta0_deg": math.degrees(float(theta[0]))}
    for tm in CHECK_TIMES_MIN:
        if tm * 60.0 <= t[-1] * (1 + 1e-9):
            e = float(np.interp(tm * 60.0, t, energy))
            out[f"drop_{tm:g}min_pct"] = 100.0 * (t0e - e) / t0e
            out[f"lost_{tm:g}min_pct"] = 100.0 * (t0e - e) / (t0e - tf)
    for th in (6.0, 24.0):
        if th * H <= t[-1] * (1 + 1e-9):
            e = float(np.interp(th * H, t, energy))
            out[f"lost_{th:g}h_pct"] = 100.0 * (t0e - e) / (t0e - tf)
    lost = summ["energy_lost_fraction"]
    out["lost_end_pct"] = None if lost is None else 100.0 * lost
    t_sep = summ["separatrix_time_s"]
    out["t_sep_s"] = t_sep
    out["t_sep_h"] = None if t_sep is None else t_sep / H
    out["final_sense"] = summ["final_sense"]
    tmid, means = diagnostics.cycle_mean_nutation(t, theta)
    means_deg = np.degrees(means)
    # nu to the final direction; an undecided run is measured to the end of body z that
    # hz is on at its last sample (and says so in nu_sense_decided).
    nu_sense = summ["final_sense"] or ("+z" if h[-1, 2] > 0 else "-z")
    out["nu_sense"], out["nu_sense_decided"] = nu_sense, summ["final_sense"] is not None
    ntmid, nu_means = diagnostics.cycle_mean_nutation(t, diagnostics.nu_angle(theta, nu_sense))
    nu_deg = np.degrees(nu_means)
    below = np.nonzero(nu_deg < NU_MEAN_DONE_DEG)[0]
    out["t_nu10_h"] = float(ntmid[below[0]] / H) if below.size else None
    out["nu_mean_end_deg"] = float(nu_deg[-1]) if nu_means.size else None
    out["nu_mean_min_deg"] = float(nu_deg.min()) if nu_means.size else None
    # The end state at fixed times (runs of different lengths compared at the same time):
    # the cycle mean of nu interpolated between the cycles' mid times.
    for th in (6.0, 24.0):
        if th * H <= t[-1] * (1 + 1e-9):
            out[f"nu_mean_{th:g}h_deg"] = (float(np.interp(th * H, ntmid, nu_deg))
                                           if nu_means.size else None)
    out["energy_balance_rel"] = summ["energy_balance_rel"]
    out["h_drift_rel"] = summ["h_drift_rel"]
    out["reynolds_min"], out["reynolds_max"] = summ["reynolds_min"], summ["reynolds_max"]
    lo, hi = paper.BLASIUS_RN_RANGE
    for label, sel in (("run", slice(None)), ("30min", t <= 1800.0 + 1e-9)):
        band = diagnostics.blasius_outside_time(t[sel], rn[sel])
        span = float(t[sel][-1] - t[sel][0])
        out[f"rn_below_{label}_pct"] = 100.0 * band["below_s"] / span
        out[f"rn_above_{label}_pct"] = 100.0 * band["above_s"] / span
    # Dissipation-weighted share outside the band: where the energy actually goes.
    p = np.diff(e_diss)
    mid = 0.5 * (rn[1:] + rn[:-1])
    tot = float(p.sum())
    out["diss_below_rn_pct"] = 100.0 * float(p[mid <= lo].sum()) / tot if tot > 0 else None
    out["diss_above_rn_pct"] = 100.0 * float(p[mid >= hi].sum()) / tot if tot > 0 else None
    # Share of the first 30 min's dissipation done in the first 10 min (the start-up swing).
    if t[-1] >= 1800.0:
        e30 = float(np.interp(1800.0, t, e_diss))
        out["diss_first10_of_30min_pct"] = (100.0 * float(np.interp(600.0, t, e_diss)) / e30
                                            if e30 > 0 else None)
    # Start-up swing: the slug released at rest at alpha0, first 120 s.
    first = t <= 120.0
    out["startup_alpha_swing_deg"] = math.degrees(float(np.max(np.abs(
        c["alpha_rad"][first] - c["alpha_rad"][0]))))
    out["startup_adot_max_rad_s"] = float(np.max(np.abs(adot[first])))
    # Late dissipation (the 'stall'): mean power over the last hour vs the largest 10-min
    # mean power of the run, W.
    if t[-1] >= 2 * H:
        e_last = float(e_diss[-1] - np.interp(t[-1] - H, t, e_diss)) / H
        grid = np.arange(0.0, t[-1] - 600.0, 60.0)
        p10 = (np.interp(grid + 600.0, t, e_diss) - np.interp(grid, t, e_diss)) / 600.0
        out["power_last_hour_W"] = e_last
        out["power_peak_10min_W"] = float(p10.max())
        out["power_last_over_peak"] = e_last / float(p10.max()) if p10.max() > 0 else None
        late = t >= t[-1] - H
        out["adot_rms_last_hour_rad_s"] = float(np.sqrt(np.mean(adot[late] ** 2)))
        out["adot_rms_last_hour_over_w0"] = out["adot_rms_last_hour_rad_s"] / cfg.spin_rate_rad_s
        rem = float(energy[-1]) - tf
        out["remaining_time_at_last_rate_h"] = rem / e_last / H if e_last > 0 else None
    if series:
        tg = np.arange(0.0, min(82 * 60.0, t[-1]) + 1e-9, 60.0)
        eg = np.interp(tg, t, energy)
        mins, _ = find_peaks(-theta, prominence=math.radians(0.01))
        if mins.size >= 2:
            env_max = np.maximum.reduceat(theta, mins)[:-1]
            env_min = theta[mins[:-1]]
        else:
            env_max = env_min = np.empty(0)
        idx = _downsample(np.arange(tmid.size), 600)
        out["series"] = {
            "energy_t_s": tg, "energy_drop_pct": _r(100.0 * (t0e - eg) / t0e),
            "energy_lost_pct": _r(100.0 * (t0e - eg) / (t0e - tf))}
        if series == "cycles":
            early = np.nonzero(tmid <= EARLY_H * H)[0]
            ie = early[_downsample(np.arange(early.size), 600)] if early.size else early
            out["series"].update({
                "early_t_s": _r(tmid[ie]), "early_mean_deg": _r(means_deg[ie]),
                "early_max_deg": _r(np.degrees(env_max[ie])) if env_max.size else [],
                "early_min_deg": _r(np.degrees(env_min[ie])) if env_min.size else [],
                "cycle_t_s": _r(tmid[idx]), "cycle_mean_deg": _r(means_deg[idx]),
                "cycle_max_deg": _r(np.degrees(env_max[idx])) if env_max.size else [],
                "cycle_min_deg": _r(np.degrees(env_min[idx])) if env_min.size else []})
    return out
