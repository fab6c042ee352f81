"""Compiling the scalar kernels into numba entry points whose disk cache hits.

numba resolves a callee through the caller's globals, and keys a cached function by
its own source file, its bytecode and, for a closure, the pickled values it closes
over. Two consequences for code built from the kernels of :mod:`analytic.slug`:

* the kernels are plain functions, so a caller is compiled from a copy of itself
  whose globals name the compiled kernels (:func:`with_globals`);
* an edit of a kernel in another file does not invalidate the caller's cache, and a
  closure over a compiled function never hits (its pickle differs per process). The
  cached entry points therefore close over one integer, :func:`source_key`: a hash of
  everything they are compiled from, the same in every process;
* numba names a compiled function by its qualified name and a per-process counter, and
  the JIT links by name: two cached libraries loaded into one process whose functions
  have the same name (the same entry point compiled for two friction laws, each first
  in its own process) resolve to whichever was loaded first, so the second law ran the
  first one's code. Every copy made for a key therefore carries the key in its
  qualified name (``with_globals(..., key=...)``): equal names then mean equal code.
"""

from __future__ import annotations

import hashlib
import inspect
import types


def with_globals(fn, extra: dict, key: int | None = None):
    """The same function with some globals swapped (for their compiled versions); with
    ``key`` (a :func:`source_key`) its qualified name carries the key (module docstring)."""
    g = dict(fn.__globals__)
    g.update(extra)
    new = types.FunctionType(fn.__code__, g, fn.__name__, fn.__defaults__, fn.__closure__)
    if key is not None:
        new.__qualname__ = f"{fn.__qualname__}__k{key:x}"
    return new


def source_key(name: str, *modules: types.ModuleType) -> int:
    """A 62-bit hash of ``name`` and of the source of ``modules`` (a cache key)."""
    digest = hashlib.sha256(name.encode())
    for module in modules:
        digest.update(inspect.getsource(module).encode())
    return int.from_bytes(digest.digest()[:8], "little") >> 2
