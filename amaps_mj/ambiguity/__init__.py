"""The final-spin ambiguity: Monte Carlo sweeps of the final sense, with statistics.

Past the first separatrix crossing the major axis (body z) ends along +H or -H, and
which one depends on the last digits of the initial state and of the integration
(spec 5, the paper's "ambiguity"). A single run proves nothing; this module runs
many and counts.

Decision rule (:class:`analytic.diagnostics.SenseDecider`, shared with ``simulate``)
-----------------------------------------------------------------------------------
After the first zero of hy (the first separatrix crossing, ``t_sep``) the run is
followed chunk by chunk. Every zero of hz (the momentum passing back over the
separatrix to the other side) resets a counter; every zero of hy (one half nutation
cycle about +z or -z) increments it. The sense is *decided* as sign(hz) once the
counter reaches ``2 * decide_cycles`` (default 10 full cycles on one side), and the
run stops there. One cycle is not enough: on 500 runs of cases J and K (no rotor,
random tilt direction and slug angle, followed to 5 h) the momentum went back over
the separatrix after up to 2 full cycles on one side (4 hy zeros), and a one-cycle
decision disagreed with the sign of hz at 5 h in 2 runs of 120; no run that had kept
its side for 10 cycles ever left it (the shortest final stretch held 557 hy zeros).
With the rotor (h_r/|H| = 0.3 and 0.36, 150 runs each of case K to 5 h) the longest
excursion was 2.5 cycles (5 hy zeros) and the shortest final stretch 393 hy zeros.
So 10 cycles is 4 to 5 times the longest excursion seen. Not decided by the time cap
(default 5 h of motion, the transfer to apogee: an undecided run there is a failed
mission) the run is *undecided*: counted, never dropped. P(+z) is plus_z / n with
undecided runs counted as not +z (the conservative reading for "is the sense
certain"); the fraction among decided runs is reported beside it.

Reproducibility
---------------
Run i of a sweep draws its initial condition from
``numpy.random.default_rng(SeedSequence(seed, spawn_key=(i,)))`` (exactly the i-th
child of ``SeedSequence(seed).spawn``), the varied parameters in a fixed canonical
order, so results depend neither on the worker count, nor on the order runs finish,
nor on N (a larger N extends a sweep). Each run is deterministic (fixed chunking:
the analytic integrator restarts every ``chunk_s`` of motion).

Streaming and resume
--------------------
A sweep is identified by a key (a hash of everything that defines its runs except
N). Each finished run is appended, as one JSON line, to ``DIR/runs-<key>.jsonl``
(flushed at once); an interrupted sweep started again skips the indices already in
the file (a line cut off by the interruption is ignored and that run redone).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from amaps_mj.reports.common import pyplot, savefig
from analytic.config import AmapsConfig
from analytic.diagnostics import DECIDE_CYCLES, SenseDecider
from analytic.errors import AmapsError

Z95 = 1.959963984540054
"""The 97.5 % quantile of the standard normal (two-sided 95 %)."""

CAP_S_DEFAULT = 5.0 * 3600.0
"""Time cap, s of motion: the transfer to apogee (spec 1, about 5 h)."""
DECIDE_CYCLES_DEFAULT = DECIDE_CYCLES
"""Full nutation cycles on one side (2 hy zeros each) that decide the sense."""
ANALYTIC_CHUNK_S = 150.0
"""Chunk of the analytic integration (restart point and decision latency), s."""
SAMPLES_PER_SPIN = 8
"""Sampling: 8 per initial spin period 2 pi/w0. The shortest nutation period (about
the minor axis, 1.43 spin periods for these moments) still gets 11 samples, so no
zero of hy or hz is missed; the analytic samples come from dense output and the
MuJoCo ones every k steps, so the sampling does not change the trajectory."""

ENGINES = ("analytic", "mujoco")
MODELS = {"analytic": ("full", "paper"), "mujoco": ("full", "free")}


# ------------------------------------------------------------------ parameters to vary
@dataclass(frozen=True)
class VaryParam:
    """A parameter of the initial condition that a sweep draws uniformly in [lo, hi]."""

    name: str
    field: str
    lo: float
    hi: float
    unit: str  # 'deg' (stored as rad in the config) or 'rad/s'

    def to_field(self, value: float) -> float:
        return math.radians(value) if self.unit == "deg" else value


# Canonical order (the draw order), name -> (config field, default range, unit).
VARY_DEFAULTS: dict[str, tuple[str, float, float, str]] = {
    "tilt-direction": ("tilt_direction_rad", 0.0, 360.0, "deg"),
    "theta0": ("theta0_rad", 80.0, 89.5, "deg"),
    "alpha0": ("alpha0_rad", 0.0, 360.0, "deg"),
    "alpha-dot0": ("alpha_dot0_rad_s", -0.05, 0.05, "rad/s"),
}


def parse_vary(text: str | Iterable[str]) -> tuple[VaryParam, ...]:
    """Parse ``tilt-direction,theta0=85:89,...`` (ranges in deg, or rad/s for alpha-dot0)."""
    items = [s.strip() for s in (text.split(",") if isinstance(text, str) else text)]
    items = [s for s in items if s]
    if not items:
        raise AmapsError("--vary needs at least one parameter; choose from "
                         + ", ".join(VARY_DEFAULTS))
    out: dict[str, VaryParam] = {}
    for item in items:
        name, _, rng = item.partition("=")
        name = name.strip().lower().replace("_", "-")
        if name not in VARY_DEFAULTS:
            raise AmapsError(f"unknown parameter to vary {name!r}; choose from "
                             + ", ".join(VARY_DEFAULTS))
        fld, lo, hi, unit = VARY_DEFAULTS[name]
        if rng:
            try:
                a, b = (float(x) for x in rng.split(":"))
            except ValueError:
                raise AmapsError(f"--vary {item!r}: give a range as NAME=LOW:HIGH") from None
            if not (math.isfinite(a) and math.isfinite(b) and a <= b):
                raise AmapsError(f"--vary {item!r}: need finite LOW <= HIGH")
            lo, hi = a, b
        out[name] = VaryParam(name, fld, lo, hi, unit)
    return tuple(out[n] for n in VARY_DEFAULTS if n in out)


# ------------------------------------------------------------------------- the sweep spec
@dataclass(frozen=True)
class SweepSpec:
    """Everything that defines the runs of a sweep except their number."""

    cfg: AmapsConfig
    engine: str = "analytic"
    model: str = "full"
    vary: tuple[VaryParam, ...] = ()
    seed: int = 0
    rotor_fraction: float = 0.0
    """h_r / |H| of the gyrostat rotor (analytic: h_r added to hz; MuJoCo: the rotor hinge
    body of :func:`amaps_mj.model_builder.build_spec`, present only when h_r > 0)."""
    cap_s: float = CAP_S_DEFAULT
    decide_cycles: int = DECIDE_CYCLES_DEFAULT
    rtol: float = 1e-10
    integrator: str = "RK4"
    dt_s: float | None = None
    inertia: str = "paper"
    grid: tuple[tuple[str, tuple[float, ...]], ...] | None = None
    """Instead of random draws: a product grid ((name, values), (name, values)), run i
    the i-th point in row-major order (first name slowest)."""

    def validate(self) -> None:
        if self.engine not in ENGINES:
            raise AmapsError(f"unknown engine {self.engine!r}; choose analytic or mujoco")
        if self.model not in MODELS[self.engine]:
            raise AmapsError(f"--model {self.model!r} is not a model of the {self.engine} "
                             f"engine; choose one of {', '.join(MODELS[self.engine])}")
        if not (math.isfinite(self.rotor_fraction) and 0.0 <= self.rotor_fraction < 1.0):
            raise AmapsError(f"--rotor-fraction must lie in [0, 1), got {self.rotor_fraction!r}")
        if self.rotor_fraction > 0.0 and self.engine == "mujoco" and self.inertia != "paper":
            raise AmapsError("the MuJoCo rotor is built with --inertia paper only")
        if not (math.isfinite(self.cap_s) and self.cap_s > 0.0):
            raise AmapsError(f"the time cap must be positive, got {self.cap_s!r} s")
        if self.decide_cycles < 1:
            raise AmapsError(f"--decide-cycles must be at least 1, got {self.decide_cycles}")
        if not self.vary and not self.grid:
            raise AmapsError("nothing varies: give --vary")

    def key(self) -> str:
        """A short hash of the spec (the name of its results file)."""
        d = self.describe()
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:12]

    def describe(self) -> dict:
        return {
            "config_toml": self.cfg.to_toml(), "case": self.cfg.name,
            "engine": self.engine, "model": self.model,
            "vary": [dataclasses.asdict(v) for v in self.vary], "seed": self.seed,
            "rotor_fraction": self.rotor_fraction, "cap_s": self.cap_s,
            "decide_cycles": self.decide_cycles,
            "rtol": self.rtol if self.engine == "analytic" else None,
            "integrator": self.integrator if self.engine == "mujoco" else None,
            "dt_s": self.dt_s if self.engine == "mujoco" else None,
            "inertia": self.inertia if self.engine == "mujoco" else None,
            "grid": [[n, list(v)] for n, v in self.grid] if self.grid else None,
            "chunk_s": ANALYTIC_CHUNK_S if self.engine == "analytic" else None,
            "samples_per_spin": SAMPLES_PER_SPIN,
        }

    # -------------------------------------------------------------- initial conditions
    def grid_size(self) -> int:
        return math.prod(len(v) for _, v in self.grid) if self.grid else 0

    def params(self, i: int) -> dict[str, float]:
        """The varied parameters of run i (deg, or rad/s), reproducible from the seed."""
        if self.grid:
            (nx, xs), (ny, ys) = self.grid
            return {nx: float(xs[i // len(ys)]), ny: float(ys[i % len(ys)])}
        rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(i,)))
        return {v.name: float(rng.uniform(v.lo, v.hi)) for v in self.vary}

    def run_config(self, i: int) -> AmapsConfig:
        p = self.params(i)
        changes = {VARY_DEFAULTS[n][0]: (math.radians(x) if VARY_DEFAULTS[n][3] == "deg"
                                         else x) for n, x in p.items()}
        changes["rotor_momentum_kg_m2_s"] = self.rotor_fraction * self.cfg.h_mag
        return self.cfg.replace(**changes)


# ------------------------------------------------------------------------ the decision
# ----------------------------------------------------------------------------- one run
def run_one(spec: SweepSpec, i: int) -> dict:
    """Run i of the sweep to a decision or the cap; one JSON-ready record."""
    cfg = spec.run_config(i)
    decider = SenseDecider(spec.decide_cycles)
    sample_dt = 2.0 * math.pi / cfg.spin_rate_rad_s / SAMPLES_PER_SPIN
    wall0 = time.perf_counter()
    if spec.engine == "analytic":
        from analytic import integrate

        integrate.integrate(cfg, spec.model, t_end_s=spec.cap_s, sample_dt_s=sample_dt,
                            rtol=spec.rtol, chunk_s=ANALYTIC_CHUNK_S,
                            on_chunk=decider.update)
    else:
        from amaps_mj import mujoco_engine

        mujoco_engine.simulate(cfg, model=spec.model, integrator=spec.integrator,
                               dt_s=spec.dt_s, inertia=spec.inertia, t_end_s=spec.cap_s,
                               sample_dt_s=sample_dt, on_chunk=decider.update)
    return {"i": i, "params": spec.params(i), "sense": decider.sense,
            "t_sep_s": decider.t_sep, "t_decided_s": decider.t_decided,
            "t_run_s": decider.t_last, "hz_recrossings": decider.hz_crossings_after_sep,
            "wall_s": time.perf_counter() - wall0}


def run_block(spec: SweepSpec, indices: list[int]) -> list[dict]:
    """Several runs in one task (cuts the per-task overhead of pools and clusters)."""
    return [run_one(spec, i) for i in indices]


# --------------------------------------------------------------------------- statistics
def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson (1927) score interval for a binomial proportion k/n (95 % by default),
    from scipy.stats.binomtest; (0, 1) when there is no run."""
    if n <= 0:
        return (0.0, 1.0)
    from scipy.stats import binomtest, norm

    level = 2.0 * norm.cdf(z) - 1.0
    ci = binomtest(int(k), int(n)).proportion_ci(confidence_level=level, method="wilson")
    return (float(ci.low), float(ci.high))


