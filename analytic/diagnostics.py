"""Diagnostics of a sampled run, shared by the analytic and the MuJoCo engines.

Inputs are sampled time series in SI (body-frame angular momentum, kinetic
energy, dissipated energy, slug rate); outputs are the quantities the paper and
the testbed talk about: nutation theta, energy fractions, conservation errors,
Reynolds-number range, the first separatrix crossing and the final sense.

Definitions (stated once, used everywhere):

- theta = arccos(hz / |h|): the angle between body z (major axis) and H.
- Separatrix crossing: before it, h circles the minor axis (body y) in body
  axes, so hy keeps its sign while hz changes sign every cycle; after it, h
  circles +z or -z, so hz keeps its sign and hy changes sign. The first
  crossing time ``t_sep`` is the first zero of hy (linear interpolation between
  samples).
- Final sense: the sign of hz ("+z" if body z, the major axis, ends along +H,
  the intended orientation; "-z" reversed), decided only once hz has kept that
  sign through ``2 * DECIDE_CYCLES`` zeros of hy (10 full nutation cycles on one
  side of the separatrix) since its own last zero; otherwise undecided (None).
  One cycle is not enough: in Monte Carlo runs of cases J and K the momentum
  went back over the separatrix after up to 2.5 cycles on one side (see
  amaps_mj/ambiguity and reports/ambiguity). :class:`SenseDecider` applies the
  same rule to a run as it streams and stops it once decided.
- nu, the angle between body z and its final direction: theta for a final sense
  "+z", 180 deg - theta for "-z" (:func:`nu_angle`); every time to stabilize and every
  final nutation is stated in nu, so a run that ends reversed reaches "stabilized" too.
  As a run streams, the final sense is not known yet: from the first separatrix
  crossing on, :class:`NuMonitor` uses nu relative to the end of body z that hz is on,
  min(theta, 180 deg - theta) (:func:`side_nu_angle`), which equals nu from the last
  zero of hz on (docs/model.md §9.2).
- Cycle-mean nutation: the mean of theta (or nu) over each nutation cycle, the cycles
  delimited by successive local minima (prominence above ``min_prominence_rad``),
  assigned to the cycle's mid time.
"""

from __future__ import annotations

import math

import numpy as np

from analytic import paper

DECIDE_CYCLES = 10
"""Full nutation cycles on one side of the separatrix (two zeros of hy each) that
decide the final sense."""


def nutation_angle(h_body: np.ndarray) -> np.ndarray:
    """theta = arccos(hz/|h|), rad, for an (N, 3) array of body-frame momenta."""
    mag = np.linalg.norm(h_body, axis=-1)
    return np.arccos(np.clip(h_body[..., 2] / mag, -1.0, 1.0))


def nu_angle(theta_rad: np.ndarray, sense: str) -> np.ndarray:
    """nu, rad: theta for the final sense '+z', pi - theta for '-z' (docs/model.md §9.2)."""
    if sense not in ("+z", "-z"):
        raise ValueError(f"sense must be '+z' or '-z', got {sense!r}")
    theta = np.asarray(theta_rad, float)
    return theta if sense == "+z" else np.pi - theta


def side_nu_angle(theta_rad: np.ndarray) -> np.ndarray:
    """min(theta, pi - theta) = arccos(|hz|/|h|), rad: nu relative to the end of body z
    on the side of hz (docs/model.md §9.2, streaming rule)."""
    theta = np.asarray(theta_rad, float)
    return np.minimum(theta, np.pi - theta)


