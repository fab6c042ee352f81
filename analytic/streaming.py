"""Bounded-memory versions of a run's summary and time grid, for runs of any length.

:class:`StreamingSummary` is fed the blocks of sample columns either engine produces
(the keys of :func:`analytic.integrate.sample_columns`, SI units) and keeps only what
:func:`analytic.diagnostics.summarize` needs: first and last values, running maxima
and minima, the first zero of hy, the counts of the final-sense rule, the Blasius band
times as running sums and the prominent minima of theta for the last cycle mean.
``result()`` returns the dict of ``summarize`` (same keys, same definitions: see
:mod:`analytic.diagnostics` and docs/model.md, definitions of theta, separatrix
crossing and final sense). Block boundaries change nothing: each block is joined to
the last sample of the one before, so a zero of hy (or hz) between two blocks is found.

:class:`SampleGrid` is the analytic engine's sample-time grid ``dt * k`` (k = 0, 1, ...,
and t_end appended when it is not on the grid) without the array: times of any index
range and the engine's chunks, bitwise equal to the whole-grid construction.

Exactness (what the tests check):

- t_end, samples, T0, T_end, theta_end, the maxima and minima, the separatrix time, the
  final sense: equal bit for bit (the same floating-point operations on the same
  numbers; the crossing interpolation uses the two samples on either side of the zero
  whichever block they came in).
- theta_mean_end_deg: equal bit for bit. The cumulative trapezoid integral of theta is
  continued sequentially from block to block, as numpy's ``cumsum`` runs along the whole
  array, and the prominence test of ``scipy.signal.find_peaks`` is reproduced exactly
  (a peak of -theta qualifies when fl(x_peak - max(left_min, right_min)) >= 0.01 deg,
  the left and right minima taken up to the nearest higher sample or the ends).
- blasius_band_time_s: the same time steps fall in each band, but ``summarize`` adds
  them pairwise over the whole run and this class adds each block's (``math.fsum``, exact
  then rounded) into a compensated running sum: the two differ by the rounding of a sum of
  N positive terms, at most about (log2 N + 2) eps times the total (pairwise bound).

Memory: a fixed number of floats plus (a) the stack of peaks of -theta that may still
bound the prominence of a later peak, pruned whenever a dip of at least the prominence
threshold makes the older ones irrelevant (one nutation cycle's worth in a damping run;
it grows by at most one entry per cycle only while the oscillation of theta stays under
0.01 deg and drifts one way), (b) peaks whose right side is still open (one or two), and
(c) the samples of a run of exactly equal theta values (one or two in real runs).
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np

from analytic import diagnostics, paper
from analytic.config import ConfigError

DEFAULT_PROMINENCE_RAD = math.radians(0.01)
"""The prominence threshold of :func:`analytic.diagnostics.cycle_mean_nutation`, rad."""

_H_KEYS = ("hx_kg_m2_s", "hy_kg_m2_s", "hz_kg_m2_s")


def _max(a, b):
    """np.max semantics for a running maximum (NaN propagates)."""
    return b if a is None else float(np.maximum(a, b))


def _min(a, b):
    return b if a is None else float(np.minimum(a, b))


class _CompensatedSum:
    """Neumaier's compensated sum of floats (error about 2 eps of the total)."""

    def __init__(self):
        self.s = 0.0
        self.c = 0.0

    def add(self, x: float) -> None:
        s = self.s + x
        if abs(self.s) >= abs(x):
            self.c += (self.s - s) + x
        else:
            self.c += (x - s) + self.s
        self.s = s

    @property
    def value(self) -> float:
        return self.s + self.c