def runs_needed_for(p_lower: float, z: float = Z95) -> int:
    """Smallest n with Wilson lower bound >= p_lower when all n runs succeed: n/(n+z^2)."""
    return math.ceil(z * z * p_lower / (1.0 - p_lower))


def summarize(records: list[dict]) -> dict:
    """Counts, P(+z) with its Wilson interval, crossing-time distribution."""
    n = len(records)
    plus = sum(r["sense"] == "+z" for r in records)
    minus = sum(r["sense"] == "-z" for r in records)
    und = n - plus - minus
    tsep = np.array([r["t_sep_s"] for r in records if r["t_sep_s"] is not None], float)
    tdec = np.array([r["t_decided_s"] for r in records if r["t_decided_s"] is not None], float)

    def pct(a):
        if not a.size:
            return None
        q = np.percentile(a, [0, 5, 25, 50, 75, 95, 100])
        return dict(zip(("min", "p5", "p25", "median", "p75", "p95", "max"),
                        (float(x) for x in q), strict=True))

    return {
        "n": n, "plus_z": plus, "minus_z": minus, "undecided": und,
        "p_plus": plus / n if n else None,
        "ci95": list(wilson_interval(plus, n)),
        "undecided_fraction": und / n if n else None,
        "p_plus_among_decided": plus / (plus + minus) if plus + minus else None,
        "ci95_among_decided": list(wilson_interval(plus, plus + minus)),
        "t_sep_median_s": float(np.median(tsep)) if tsep.size else None,
        "t_sep_s": pct(tsep),
        "no_crossing": int(n - tsep.size),
        "t_decided_s": pct(tdec),
        "run_wall_s_mean": float(np.mean([r["wall_s"] for r in records])) if n else None,
    }


