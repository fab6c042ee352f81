"""The sweep paths give the same records: MuJoCo's rollout threads against the run loop and
the process pool (amaps_mj.engines.mujoco_rollout, amaps_mj.ambiguity.threads)."""

import numpy as np
import pytest

from amaps_mj import ambiguity as amb
from amaps_mj.ambiguity import runner
from amaps_mj.engines import get_engine, make_options, mujoco_rollout
from analytic.config import case_config

# 40 min of case K with 2 decision cycles: the crossing (19-24 min) and a decision inside
# the cap for most draws; the sweep step makes a run about 18k steps.
SPEC = amb.SweepSpec(cfg=case_config("K"), engine="mujoco",
                     vary=amb.parse_vary("tilt-direction,alpha0"), seed=7, cap_s=2400.0,
                     decide_cycles=2)


@pytest.fixture(scope="module")
def pool():
    """The process pool's sweep of 4 runs (the reference of the other paths)."""
    return amb.run_sweep(SPEC, 4, workers=2)


def _strip(records):
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in records]


def test_rollout_threads_give_the_run_loop_samples_bitwise():
    """Each run's chunks of columns from the rollout threads (2 threads, 3 runs stepped
    at once, sharing one compiled model) equal bitwise the C engine's run loop (mj_step)
    from the same physics: same steps, same native callback, same chunk boundaries.
    Bitwise, not a tolerance: the same IEEE operations in the same order."""
    cap = 300.0
    sample_dt = amb.spec.sample_dt_s(SPEC.cfg)
    opts = runner.engine_options(SPEC)
    got = {}

    def job(i):
        got[i] = []
        return i, SPEC.run_config(i), lambda c: got[i].append(c) and False

    mujoco_rollout.run_batch([job(i) for i in range(3)], "full", t_end_s=cap,
                             sample_dt_s=sample_dt, nthread=2,
                             options=make_options(get_engine("mujoco"), **opts))
    for i in range(3):
        ref = []
        get_engine("mujoco").run(SPEC.run_config(i), "full", t_end_s=cap,
                                 sample_dt_s=sample_dt,
                                 on_chunk=lambda c, ref=ref: ref.append(c) and False, **opts)
        assert [len(c["t_s"]) for c in got[i]] == [len(c["t_s"]) for c in ref]
        for a, b in zip(ref, got[i], strict=True):
            for key in b:
                assert np.array_equal(a[key], b[key]), key


def test_a_sweep_on_rollout_threads_gives_the_process_pool_records(pool):
    """Four runs to their decision: the records (sense, crossing and decision times,
    hz recrossings, the run's end) equal the process pool's, wall time aside."""
    thr = amb.run_sweep(SPEC, 4, workers=2, threads=True)
    assert thr["workers"] == "threads:2"
    assert _strip(thr["records"]) == _strip(pool["records"])
    assert any(r["sense"] for r in thr["records"])


def test_threads_refuse_the_analytic_engine():
    spec = amb.SweepSpec(cfg=case_config("K"), vary=amb.parse_vary("tilt-direction"))
    with pytest.raises(amb.spec.AmapsError, match="--threads runs MuJoCo sweeps only"):
        amb.run_sweep(spec, 2, threads=True)


def test_a_dask_cluster_of_two_single_threaded_workers_gives_the_pool_records(pool):
    """The same MuJoCo sweep on a Dask LocalCluster of 2 workers, 1 thread each: the
    pool's counts, and its records run by run (each run is deterministic). In-process
    workers (processes=False): worker processes take about 15 s to start and import here;
    benchmarks/bench_sweeps.py runs them as processes."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  protocol="tcp", host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        res = amb.run_sweep(SPEC, 4, scheduler=cluster.scheduler_address)
    assert res["workers"].startswith("dask:")
    keys = ("n", "plus_z", "minus_z", "undecided")
    assert {k: res[k] for k in keys} == {k: pool[k] for k in keys}
    assert _strip(res["records"]) == _strip(pool["records"])


def test_an_interrupted_threads_sweep_keeps_its_finished_runs_and_frees_the_callback():
    """SIGINT (the sweep's handler, as from Ctrl-C) after the first finished run: the
    sweep stops with SweepInterrupted, the finished run is kept whole, and the shared
    models leave the damping registry (the callback is process-global). A 2-minute cap:
    the six runs end together, at the end of their first chunk."""
    import dataclasses
    import signal

    from amaps_mj import damping

    spec = dataclasses.replace(SPEC, cap_s=120.0)

    before = damping.registered_models()

    def on_record(_r, done, _n):
        if done == 1:
            signal.raise_signal(signal.SIGINT)

    with pytest.raises(amb.SweepInterrupted) as exc:
        amb.run_sweep(spec, 6, workers=2, threads=True, on_record=on_record)
    assert exc.value.kept == 1 and exc.value.total == 6
    assert all(set(r) >= {"i", "sense", "t_sep_s"} for r in exc.value.summary["records"])
    assert damping.registered_models() == before


def test_runs_whose_steps_differ_get_their_own_models_on_the_threads():
    """Draws of theta0 and alpha-dot0 change each run's kinetic energy, so its rate bound
    and its sweep step (here three distinct steps over 8 runs): the threads path gives
    such runs a physics of their own and still the in-process records (4 min each)."""
    from amaps_mj.physics import AmapsPhysics

    spec = amb.SweepSpec(cfg=case_config("K"), engine="mujoco",
                         vary=amb.parse_vary("theta0=20:89.5,alpha-dot0=-0.5:0.5"), seed=3,
                         cap_s=240.0, decide_cycles=2)
    rad = runner.engine_options(spec)["omega_dt_rad"]
    dts = {AmapsPhysics(spec.run_config(i), sample_dt_s=amb.spec.sample_dt_s(spec.cfg),
                        omega_dt_rad=rad).dt for i in range(8)}
    assert len(dts) >= 2
    alone = amb.run_sweep(spec, 8, workers=1)
    thr = amb.run_sweep(spec, 8, workers=2, threads=True)
    assert _strip(thr["records"]) == _strip(alone["records"])