def zero_crossings(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Times where the sampled x changes sign, linearly interpolated, s (t and x of one
    length; ValueError naming them otherwise)."""
    t, x = np.asarray(t, float), np.asarray(x, float)
    if t.ndim != 1 or t.shape != x.shape:
        raise ValueError(f"t and x must be 1-D arrays of one length, got shapes {t.shape} "
                         f"and {x.shape}")
    s = np.signbit(x)
    idx = np.nonzero(s[1:] != s[:-1])[0]
    if idx.size == 0:
        return np.empty(0)
    x0, x1 = x[idx], x[idx + 1]
    frac = x0 / (x0 - x1)
    return t[idx] + frac * (t[idx + 1] - t[idx])


def separatrix_time(t: np.ndarray, h_body: np.ndarray) -> float | None:
    """First zero of hy (the run's first passage to the major-axis side), s, or None.
    ``h_body`` (N, 3) for the N times ``t`` (ValueError naming them otherwise)."""
    t, h_body = np.asarray(t, float), np.asarray(h_body, float)
    if t.ndim != 1 or h_body.shape != (t.size, 3):
        raise ValueError(f"h_body must be (N, 3) for the N times t (1-D), got shapes "
                         f"{t.shape} and {h_body.shape}")
    z = zero_crossings(t, h_body[:, 1])
    return float(z[0]) if z.size else None


def final_sense(t: np.ndarray, h_body: np.ndarray,
                cycles: int | None = None) -> str | None:
    """'+z', '-z' or None (undecided) at the end of a run: see the module docstring."""
    needed = 2 * (DECIDE_CYCLES if cycles is None else cycles)
    t_sep = separatrix_time(t, h_body)
    if t_sep is None:
        return None
    hy_zeros = zero_crossings(t, h_body[:, 1])
    hz_zeros = zero_crossings(t, h_body[:, 2])
    hz_after = hz_zeros[hz_zeros >= t_sep]
    # The count of hy zeros since the crossing, reset at every later zero of hz.
    if hz_after.size:
        count = np.count_nonzero(hy_zeros > hz_after[-1])
    else:
        count = np.count_nonzero(hy_zeros >= t_sep)
    if count < needed:
        return None
    return "+z" if h_body[-1, 2] > 0 else "-z"


class SenseDecider:
    """Decides the final sense as a run streams in (the rule of the module docstring).

    ``update(columns)`` takes each new block of samples (keys t_s, hy_kg_m2_s,
    hz_kg_m2_s) and returns True once the sense is decided: an ``on_chunk`` early
    stop for either engine.
    """

    def __init__(self, decide_cycles: int = DECIDE_CYCLES):
        self.needed = 2 * decide_cycles
        self.t_sep: float | None = None
        self.sense: str | None = None
        self.t_decided: float | None = None
        self.hz_crossings_after_sep = 0
        self._count = 0
        self._last: tuple[float, float, float] | None = None
        self.t_last = 0.0

    def update(self, cols: dict) -> bool:
        t = np.asarray(cols["t_s"], float)
        hy = np.asarray(cols["hy_kg_m2_s"], float)
        hz = np.asarray(cols["hz_kg_m2_s"], float)
        if self._last is not None:
            t = np.concatenate(([self._last[0]], t))
            hy = np.concatenate(([self._last[1]], hy))
            hz = np.concatenate(([self._last[2]], hz))
        if t.size:
            self._last = (float(t[-1]), float(hy[-1]), float(hz[-1]))
            self.t_last = float(t[-1])
        if self.sense is not None or t.size < 2:
            return self.sense is not None
        sy, sz = np.signbit(hy), np.signbit(hz)
        # Only samples where hy or hz changes sign do anything: visit those alone.
        for k in (np.flatnonzero((sy[1:] != sy[:-1]) | (sz[1:] != sz[:-1])) + 1).tolist():
            cy, cz = sy[k] != sy[k - 1], sz[k] != sz[k - 1]
            if cy and self.t_sep is None:
                frac = hy[k - 1] / (hy[k - 1] - hy[k])
                self.t_sep = float(t[k - 1] + frac * (t[k] - t[k - 1]))
            if self.t_sep is None:
                continue
            if cz:
                self._count = 0
                self.hz_crossings_after_sep += 1
            if cy:
                self._count += 1
                if self._count >= self.needed:
                    self.sense = "-z" if sz[k] else "+z"
                    self.t_decided = float(t[k])
                    return True
        return False


def end_nu(theta_end_rad: float, theta_mean_end_rad: float | None, sense: str | None,
           hz_end: float) -> dict:
    """The final nutation in nu (docs/model.md §9.2, finished-run rule): nu at the last
    sample and the last cycle mean of nu, deg, measured to the final sense, or, when it
    is undecided, to the end of body z that hz is on at the last sample (``nu_sense``)."""
    side = sense or ("+z" if hz_end > 0 else "-z")
    return {"nu_sense": side,
            "nu_end_deg": math.degrees(float(nu_angle(theta_end_rad, side))),
            "nu_mean_end_deg": (None if theta_mean_end_rad is None else
                                math.degrees(float(nu_angle(theta_mean_end_rad, side))))}


def nutation_cycles(theta: np.ndarray,
                    min_prominence_rad: float = math.radians(0.01)) -> np.ndarray:
    """Sample indices of the local minima of theta (prominence above min_prominence_rad)
    that delimit the nutation cycles (docs/model.md §9.5), increasing."""
    from scipy.signal import find_peaks

    minima, _ = find_peaks(-np.asarray(theta, float), prominence=min_prominence_rad)
    return minima


def cycle_mean_nutation(t: np.ndarray, theta: np.ndarray,
                        min_prominence_rad: float = math.radians(0.01)):
    """(t_mid, mean theta) per nutation cycle, cycles between local minima of theta
    (:func:`nutation_cycles`).

    The mean is the trapezoidal time average of theta over the cycle, rad.
    Returns two empty arrays if fewer than two minima are found.
    """
    minima = nutation_cycles(theta, min_prominence_rad)
    if minima.size < 2:
        return np.empty(0), np.empty(0)
    # Cumulative trapezoid integral of theta, then differences between minima.
    cum = np.concatenate(([0.0], np.cumsum(0.5 * (theta[1:] + theta[:-1]) * np.diff(t))))
    t0, t1 = t[minima[:-1]], t[minima[1:]]
    means = (cum[minima[1:]] - cum[minima[:-1]]) / (t1 - t0)
    return 0.5 * (t0 + t1), means


def blasius_outside_time(t: np.ndarray, reynolds: np.ndarray,
                         band=paper.BLASIUS_RN_RANGE) -> dict:
    """Time spent below, inside and above the Blasius band 2000 < Rn < 1e5, s."""
    dt = np.diff(t)
    mid = 0.5 * (reynolds[1:] + reynolds[:-1])
    lo, hi = band
    return {
        "below_s": float(dt[mid <= lo].sum()),
        "inside_s": float(dt[(mid > lo) & (mid < hi)].sum()),
        "above_s": float(dt[mid >= hi].sum()),
    }


def energy_lost_fraction(t0_J: float, t_J: float, t_final_J: float) -> float | None:
    """(T0 - T)/(T0 - T_final), or None (not determined) when there is no energy to lose:
    T0 - T_final at most 1e-12 T0 (the rounding of the two energies), as when the run
    starts in pure spin about the major axis (theta0 = 0 or 180 deg)."""
    room = t0_J - t_final_J
    if not room > 1e-12 * abs(t0_J):
        return None
    return (t0_J - t_J) / room


def summarize(t, h_body, energy_J, e_diss_J, alpha_dot, reynolds, energy_final_J) -> dict:
    """The run summary common to both engines (keys of ``simulate --json``).

    energy_drop_fraction = (T0 - T)/T0 at the end; energy_lost_fraction =
    (T0 - T)/(T0 - T_final) (None with nothing to lose: :func:`energy_lost_fraction`);
    h_drift_rel = max ||h(t)| - |h(0)|| / |h(0)|;
    energy_balance_rel = max |T + E_dissipated - T0| / T0.
    """
    t = np.asarray(t)
    h_body = np.asarray(h_body)
    energy_J = np.asarray(energy_J)
    e_diss_J = np.asarray(e_diss_J)
    theta = nutation_angle(h_body)
    hmag = np.linalg.norm(h_body, axis=1)
    t0_energy = float(energy_J[0])
    tm, means = cycle_mean_nutation(t, theta)
    outside = blasius_outside_time(t, np.asarray(reynolds))
    sense = final_sense(t, h_body)
    return {
        "t_end_s": float(t[-1]),
        "samples": int(t.size),
        "T0_J": t0_energy,
        "T_end_J": float(energy_J[-1]),
        "T_final_J": float(energy_final_J),
        "energy_drop_fraction": (t0_energy - float(energy_J[-1])) / t0_energy,
        "energy_lost_fraction": energy_lost_fraction(t0_energy, float(energy_J[-1]),
                                                     float(energy_final_J)),
        "theta_end_deg": math.degrees(float(theta[-1])),
        "theta_mean_end_deg": math.degrees(float(means[-1])) if means.size else None,
        **end_nu(float(theta[-1]), float(means[-1]) if means.size else None, sense,
                 float(h_body[-1, 2])),
        "separatrix_time_s": separatrix_time(t, h_body),
        "final_sense": sense,
        "h_drift_rel": float(np.max(np.abs(hmag - hmag[0])) / hmag[0]),
        "energy_balance_rel": float(np.max(np.abs(energy_J + e_diss_J - t0_energy)) / t0_energy),
        "alpha_dot_max_rad_s": float(np.max(np.abs(alpha_dot))),
        "reynolds_min": float(np.min(reynolds)),
        "reynolds_max": float(np.max(reynolds)),
        "blasius_band_time_s": outside,
    }


class CycleMeanMonitor:
    """Follows the cycle-mean nutation of a run as blocks of samples arrive.

    ``update(t, theta)`` appends samples and returns the latest complete cycle
    mean (rad) or None; only the last few cycles are kept, so memory stays
    bounded on long runs.
    """

    def __init__(self, keep_s: float):
        self.keep_s = keep_s
        self._t = np.empty(0)
        self._theta = np.empty(0)
        self.latest: float | None = None

    def update(self, t: np.ndarray, theta: np.ndarray) -> float | None:
        self._t = np.concatenate((self._t, t))
        self._theta = np.concatenate((self._theta, theta))
        if self._t.size and self._t[-1] - self._t[0] > 2 * self.keep_s:
            keep = self._t >= self._t[-1] - self.keep_s
            self._t, self._theta = self._t[keep], self._theta[keep]
        _, means = cycle_mean_nutation(self._t, self._theta)
        if means.size:
            self.latest = float(means[-1])
        return self.latest


class NuMonitor:
    """The cycle-mean of nu as a run streams in (the ``--until-nutation`` stop).

    ``update(t, theta, hy)`` takes each new block of samples (s, rad, kg m^2/s) and
    returns the latest complete cycle mean of nu (rad) or None. Rule (docs/model.md
    §9.2): nothing is returned before the first separatrix crossing t_sep (the first
    zero of hy, as :func:`separatrix_time`, the block boundary included); from t_sep on
    nu = min(theta, pi - theta) (:func:`side_nu_angle`), the angle to the end of body z
    that hz is on, and only cycles that start at or after t_sep count. Once hz keeps its
    sign this is nu for that final sense exactly; for a run that ends on +z it is the
    cycle-mean of theta after t_sep.
    """

    def __init__(self, keep_s: float):
        self._cycles = CycleMeanMonitor(keep_s)
        self.t_sep: float | None = None
        self._last: tuple[float, float] | None = None

    @property
    def latest(self) -> float | None:
        return self._cycles.latest

    def update(self, t: np.ndarray, theta: np.ndarray, hy: np.ndarray) -> float | None:
        t = np.asarray(t, float)
        theta = np.asarray(theta, float)
        hy = np.asarray(hy, float)
        if self.t_sep is None:
            tt, yy = t, hy
            if self._last is not None:
                tt = np.concatenate(([self._last[0]], t))
                yy = np.concatenate(([self._last[1]], hy))
            if t.size:
                self._last = (float(t[-1]), float(hy[-1]))
            z = zero_crossings(tt, yy)
            if z.size == 0:
                return None
            self.t_sep = float(z[0])
        after = t >= self.t_sep
        return self._cycles.update(t[after], side_nu_angle(theta[after]))