# ---------------------------------------------------------------------- streaming store
class RunStore:
    """The JSON-lines file of a sweep's finished runs (append, flush, resume)."""

    def __init__(self, out_dir: Path | None, spec: SweepSpec):
        self.path = None if out_dir is None else Path(out_dir) / f"runs-{spec.key()}.jsonl"
        self.records: dict[int, dict] = {}
        self._fh = None
        if self.path is None:
            return
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            meta = self.path.with_name(f"sweep-{spec.key()}.json")
            if not meta.exists():
                meta.write_text(json.dumps(spec.describe(), indent=2) + "\n")
            if self.path.exists():
                for line in self.path.read_text().splitlines():
                    try:
                        r = json.loads(line)
                    except json.JSONDecodeError:
                        continue  # a line cut off by an interruption: that run is redone
                    if isinstance(r, dict) and isinstance(r.get("i"), int):
                        self.records[r["i"]] = r
            self._fh = self.path.open("a", encoding="utf-8")
        except OSError as exc:
            raise AmapsError(f"cannot write results to {out_dir}: "
                             f"{exc.strerror or exc}") from None
        # A cut-off last line has no newline: start the next record on a fresh line.
        if self.path.stat().st_size and not self.path.read_bytes().endswith(b"\n"):
            self._fh.write("\n")

    def add(self, rec: dict) -> None:
        self.records[rec["i"]] = rec
        if self._fh is not None:
            self._fh.write(json.dumps(rec) + "\n")
            self._fh.flush()

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None


