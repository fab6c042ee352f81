"""A thin adapter over CyRK's C++ solver (DOP853 with dense output), called by ctypes.

CyRK exposes its C++ ``cysolve_ivp`` to numba through ctypes function objects
(``CyRK.nb.numba_solver``). Calling those objects from Python directly, instead
of through the numba-jitted ``nbsolve2_ivp`` wrapper, avoids compiling that
wrapper (about 7 s per process, not cacheable because it holds ctypes
pointers). Everything CyRK-specific is kept in this module; CyRK is pinned to
0.20.x in pyproject.toml because these names are not a stable API.
"""

from __future__ import annotations

import ctypes

import numpy as np
from CyRK import find_ode_method_int
from CyRK.cy.common import MAX_SIZE
from CyRK.nb import numba_solver as _api

_DOP853 = find_ode_method_int("DOP853")
_DBL = ctypes.sizeof(ctypes.c_double)


def _ptr(a: np.ndarray) -> int:
    return a.ctypes.data


def solve_segment(address: int, t_a: float, t_b: float, y0: np.ndarray, t_eval: np.ndarray,
                  args: np.ndarray, rtols: np.ndarray, atols: np.ndarray,
                  max_ram_mb: int = 2000):
    """Integrate dy/dt = f(t, y; args) from t_a to t_b with DOP853; sample at t_eval.

    ``address`` is a C callback ``void f(double* dy, double t, double* y, double* args)``.
    Returns (states (len(t_eval), n) from the dense output, steps taken). Raises
    RuntimeError with CyRK's message if the integration fails.
    """
    y0 = np.ascontiguousarray(y0, dtype=np.float64)
    t_eval = np.ascontiguousarray(t_eval, dtype=np.float64)
    args = np.ascontiguousarray(args, dtype=np.float64)
    rtols = np.ascontiguousarray(rtols, dtype=np.float64)
    atols = np.ascontiguousarray(atols, dtype=np.float64)
    ptr = _api.c_numba_cysolve_ivp(
        address, float(t_a), float(t_b), _ptr(y0), y0.size, _DOP853, t_eval.size + 16, 0,
        _ptr(args), args.size * _DBL, 0, max_ram_mb, False, _ptr(t_eval), t_eval.size,
        None, None, 0, _ptr(rtols), rtols.size, _ptr(atols), atols.size, float(MAX_SIZE),
        0.0, True)
    if not ptr:
        raise RuntimeError("CyRK returned no solution object")
    try:
        if not _api.c_get_success(ptr):
            buf = ctypes.create_string_buffer(512)
            _api.c_get_msg_buf(ptr, ctypes.addressof(buf), 512)
            raise RuntimeError(f"DOP853 failed between t = {t_a:g} and {t_b:g} s: "
                               f"{buf.value.decode(errors='replace')}")
        size = _api.c_get_size(ptr)
        n = _api.c_get_num_dy(ptr)
        y = np.ctypeslib.as_array(_api.c_get_y_ptr(ptr), shape=(size, n)).copy()
        steps = int(_api.c_get_steps(ptr))
    finally:
        _api.c_free(ptr)
    return y, steps
