"""A disk cache of numba-compiled C callbacks that a later process loads without numba.

numba's own disk cache needs numba to load it: importing numba and initializing its
compiler (its target registries import scipy.linalg and numba's random and linalg
code) costs about half a second of every fresh process, for a right-hand side that
then loads in milliseconds. This module keeps the machine code of a compiled
``numba.cfunc`` (an ELF object, as numba's cache does) and loads it with llvmlite's
MCJIT alone: the same bytes numba would run, at the same address semantics, so a run
through a loaded callback is bitwise the run through numba's.

* :func:`store` writes the object of a cfunc that numba has just compiled, with a
  header naming its symbol and a SHA-256 digest of the header and object together;
  :func:`load` returns the callback's address, or None when there is no entry, or when
  the entry fails its digest or header checks (one line on stderr says so; the caller
  then compiles with numba and stores a fresh entry). The digest is checked before any
  byte of the object reaches the linker.
* The entry's key covers everything the machine code depends on: the caller's source
  key (:func:`analytic._jit.source_key`), the numba, llvmlite and Python versions,
  the host CPU and its features, and every ``NUMBA_*`` environment variable.
* Only a callback that cannot fail is stored. A numba ``cfunc`` returns nothing to its
  C caller: when its body raises, numba's wrapper prints the exception as unraisable
  and returns with the outputs unwritten, and it does so through numba's runtime
  helpers, which do not exist in a process without numba. The callers compile with
  ``error_model="numpy"`` (a division by zero gives inf or NaN, which the integrator
  and the finite checks refuse, instead of raising), and :func:`store` proves from the
  compiled module's IR that the function the wrapper calls returns status 0 on every
  path (:func:`_never_fails`): the wrapper's error branch is then dead code; and that
  no code calls numba's release of an array's memory (:func:`_releases_memory`). An
  object whose callee may fail, that may release memory, or that needs any other
  symbol missing from the process (numba's allocator, say), is not stored; numba then
  runs it in every process. The runtime helpers of those dead paths are bound to
  ``abort`` when an entry is loaded, since a symbol must resolve for the object to link.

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

FORMAT = 2
"""Version of the entry format: a line with the SHA-256 hex digest of the rest, a JSON
header line, then the object's bytes."""

WRAPPER_ERROR_HELPERS = frozenset({
    "numba_do_raise", "numba_gil_ensure", "numba_gil_release",
    "numba_runtime_build_excinfo_struct", "numba_unpickle",  # reporting an exception
    "NRT_Free", "NRT_MemInfo_call_dtor",  # freeing an array that owns memory
})
"""numba runtime symbols a stored object may still declare: those of the wrapper's
error branch, dead once :func:`_never_fails` holds (module docstring), and those of
the release of an array that owns memory, dead once no code calls them or numba's
``NRT_decref`` (:data:`_RELEASE`; the carrays here own no memory)."""

_RELEASE = frozenset({"NRT_decref", "NRT_Free", "NRT_MemInfo_call_dtor"})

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


def _missing_symbols(module) -> list[str]:
    """Symbols the compiled module declares without defining and that this process
    does not provide (libm and the Python C API are in the process; LLVM's intrinsics,
    ``llvm.*``, become instructions or libm calls when the object is generated)."""
    process = ctypes.CDLL(None)
    declared = [f.name for f in module.functions if f.is_declaration]
    declared += [g.name for g in module.global_variables if g.is_declaration]
    return sorted(s for s in set(declared)
                  if not s.startswith("llvm.") and not hasattr(process, s))


def _never_fails(module, wrapper: str) -> bool:
    """Whether every defined function the cfunc ``wrapper`` calls for a status (numba's
    calling convention: an i32, 0 for success) returns 0 on every path, following the
    returned value through calls, phi nodes and selects; anything else (a status
    constant other than 0, a value of another kind) counts as a possible failure."""
    fn = module.get_function(wrapper)
    callees = [list(i.operands)[-1] for b in fn.blocks for i in b.instructions
               if i.opcode == "call" and str(i.type) == "i32"]
    seen: dict[str, bool] = {}
    return bool(callees) and all(_status_zero(module, c.name, seen) for c in callees)