class ProminentMinima:
    """The last two minima of theta that ``find_peaks(-theta, prominence=P)`` keeps.

    Fed blocks of (t (s), theta (rad), cum (rad s), the cumulative trapezoid integral of
    theta from t = 0 at each sample), it keeps, for the two latest qualified minima, their
    time and cum at the minimum's sample (the middle sample, rounded down, of a run of
    equal values, as find_peaks). :meth:`last_cycle_mean` is then the last value of
    :func:`analytic.diagnostics.cycle_mean_nutation`, rad.

    The signal is handled as runs of equal values of x = -theta; a run is a peak when the
    runs on both sides are lower (so the first and the last run never are). Its prominence
    is x_peak - max(left_min, right_min), each minimum taken from the peak to the nearest
    higher sample (or the end). Left minima come from a stack of earlier peaks with the
    minimum of x after each; right minima from the samples that follow the peak.
    """

    def __init__(self, prominence_rad: float = DEFAULT_PROMINENCE_RAD):
        self.p = float(prominence_rad)
        self._n = 0  # samples seen (global index of the next sample)
        # The open (last, maybe unfinished) run of equal x: value, first index, t and cum.
        self._run_v: float | None = None
        self._run_a = 0
        self._run_t = np.empty(0)
        self._run_c = np.empty(0)
        self._prev_v: float | None = None  # value of the finished run before the open one
        # Stack of [x_peak, min of x after it]; the bottom entry is the signal's start
        # (x = +inf) or, once pruned, a floor that makes every left side long enough.
        self._stack: list[list[float]] = [[math.inf, math.inf]]
        self._floor_ok = False
        self._pending: list[list] = []  # [x_peak, right_min, index, t, cum]
        self._qualified: list[tuple[int, float, float]] = []  # last two (index, t, cum)
        self.max_stack = 1

    def update(self, t: np.ndarray, theta: np.ndarray, cum: np.ndarray) -> None:
        x = -np.asarray(theta, float)
        t = np.asarray(t, float)
        cum = np.asarray(cum, float)
        if x.size == 0:
            return
        a0 = self._n if self._run_v is None else self._run_a
        self._n += x.size
        if self._run_v is not None:
            x = np.concatenate((np.full(self._run_t.size, self._run_v), x))
            t = np.concatenate((self._run_t, t))
            cum = np.concatenate((self._run_c, cum))
        starts = np.concatenate(([0], np.nonzero(x[1:] != x[:-1])[0] + 1))
        vals = x[starts]
        # The last run stays open: it may go on in the next block.
        last = int(starts[-1])
        self._run_v, self._run_a = float(vals[-1]), a0 + last
        self._run_t, self._run_c = t[last:].copy(), cum[last:].copy()
        m = starts.size - 1  # finished runs
        if m == 0:
            return
        ends = starts[1:] - 1
        fin = vals[:m]
        prev = np.concatenate(([np.nan if self._prev_v is None else self._prev_v], vals[:m - 1]))
        nxt = vals[1:m + 1]
        is_peak = (prev < fin) & (nxt < fin)  # NaN prev (no run before) is never a peak
        self._prev_v = float(fin[-1])
        self._advance_pending(fin, 0)
        peaks = np.nonzero(is_peak)[0]
        done = 0  # finished runs folded into the stack so far
        for j in peaks:
            if j > done:  # the runs between the previous peak and this one
                self._stack[-1][1] = min(self._stack[-1][1], float(fin[done:j].min()))
            v = float(fin[j])
            left_ok = self._push(v)
            done = j + 1
            if left_ok:
                mid = (int(starts[j]) + int(ends[j])) // 2
                self._pending.append([v, v, a0 + mid, float(t[mid]), float(cum[mid])])
                self._advance_pending(fin, j + 1, only_last=True)
        if done < m:
            self._stack[-1][1] = min(self._stack[-1][1], float(fin[done:m].min()))

    def _push(self, v: float) -> bool:
        """Find the left minimum of a new peak of height v, push it; True if its left
        side reaches the prominence."""
        st = self._stack
        left = v
        while len(st) > 1 and st[-1][0] <= v:
            val, seg = st.pop()
            left = min(left, val, seg)
        left = min(left, st[-1][1])
        ok = (self._floor_ok and len(st) == 1) or (v - left) >= self.p
        st[-1][1] = left
        st.append([v, math.inf])
        # Prune: any later peak that reaches below this one is at least v high and its
        # left side contains the dip below (v - left >= p): it passes the left test.
        if len(st) > 2 and (v - st[-2][1]) >= self.p:
            self._stack = [[math.inf, math.inf], st[-1]]
            self._floor_ok = True
        elif len(st) == 2 and not self._floor_ok and (v - st[0][1]) >= self.p:
            self._floor_ok = True
        self.max_stack = max(self.max_stack, len(self._stack))
        return ok

    def _advance_pending(self, fin: np.ndarray, start: int, only_last: bool = False) -> None:
        """Carry the right-side search of the open peaks over finished runs fin[start:]."""
        seg = fin[start:]
        if seg.size == 0 or not self._pending:
            return
        keep = []
        todo = self._pending[-1:] if only_last else self._pending
        for pk in todo:
            v, rmin = pk[0], pk[1]
            higher = np.nonzero(seg > v)[0]
            stop = int(higher[0]) if higher.size else seg.size
            run_min = np.minimum.accumulate(np.concatenate(([rmin], seg[:stop])))
            ok = np.nonzero((v - run_min) >= self.p)[0]
            if ok.size:
                self._qualify(pk)
            elif higher.size == 0:
                pk[1] = float(run_min[-1])
                keep.append(pk)
        self._pending = (self._pending[:-1] + keep) if only_last else keep

    def _qualify(self, pk) -> None:
        self._qualified.append((pk[2], pk[3], pk[4]))
        self._qualified.sort()
        del self._qualified[:-2]

    def last_minima(self) -> list[tuple[int, float, float]]:
        """(index, t (s), cum (rad s)) of the last two qualified minima of the stream so far,
        counting the last run (the signal's end) in the right sides still open."""
        quals = list(self._qualified)
        if self._run_v is not None:
            for v, rmin, idx, t, c in self._pending:
                if self._run_v <= v and (v - min(rmin, self._run_v)) >= self.p:
                    quals.append((idx, t, c))
        return sorted(quals)[-2:]

    def last_cycle_mean(self) -> float | None:
        """The trapezoidal mean of theta over the last complete cycle, rad, or None."""
        q = self.last_minima()
        if len(q) < 2:
            return None
        (_, t0, c0), (_, t1, c1) = q
        return (c1 - c0) / (t1 - t0)


