"""analytic._native: numba-compiled C callbacks stored as machine code and loaded by
llvmlite alone, and the ctypes batch evaluator's argument checks.

A loaded entry must be the compiled code itself (the bitwise checks of a fresh process
are in tests/test_kernels.py); these tests hold the refusals: a damaged or stale entry
is never loaded, an object that needs more of numba's runtime than the error-path
helpers is never stored, and the batch evaluator refuses arrays its raw pointers would
misread.
"""

from __future__ import annotations

import ctypes
import os
import subprocess
import sys

import numpy as np
import pytest

from analytic import _native
from analytic import discrete_model as dm
from analytic.config import case_config

nb = pytest.importorskip("numba")
F64P = nb.types.CPointer(nb.types.float64)


def _square_all(out_ptr, x_ptr, n):  # a cfunc without allocation: storable
    out = nb.carray(out_ptr, (n,))
    x = nb.carray(x_ptr, (n,))
    for i in range(n):
        out[i] = x[i] * x[i]


def _allocating(out_ptr, x_ptr, n):  # allocates an array: needs numba's allocator
    out = nb.carray(out_ptr, (n,))
    tmp = np.empty(n)
    for i in range(n):
        tmp[i] = 2.0 * nb.carray(x_ptr, (n,))[i]
    out[:] = tmp


def _cfunc(fn):
    return nb.cfunc(nb.types.void(F64P, F64P, nb.types.int64))(fn)


def _call(address: int, x: np.ndarray) -> np.ndarray:
    out = np.zeros_like(x)
    ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int64)(address)(
        out.ctypes.data, x.ctypes.data, x.size)
    return out


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("AMAPS_MJ_CACHE_DIR", str(tmp_path))
    return tmp_path


def test_a_stored_entry_loads_and_runs_the_same_code(cache):
    path = _native.store("square", 7, _cfunc(_square_all))
    assert path is not None and path.parent == cache
    address = _native.load("square", 7)
    x = np.array([1.5, -2.0, 3.0])
    assert address and np.array_equal(_call(address, x), x * x)


def test_an_entry_is_not_loaded_for_another_key_or_numba_setting(cache, monkeypatch):
    _native.store("square", 7, _cfunc(_square_all))
    assert _native.load("square", 8) is None  # another source
    monkeypatch.setenv("NUMBA_OPT", "0")  # numba would compile other code
    assert _native.load("square", 7) is None


@pytest.mark.parametrize("damage", ["truncated", "header", "empty"])
def test_a_damaged_entry_is_not_loaded(cache, damage):
    path = _native.store("square", 7, _cfunc(_square_all))
    data = path.read_bytes()
    path.write_bytes({"truncated": data[:-100], "header": b"{not json\n" + data,
                      "empty": b""}[damage])
    assert _native.load("square", 7) is None


def test_an_object_needing_numba_beyond_its_error_paths_is_not_stored(cache):
    fn = _cfunc(_allocating)
    x = np.array([1.0, 2.0])
    assert np.array_equal(_call(fn.address, x), 2 * x)  # it runs under numba
    assert _native.store("alloc", 7, fn) is None  # but needs NRT's allocator
    assert list(cache.iterdir()) == []


def test_the_right_hand_side_recompiles_over_a_damaged_entry(tmp_path):
    """A fresh process whose entries are truncated compiles with numba, rewrites them,
    and the next process loads them again."""
    env = dict(os.environ, AMAPS_MJ_CACHE_DIR=str(tmp_path))
    probe = "from analytic import discrete_model as dm; print(dm.compiled().source)"

    def source():
        return subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True,
                              text=True, check=True).stdout.strip()

    assert source() == "numba"
    for f in tmp_path.glob("*.nbo"):
        f.write_bytes(f.read_bytes()[:500])
    assert source() == "numba"
    assert source() == "native cache"


@pytest.mark.parametrize("bad", ["dtype", "shape", "order", "readonly"])
def test_the_batch_evaluator_refuses_arrays_its_pointers_would_misread(bad):
    cfg = case_config("K")
    p = dm.params_vector(cfg, "full")
    ys = np.tile(dm.initial_state(cfg, "full"), (4, 1))
    w, a, e = np.zeros((4, 3)), np.zeros(4), np.zeros(4)
    if bad == "dtype":
        ys = ys.astype(np.float32)
    elif bad == "shape":
        w = np.zeros((3, 3))  # one row short: the callback would write past it
    elif bad == "order":
        w = np.asfortranarray(np.zeros((4, 3)))
    else:
        e.flags.writeable = False
    with pytest.raises(TypeError, match="rates_batch_into"):
        dm.compiled().rates_batch_into(w, a, e, ys, p)


def test_the_batch_evaluator_equals_the_python_rates():
    cfg = case_config("K")
    p = dm.params_vector(cfg, "full")
    y = dm.initial_state(cfg, "full")
    y[dm.IDX_P] += 0.3 * cfg.slug_Iz_kg_m2
    w, a, e = np.zeros((1, 3)), np.zeros(1), np.zeros(1)
    dm.compiled().rates_batch_into(w, a, e, y[None, :].copy(), p)
    w_ref, a_ref = dm.body_rates(y, p)
    # Compiled and Python evaluate the same expressions in the same order; numba may
    # contract a multiply-add, so agreement to a few ulps of the largest term.
    np.testing.assert_allclose(w[0], w_ref, rtol=1e-14, atol=1e-15)
    assert a[0] == pytest.approx(a_ref, rel=1e-13, abs=1e-15)
    assert e[0] == pytest.approx(dm.kinetic_energy(y, p), rel=1e-14)
