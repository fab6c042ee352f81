"""analytic.streaming against the whole-array constructions it replaces.

The references are the batch functions themselves (diagnostics.summarize on the
concatenated arrays, scipy.signal.find_peaks, the time grid of analytic.integrate
rebuilt here as it is written there): the streaming code is a different algorithm for the
same definitions, so agreement is the test.
"""

import math

import numpy as np
import pytest
from scipy.signal import find_peaks

from analytic import diagnostics as dg
from analytic import integrate
from analytic.config import ConfigError, case_config
from analytic.streaming import ProminentMinima, SampleGrid, StreamingSummary

EPS = np.finfo(float).eps

# Real runs of the analytic engine: K crosses the separatrix and ends +z, J ends -z,
# H does not cross but visits all three Blasius bands, the rotor run crosses undecided.
RUNS = {
    "K": (lambda: case_config("K"), 30.0),
    "J": (lambda: case_config("J"), 45.0),
    "H": (lambda: case_config("H"), 10.0),
    "K-rotor": (lambda: case_config("K", rotor_momentum_kg_m2_s=500.0), 25.0),
}


@pytest.fixture(scope="module")
def runs():
    out = {}
    for name, (make, minutes) in RUNS.items():
        cfg = make()
        out[name] = (cfg, integrate.integrate(cfg, "full", t_end_s=60.0 * minutes))
    return out