class StreamingSummary:
    """:func:`analytic.diagnostics.summarize` over a run fed in blocks, in bounded memory.

    Args:
        energy_final_J: T_final, the kinetic energy of the final major-axis spin, J
            (``AmapsConfig.energy_final_J``).
        decide_cycles: nutation cycles of the final-sense rule (diagnostics.DECIDE_CYCLES).
        band: the Blasius band of Reynolds numbers (paper.BLASIUS_RN_RANGE).

    ``update(columns)`` takes one block (dict of equal-length arrays with at least t_s,
    hx/hy/hz_kg_m2_s, T_J, e_diss_J, alpha_dot_rad_s, reynolds; SI); ``result()`` returns
    the summary dict of everything fed so far (it may be called at any time).
    """

    def __init__(self, energy_final_J: float, decide_cycles: int = diagnostics.DECIDE_CYCLES,
                 band=paper.BLASIUS_RN_RANGE,
                 min_prominence_rad: float = DEFAULT_PROMINENCE_RAD):
        self.energy_final_J = float(energy_final_J)
        self.needed = 2 * int(decide_cycles)
        self.band = band
        self.samples = 0
        self._last: dict | None = None  # last sample: t, hy, hz, reynolds, theta, cum
        self._t0_energy: float | None = None
        self._hmag0: float | None = None
        self._h_dev_max = None
        self._bal_max = None
        self._adot_max = None
        self._re_min = None
        self._re_max = None
        self._energy_end = None
        self._theta_end = None
        # Separatrix and final sense (diagnostics.final_sense, streamed).
        self.t_sep: float | None = None
        self._last_hz_zero: float | None = None  # last zero of hz (any time)
        self._last_hz_after: float | None = None  # last zero of hz at or after t_sep
        self._count = 0
        self._hz_end = None
        self._bands = [_CompensatedSum(), _CompensatedSum(), _CompensatedSum()]
        self.minima = ProminentMinima(min_prominence_rad)

    def update(self, cols: dict) -> None:
        """Add one block of samples (the engines' column dict, SI)."""
        t = np.asarray(cols["t_s"], float)
        n = t.size
        if n == 0:
            return
        h = np.column_stack([np.asarray(cols[k], float) for k in _H_KEYS])
        energy = np.asarray(cols["T_J"], float)
        e_diss = np.asarray(cols["e_diss_J"], float)
        adot = np.asarray(cols["alpha_dot_rad_s"], float)
        re = np.asarray(cols["reynolds"], float)
        theta = diagnostics.nutation_angle(h)
        hmag = np.linalg.norm(h, axis=1)
        if self._t0_energy is None:
            self._t0_energy = float(energy[0])
            self._hmag0 = float(hmag[0])
        t0e, hm0 = self._t0_energy, self._hmag0
        self._h_dev_max = _max(self._h_dev_max, float(np.max(np.abs(hmag - hm0))))
        self._bal_max = _max(self._bal_max, float(np.max(np.abs(energy + e_diss - t0e))))
        self._adot_max = _max(self._adot_max, float(np.max(np.abs(adot))))
        self._re_min = _min(self._re_min, float(np.min(re)))
        self._re_max = _max(self._re_max, float(np.max(re)))
        self._energy_end = float(energy[-1])
        self._theta_end = float(theta[-1])
        self._hz_end = float(h[-1, 2])

        # Join to the last sample of the previous block: pairs (k-1, k) across the seam.
        lp = self._last
        if lp is not None:
            tt = np.concatenate(([lp["t"]], t))
            hy = np.concatenate(([lp["hy"]], h[:, 1]))
            hz = np.concatenate(([lp["hz"]], h[:, 2]))
            ree = np.concatenate(([lp["re"]], re))
            th = np.concatenate(([lp["theta"]], theta))
            c_prev = lp["cum"]
        else:
            tt, hy, hz, ree, th, c_prev = t, h[:, 1], h[:, 2], re, theta, None
        self._crossings(tt, hy, hz)
        self._band_times(tt, ree)
        if tt.size > 1:
            terms = 0.5 * (th[1:] + th[:-1]) * np.diff(tt)
            start = 0.0 if c_prev is None else c_prev
            cum = np.cumsum(np.concatenate(([start], terms)))
            if c_prev is not None:
                cum = cum[1:]
        else:
            cum = np.zeros(1)
        self.minima.update(t, theta, cum)
        self._last = {"t": float(t[-1]), "hy": float(h[-1, 1]), "hz": float(h[-1, 2]),
                      "re": float(re[-1]), "theta": float(theta[-1]), "cum": float(cum[-1])}
        self.samples += n

    def _crossings(self, t, hy, hz) -> None:
        """diagnostics.separatrix_time and final_sense's counts, one block at a time."""
        if t.size < 2:
            return
        hy_z = diagnostics.zero_crossings(t, hy)
        hz_z = diagnostics.zero_crossings(t, hz)
        if self.t_sep is None:
            if hy_z.size == 0:
                if hz_z.size:
                    self._last_hz_zero = float(hz_z[-1])
                return
            self.t_sep = float(hy_z[0])
            # A zero of hz of an earlier block can only tie with t_sep at the seam.
            if self._last_hz_zero is not None and self._last_hz_zero >= self.t_sep:
                self._last_hz_after = self._last_hz_zero
        if hz_z.size:
            self._last_hz_zero = float(hz_z[-1])
        after = hz_z[hz_z >= self.t_sep]
        if after.size:
            self._last_hz_after = float(after[-1])
            self._count = int(np.count_nonzero(hy_z > self._last_hz_after))
        elif self._last_hz_after is not None:
            self._count += int(np.count_nonzero(hy_z > self._last_hz_after))
        else:
            self._count += int(np.count_nonzero(hy_z >= self.t_sep))

    def _band_times(self, t, re) -> None:
        if t.size < 2:
            return
        dt = np.diff(t)
        mid = 0.5 * (re[1:] + re[:-1])
        lo, hi = self.band
        for acc, mask in zip(self._bands, (mid <= lo, (mid > lo) & (mid < hi), mid >= hi),
                             strict=True):
            acc.add(math.fsum(dt[mask]))

    @property
    def final_sense(self) -> str | None:
        """'+z', '-z' or None by diagnostics.final_sense's rule on the samples so far."""
        if self.t_sep is None or self._count < self.needed:
            return None
        return "+z" if self._hz_end > 0 else "-z"

    def result(self) -> dict:
        """The summary dict of diagnostics.summarize (same keys and units)."""
        if self.samples == 0:
            raise ValueError("no samples fed to the summary")
        t0e = self._t0_energy
        e_end = self._energy_end
        ef = self.energy_final_J
        mean = self.minima.last_cycle_mean()
        below, inside, above = (float(b.value) for b in self._bands)
        return {
            "t_end_s": self._last["t"],
            "samples": int(self.samples),
            "T0_J": t0e,
            "T_end_J": e_end,
            "T_final_J": ef,
            "energy_drop_fraction": (t0e - e_end) / t0e,
            "energy_lost_fraction": diagnostics.energy_lost_fraction(t0e, e_end, ef),
            "theta_end_deg": math.degrees(self._theta_end),
            "theta_mean_end_deg": math.degrees(mean) if mean is not None else None,
            **diagnostics.end_nu(self._theta_end, mean, self.final_sense, self._hz_end),
            "separatrix_time_s": self.t_sep,
            "final_sense": self.final_sense,
            "h_drift_rel": float(self._h_dev_max / self._hmag0),
            "energy_balance_rel": float(self._bal_max / t0e),
            "alpha_dot_max_rad_s": self._adot_max,
            "reynolds_min": self._re_min,
            "reynolds_max": self._re_max,
            "blasius_band_time_s": {"below_s": below, "inside_s": inside, "above_s": above},
        }


