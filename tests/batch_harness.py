"""The harness of the batch tests (tests/test_mjx_batch.py, tests/test_warp_batch.py):
each configuration's single run and the batch of all of them, chunk by chunk as
on_chunk sees them, and the run-by-run comparison of the two. Each test file keeps its
own state comparison (a tolerance for MJX's vmap, bitwise for Warp's worlds)."""

from __future__ import annotations

import numpy as np

STATE_KEYS = ("qw", "qx", "qy", "qz", "wx_rad_s", "wy_rad_s", "wz_rad_s", "alpha_rad",
              "alpha_dot_rad_s", "e_diss_J", "hx_kg_m2_s", "hy_kg_m2_s", "hz_kg_m2_s")
"""The state columns compared between a batch's run and its single run."""


def single_chunks(simulate, cfgs, run: dict, stop) -> list[tuple[list[dict], object]]:
    """(the chunks on_chunk saw, the Run) of ``simulate(cfg, "full", **run)`` for each
    configuration; ``stop(i, n_seen)`` True ends run i (as a sweep's decision would)."""
    out = []
    for i, c in enumerate(cfgs):
        seen: list[dict] = []

        def on_chunk(cols, seen=seen, i=i):
            seen.append(cols)
            return stop(i, len(seen))

        out.append((seen, simulate(c, "full", on_chunk=on_chunk, **run)))
    return out


def batch_chunks(run_batch, cfgs, run: dict, stop, width: int):
    """(the chunks of each run, the runs in the order they ended, the BatchResult) of
    ``run_batch(cfgs, "full", width=width, **run)`` with the same ``stop``."""
    seen: dict[int, list[dict]] = {i: [] for i in range(len(cfgs))}
    ended: list[int] = []

    def on_chunk(i, cols):
        seen[i].append(cols)
        return stop(i, len(seen[i]))

    res = run_batch(cfgs, "full", on_chunk=on_chunk, on_end=lambda i, _r: ended.append(i),
                    width=width, **run)
    return seen, ended, res


def assert_batch_equals_singles(singles, seen, res, compare_state, stopped: int) -> None:
    """Run by run: the same chunks at the same times (exact: both count steps), each
    state column equal by ``compare_state(batch_column, single_column, message)``, the
    same steps, step and last sample time, and only run ``stopped`` ended by on_chunk."""
    for i, (want, run) in enumerate(singles):
        got = seen[i]
        assert len(got) == len(want), i
        for a, b in zip(want, got, strict=True):
            np.testing.assert_array_equal(b["t_s"], a["t_s"])
            for k in STATE_KEYS:
                compare_state(b[k], a[k], f"run {i} {k}")
        r = res.runs[i]
        assert r["i"] == i and r["steps"] == run.steps and r["dt_s"] == run.dt_s
        assert r["t_end_s"] == float(want[-1]["t_s"][-1])
        assert r["stopped"] == (i == stopped)
