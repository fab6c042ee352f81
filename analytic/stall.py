"""The stall after capture: power laws of the slug's drive in nu (docs/model.md §16).

After the capture the momentum circles body z, the ring's axis, at the angle nu
(docs/model.md §9.2). The slug is then driven only at second order in nu, so over a run's
late hours the per-block slug rms rate, the dissipated power and the rate of change of nu
follow power laws of nu:

    alpha'_rms ~ nu^a,   P ~ nu^b,   -dnu/dt ~ nu^c,

expected a = 2, b = 11/4 a = 5.5 (Blasius: P = K |alpha'|^(11/4), docs/model.md §3) and
c = b - 2 = 4.5 (the energy left to lose grows as nu^2). This module measures the blocks
of a sampled run (:func:`stall_blocks`), fits each law by least squares in log-log
(:func:`power_law_fit`: the regression's standard error of the exponent and a bootstrap
percentile interval over the blocks) and extrapolates the fitted -dnu/dt law to the time a
run would need to reach a given nu (:func:`time_to_nu_h`). Fitting and extrapolation are
numpy only; the nutation cycles are those of :func:`analytic.diagnostics.nutation_cycles`.

Units: nu in deg, dnu/dt in deg/h, power in W, slug rate in rad/s, times in h unless a
name ends in ``_s``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from analytic.errors import AmapsError

H = 3600.0
"""One hour, s."""
BLOCK_S = 1800.0
"""Length of one block of whole nutation cycles, s. Half an hour holds about a hundred
nutation cycles of case K after the capture (period about 16 s), enough for the slope of
nu within the block to average out the cycle-to-cycle scatter of the cycle means, and 18 h
of fit window still give 36 blocks for the bootstrap."""
N_BOOT = 2000
"""Bootstrap resamples: the 2.5 and 97.5 percentiles of 2000 resamples move by about
0.05 standard errors between seeds."""
LEVEL = 0.95
"""Level of the bootstrap percentile intervals."""
SEED = 20241
"""Seed of the bootstrap's generator (the report regenerates to the same numbers)."""


class StallError(AmapsError):
    """A stall fit that cannot be made from the data given (one line)."""


@dataclass(frozen=True)
class PowerLaw:
    """y = prefactor * x**exponent fitted by least squares on (log x, log y).

    ``se``: the regression's standard error of the exponent (residual scatter, n - 2
    degrees of freedom); ``lo``/``hi``: the bootstrap percentile interval of the exponent
    at ``level`` (resampling the (x, y) pairs with replacement); ``boot_*``: the
    resampled exponents and prefactors, for intervals of derived quantities."""

    exponent: float
    prefactor: float
    se: float
    lo: float
    hi: float
    n: int
    level: float
    boot_exponent: np.ndarray = field(repr=False)
    boot_prefactor: np.ndarray = field(repr=False)

    def __call__(self, x):
        return self.prefactor * np.asarray(x, float) ** self.exponent

    def as_dict(self) -> dict:
        """The JSON-ready numbers (no bootstrap arrays)."""
        return {"exponent": self.exponent, "prefactor": self.prefactor, "se": self.se,
                "lo": self.lo, "hi": self.hi, "n": self.n, "level": self.level}


def _ols(lx: np.ndarray, ly: np.ndarray) -> tuple[float, float, float]:
    """(slope, intercept, standard error of the slope) of ly on lx."""
    mx = lx.mean()
    dx = lx - mx
    sxx = float(dx @ dx)
    slope = float(dx @ (ly - ly.mean())) / sxx
    icpt = float(ly.mean() - slope * mx)
    res = ly - (icpt + slope * lx)
    dof = lx.size - 2
    se = math.sqrt(float(res @ res) / dof / sxx) if dof > 0 else math.nan
    return slope, icpt, se


