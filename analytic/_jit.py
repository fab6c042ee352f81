"""Compiling the scalar kernels into numba entry points whose disk cache hits.

numba resolves a callee through the caller's globals, and keys a cached function by
its own source file, its bytecode and, for a closure, the pickled values it closes
over. Two consequences for code built from the kernels of :mod:`analytic.slug`:

* the kernels are plain functions, so a caller is compiled from a copy of itself
  whose globals name the compiled kernels (:func:`with_globals`);
* an edit of a kernel in another file does not invalidate the caller's cache, and a
  closure over a compiled function never hits (its pickle differs per process). The
  cached entry points therefore close over one integer, :func:`source_key`: a hash of
  everything they are compiled from, the same in every process.
"""

from __future__ import annotations

import hashlib
import inspect
import types


def with_globals(fn, extra: dict):
    """The same function with some globals swapped (for their compiled versions)."""
    g = dict(fn.__globals__)
    g.update(extra)
    return types.FunctionType(fn.__code__, g, fn.__name__, fn.__defaults__, fn.__closure__)


def source_key(name: str, *modules: types.ModuleType) -> int:
    """A 62-bit hash of ``name`` and of the source of ``modules`` (a cache key)."""
    digest = hashlib.sha256(name.encode())
    for module in modules:
        digest.update(inspect.getsource(module).encode())
    return int.from_bytes(digest.digest()[:8], "little") >> 2
