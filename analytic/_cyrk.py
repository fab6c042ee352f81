"""A thin adapter over CyRK's C++ solver (DOP853 with dense output), called by ctypes.

CyRK exposes its C++ ``cysolve_ivp`` through a Cython module of function addresses
(``CyRK.nb.numba_c_api``) that its ``CyRK.nb.numba_solver`` wraps in ctypes function
objects for numba. Calling the C functions from Python directly, instead of through
the numba-jitted ``nbsolve2_ivp`` wrapper, avoids compiling that wrapper (about 7 s
per process, not cacheable because it holds ctypes pointers).

CyRK's package initializer imports numba (for its numba solvers), about 0.2 s of a
fresh process that needs none of it once the right-hand side comes from the native
cache (:mod:`analytic._native`). :func:`_cyrk_without_numba` therefore imports the
three extension modules used here under a package module that has not run its
initializer (after CyRK's own AVX2 check); the first use of any other CyRK name runs
the initializer into that same module, so ``import CyRK`` elsewhere still gets the
whole package. The deferral uses the import system's documented steps (``find_spec``,
``module_from_spec``, ``sys.modules``, ``loader.exec_module``) and a PEP 562 module
``__getattr__``, the execution deferred as ``importlib.util.LazyLoader`` defers it;
LazyLoader itself cannot be used: importing a submodule reads the package's ``__path__``,
which runs the initializer, and numba with it. The prototypes below mirror
``CyRK.nb.numba_solver``'s. Everything CyRK-specific is kept in this module; CyRK is
pinned to 0.20.x in pyproject.toml because these names are not a stable API.
"""

from __future__ import annotations

import ctypes
import importlib
import importlib.util
import sys
import threading

import numpy as np


def _cyrk_without_numba():
    """(CyRK.nb.numba_c_api, CyRK.cy.common, CyRK.cy.pyhelpers), CyRK's initializer
    deferred to the first use of another package attribute (module docstring)."""
    if "CyRK" not in sys.modules:
        spec = importlib.util.find_spec("CyRK")
        package = importlib.util.module_from_spec(spec)
        lock = threading.RLock()  # one initializer run: other threads wait for its end
        running = []

        def complete(name):  # PEP 562: the package's own initializer, run on demand
            with lock:
                if "__getattr__" in package.__dict__ and not running:
                    running.append(True)  # a lookup from the initializer itself: below
                    try:
                        spec.loader.exec_module(package)
                    finally:
                        running.clear()
                    del package.__getattr__
            try:  # the attribute as the (now, or partly: initializing) complete package has it
                return package.__dict__[name]
            except KeyError:
                raise AttributeError(f"module 'CyRK' has no attribute {name!r}") from None

        package.__getattr__ = complete
        sys.modules["CyRK"] = package
        importlib.import_module("CyRK._cpu_check").check_cpu()
    return tuple(importlib.import_module(f"CyRK.{m}")
                 for m in ("nb.numba_c_api", "cy.common", "cy.pyhelpers"))


_c_api, _common, _helpers = _cyrk_without_numba()
MAX_SIZE = _common.MAX_SIZE
_DOP853 = _helpers.find_ode_method_int("DOP853")
_DBL = ctypes.sizeof(ctypes.c_double)

_v, _sz, _d, _b, _i = ctypes.c_void_p, ctypes.c_size_t, ctypes.c_double, ctypes.c_bool, ctypes.c_int
_solve = ctypes.CFUNCTYPE(
    _v,  # the solution object (a released unique_ptr)
    _v, _d, _d, _v, _sz, _i,  # diffeq, t_start, t_end, y0, y0_len, method
    _sz, _sz, _v, _sz,  # expected_size, num_extra, args, args_len (bytes)
    _sz, _sz, _b, _v, _sz,  # max_num_steps, max_ram_MB, dense output, t_eval, t_eval_len
    _v, _v, _sz,  # pre_eval_func, events, events_len
    _v, _sz, _v, _sz,  # rtols, rtols_len, atols, atols_len
    _d, _d, _b,  # max_step, first_step, force_retain_solver
)(_c_api.get_solve_func_ptr())
_success = ctypes.CFUNCTYPE(_b, _v)(_c_api.get_success_func_ptr())
_size = ctypes.CFUNCTYPE(_sz, _v)(_c_api.get_size_func_ptr())
_num_dy = ctypes.CFUNCTYPE(_sz, _v)(_c_api.get_num_dy_func_ptr())
_steps = ctypes.CFUNCTYPE(_sz, _v)(_c_api.get_steps_taken_func_ptr())
_y_ptr = ctypes.CFUNCTYPE(ctypes.POINTER(_d), _v)(_c_api.get_y_func_ptr())
_message = ctypes.CFUNCTYPE(None, _sz, _sz, _sz)(_c_api.get_message_buffer_func_ptr())
_free = ctypes.CFUNCTYPE(None, _v)(_c_api.get_free_func_ptr())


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
    ptr = _solve(
        address, float(t_a), float(t_b), _ptr(y0), y0.size, _DOP853, t_eval.size + 16, 0,
        _ptr(args), args.size * _DBL, 0, max_ram_mb, False, _ptr(t_eval), t_eval.size,
        None, None, 0, _ptr(rtols), rtols.size, _ptr(atols), atols.size, float(MAX_SIZE),
        0.0, True)
    if not ptr:
        raise RuntimeError("CyRK returned no solution object")
    try:
        if not _success(ptr):
            buf = ctypes.create_string_buffer(512)
            _message(ptr, ctypes.addressof(buf), 512)
            raise RuntimeError(f"DOP853 failed between t = {t_a:g} and {t_b:g} s: "
                               f"{buf.value.decode(errors='replace')}")
        size = _size(ptr)
        n = _num_dy(ptr)
        y = np.ctypeslib.as_array(_y_ptr(ptr), shape=(size, n)).copy()
        steps = int(_steps(ptr))
    finally:
        _free(ptr)
    return y, steps
