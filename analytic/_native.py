"""A disk cache of numba-compiled C callbacks that a later process loads without numba.

numba's own disk cache needs numba to load it: importing numba and initializing its
compiler (its target registries import scipy.linalg and numba's random and linalg
code) costs about half a second of every fresh process, for a right-hand side that
then loads in milliseconds. This module keeps the machine code of a compiled
``numba.cfunc`` (an ELF object, as numba's cache does) and loads it with llvmlite's
MCJIT alone: the same bytes numba would run, at the same address semantics, so a run
through a loaded callback is bitwise the run through numba's.

* :func:`store` writes the object of a cfunc that numba has just compiled, with a
  header naming its symbol; :func:`load` returns the callback's address, or None when
  the entry is missing, stale or unreadable (the caller then compiles with numba).
* The entry's key covers everything the machine code depends on: the caller's source
  key (:func:`analytic._jit.source_key`), the numba, llvmlite and Python versions,
  the host CPU and its features, and every ``NUMBA_*`` environment variable.
* The object refers to a few numba runtime helpers that only an error path reaches (a
  Python exception raised inside the callback, a reference count reaching zero on an
  array that owns memory: the callbacks here allocate nothing and raise only on a
  division by zero, impossible for a validated configuration). Without numba loaded
  those helpers do not exist, so they are bound to ``abort``: reaching one stops the
  process loudly instead of continuing with an undefined derivative. An object that
  needs any other symbol missing from the process is not stored at all.

Where: ``$AMAPS_MJ_CACHE_DIR`` if set, else ``analytic/__pycache__/native`` when the
package directory is writable (beside numba's cache), else ``~/.cache/amaps-mj/native``.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import json
import os
import platform
import sys
import tempfile
from importlib import metadata
from pathlib import Path

FORMAT = 1
"""Version of the entry format (header line, then the object's bytes)."""

ERROR_PATH_HELPERS = frozenset({
    "numba_do_raise", "numba_gil_ensure", "numba_gil_release",
    "numba_runtime_build_excinfo_struct", "numba_unpickle",  # raising an exception
    "NRT_Free", "NRT_MemInfo_call_dtor",  # freeing an array that owns memory
})
"""numba runtime symbols an object may refer to: reached only on the error paths named
in the module docstring, bound to ``abort`` when loaded without numba."""

_ENGINES: list = []  # the MCJIT engines own the loaded code: kept for the process


def cache_dir() -> Path:
    """The directory of the entries (module docstring, "Where")."""
    env = os.environ.get("AMAPS_MJ_CACHE_DIR")
    if env:
        return Path(env)
    here = Path(__file__).resolve().parent / "__pycache__" / "native"
    parent = here.parent
    if os.access(parent if parent.exists() else parent.parent, os.W_OK):
        return here
    return Path.home() / ".cache" / "amaps-mj" / "native"


@functools.cache
def _llvm():
    import llvmlite.binding as llvm

    llvm.initialize_native_target()
    llvm.initialize_native_asmprinter()
    return llvm


@functools.cache
def _toolchain() -> dict:
    """The versions and host CPU the machine code depends on (read once per process:
    the package metadata costs milliseconds a look-up)."""
    llvm = _llvm()
    return {"numba": metadata.version("numba"), "llvmlite": metadata.version("llvmlite"),
            "python": sys.version, "machine": platform.machine(),
            "cpu": llvm.get_host_cpu_name(),
            "features": llvm.get_host_cpu_features().flatten()}


def entry_key(name: str, source_key: int) -> str:
    """A hex digest of everything the compiled machine code depends on."""
    parts = {
        "format": FORMAT, "name": name, "source": source_key, **_toolchain(),
        "env": sorted((k, v) for k, v in os.environ.items() if k.startswith("NUMBA_")),
    }
    return hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()


def _path(name: str, digest: str) -> Path:
    return cache_dir() / f"{name}-{digest[:24]}.nbo"


def _missing_symbols(ir: str) -> list[str]:
    """Symbols the compiled module declares without defining and that this process
    does not provide (libm and the Python C API are in the process; LLVM's intrinsics,
    ``llvm.*``, become instructions or libm calls when the object is generated)."""
    llvm = _llvm()
    module = llvm.parse_assembly(ir)
    process = ctypes.CDLL(None)
    declared = [f.name for f in module.functions if f.is_declaration]
    declared += [g.name for g in module.global_variables if g.is_declaration]
    return sorted(s for s in set(declared)
                  if not s.startswith("llvm.") and not hasattr(process, s))


def store(name: str, source_key: int, cfunc) -> Path | None:
    """Write the machine code of ``cfunc`` (a ``numba.cfunc`` compiled in this process,
    not loaded from numba's cache) as the entry ``name``; returns its path, or None
    when it cannot be stored (an unresolvable symbol, an unwritable directory)."""
    library = cfunc._library
    try:
        obj = library._get_compiled_object()
        missing = _missing_symbols(library.get_llvm_str())
    except (AttributeError, RuntimeError):  # numba's internals moved: no entry, numba runs
        return None
    if not set(missing) <= ERROR_PATH_HELPERS:
        return None
    digest = entry_key(name, source_key)
    header = {"format": FORMAT, "key": digest, "symbol": cfunc.native_name,
              "stubs": missing, "size": len(obj)}
    path = _path(name, digest)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
        os.chmod(tmp, 0o644)  # mkstemp makes 0600; the entry is as readable as numba's
        with os.fdopen(fd, "wb") as fh:
            fh.write(json.dumps(header).encode() + b"\n" + obj)
        os.replace(tmp, path)
    except OSError:
        return None
    return path


def load(name: str, source_key: int) -> int | None:
    """The address of the entry ``name`` compiled from ``source_key`` (a C function
    pointer valid for the life of the process), or None when there is no such entry."""
    try:
        digest = entry_key(name, source_key)
        data = _path(name, digest).read_bytes()
        line, obj = data.split(b"\n", 1)
        header = json.loads(line)
    except (OSError, ValueError):
        return None
    if (header.get("format") != FORMAT or header.get("key") != digest
            or header.get("size") != len(obj)
            or not set(header.get("stubs", ())) <= ERROR_PATH_HELPERS):
        return None
    llvm = _llvm()
    abort = ctypes.cast(ctypes.CDLL(None).abort, ctypes.c_void_p).value
    for symbol in header["stubs"]:
        if not llvm.address_of_symbol(symbol):  # numba, if loaded, has the real one
            llvm.add_symbol(symbol, abort)
    target = llvm.Target.from_default_triple().create_target_machine()
    engine = llvm.create_mcjit_compiler(llvm.parse_assembly(""), target)
    engine.add_object_file(llvm.ObjectFileRef.from_data(obj))
    engine.finalize_object()
    address = engine.get_function_address(header["symbol"])
    if not address:
        return None
    _ENGINES.append(engine)
    return address