def power_law_fit(x, y, *, n_boot: int = N_BOOT, level: float = LEVEL,
                  seed: int = SEED) -> PowerLaw:
    """Fit y = prefactor * x**exponent (x, y > 0) by ordinary least squares in log-log.

    The interval is the bootstrap percentile interval of the exponent (pairs resampled
    with replacement, ``n_boot`` times, numpy's default generator seeded with ``seed``);
    resamples whose x are all equal are drawn again. Every resample is the same OLS as the
    fit (vectorized over the resamples)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if x.shape != y.shape or x.ndim != 1:
        raise StallError("power_law_fit needs two 1-d arrays of the same length")
    if x.size < 3:
        raise StallError(f"power_law_fit needs at least 3 points, got {x.size}")
    if not (np.all(x > 0) and np.all(y > 0) and np.all(np.isfinite(x * y))):
        raise StallError("power_law_fit needs finite positive x and y")
    lx, ly = np.log(x), np.log(y)
    if np.ptp(lx) == 0.0:
        raise StallError("power_law_fit needs at least two distinct x")
    slope, icpt, se = _ols(lx, ly)
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, x.size, (n_boot, x.size))
    bad = np.ptp(lx[idx], axis=1) == 0.0
    while bad.any():  # a resample with one distinct x has no slope: draw it again
        idx[bad] = rng.integers(0, x.size, (int(bad.sum()), x.size))
        bad = np.ptp(lx[idx], axis=1) == 0.0
    bx, by = lx[idx], ly[idx]
    dx = bx - bx.mean(axis=1, keepdims=True)
    bs = (dx * (by - by.mean(axis=1, keepdims=True))).sum(axis=1) / (dx * dx).sum(axis=1)
    bi = by.mean(axis=1) - bs * bx.mean(axis=1)
    q = 100.0 * (1.0 - level) / 2.0
    lo, hi = np.percentile(bs, [q, 100.0 - q]) if n_boot else (math.nan, math.nan)
    return PowerLaw(slope, math.exp(icpt), se, float(lo), float(hi), int(x.size), level,
                    bs, np.exp(bi))


def stall_blocks(t_s, nu_rad, alpha_dot_rad_s, e_diss_J, t_from_s: float, t_to_s: float,
                 block_s: float = BLOCK_S, energy_left_J=None) -> dict:
    """Per block of whole nutation cycles in [t_from_s, t_to_s] (cycles between minima of
    nu, :func:`analytic.diagnostics.nutation_cycles`; consecutive cycles grouped into
    blocks of ``block_s`` s by their mid times): the block's mid time (``t_h``), time-mean
    nu (``nu_deg``), rms slug rate (``adot_rms_rad_s``), mean dissipated power
    (``power_W`` = the rise of E_diss over the block / its length) and, given
    ``energy_left_J`` (T - T_final per sample), its time mean (``energy_left_J``). Arrays
    of equal length; means are trapezoidal time averages over the block's cycles."""
    from analytic.diagnostics import nutation_cycles

    t = np.asarray(t_s, float)
    sel = np.nonzero((t >= t_from_s) & (t <= t_to_s))[0]
    if sel.size < 3:
        raise StallError(f"no samples in the stall window {t_from_s / H:.3g} to "
                         f"{t_to_s / H:.3g} h")
    t = t[sel]
    nu = np.degrees(np.asarray(nu_rad, float)[sel])
    ed = np.asarray(e_diss_J, float)[sel]
    m = nutation_cycles(np.radians(nu))
    if m.size < 3:
        raise StallError("fewer than two nutation cycles in the stall window")
    dt = np.diff(t)

    def cum(x):
        return np.concatenate(([0.0], np.cumsum(0.5 * (x[1:] + x[:-1]) * dt)))

    cums = {"nu_deg": cum(nu), "adot2": cum(np.asarray(alpha_dot_rad_s, float)[sel] ** 2)}
    if energy_left_J is not None:
        cums["energy_left_J"] = cum(np.asarray(energy_left_J, float)[sel])
    c_mid = 0.5 * (t[m[:-1]] + t[m[1:]])
    block = np.floor((c_mid - t[0]) / block_s).astype(int)
    out: dict = {k: [] for k in ("t_h", "nu_deg", "adot_rms_rad_s", "power_W", "n_cycles",
                                 *(("energy_left_J",) if energy_left_J is not None else ()))}
    for b in np.unique(block):
        k = np.nonzero(block == b)[0]
        i0, i1 = m[k[0]], m[k[-1] + 1]
        span = t[i1] - t[i0]

        def mean(key, i0=i0, i1=i1, span=span):
            return (cums[key][i1] - cums[key][i0]) / span

        out["t_h"].append(0.5 * (t[i0] + t[i1]) / H)
        out["nu_deg"].append(mean("nu_deg"))
        out["adot_rms_rad_s"].append(math.sqrt(mean("adot2")))
        out["power_W"].append((ed[i1] - ed[i0]) / span)
        out["n_cycles"].append(int(k.size))
        if energy_left_J is not None:
            out["energy_left_J"].append(mean("energy_left_J"))
    return {k: np.asarray(v) for k, v in out.items()}