def _cuts(c, rng):
    """Block boundaries: random sizes (1 to 900 samples), a stretch of size-1 blocks, and
    cuts right after the last sample before each zero of hy and of hz (the zero then lies
    between two blocks)."""
    n = c["t_s"].size
    cuts = set(np.cumsum(rng.integers(1, 900, size=n // 20)).tolist())
    cuts.update(range(100, 160))  # blocks of one sample
    for key in ("hy_kg_m2_s", "hz_kg_m2_s"):
        s = np.signbit(c[key])
        cuts.update((np.nonzero(s[1:] != s[:-1])[0] + 1).tolist())
    return [*sorted(x for x in cuts if 0 < x < n), n]


def _feed(cfg, c, cuts):
    ss = StreamingSummary(cfg.energy_final_J)
    a = 0
    for b in cuts:
        ss.update({k: v[a:b] for k, v in c.items()})
        a = b
    return ss


@pytest.mark.parametrize("name", list(RUNS))
def test_streaming_summary_equals_summarize(runs, name, rng):
    cfg, tr = runs[name]
    ref = tr.summary()
    c = tr.columns
    got = _feed(cfg, c, _cuts(c, rng)).result()
    assert set(got) == set(ref)
    # Everything but the band times is the same floating-point arithmetic on the same
    # numbers (module docstring): equal bit for bit, including the interpolated
    # separatrix time and the last cycle mean.
    for key in ref:
        if key != "blasius_band_time_s":
            assert got[key] == ref[key], key
    # Band times: the same steps in each band, summed in another order. A sum of N
    # positive terms rounds by at most (log2 N + 2) eps of the total in pairwise order
    # (summarize) and about 2 eps in the compensated sum here.
    n = c["t_s"].size
    tol = (math.log2(n) + 4) * EPS * ref["t_end_s"]
    for key, val in ref["blasius_band_time_s"].items():
        assert got["blasius_band_time_s"][key] == pytest.approx(val, rel=0, abs=tol), key


def test_the_runs_exercise_every_branch(runs):
    """Guards the test above against vacuous agreement (None == None everywhere)."""
    senses = {name: tr.summary()["final_sense"] for name, (_, tr) in runs.items()}
    assert senses["K"] == "+z" and senses["J"] == "-z" and senses["K-rotor"] is None
    assert runs["H"][1].summary()["separatrix_time_s"] is None
    bands = runs["H"][1].summary()["blasius_band_time_s"]
    assert all(v > 0 for v in bands.values())


def test_zero_of_hy_between_two_blocks_is_found(runs):
    cfg, tr = runs["K"]
    c = tr.columns
    s = np.signbit(c["hy_kg_m2_s"])
    k = int(np.nonzero(s[1:] != s[:-1])[0][0])  # zero between samples k and k + 1
    ss = _feed(cfg, c, [k + 1, c["t_s"].size])
    assert ss.result()["separatrix_time_s"] == tr.summary()["separatrix_time_s"]
    assert c["t_s"][k] < ss.t_sep < c["t_s"][k + 1]


def test_result_midway_is_the_summary_of_the_samples_so_far(runs, rng):
    cfg, tr = runs["K"]
    c = tr.columns
    half = c["t_s"].size // 2
    ss = _feed(cfg, c, [300, 301, half])
    ref = dg.summarize(c["t_s"][:half], tr.y[:half, 0:3], c["T_J"][:half],
                       c["e_diss_J"][:half], c["alpha_dot_rad_s"][:half],
                       c["reynolds"][:half], cfg.energy_final_J)
    got = ss.result()
    assert {k: got[k] for k in ref if k != "blasius_band_time_s"} == \
        {k: ref[k] for k in ref if k != "blasius_band_time_s"}


def _signals(rng, trial, n):
    kind = trial % 3
    if kind == 0:  # coarse random walk: many plateaus and ties
        return np.round(rng.normal(size=n).cumsum()) * 0.5
    if kind == 1:  # four levels: plateaus, equal peaks, long flat stretches
        return rng.integers(0, 4, size=n).astype(float)
    k = np.arange(n)  # a damped, drifting oscillation, rounded (the nutation's shape)
    x = np.sin(k * rng.uniform(0.1, 1.0)) * np.exp(-k * rng.uniform(0.0, 0.05))
    return np.round(x + k * rng.uniform(-0.02, 0.02), int(rng.integers(1, 4)))


def test_prominent_minima_agree_with_find_peaks(rng):
    """Synthetic signals built to have plateaus, equal peaks, peaks at block edges and
    prominences at the threshold; blocks of 1 to 50 samples."""
    for trial in range(600):
        n = int(rng.integers(1, 250))
        theta = _signals(rng, trial, n)
        prom = float(rng.choice([1e-3, 0.3, 0.5, 1.0]))
        t = 0.7 * np.arange(n)
        cum = np.concatenate(([0.0], np.cumsum(0.5 * (theta[1:] + theta[:-1]) * np.diff(t))))
        minima, _ = find_peaks(-theta, prominence=prom)
        pm = ProminentMinima(prom)
        a = 0
        while a < n:
            b = min(n, a + int(rng.choice([1, 1, 2, 3, 7, 50])))
            pm.update(t[a:b], theta[a:b], cum[a:b])
            a = b
        assert [m[0] for m in pm.last_minima()] == minima[-2:].tolist(), trial
        ref_t, ref_mean = dg.cycle_mean_nutation(t, theta, prom)
        got = pm.last_cycle_mean()
        assert (got is None) == (ref_mean.size == 0)
        if got is not None:
            assert got == ref_mean[-1]


def test_prominence_stack_stays_small_on_a_damping_run(runs):
    cfg, tr = runs["K"]
    ss = _feed(cfg, tr.columns, [*range(50, tr.t.size, 50), tr.t.size])
    # A dip of more than 0.01 deg every nutation cycle prunes the stack (module docstring).
    assert ss.minima.max_stack <= 4


# ------------------------------------------------------------------------ the grid
def _grid_as_integrate_builds_it(t_end_s, dt):
    n_total = math.floor(t_end_s / dt + 1e-9) + 1
    t_all = dt * np.arange(n_total)
    if t_all[-1] < t_end_s - 1e-9 * t_end_s:
        t_all = np.append(t_all, t_end_s)
    return t_all


def _chunks_as_integrate_walks_them(t_all, t_end_s, chunk_s):
    out = []
    i0, t_a, k = 0, 0.0, 0
    while i0 < t_all.size - 1:
        k += 1
        t_b = min(k * chunk_s, t_end_s)
        i1 = int(np.searchsorted(t_all, t_b + 1e-9 * max(1.0, t_b), side="right"))
        t_eval = t_all[i0 + 1:i1]
        if t_eval.size == 0:
            continue
        t_b = float(t_eval[-1])
        out.append((t_a, t_b, t_eval))
        i0, t_a = i1 - 1, t_b
    return out


GRIDS = [  # (t_end, dt, chunk): on and off the grid, chunks finer than the sampling
    (1800.0, integrate.default_sample_dt(case_config("K")), 600.0),
    (1800.0, 0.1, 600.0),
    (1000.3, 0.1, 60.0),
    (7.0, 3.0, 1.0),
    (86400.0, integrate.default_sample_dt(case_config("H")), 600.0),
    (100.0, 1.0 / 3.0, 7.3),
    (0.5, 2.0, 600.0),
]


@pytest.mark.parametrize(("t_end", "dt", "chunk"), GRIDS)
def test_sample_grid_is_bitwise_the_integrate_grid(t_end, dt, chunk, rng):
    ref = _grid_as_integrate_builds_it(t_end, dt)
    grid = SampleGrid(t_end, dt)
    assert grid.n == ref.size
    assert np.array_equal(grid.times(0, grid.n), ref)
    for _ in range(20):
        i0, i1 = sorted(rng.integers(0, ref.size + 1, size=2).tolist())
        assert np.array_equal(grid.times(i0, i1), ref[i0:i1])
    for x in np.concatenate((ref[rng.integers(0, ref.size, 20)], rng.uniform(-1, t_end + 1, 20),
                             [t_end, t_end * (1 + 1e-9)])):
        assert grid.count_le(float(x)) == int(np.searchsorted(ref, x, side="right"))
    want = _chunks_as_integrate_walks_them(ref, t_end, chunk)
    got = list(grid.chunks(chunk))
    assert len(got) == len(want)
    for (a0, b0, e0), (a1, b1, e1) in zip(want, got, strict=True):
        assert (a0, b0) == (a1, b1)
        assert np.array_equal(e0, e1)


def test_sample_grid_of_a_very_long_run_allocates_nothing_up_front():
    grid = SampleGrid(6e7, 0.3)  # --minutes 1e6: 2e8 samples, 1.6 GB as one array
    assert grid.n == math.floor(6e7 / 0.3 + 1e-9) + 1 + (1 if grid.appended else 0)
    assert grid.times(grid.n - 2, grid.n)[-1] == pytest.approx(6e7)


@pytest.mark.parametrize(("t_end", "dt"), [(0.0, 1.0), (math.inf, 1.0), (10.0, 0.0),
                                           (10.0, math.nan), (1e300, 1.0)])
def test_sample_grid_refuses_bad_input(t_end, dt):
    with pytest.raises(ConfigError):
        SampleGrid(t_end, dt)