def _blocks(indices: list[int], n_workers: int) -> list[list[int]]:
    """Split into tasks: small enough to balance and stream, big enough to amortize."""
    size = max(1, min(16, len(indices) // (8 * max(1, n_workers)) or 1))
    return [indices[k:k + size] for k in range(0, len(indices), size)]


def _connect(address: str):
    try:
        from distributed import Client
    except ImportError:
        raise AmapsError("--scheduler needs Dask: pip install 'amaps-mj[dask]'") from None
    try:
        return Client(address, timeout="5s")
    except (OSError, TimeoutError, ValueError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise AmapsError(f"cannot reach the Dask scheduler at {address}: {msg}") from None


def run_sweep(spec: SweepSpec, n: int, workers: int | None = None,
              scheduler: str | None = None, out_dir: Path | None = None,
              on_record: Callable[[dict, int, int], None] | None = None,
              stop_after: int | None = None) -> dict:
    """Run (or resume) runs 0..n-1 of ``spec``; returns the summary with wall time.

    ``workers``: local processes (default all cores; 1 runs in this process).
    ``scheduler``: the address of a Dask distributed scheduler instead. ``stop_after``
    stops after that many new runs (to test resume).
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise AmapsError(f"--n must be a positive integer, got {n!r}")
    if spec.grid and n > spec.grid_size():
        raise AmapsError(f"the grid has {spec.grid_size()} points, asked for {n}")
    if workers is not None and workers < 1:
        raise AmapsError(f"--workers must be at least 1, got {workers}")
    spec.validate()
    client = _connect(scheduler) if scheduler else None  # fail fast, before any run
    store = RunStore(out_dir, spec)
    resumed = sum(1 for i in store.records if i < n)
    todo = [i for i in range(n) if i not in store.records]
    if stop_after is not None:
        todo = todo[:stop_after]
    wall0 = time.perf_counter()
    done = 0

    def take(recs):
        nonlocal done
        for r in recs:
            store.add(r)
            done += 1
            if on_record is not None:
                on_record(r, done + resumed, n)

    try:
        if client is not None:
            from distributed import as_completed

            try:
                nw = max(1, len(client.scheduler_info().get("workers", {})))
                futs = [client.submit(run_block, spec, b, pure=False)
                        for b in _blocks(todo, nw)]
                for fut in as_completed(futs):
                    take(fut.result())
            finally:
                client.close()
            used = f"dask:{scheduler}"
        else:
            nw = (os.cpu_count() or 1) if workers is None else workers
            if nw == 1 or len(todo) <= 1:
                for b in _blocks(todo, 1):
                    take(run_block(spec, b))
            else:
                import multiprocessing as mp
                from concurrent.futures import ProcessPoolExecutor, as_completed

                if spec.engine == "analytic":
                    from analytic import discrete_model

                    discrete_model.compiled()  # compile once; forked workers inherit it
                ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
                with ProcessPoolExecutor(max_workers=nw, mp_context=ctx) as pool:
                    futs = [pool.submit(run_block, spec, b) for b in _blocks(todo, nw)]
                    for fut in as_completed(futs):
                        take(fut.result())
            used = f"local:{nw}"
    finally:
        store.close()
    wall = time.perf_counter() - wall0
    records = [store.records[i] for i in range(n) if i in store.records]
    out = summarize(records)
    out.update({"wall_s": wall, "new_runs": done, "resumed_runs": resumed,
                "complete": len(records) == n, "workers": used,
                "results_file": str(store.path) if store.path else None,
                "spec": spec.describe() | {"config_toml": None}, "key": spec.key()})
    out["records"] = records
    return out


# ----------------------------------------------------------------------- comparisons
def agreement(a: list[dict], b: list[dict]) -> dict:
    """Run-by-run comparison of two sweeps over the same initial conditions."""
    by_b = {r["i"]: r for r in b}
    pairs = [(r, by_b[r["i"]]) for r in a if r["i"] in by_b]
    both = [(x, y) for x, y in pairs if x["sense"] and y["sense"]]
    agree = sum(x["sense"] == y["sense"] for x, y in both)
    return {"pairs": len(pairs), "both_decided": len(both), "agree": agree,
            "agree_fraction": agree / len(both) if both else None,
            "agree_ci95": list(wilson_interval(agree, len(both))),
            "changed": len(both) - agree,
            "changed_fraction": (len(both) - agree) / len(both) if both else None}


def intervals_overlap(s1: dict, s2: dict) -> bool:
    (a, b), (c, d) = s1["ci95"], s2["ci95"]
    return a <= d and c <= b


@dataclass
class RotorPoint:
    fraction: float
    summary: dict = field(default_factory=dict)


def predicted_threshold(cfg: AmapsConfig) -> dict:
    """Energy-sink estimate of the rotor size above which -z is no energy minimum.

    Final states: spin about body z with the slug riding along, T = (H -+ h_r)^2 /
    (2 (A+Iz)). Near -z (body z along -H), with transverse momentum components small,
    T ~ const + (1/2) sum_k h_k^2 (1/J_k - (1 + h_r/H)/(A + Iz)) over the locked x-y
    principal moments J_k(alpha); the reversed state stops being a minimum when
    h_r/H > (A + Iz)/J_max - 1, J_max the largest x-y moment (over alpha the slug can
    take). Rigid (no slug): A/B - 1.
    """
    alphas = np.linspace(0.0, 2 * math.pi, 721)
    jmax = []
    for a in alphas:
        ix, iy, _, pxy = cfg.slug_moments(a)
        m = np.array([[cfg.B_kg_m2 + ix, -pxy], [-pxy, cfg.C_kg_m2 + iy]])
        jmax.append(np.linalg.eigvalsh(m)[-1])
    az = cfg.A_kg_m2 + cfg.slug_Iz_kg_m2
    return {"rigid_A_over_B_minus_1": cfg.A_kg_m2 / cfg.B_kg_m2 - 1.0,
            "with_slug_min": az / max(jmax) - 1.0, "with_slug_max": az / min(jmax) - 1.0}


# ---------------------------------------------------------------------------- pictures
SENSE_CODE = {"+z": 1, "-z": -1, None: 0}


def neighbour_same_fraction(records: list[dict], spec: SweepSpec) -> float | None:
    """Of the pairs of grid neighbours (along x and along y) both decided, the fraction
    with the same sense: 1/2 for independent coin tosses, near 1 for smooth regions."""
    (_, xs), (_, ys) = spec.grid
    z = np.zeros((len(xs), len(ys)))
    for r in records:
        z[r["i"] // len(ys), r["i"] % len(ys)] = SENSE_CODE[r["sense"]]
    same = total = 0
    for a, b in ((z[1:, :], z[:-1, :]), (z[:, 1:], z[:, :-1])):
        ok = (a != 0) & (b != 0)
        same += int(np.count_nonzero((a == b) & ok))
        total += int(np.count_nonzero(ok))
    return same / total if total else None


def plot_map(records: list[dict], spec: SweepSpec, path: Path, title: str) -> Path:
    """The final sense over the grid plane of ``spec`` (PNG, Agg backend)."""
    from matplotlib.colors import ListedColormap

    plt = pyplot()

    (nx, xs), (ny, ys) = spec.grid
    z = np.full((len(xs), len(ys)), np.nan)
    for r in records:
        z[r["i"] // len(ys), r["i"] % len(ys)] = SENSE_CODE[r["sense"]]
    fig, ax = plt.subplots(figsize=(8, 4.8), dpi=110)
    cmap = ListedColormap(["#c0392b", "#bbbbbb", "#2e86c1"])
    ax.pcolormesh(np.asarray(xs), np.asarray(ys), z.T, cmap=cmap, vmin=-1.5, vmax=1.5,
                  shading="nearest")
    unit = {n: VARY_DEFAULTS[n][3] for n in (nx, ny)}
    ax.set_xlabel(f"{nx} ({unit[nx]})")
    ax.set_ylabel(f"{ny} ({unit[ny]})")
    ax.set_title(title, fontsize=10)
    from matplotlib.patches import Patch

    ax.legend(handles=[Patch(color="#2e86c1", label="+z (intended)"),
                       Patch(color="#c0392b", label="-z (reversed)"),
                       Patch(color="#bbbbbb", label="undecided")],
              loc="upper right", fontsize=8, framealpha=0.9)
    savefig(fig, path, dpi="figure")
    return path


def plot_rotor(curves: dict[str, list[dict]], path: Path, thresholds: dict) -> Path:
    """P(+z) against h_r/|H| with 95 % Wilson intervals, one curve per case."""
    from amaps_mj.reports import style

    plt = pyplot()

    fig, ax = plt.subplots(figsize=(8.5, 4.5), dpi=110)
    offsets = (-0.003, 0.003, 0.0)  # spread the cases' error bars apart along x
    for (case, pts), off in zip(curves.items(), offsets, strict=False):
        f = np.array([p["rotor_fraction"] for p in pts]) + off
        pp = np.array([p["p_plus"] for p in pts])
        lo = np.array([p["ci95"][0] for p in pts])
        hi = np.array([p["ci95"][1] for p in pts])
        yerr = np.clip([pp - lo, hi - pp], 0.0, None)  # rounding may leave -1e-17
        st = style.CASE_STYLE.get(case, {"color": None, "marker": "o", "ls": "-"})
        ax.errorbar(f, pp, yerr=yerr, fmt=st["marker"], ls=st["ls"], color=st["color"],
                    capsize=3, ms=5, label=f"case {case} (95 % Wilson interval)")
    th = next(iter(thresholds.values()))  # cases J and K share the ring: one band
    style.reference_band(ax, th["with_slug_min"], th["with_slug_max"],
                         "energy-sink estimate: -z stops being an energy minimum")
    style.reference_line(ax, "rigid-body threshold h_r/|H| = A/B - 1",
                         x=th["rigid_A_over_B_minus_1"], color="0.4")
    style.reference_line(ax, "P(+z) = 0.999: the certification level", y=0.999, ls="--")
    ax.set_xlabel("gyrostat rotor momentum (about body +z) over the total, h_r / |H|  (-)")
    ax.set_ylabel("probability of the intended final sense, P(+z)  (-)")
    ax.set_ylim(0.0, 1.02)
    ax.set_title("Final sense against a gyrostat rotor (one point per sweep of random runs)")
    ax.legend(loc="lower right")
    ax.grid(alpha=0.3)
    savefig(fig, path, dpi="figure")
    return path


def plot_tsep(samples: dict[str, list[float]], path: Path) -> Path:
    """Histograms of the first separatrix crossing time, one per label."""
    from amaps_mj.reports import style

    plt = pyplot()

    fig, ax = plt.subplots(figsize=(7, 4), dpi=110)
    allt = np.concatenate([np.asarray(ts, float) for ts in samples.values()] or [[]]) / 60.0
    bins = np.histogram_bin_edges(allt, bins=40) if allt.size else 40  # shared bins
    colours = [st["color"] for st in style.CASE_STYLE.values()]
    hatches = ("//", "\\\\", "..", "xx")
    for k, (label, ts) in enumerate(samples.items()):
        t = np.asarray(ts, float) / 60.0
        c = colours[k % len(colours)]
        ax.hist(t, bins=bins, color=c, alpha=0.35, hatch=hatches[k % len(hatches)],
                edgecolor=c, label=f"{label} ({t.size} runs)")
        ax.hist(t, bins=bins, histtype="step", color=c, lw=1.5)
    ax.set_xlabel("first separatrix crossing time t_sep (min)")
    ax.set_ylabel("runs per bin")
    ax.set_title("First separatrix crossing, over the runs of each sweep")
    ax.legend()
    savefig(fig, path, dpi="figure")
    return path