def _releases_memory(module, wrapper: str) -> bool:
    """Whether any function of the module calls one of :data:`_RELEASE` (an array that
    owns memory would be freed on that path), apart from ``NRT_decref`` itself and the
    cfunc ``wrapper``, whose only such call frees the exception it reports (its error
    branch, dead by :func:`_never_fails`)."""
    return any(i.opcode == "call" and list(i.operands)[-1].name in _RELEASE
               for f in module.functions if f.name not in ("NRT_decref", wrapper)
               for b in f.blocks for i in b.instructions)


def _status_zero(module, name: str, seen: dict[str, bool]) -> bool:
    """Every ``ret`` of the defined function ``name`` returns 0 (see :func:`_never_fails`;
    ``seen`` holds the answers so far, a function still on the path counting as 0, which
    holds by induction)."""
    if name not in seen:
        seen[name] = True
        seen[name] = _returns_zero(module, name, seen)
    return seen[name]


def _returns_zero(module, name: str, seen: dict[str, bool]) -> bool:
    try:
        fn = module.get_function(name)
    except NameError:  # an indirect call, say
        return False
    if fn.is_declaration:
        return False
    defs = {i.name: i for b in fn.blocks for i in b.instructions if i.name}

    def zero(value) -> bool:
        if not value.name:  # a constant: "i32 0"
            return str(value).split() == ["i32", "0"]
        inst = defs.get(value.name)
        if inst is None:  # an argument, a global: not a known status
            return False
        ops = list(inst.operands)
        if inst.opcode == "call":
            return bool(ops[-1].name) and _status_zero(module, ops[-1].name, seen)
        if inst.opcode == "phi":
            return all(zero(v) for v in ops)
        if inst.opcode == "select":
            return zero(ops[1]) and zero(ops[2])
        return False

    rets = [i for b in fn.blocks for i in b.instructions if i.opcode == "ret"]
    operands = [list(r.operands) for r in rets]
    return all(len(ops) == 1 and zero(ops[0]) for ops in operands)


def _digest(body: bytes) -> bytes:
    return hashlib.sha256(body).hexdigest().encode()


def store(name: str, source_key: int, cfunc) -> Path | None:
    """Write the machine code of ``cfunc`` (a ``numba.cfunc`` compiled in this process,
    not loaded from numba's cache) as the entry ``name``; returns its path, or None
    when it cannot be stored (a callee that may fail, an unresolvable symbol, an
    unwritable directory; module docstring)."""
    try:
        obj = cfunc._library._get_compiled_object()
        module = _llvm().parse_assembly(cfunc.inspect_llvm())
        missing = _missing_symbols(module)
        storable = (set(missing) <= WRAPPER_ERROR_HELPERS
                    and _never_fails(module, cfunc.native_name)
                    and not _releases_memory(module, cfunc.native_name))
    except (AttributeError, RuntimeError, ValueError, NameError):  # numba or llvmlite
        return None  # changed: no entry, numba runs
    if not storable:
        return None
    digest = entry_key(name, source_key)
    header = {"format": FORMAT, "key": digest, "symbol": cfunc.native_name,
              "stubs": missing, "size": len(obj)}
    body = json.dumps(header).encode() + b"\n" + obj
    path = _path(name, digest)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
        os.chmod(tmp, 0o644)  # mkstemp makes 0600; the entry is as readable as numba's
        with os.fdopen(fd, "wb") as fh:
            fh.write(_digest(body) + b"\n" + body)
        os.replace(tmp, path)
    except OSError:
        return None
    return path


def load(name: str, source_key: int) -> int | None:
    """The address of the entry ``name`` compiled from ``source_key`` (a C function
    pointer valid for the life of the process), or None when there is no such entry or
    it fails its checks (then one line on stderr names it; module docstring)."""
    digest = entry_key(name, source_key)
    path = _path(name, digest)
    try:
        data = path.read_bytes()
    except OSError:
        return None
    checksum, _, body = data.partition(b"\n")
    header = None
    if checksum == _digest(body):
        try:
            line, obj = body.split(b"\n", 1)
            header = json.loads(line)
        except ValueError:
            header = None
    if not (isinstance(header, dict) and header.get("format") == FORMAT
            and header.get("key") == digest and header.get("size") == len(obj)
            and set(header.get("stubs", ())) <= WRAPPER_ERROR_HELPERS):
        print(f"amaps-mj: note: the compiled-code cache entry {path} is damaged (its "
              "SHA-256 or header does not match); recompiling it with numba", file=sys.stderr)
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
