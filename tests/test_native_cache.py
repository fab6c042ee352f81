"""analytic._native: numba-compiled C callbacks stored as machine code and loaded by
llvmlite alone, and the ctypes batch evaluator's argument checks.

A loaded entry must be the compiled code itself (the bitwise checks of a fresh process
are in tests/test_kernels.py); these tests hold the refusals: a damaged or stale entry
is never loaded (one flipped bit in a constant or in the code included), a callback
that could fail (numba's wrapper would report the exception through helpers a process
without numba lacks) or that needs more of numba's runtime is never stored, no input
of the right-hand side stops the process, and the batch evaluator refuses arrays its
raw pointers would misread.
"""

from __future__ import annotations

import ctypes
import json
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


def _reciprocal(out_ptr, x_ptr, n):  # a division: fails on 0 unless numpy's error model
    out = nb.carray(out_ptr, (n,))
    x = nb.carray(x_ptr, (n,))
    for i in range(n):
        out[i] = 1.0 / x[i]


def _raising(out_ptr, x_ptr, n):  # raises whatever the error model
    if n < 0:
        raise ValueError("n < 0")


def _cfunc(fn, error_model="python"):
    return nb.cfunc(nb.types.void(F64P, F64P, nb.types.int64), error_model=error_model)(fn)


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


@pytest.mark.parametrize("error_model", ["python", "numpy"])
def test_a_callback_that_could_fail_is_not_stored(cache, error_model):
    """numba's default error model raises on a division by zero, and a cfunc reports the
    exception through numba's runtime: such a callback is not stored. Under numpy's
    error model the division gives inf, no path fails, and the loaded code gives inf."""
    path = _native.store("reciprocal", 7, _cfunc(_reciprocal, error_model))
    if error_model == "python":
        assert path is None and list(cache.iterdir()) == []
    else:
        x = np.array([2.0, 0.0])
        assert path is not None
        assert np.array_equal(_call(_native.load("reciprocal", 7), x), [0.5, np.inf])
    assert _native.store("raise", 7, _cfunc(_raising, error_model)) is None


def _flip_bit(path, kind: str) -> None:
    """Flip one bit of the stored object's code (a .text or .ltext section, as the code
    model puts it) or of a constant (.rodata)."""
    data = bytearray(path.read_bytes())
    checksum, header, obj = bytes(data).split(b"\n", 2)
    start = len(checksum) + len(header) + 2
    from llvmlite import binding as llvm
    sections = {s.name(): s.data() for s in
                llvm.ObjectFileRef.from_data(obj).sections() if s.size()}
    name = next(n for n in sections if (n.endswith(b"text") if kind == "code"
                                        else n.startswith(b".rodata")))
    offset = start + obj.index(sections[name]) + len(sections[name]) // 2
    data[offset] ^= 0x10
    path.write_bytes(bytes(data))


_SOURCE = "from analytic import discrete_model as dm; print(dm.compiled().source)"


@pytest.mark.parametrize("damage", ["constant", "code", "truncated"])
def test_the_right_hand_side_recompiles_over_a_damaged_entry(tmp_path, damage):
    """A fresh process whose right-hand side entry has one bit flipped in a constant or
    in the code (or is truncated) detects it by the entry's SHA-256, says so in one line,
    compiles with numba and rewrites the entry; the next process loads it again."""
    env = dict(os.environ, AMAPS_MJ_CACHE_DIR=str(tmp_path))

    def source():
        out = subprocess.run([sys.executable, "-c", _SOURCE], env=env, capture_output=True,
                             text=True, check=True)
        return out.stdout.strip(), out.stderr.strip().splitlines()

    assert source() == ("numba", [])
    entry = next(tmp_path.glob("discrete_model-blasius-rhs-*.nbo"))
    if damage == "truncated":
        entry.write_bytes(entry.read_bytes()[:500])
    else:
        _flip_bit(entry, damage)
    out, notes = source()
    assert out == "numba"
    assert len(notes) == 1 and str(entry) in notes[0] and "damaged" in notes[0]
    assert source() == ("native cache", [])


_DEGENERATE = """
import ctypes, json, sys
import numpy as np
from analytic import discrete_model as dm
from analytic._cyrk import solve_segment
from analytic.config import case_config
cfg = case_config("K")
p = dm.params_vector(cfg, "full")
p[dm.P_SCALE] = 0.0  # the slug inertia of ring_radius_m = 1e-300: rho S R^3 / 4 underflows
y = dm.initial_state(cfg, "full")
y[dm.IDX_P] = 0.0
c = dm.compiled()
rhs = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_double, ctypes.c_void_p,
                       ctypes.c_void_p)(c.address)
dy = np.zeros(dm.N_STATE)
rhs(dy.ctypes.data, 0.0, y.ctypes.data, p.ctypes.data)  # alpha-dot = 0 / 0
w, a, e = np.zeros((1, 3)), np.zeros(1), np.zeros(1)
c.rates_batch_into(w, a, e, y[None, :].copy(), p)
try:
    solve_segment(c.address, 0.0, 60.0, y, np.array([30.0]), p, np.array([1e-10]),
                  np.array([1e-12]))
    solved = "no error"
except RuntimeError as exc:
    solved = str(exc)
print(json.dumps({"source": c.source, "numba": "numba" in sys.modules,
                  "dy_finite": bool(np.isfinite(dy).all()), "adot": repr(float(a[0])),
                  "solved": solved}))
"""


def test_a_degenerate_input_gives_an_error_not_a_signal(tmp_path):
    """The inputs of ring_radius_m = 1e-300 (slug inertia 0, so alpha-dot = 0/0), built
    directly for the compiled code (past any configuration check), in a fresh process
    that compiles with numba and in one that loads the entries without numba: both end
    normally, the callbacks give NaN, and the integrator refuses it with an error.
    Before, the division by zero was an exception path bound to abort (SIGABRT)."""
    env = dict(os.environ, AMAPS_MJ_CACHE_DIR=str(tmp_path))
    results = []
    for _ in range(2):
        out = subprocess.run([sys.executable, "-c", _DEGENERATE], env=env,
                             capture_output=True, text=True, cwd=tmp_path)
        assert out.returncode == 0, out.stderr  # a signal would be negative
        results.append(json.loads(out.stdout.strip().splitlines()[-1]))
    assert [(r["source"], r["numba"]) for r in results] == [("numba", True),
                                                            ("native cache", False)]
    for r in results:
        assert not r["dy_finite"] and r["adot"] == "nan"
        assert r["solved"].startswith("DOP853 failed")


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