def block_rate(t_h, x):
    """(x at the midpoints, dx/dt per hour) from consecutive block means: central
    differences between neighbouring blocks, the rate assigned to the mean of the two."""
    t_h, x = np.asarray(t_h, float), np.asarray(x, float)
    return 0.5 * (x[1:] + x[:-1]), np.diff(x) / np.diff(t_h)


def time_to_nu_h(law: PowerLaw, nu_now_deg: float, nu_target_deg: float):
    """Time, h, for nu to fall from nu_now_deg to nu_target_deg under the fitted law
    -dnu/dt = prefactor * nu**exponent (deg/h; ``law`` a fit of -dnu/dt against nu):

        t = (nu_target^(1-c) - nu_now^(1-c)) / (k (c - 1))    (c != 1)
        t = ln(nu_now / nu_target) / k                          (c = 1)

    Returns (t, lo, hi): the value at the fit and the bootstrap percentile interval at the
    fit's level (each resample's law integrated the same way)."""
    if not nu_now_deg > nu_target_deg > 0.0:
        raise StallError(f"time_to_nu_h needs nu_now > nu_target > 0, got {nu_now_deg} "
                         f"and {nu_target_deg}")

    def t_of(k, c):
        k, c = np.asarray(k, float), np.asarray(c, float)
        one = np.isclose(c, 1.0, rtol=0.0, atol=1e-12)
        cc = np.where(one, 2.0, c)
        gen = (nu_target_deg ** (1.0 - cc) - nu_now_deg ** (1.0 - cc)) / (k * (cc - 1.0))
        return np.where(one, np.log(nu_now_deg / nu_target_deg) / k, gen)

    t = float(t_of(law.prefactor, law.exponent))
    q = 100.0 * (1.0 - law.level) / 2.0
    tb = t_of(law.boot_prefactor, law.boot_exponent)
    lo, hi = np.percentile(tb, [q, 100.0 - q]) if tb.size else (math.nan, math.nan)
    return t, float(lo), float(hi)


WINDOW_H = (6.0, 24.0)
"""The fit window, h: the late hours of the reports' 24 h analytic runs, where every case
that has crossed by then has settled on its final side."""
SETTLE_H = 1.0
"""A window starts no earlier than this long after the last zero of hz (the momentum's
last passage over the separatrix), h: the first hour after the capture still carries the
crossing's transient."""
MIN_WINDOW_H = 6.0
"""Shortest window fitted, h (12 blocks): below it the exponents' intervals are too wide
to say anything."""


MIN_BLOCKS = 4
"""Fewest blocks fitted: three rates between neighbouring blocks, one degree of freedom
left for the standard error of each law."""
SMALL_NU_EXPONENT = 2 * 11 / 4 - 1
"""The exponent of -dnu/dt in the limit nu -> 0 with Blasius friction (docs/model.md §16):
alpha'_rms ~ nu^2, P = K |alpha'|^(11/4) ~ nu^5.5 and T - T_final ~ nu^2, so
-dnu/dt = P / (d(T - T_final)/dnu) ~ nu^4.5."""


EXPECTED_SMALL_NU = {"adot_rms": 2.0, "power": 2.0 * 11 / 4, "dnu_dt": SMALL_NU_EXPONENT,
                     "energy_slope": 1.0}
"""The exponents of the four laws of :func:`stall_fit` in the limit nu -> 0 with Blasius
friction (docs/model.md §16)."""


