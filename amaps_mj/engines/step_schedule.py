"""The fixed-step engines' schedule of steps per sample: samples on the analytic engine's
grid, the last one at the requested end.

The analytic engine samples at t_k = k s (k = 0, 1, ...; s the sample interval) and at
t_end when t_end is not on that grid (:class:`analytic.streaming.SampleGrid`). A
fixed-step engine (MuJoCo C, MJX, Warp, Basilisk) with a step dt that divides s
(its default step rule makes it so: :func:`amaps_mj.step_size.default_dt_s`) reaches
each grid time after every = s / dt steps; to reach t_end it takes the whole steps that
fit after the last grid time and then **one shorter step** r = t_end - (steps so far) dt,
0 < r < dt (none when t_end is a whole number of steps). So the two engines' summaries
compare at one time: asked for 600 s of case K, MuJoCo at its default step (5.8 ms)
ended at 600.0035 s before (the first whole step at or after the end), and its summary
lost 7.4e-3 J more than the analytic one's, none of it physics (now 1.3e-8 J:
docs/model.md §12.4).

Why a shorter last step rather than a step dividing t_end too: dt must already divide
s, and s (1/20 of the spin period) and t_end share no common divisor in general. One
step of r < dt keeps every claim about the integrator's order: its local error is
O(r^(p+1)) <= O(dt^(p+1)), one step among t_end / dt, so the global error stays
O(dt^p). In ``amaps-mj validate`` the damped windows (300 s) are whole numbers of every
step of the grid (no short step); the rigid runs (20 nutation periods) end with one, and
their maximum errors over the samples then include the exact end.

The times given to the columns are the grid's (``SampleGrid.times``: bitwise those of
the analytic engine when the interval is the one asked for), not the sum of the steps.
A step that does not divide s (given with --dt) samples every round(s / dt) steps: the
grid is then that of the effective interval every * dt (reported as
``sample_dt_effective_s``), still ending with the short step at t_end.
"""

from __future__ import annotations

import math

import numpy as np

from analytic.streaming import SampleGrid

RELATIVE_TIME_TOL = 1e-9
"""Times closer than this fraction of the step (or of t_end, SampleGrid's rule) are the
same time: a remainder below it takes no step (rounding of t_end / dt, not a step)."""


class StepSchedule:
    """Steps per sample of a run of ``t_end_s`` at step ``dt_s``, sampling every ``every``
    steps (module docstring).

    Sample j = 1 .. n (``n`` = samples after t = 0) comes after ``full_steps(j)`` whole
    steps counted from sample j - 1; the last sample then takes the short step
    ``last_step_s`` (0: none). ``times(i0, i1)`` are the sample times (s) of samples
    i0 .. i1 - 1 (0 is t = 0), ``steps_before(j)`` the whole steps before sample j.
    """

    def __init__(self, t_end_s: float, dt_s: float, every: int,
                 sample_dt_s: float | None = None):
        dt, every = float(dt_s), max(1, int(every))
        interval = every * dt
        if sample_dt_s is not None and abs(interval - sample_dt_s) <= (
                RELATIVE_TIME_TOL * sample_dt_s):
            interval = float(sample_dt_s)  # dt divides the interval: the analytic grid
        self.grid = SampleGrid(t_end_s, interval)
        self.dt_s, self.every = dt, every
        self.t_end_s = float(t_end_s)
        self.n = self.grid.n - 1
        """Samples after t = 0."""
        n_grid_steps = (self.grid.n_grid - 1) * every
        self.last_full = every
        self.last_step_s = 0.0
        if self.grid.appended:
            rest = self.t_end_s - n_grid_steps * dt
            m = max(0, math.floor(rest / dt + RELATIVE_TIME_TOL))
            r = rest - m * dt
            self.last_full = m
            self.last_step_s = r if r > RELATIVE_TIME_TOL * dt else 0.0
            if m == 0 and self.last_step_s == 0.0:  # t_end within rounding of a grid time
                self.last_full = 0
        self.total_full_steps = n_grid_steps + (self.last_full if self.grid.appended else 0)
        self.total_steps = self.total_full_steps + (1 if self.last_step_s else 0)
        """Steps of the whole run (the short one counted as one)."""

    def full_steps(self, j: int) -> int:
        """Whole steps from sample j - 1 to sample j (1 <= j <= n)."""
        return self.last_full if (self.grid.appended and j == self.n) else self.every

    def short_step_s(self, j: int) -> float:
        """The shorter step taken after sample j's whole steps (only the last sample's
        may be non-zero), s."""
        return self.last_step_s if j == self.n else 0.0

    def steps_before(self, j: int) -> int:
        """Steps (the short one counted as one) from t = 0 to sample j."""
        if j >= self.n:
            return self.total_steps
        return j * self.every

    def times(self, i0: int, i1: int) -> np.ndarray:
        """Sample times of samples i0 .. i1 - 1, s (0: t = 0)."""
        return self.grid.times(i0, i1)

    def counts(self) -> np.ndarray:
        """``full_steps(j)`` for j = 1 .. n as an array (the engines that schedule a block
        of samples at once)."""
        c = np.full(self.n, self.every, dtype=np.int64)
        if self.n:
            c[-1] = self.full_steps(self.n)
        return c
