"""Every engine samples the same times, the last at the requested end
(amaps_mj/engines/step_schedule.py).

The schedule's arithmetic against the analytic engine's grid (analytic.streaming.SampleGrid,
an independent construction); then the C engine beside the analytic one on 600 s of case K
at its default step: the same sample times, bitwise, the last 600.0 s, and the summaries'
energy apart by no more than the two engines' own error estimates (MuJoCo's truncation
error from a run at half the step, the reference's from a run at a tenth of its rtol).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from amaps_mj.engines import get_engine
from amaps_mj.engines.step_schedule import StepSchedule
from analytic import reference_error
from analytic.config import case_config
from analytic.streaming import SampleGrid


@pytest.mark.parametrize(("t_end", "sample_dt", "every"), [
    (600.0, 0.3141592653589793, 54),   # case K's default grid and step: t_end off the grid
    (10.0, 0.5, 4),                    # t_end on the grid: no short step
    (1.0, 0.4, 3),                     # t_end a whole number of steps past the last grid time
    (0.35, 0.4, 3),                    # a run shorter than one interval
])
def test_the_schedule_reaches_the_grid_times_and_ends_at_t_end(t_end, sample_dt, every):
    dt = sample_dt / every
    s = StepSchedule(t_end, dt, every, sample_dt)
    grid = SampleGrid(t_end, sample_dt)
    np.testing.assert_array_equal(s.times(0, s.n + 1), grid.times(0, grid.n))
    assert s.times(s.n, s.n + 1)[0] == t_end
    # The time the steps reach: whole steps of dt and the one short step, summed exactly
    # (math.fsum) so that the comparison sees the schedule, not rounding of the sum.
    steps = [dt] * sum(s.full_steps(j) for j in range(1, s.n + 1))
    if s.last_step_s:
        steps.append(s.last_step_s)
        assert 0.0 < s.last_step_s < dt
    assert math.fsum(steps) == pytest.approx(t_end, rel=1e-12, abs=0)  # rounding of k*dt
    # Each grid sample after exactly `every` whole steps.
    assert all(s.full_steps(j) == every for j in range(1, grid.n_grid))
    assert s.total_steps == len(steps)


def test_the_last_sample_is_at_the_end_when_t_end_is_on_the_grid():
    s = StepSchedule(10.0, 0.125, 4, 0.5)
    assert s.last_step_s == 0.0 and s.full_steps(s.n) == 4 and s.total_steps == 80


@pytest.fixture(scope="module")
def case_k_600s():
    cfg = case_config("K")
    mj = get_engine("mujoco")
    m = mj.run(cfg, "full", t_end_s=600.0)
    m2 = mj.run(cfg, "full", t_end_s=600.0, dt_s=m.options["dt_s"] / 2)
    ref = reference_error.reference_pair(cfg, "full", t_end_s=600.0)
    return m, m2, ref


def test_mujoco_and_analytic_sample_the_same_times_to_the_end(case_k_600s):
    m, _, ref = case_k_600s
    ta, tm = ref.run.columns["t_s"], m.columns["t_s"]
    np.testing.assert_array_equal(tm, ta)  # the same grid, bitwise
    assert tm[-1] == 600.0 and ta[-1] == 600.0


def test_the_energy_lost_agrees_within_the_two_engines_error_estimates(case_k_600s):
    """Before the last sample sat at the end, MuJoCo at its default step ended at
    600.0035 s and the two summaries' T_end differed by 7.4e-3 J that was not physics.
    Now the difference must lie within MuJoCo's truncation estimate (|E(dt) - E(dt/2)|,
    RK4: the error of the dt run is 16/15 of it in the asymptotic range; the non-smooth
    Blasius torque makes that range ragged, so the difference itself is the estimate)
    plus the reference's own error bound (analytic.reference_error)."""
    m, m2, ref = case_k_600s
    lost = {k: float(r.columns["T_J"][0] - r.columns["T_J"][-1])
            for k, r in (("mj", m), ("mj2", m2), ("ref", ref.run))}
    truncation = abs(lost["mj"] - lost["mj2"])
    bound = ref.bound(lambda r: float(r.columns["T_J"][0] - r.columns["T_J"][-1]))
    assert truncation > 0.0 and bound > 0.0  # both estimates measured, not assumed zero
    diff = abs(lost["mj"] - lost["ref"])
    assert diff <= truncation + bound, (diff, truncation, bound)
    assert diff < 1e-6  # six orders below the 7.4e-3 J of the end-time mismatch


def test_the_reference_bound_covers_its_error_at_a_coarser_tolerance(case_k_600s):
    """At rtol 1e-12 the analytic engine errs by 2.7e-6 J in the energy lost over these
    600 s (docs/model.md §12.3), far above MuJoCo's error at half its default step
    (~1e-9 J, estimated by the difference to the default step): the bound from the run at
    1e-13 must cover the difference to MuJoCo, and be no more than 10 times it (a bound,
    not a blanket)."""
    _, m2, _ = case_k_600s
    cfg = case_config("K")
    coarse = reference_error.reference_pair(cfg, "full", t_end_s=600.0, rtol=1e-12)
    lost = lambda r: float(r.columns["T_J"][0] - r.columns["T_J"][-1])  # noqa: E731
    err = abs(lost(coarse.run) - lost(m2))
    bound = coarse.bound(lost)
    assert err <= bound <= 10 * err, (err, bound)
    margin = reference_error.check_tolerance(1e-4, bound, "energy lost to 1e-4 J")
    assert margin > 1.0
    with pytest.raises(reference_error.ReferenceTooCoarse, match="not above the reference"):
        reference_error.check_tolerance(1e-6, bound, "energy lost to 1e-6 J")


@pytest.mark.parametrize(("engine", "atol_rad_s"), [
    # MJX is float64 and MuJoCo's RK4 step by step (its undamped state equals C's to
    # 1e-15 per step, tests/test_mjx_engine.py): 1e-12 rad/s over 1.1 s.
    ("mjx", 1e-12),
    # Warp is float32: rounding of the rates (~1 rad/s) is 6e-8 a step; 1e-5 over 190 steps.
    ("warp", 1e-5),
])
def test_the_ports_end_on_the_c_engines_samples(engine, atol_rad_s):
    """MJX and Warp take the C engine's short last step: the same sample times, the last at
    the end asked for (1.1 s: not a whole number of the default step), and rates that agree
    with C's at that last sample."""
    from amaps_mj.engines import registry

    e = registry[engine]
    if not e.available():
        pytest.skip(f"the {engine} engine is not installed ({e.install_hint})")
    cfg = case_config("K")
    c = get_engine("mujoco").run(cfg, "full", t_end_s=1.1)
    p = e.run(cfg, "full", t_end_s=1.1)
    np.testing.assert_array_equal(p.columns["t_s"], c.columns["t_s"])
    assert p.columns["t_s"][-1] == 1.1 and p.steps == c.steps
    for k in ("wx_rad_s", "wy_rad_s", "wz_rad_s", "alpha_dot_rad_s"):
        assert abs(p.columns[k][-1] - c.columns[k][-1]) < atol_rad_s, k
