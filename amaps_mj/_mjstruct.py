"""Byte offsets of mjData fields, for native code that reads MuJoCo structs by raw pointer.

The numba passive-force callback (:mod:`amaps_mj.damping`) receives ``const mjModel*``
and ``mjData*`` and must find ``d->qvel``, ``d->qfrc_passive`` and ``d->ctrl`` in the
struct. Offsets are found in two independent ways, and used only if both agree:

1. **Layout from the documented declaration.** ``mujoco.introspect.structs`` is the
   machine-readable form of the wheel's own ``mjdata.h`` (generated from the header
   of the same release). Each struct is rebuilt as a ``ctypes.Structure``, which applies
   the platform's C ABI alignment rules; this gives every field's offset and
   ``sizeof(mjData)``.
2. **Live pointer search.** A small model with non-empty ``qvel``, ``qfrc_passive``,
   ``ctrl``, ``act`` ... is compiled; the bytes of its ``mjData`` struct (at
   ``MjData._address``, ``sizeof(mjData)`` long, from step 1) are read and each 8-byte
   aligned word is compared with the data pointers of the numpy views
   (``d.qvel.ctypes.data`` ...). Each pointer value must occur at the offset step 1
   predicts, and anywhere else only in a pointer field whose array is empty in the
   probe (an empty array gets the address of the next one in ``d->buffer``).

If the release changed the layout so that the two disagree, :func:`data_offsets`
raises :class:`StructLayoutError` instead of letting native code write to the
wrong address. The check runs once per process (cached).
"""

from __future__ import annotations

import ctypes
import functools

import mujoco
import numpy as np
from mujoco.introspect import ast_nodes, structs

__all__ = ["StructLayoutError", "data_offsets", "data_struct_size", "verify_offsets"]


class StructLayoutError(RuntimeError):
    """The mjData layout derived from the headers does not match the loaded library."""


_SCALARS = {
    "int": ctypes.c_int,
    "unsigned int": ctypes.c_uint,
    "char": ctypes.c_char,
    "unsigned char": ctypes.c_ubyte,
    "float": ctypes.c_float,
    "double": ctypes.c_double,
    "mjtNum": ctypes.c_double,
    "mjtByte": ctypes.c_ubyte,
    "mjtBool": ctypes.c_bool,
    "mjtSize": ctypes.c_int64,
    "size_t": ctypes.c_size_t,
    "uintptr_t": ctypes.c_size_t,
    "uint64_t": ctypes.c_uint64,
    "int64_t": ctypes.c_int64,
}

# Pointer fields verified against live numpy views (all mjtNum*). Not qpos: it is the
# first array of d->buffer, so its value also appears in the `buffer` field.
_VERIFIED = ("qvel", "act", "ctrl", "qfrc_applied", "qacc", "act_dot",
             "qfrc_passive", "qfrc_bias", "actuator_force")


def _ctype(node, cache):
    if isinstance(node, ast_nodes.PointerType):
        return ctypes.c_void_p
    if isinstance(node, ast_nodes.ArrayType):
        t = _ctype(node.inner_type, cache)
        for n in reversed(node.extents):
            t = t * n
        return t
    if isinstance(node, ast_nodes.ValueType):
        if node.name in _SCALARS:
            return _SCALARS[node.name]
        if node.name in structs.STRUCTS:
            return _struct(node.name, cache)
    raise StructLayoutError(f"no ctypes mapping for C type {node}")


def _struct(name, cache):
    if name not in cache:
        decl = structs.STRUCTS[name]
        fields = []
        for f in decl.fields:
            if not isinstance(f, ast_nodes.StructFieldDecl):
                raise StructLayoutError(f"{name}: unsupported member {f}")
            fields.append((f.name, _ctype(f.type, cache)))
        cache[name] = type(name, (ctypes.Structure,), {"_fields_": fields})
    return cache[name]


@functools.cache
def _mjdata_ctypes():
    return _struct("mjData", {})


def data_struct_size() -> int:
    """sizeof(mjData) in bytes, from the introspected declaration."""
    return ctypes.sizeof(_mjdata_ctypes())


_PROBE_XML = """
<mujoco>
  <worldbody>
    <body>
      <joint name="h" type="hinge"/>
      <geom size="0.1"/>
    </body>
  </worldbody>
  <actuator>
    <general joint="h" dyntype="integrator" gainprm="0"/>
  </actuator>
</mujoco>
"""


@functools.cache
def data_offsets() -> dict[str, int]:
    """Byte offsets of every mjData field, verified against the loaded library.

    Returns ``{field name: offset in bytes from the start of mjData}``. Raises
    :class:`StructLayoutError` if the declared layout and the live struct disagree.
    """
    cls = _mjdata_ctypes()
    offsets = {name: getattr(cls, name).offset for name, _ in cls._fields_}
    verify_offsets(offsets, ctypes.sizeof(cls))
    return offsets


def verify_offsets(offsets: dict[str, int], size: int) -> None:
    """Check claimed mjData ``offsets`` (bytes) against a live probe struct of ``size`` bytes.

    Every pointer field in ``_VERIFIED`` must hold its numpy view's data pointer at the
    claimed offset; the same value elsewhere in the struct is allowed only in a pointer
    field whose array is empty. Raises :class:`StructLayoutError` otherwise.
    """
    cls = _mjdata_ctypes()
    m = mujoco.MjModel.from_xml_string(_PROBE_XML)
    d = mujoco.MjData(m)
    words = np.frombuffer(ctypes.string_at(d._address, size - size % 8), dtype=np.uint64)
    by_offset = {off: name for name, off in offsets.items()}
    for name in _VERIFIED:
        arr = getattr(d, name)
        if arr.size == 0:
            raise StructLayoutError(f"probe model has an empty d.{name}")
        hits = [int(h) * 8 for h in np.flatnonzero(words == np.uint64(arr.ctypes.data))]
        if offsets[name] not in hits:
            raise StructLayoutError(
                f"d.{name} pointer not at byte {offsets[name]} of mjData where the headers "
                f"put it (found at {hits}): mujoco {mujoco.__version__} layout changed")
        for h in hits:
            if h != offsets[name] and not _is_empty_pointer_field(d, cls, by_offset.get(h)):
                raise StructLayoutError(
                    f"d.{name} pointer value also found at byte {h} of mjData "
                    f"({by_offset.get(h, 'not a field start')}): ambiguous layout")


def _is_empty_pointer_field(d, cls, name) -> bool:
    """True for a pointer field whose array is empty in ``d``.

    An empty array is given the address of the next array in d->buffer, so its
    pointer legitimately equals a neighbour's. (``buffer`` itself equals qpos.)
    """
    if name is None or dict(cls._fields_)[name] is not ctypes.c_void_p:
        return False
    view = getattr(d, name, None)
    return isinstance(view, np.ndarray) and view.size == 0
