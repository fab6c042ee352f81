"""The final-spin ambiguity: Monte Carlo sweeps of the final sense, with statistics.

Past the first separatrix crossing the major axis (body z) ends along +H or -H, and
which one depends on the last digits of the initial state and of the integration
(docs/model.md, the paper's "ambiguity"). A single run proves nothing; this module runs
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

MuJoCo step
-----------
A MuJoCo sweep steps at the sweep step (:func:`amaps_mj.step_size.sweep_dt_s`: the largest
RK4 step whose energy balance and |h| drift over the cap stay under 1e-6, 0.131 s for case
K) unless ``--dt`` is given or ``--step-rule default`` asks for the engine's default
(5.9 ms in case K). That P(+z) does not depend on it is measured by
benchmarks/bench_sweeps.py (the same runs at a step 4 times smaller).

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
N). Each finished run is appended, as one whole JSON line, to ``DIR/runs-<key>.jsonl``
(one unbuffered write); an interrupted sweep started again skips the indices already in
the file (a line cut off by a kill is dropped, with a note, and that run redone).
SIGINT or SIGTERM stops a sweep cleanly: the finished runs are kept, the workers are
terminated, and :class:`SweepInterrupted` says how many runs the file holds. A Dask
sweep whose scheduler goes away, or that has had no worker for ``DASK_NO_WORKER_S``, stops
the same way with :class:`SweepLost` (an AmapsError).

Modules
-------
:mod:`~amaps_mj.ambiguity.spec` (what a sweep runs), :mod:`~amaps_mj.ambiguity.runner`
(one run, the engine dispatch), :mod:`~amaps_mj.ambiguity.stats` (counts and intervals),
:mod:`~amaps_mj.ambiguity.store` (the JSON-lines file), :mod:`~amaps_mj.ambiguity.scheduling`
(pool, Dask, interrupts), :mod:`~amaps_mj.ambiguity.threads` (MuJoCo runs on MuJoCo's
rollout threads in one process), :mod:`~amaps_mj.ambiguity.batch` (the runs as batches on
an engine that offers them: MJX), :mod:`~amaps_mj.ambiguity.execution` (options and
progress),
:mod:`~amaps_mj.ambiguity.maps`, :mod:`~amaps_mj.ambiguity.compare`,
:mod:`~amaps_mj.ambiguity.plots`, :mod:`~amaps_mj.ambiguity.report`. The energy-sink
estimate of the rotor threshold is :func:`analytic.gyrostat.predicted_threshold`.
"""

from amaps_mj.ambiguity.batch import run_as_batches
from amaps_mj.ambiguity.compare import CompareOptions, compare, strip
from amaps_mj.ambiguity.execution import Execution, sweep_with_progress
from amaps_mj.ambiguity.maps import MapOptions, make_map, neighbour_same_fraction
from amaps_mj.ambiguity.plots import plot_map, plot_rotor, plot_tsep
from amaps_mj.ambiguity.runner import run_block, run_engine, run_one
from amaps_mj.ambiguity.scheduling import SweepInterrupted, SweepLost, run_sweep
from amaps_mj.ambiguity.spec import (
    ANALYTIC_CHUNK_S,
    CAP_S_DEFAULT,
    DECIDE_CYCLES_DEFAULT,
    ENGINES,
    MODELS,
    SAMPLES_PER_SPIN,
    VARY_DEFAULTS,
    SweepSpec,
    VaryParam,
    cap_s_from_minutes,
    parse_vary,
)
from amaps_mj.ambiguity.stats import (
    SENSE_CODE,
    Z95,
    agreement,
    intervals_overlap,
    runs_needed_for,
    summarize,
    wilson_interval,
)
from amaps_mj.ambiguity.store import RunStore, check_out_dir
from analytic.diagnostics import SenseDecider
from analytic.gyrostat import predicted_threshold

__all__ = [
    "ANALYTIC_CHUNK_S", "CAP_S_DEFAULT", "DECIDE_CYCLES_DEFAULT", "ENGINES", "MODELS",
    "SAMPLES_PER_SPIN", "SENSE_CODE", "VARY_DEFAULTS", "Z95", "CompareOptions", "Execution",
    "MapOptions", "RunStore", "SenseDecider", "SweepInterrupted", "SweepLost", "SweepSpec",
    "VaryParam",
    "agreement", "cap_s_from_minutes", "check_out_dir", "compare", "intervals_overlap",
    "make_map", "neighbour_same_fraction", "parse_vary", "plot_map", "plot_rotor",
    "plot_tsep", "predicted_threshold", "run_as_batches", "run_block", "run_engine", "run_one",
    "run_sweep", "runs_needed_for", "strip", "summarize", "sweep_with_progress", "wilson_interval",
]