# ----------------------------------------------------------------------- the time grid
class SampleGrid:
    """The sample times t_k = dt * k, k = 0 .. n_grid - 1, then t_end if not on the grid, s.

    Bitwise the array ``analytic.integrate`` builds (``dt * np.arange(n_total)`` with
    n_total = floor(t_end / dt + 1e-9) + 1, t_end appended when the last grid time is
    short of it by more than 1e-9 t_end), computed only for the indices asked for.
    """

    def __init__(self, t_end_s: float, dt_s: float):
        t_end_s, dt_s = float(t_end_s), float(dt_s)
        if not (t_end_s > 0.0 and math.isfinite(t_end_s)):
            raise ConfigError(f"run length must be positive, got {t_end_s!r} s")
        if not (dt_s > 0.0 and math.isfinite(dt_s)):
            raise ConfigError(f"sample interval must be positive, got {dt_s!r} s")
        n = math.floor(t_end_s / dt_s + 1e-9) + 1
        if n >= 2 ** 53:
            raise ConfigError(f"{t_end_s:g} s sampled every {dt_s:g} s is more samples "
                              "than float64 time stamps can tell apart")
        self.t_end_s, self.dt_s, self.n_grid = t_end_s, dt_s, n
        last = dt_s * float(n - 1)
        self.appended = bool(last < t_end_s - 1e-9 * t_end_s)
        self.n = n + 1 if self.appended else n
        """Number of sample times."""

    def times(self, i0: int, i1: int) -> np.ndarray:
        """t_all[i0:i1] (0 <= i0 <= i1 <= n), s."""
        i0, i1 = max(0, int(i0)), min(self.n, int(i1))
        if i1 <= i0:
            return np.empty(0)
        g1 = min(i1, self.n_grid)
        out = self.dt_s * np.arange(i0, g1) if g1 > i0 else np.empty(0)
        if self.appended and i1 == self.n:
            out = np.append(out, self.t_end_s)
        return out

    def count_le(self, x: float) -> int:
        """The number of sample times <= x: ``np.searchsorted(t_all, x, side="right")``."""
        dt, n = self.dt_s, self.n_grid
        if not x >= 0.0:
            return 0
        k = min(n - 1, math.floor(x / dt))  # a guess within one or two of the answer
        while k + 1 < n and dt * float(k + 1) <= x:
            k += 1
        while k >= 0 and dt * float(k) > x:
            k -= 1
        count = k + 1
        if self.appended and count == n and self.t_end_s <= x:
            count += 1
        return count

    def chunks(self, chunk_s: float) -> Iterator[tuple[float, float, np.ndarray]]:
        """(t_a, t_b, t_eval) of each chunk, as ``analytic.integrate.integrate`` walks them.

        Chunk boundaries are the multiples of chunk_s (and t_end); t_eval are the samples
        after t_a up to t_b (with t_b moved onto the last of them); a stretch with no
        sample joins the next one.
        """
        i0, t_a, k = 0, 0.0, 0
        while i0 < self.n - 1:
            k += 1
            t_b = min(k * chunk_s, self.t_end_s)
            i1 = self.count_le(t_b + 1e-9 * max(1.0, t_b))
            t_eval = self.times(i0 + 1, i1)
            if t_eval.size == 0:
                # Skip the empty stretches at once (a chunk far shorter than the sampling
                # interval would otherwise loop once per chunk): jump to the last multiple
                # of chunk_s that still has no sample (the same chunks as stepping).
                t_n = float(self.times(i0 + 1, i0 + 2)[0])
                k_jump = math.floor(t_n / chunk_s) - 1
                t_j = k_jump * chunk_s
                if k_jump > k and t_j + 1e-9 * max(1.0, t_j) < t_n:
                    k = k_jump
                continue
            t_b = float(t_eval[-1])
            yield t_a, t_b, t_eval
            i0, t_a = i1 - 1, t_b
