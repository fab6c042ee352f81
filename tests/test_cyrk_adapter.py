"""analytic._cyrk calls CyRK's private ctypes entry point with 25 positional arguments.

Two arguments of one type swapped would pass ctypes' checks, so the adapter is held
against CyRK's public numba wrapper ``nbsolve2_ivp`` on a short case K run: both end in
the same C++ solver with the same inputs, so the samples and the step count must be
bitwise equal (any reordering in a CyRK release changes them or fails).
"""

import numpy as np
import pytest

from analytic import discrete_model
from analytic._cyrk import solve_segment
from analytic.config import case_config
from analytic.integrate import _tolerances, default_sample_dt


@pytest.fixture(scope="module")
def public_solver():
    nb = pytest.importorskip("numba")
    from CyRK import nbsolve2_ivp

    @nb.njit
    def solve(address, t_a, t_b, y0, t_eval, args, rtols, atols):
        sol = nbsolve2_ivp(address, (t_a, t_b), y0, method="DOP853", t_eval=t_eval,
                           dense_output=False, args=args, rtols=rtols, atols=atols,
                           expected_size=t_eval.size + 16)
        return sol.success, sol.y.copy(), sol.steps_taken

    return solve


def test_adapter_equals_cyrk_public_nbsolve2_ivp(public_solver):
    cfg = case_config("K")
    p = discrete_model.params_vector(cfg, "full")
    y0 = discrete_model.initial_state(cfg, "full")
    rtols, atols = _tolerances(cfg, y0, p, 1e-10)
    t_eval = default_sample_dt(cfg) * np.arange(1, 41)  # 40 samples, 2 spin periods
    address = discrete_model.compiled().address
    ours, steps = solve_segment(address, 0.0, float(t_eval[-1]), y0, t_eval, p, rtols, atols)
    ok, theirs, their_steps = public_solver(address, 0.0, float(t_eval[-1]), y0, t_eval, p,
                                            rtols, atols)
    assert ok
    assert steps > 10  # a real adaptive run, not a single step
    assert ours.shape == (t_eval.size, y0.size)
    assert np.array_equal(ours, np.asarray(theirs).T)  # bitwise: same solver, same inputs
    assert steps == their_steps