def stall_fit(t_s, h_body, theta_rad, alpha_dot_rad_s, e_diss_J, energy_J,
              energy_final_J: float, *, window_h=WINDOW_H, settle_h: float = SETTLE_H,
              min_window_h: float = MIN_WINDOW_H, nu_target_deg: float = 10.0,
              block_s: float = BLOCK_S, small_nu_exponent: float = SMALL_NU_EXPONENT) -> dict:
    """The stall laws of one sampled run (module docstring), as a JSON-ready dict.

    The window is [max(window_h[0], last zero of hz after the first crossing + settle_h),
    min(window_h[1], end)], h; the run must have crossed (a zero of hy) and the window be
    at least min_window_h long, else ``{"fitted": False, "reason": ...}``. nu is measured
    to the end of body z on the side of hz at the last sample.

    Laws against the blocks' nu (each :meth:`PowerLaw.as_dict`): ``adot_rms`` (rad/s),
    ``power`` (W), ``dnu_dt`` (-dnu/dt, deg/h, from neighbouring blocks) and
    ``energy_slope`` (d(T - T_final)/dnu, J/deg, from neighbouring blocks). The energy
    identity dT/dt = -P gives -dnu/dt = P / (d(T - T_final)/dnu), so the exponents close
    as dnu_dt = power - energy_slope (``dnu_dt_closure_exponent``). Extrapolation from the
    last block to nu_target_deg, h from t = 0: with the fitted -dnu/dt law
    (``t_to_target_h``, bootstrap interval ``_lo_h``/``_hi_h``) and with the small-nu
    exponent through the fitted rate at the last block (``t_to_target_small_nu_h``)."""
    from analytic.diagnostics import nu_angle, zero_crossings

    t = np.asarray(t_s, float)
    h = np.asarray(h_body, float)
    hy0 = zero_crossings(t, h[:, 1])
    if hy0.size == 0:
        return {"fitted": False, "reason": "no separatrix crossing"}
    hz0 = zero_crossings(t, h[:, 2])
    hz0 = hz0[hz0 >= hy0[0]]
    t_capture = float(hz0[-1]) if hz0.size else float(hy0[0])
    start = max(window_h[0] * H, t_capture + settle_h * H)
    stop = min(window_h[1] * H, float(t[-1]))
    base = {"t_capture_h": t_capture / H, "window_h": [start / H, stop / H],
            "nu_target_deg": nu_target_deg, "block_s": block_s,
            "small_nu_exponent": small_nu_exponent}
    if stop - start < min_window_h * H:
        return {"fitted": False, "reason": f"window shorter than {min_window_h:g} h", **base}
    sense = "+z" if h[-1, 2] > 0 else "-z"
    nu = nu_angle(theta_rad, sense)
    try:
        b = stall_blocks(t, nu, alpha_dot_rad_s, e_diss_J, start, stop, block_s,
                         energy_left_J=np.asarray(energy_J, float) - energy_final_J)
    except StallError as e:
        return {"fitted": False, "reason": str(e), **base}
    if b["t_h"].size < MIN_BLOCKS:
        return {"fitted": False, "reason": f"fewer than {MIN_BLOCKS} blocks", **base}
    nu_mid, dnu = block_rate(b["t_h"], b["nu_deg"])
    _, dg = block_rate(b["t_h"], b["energy_left_J"])
    if np.any(dnu >= 0.0) or np.any(dg >= 0.0):
        return {"fitted": False, "reason": "nu or the energy does not fall between every "
                "two blocks", **base}
    laws = {"adot_rms": power_law_fit(b["nu_deg"], b["adot_rms_rad_s"]),
            "power": power_law_fit(b["nu_deg"], b["power_W"]),
            "dnu_dt": power_law_fit(nu_mid, -dnu),
            "energy_slope": power_law_fit(nu_mid, dg / dnu)}
    nu_end = float(b["nu_deg"][-1])
    out = {"fitted": True, **base, "sense": sense, "n_blocks": int(b["t_h"].size),
           "nu_start_deg": float(b["nu_deg"][0]), "nu_end_deg": nu_end,
           "t_end_h": float(b["t_h"][-1]),
           **{k: v.as_dict() for k, v in laws.items()},
           "dnu_dt_closure_exponent": laws["power"].exponent
           - laws["energy_slope"].exponent}
    if nu_end > nu_target_deg:
        law = laws["dnu_dt"]
        dt, lo, hi = time_to_nu_h(law, nu_end, nu_target_deg)
        rate_end = float(law(nu_end))
        c = small_nu_exponent
        small = PowerLaw(c, rate_end / nu_end ** c, 0.0, c, c, 1, law.level,
                         np.empty(0), np.empty(0))
        out.update(t_to_target_h=out["t_end_h"] + dt, t_to_target_lo_h=out["t_end_h"] + lo,
                   t_to_target_hi_h=out["t_end_h"] + hi,
                   t_to_target_small_nu_h=out["t_end_h"]
                   + time_to_nu_h(small, nu_end, nu_target_deg)[0])
    return out
