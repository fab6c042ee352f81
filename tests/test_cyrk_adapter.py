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


_THREADS = """
import sys, threading
import analytic._cyrk
assert "numba" not in sys.modules  # the adapter alone: CyRK's initializer deferred
import CyRK
got, errors = [], []
def use():
    try:
        got.append(CyRK.nbsolve2_ivp is not None and CyRK.__version__)
    except Exception as exc:
        errors.append(repr(exc))
threads = [threading.Thread(target=use) for _ in range(4)]
for t in threads:
    t.start()
for t in threads:
    t.join()
print(len(set(got)), len(got), errors, "__getattr__" in CyRK.__dict__, "numba" in sys.modules)
"""


def test_the_deferred_cyrk_initializer_completes_once_for_concurrent_threads():
    """Four threads using CyRK names at once after the adapter's deferred import: each
    waits for the one initializer run and sees the whole package (before, the threads
    that came second found the trigger gone and the package still empty)."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", _THREADS], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["1", "4", "[]", "False", "True"]
