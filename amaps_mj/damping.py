"""Blasius wall friction on the mercury slug, as a MuJoCo passive-force callback.

The law (docs/model.md, state and equations), on the slug hinge with rate a' = qvel[dof]
(rad/s):

    Q = -K sign(a') |a'|^(7/4)          generalized torque, N m, ADDED to qfrc_passive[dof]
    P = -Q a' = K |a'|^(11/4) >= 0      dissipated power, W

with K in N m s^(7/4) (:attr:`analytic.config.AmapsConfig.blasius_K`). The law is not
written here: the native callback and its Python twin both call the friction kernel of
:mod:`analytic.slug` (``FrictionLaw.callback_law`` of the configured ``friction_law``;
Blasius by default), which numba compiles into the callback. For Blasius that is
:func:`analytic.slug.blasius_law_roots`: the powers as |a'|^(3/4) = sqrt(|a'|)
sqrt(sqrt(|a'|)); square roots are correctly rounded in IEEE 754, so the native and the
Python implementations give bitwise equal results (a ``pow`` from two different maths
libraries need not), and it is faster than ``pow``.

Mechanism: a numba ``cfunc``
----------------------------
``mujoco.set_mjcb_passive`` accepts a ``ctypes`` function pointer and then stores the raw
pointer in ``mjcb_passive``: MuJoCo calls it with no Python and no GIL (MuJoCo Python
docs, "Callbacks"). The callback here is a numba ``cfunc`` of C type
``void (const mjModel*, mjData*)``, compiled at first use and cached on disk by numba
(a fresh process loads it: about 0.35 s of CPU instead of 0.55 s). Chosen over

* a C library compiled at install or first use: needs a C compiler on every machine,
  and a build step in packaging; numba is already a dependency (analytic engine);
* a MuJoCo passive-force engine plugin: must be compiled against the headers and linked
  to libmujoco of the exact MuJoCo version, per platform; the same compiler problem,
  plus a plugin instance declared in every MJCF.

The cfunc reads mjData by raw pointer, so it needs the byte offsets of ``d->qvel``,
``d->qfrc_passive`` and ``d->ctrl``. They come from :mod:`amaps_mj._mjstruct`: the
struct layout is rebuilt from ``mujoco.introspect`` (the wheel's own header in machine
form) with ``ctypes``, then checked against the live pointers of a probe ``MjData``
(each pointer value found where the headers put it, nowhere else except empty-array
aliases). Any disagreement raises before a native callback is ever installed. mjModel is
not read at all: the model pointer is only the key of the registry. The offsets and the
registry address are not compiled in (the cached code must serve every process): the
callback reads them from a small context block (``_CTX``) that it finds by symbol name,
filled in from this process's verified offsets before the callback is handed out.

Registry (the callback is process-global)
-----------------------------------------
``mjcb_passive`` is one global pointer for all models. The callback therefore looks the
model pointer up in a fixed-capacity registry (a numpy buffer, never reallocated, whose
address is in the context block): ``model address -> (slug dof address, energy ctrl
index, K, a_c)``, K and a_c the friction law's coefficient and crossover rate (rad/s; 0
for Blasius), so models of one law with different slugs step together; one entry per
damped hinge (a model with several ring dampers, docs/model.md §15, has one entry per slug
hinge, each with its own K, a_c and energy state; the callback applies every entry of the
model). A model that is not registered gets nothing added: a rigid model, and any
model being compiled (MuJoCo 4.0.1 evaluates one step on the new mjModel inside the
compiler, calling mjcb_passive once, four times with RK4, before Python holds the model;
registration comes after compiling).
Registration, K and removal are managed by the context manager :func:`blasius_damping`.

Blocks may overlap in any order, also on threads (``mj_step`` releases the GIL, so models
really step at the same time): installation is reference-counted under a lock. The first
registration saves the callback installed before (or None) and installs the Blasius one;
the last removal restores it; blocks in between only add and remove registry entries.
The native callback reads the registry without a lock while other threads change it, so
entries never move: an entry is written completely before its key (the model address) is
published, and removal clears only the key, one aligned 8-byte store. A reader therefore
sees each entry either whole or absent, and the entries of other models not at all
changed. Native and Python blocks cannot be open at the same time (one callback serves
all registered models).

Energy state, integrated inside the integrator
----------------------------------------------
:func:`add_energy_state` adds an actuator with ``dyntype="integrator"`` and zero gain and
bias (it applies no force). The callback writes the power P into its ``ctrl``; since
``mj_passive`` (inside ``mj_fwdVelocity``) runs before ``mj_fwdActuation`` computes
``act_dot = ctrl``, the activation E = act[actuator_actadr] obeys dE/dt = P(t) and is
integrated by MuJoCo's own integrator, at every RK4 stage, with the integrator's own
order (tests/test_damping.py checks 4th order for RK4). Consequences: the energy
actuator's ``ctrl`` is owned by the callback (anything written there is overwritten at
the next step; after a step it holds the power of the last RK4 stage, not of the new
state); disabling actuation (``mjDSBL_ACTUATION``) freezes E.

Integrators: the callback force is explicit in all of them (MuJoCo issue 2433: custom
passive forces from ``mjcb_passive`` or plugins do not enter ``qDeriv``, so implicit and
implicitfast do not treat them implicitly).

The pure-Python implementation :func:`python_passive` of the same law, installed with
``blasius_damping(..., native=False)``, is kept as a reference; it costs about 2 us per
call (benchmarks/bench_callback.py) and, unlike the native one, makes any model compile
fail while it is installed (the bindings cannot wrap the model still being compiled).
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import math
import threading
from collections.abc import Iterator
from dataclasses import dataclass

import mujoco
import numpy as np

from amaps_mj import _mjstruct
from analytic import slug

DEFAULT_FRICTION_LAW = "blasius"

__all__ = [
    "ENERGY_ACTUATOR",
    "BlasiusDamping",
    "add_energy_state",
    "blasius_dampers",
    "blasius_damping",
    "blasius_law",
    "native_callback",
    "python_passive",
    "registered_models",
]

ENERGY_ACTUATOR = "blasius_energy"
"""Default name of the energy-state actuator added by :func:`add_energy_state`."""

_CAPACITY = 64
"""Damped hinges (registry entries) that can be registered at the same time."""

# Registry, read by the native callback through its address (never reallocated):
#   word 0: number n of slots in use; slot i (0 <= i < n) at words 1+5i .. 5+5i:
#   model address (0: free slot), slug dof address, energy ctrl index (-1: none),
#   K and a_c as float64 bits. Slots never move while models are registered (module
#   docstring).
_ENTRY = 5
_REG = np.zeros(1 + _ENTRY * _CAPACITY, dtype=np.int64)
_REG_F = _REG.view(np.float64)
# Mirror for the Python implementation: model address -> [(dof, ctrl index, K, a_c), ...].
_PY_REG: dict[int, list[tuple[int, int, float, float]]] = {}


@dataclass
class _Installation:
    """The process-wide installation state, changed only under ``_LOCK``."""

    count: int = 0
    """Open :func:`blasius_damping` blocks."""
    previous: object = None
    """The mjcb_passive that was installed before the first open block."""
    native: bool | None = None
    """Kind of the installed callback while count > 0."""
    friction_law: str | None = None
    """Name of the installed callback's friction law while count > 0."""
    law: object = None
    """That law's kernel (a', K, a_c) -> (Q, P), for the Python callback."""
    callback: object = None
    """The installed callback object (kept alive while MuJoCo holds its pointer)."""


_LOCK = threading.Lock()
_STATE = _Installation()


def blasius_law(alpha_dot: float, K: float) -> tuple[float, float]:
    """(Q, P) for a slug rate ``alpha_dot`` (rad/s) and K (N m s^(7/4)), scalar floats.

    Q = -K sign(a')|a'|^(7/4) (N m), P = K|a'|^(11/4) (W):
    :func:`analytic.slug.blasius_law_roots`, the kernel the native callback runs (bitwise
    equal results). NaN rates give NaN.
    """
    return slug.blasius_law_roots(float(alpha_dot), float(K))


def python_passive(m: mujoco.MjModel, d: mujoco.MjData) -> None:
    """The friction law as a Python ``mjcb_passive`` callable (reference implementation).

    Adds Q to ``d.qfrc_passive[dof]`` and writes P to ``d.ctrl[energy]`` for a registered
    model; does nothing for any other model.
    """
    for dof, ctrl, K, ac in _PY_REG.get(m._address, ()):
        q, p = _STATE.law(float(d.qvel[dof]), K, ac)
        d.qfrc_passive[dof] += q
        if ctrl >= 0:
            d.ctrl[ctrl] = p


_CTX_SYMBOL = "amaps_mj_damping_context_v1"
# What the native callback reads at run time, through the external symbol above (so
# the compiled code holds no process-specific address and can be cached on disk):
#   word 0: registry address; words 1..3: byte offsets of d->qvel, d->qfrc_passive,
#   d->ctrl (verified by _mjstruct in this process before any callback is installed).
_CTX = (ctypes.c_int64 * 4)()


def native_callback(friction_law: str = DEFAULT_FRICTION_LAW):
    """The compiled callback (a numba ``cfunc``; pass ``.ctypes`` to set_mjcb_passive)
    applying the named law of :data:`analytic.slug.FRICTION_LAWS`.

    Built once per process and law, and cached on disk by numba: the registry address
    and the verified mjData offsets are read at run time from a context block that
    the compiled code finds by symbol name (:data:`_CTX_SYMBOL`), filled in before the
    callback is returned. The cache key is a hash of the law's name and of this
    module's and :mod:`analytic.slug`'s source (:mod:`analytic._jit`).
    """
    return _native_callback(friction_law)


@functools.cache
def _native_callback(friction_law: str):
    import sys

    from llvmlite import binding as llvm
    from numba import cfunc, njit, types

    from analytic._jit import source_key, with_globals

    off = _mjstruct.data_offsets()
    _CTX[:] = (_REG.ctypes.data, off["qvel"], off["qfrc_passive"], off["ctrl"])
    llvm.add_symbol(_CTX_SYMBOL, ctypes.addressof(_CTX))
    prims = _primitives()
    key = source_key(friction_law, sys.modules[__name__], slug)
    template = _passive_template(key)
    # numpy's error model: a division by zero gives inf or NaN instead of raising, so no
    # path of the callback fails (a cfunc cannot report an exception to MuJoCo: numba
    # would print it and return with the force unwritten); MuJoCo's warnings and the
    # run's finite checks see the NaN.
    law = njit(error_model="numpy")(slug.friction_law(friction_law).callback_law)
    fn = with_globals(template, {**prims, "law": law}, key)
    return cfunc(types.void(types.voidptr, types.voidptr), nopython=True, cache=True,
                 error_model="numpy")(fn)


@functools.cache
def _primitives() -> dict:
    """numba intrinsics for raw memory access: addr (pointer -> int64), load_i64,
    load_f64, store_f64 (at an int64 address) and ctx (the address of the context)."""
    from llvmlite import ir
    from numba import types
    from numba.extending import intrinsic

    @intrinsic
    def addr(typingctx, p):
        def codegen(context, builder, signature, args):
            return builder.ptrtoint(args[0], ir.IntType(64))
        return types.int64(p), codegen

    @intrinsic
    def load_i64(typingctx, a):
        def codegen(context, builder, signature, args):
            return builder.load(builder.inttoptr(args[0], ir.IntType(64).as_pointer()))
        return types.int64(types.int64), codegen

    @intrinsic
    def load_f64(typingctx, a):
        def codegen(context, builder, signature, args):
            return builder.load(builder.inttoptr(args[0], ir.DoubleType().as_pointer()))
        return types.float64(types.int64), codegen

    @intrinsic
    def store_f64(typingctx, a, x):
        def codegen(context, builder, signature, args):
            builder.store(args[1], builder.inttoptr(args[0], ir.DoubleType().as_pointer()))
            return context.get_dummy_value()
        return types.void(types.int64, types.float64), codegen

    @intrinsic
    def ctx(typingctx):
        def codegen(context, builder, signature, args):
            gv = builder.module.globals.get(_CTX_SYMBOL)
            if gv is None:  # an external declaration, resolved when the code is linked
                gv = ir.GlobalVariable(builder.module, ir.IntType(64), _CTX_SYMBOL)
            return builder.ptrtoint(gv, ir.IntType(64))
        return types.int64(), codegen

    return {"addr": addr, "load_i64": load_i64, "load_f64": load_f64,
            "store_f64": store_f64, "ctx": ctx}


def _passive_template(key: int):
    """The callback's source, closing over the cache key alone (the primitives and the
    law kernel are bound through the globals by :func:`native_callback`)."""

    def blasius_passive(m, d):  # pragma: no cover - runs in C
        if key < 0:  # never: ties the cache entry to the key
            return
        c = ctx()  # noqa: F821 - the primitives are bound in native_callback
        reg = load_i64(c)  # noqa: F821
        mkey = addr(m)  # noqa: F821
        n = load_i64(reg)  # noqa: F821
        for i in range(n):
            entry = reg + 8 * (1 + _ENTRY * i)
            if load_i64(entry) != mkey:  # noqa: F821
                continue
            dof = load_i64(entry + 8)  # noqa: F821
            ctrl = load_i64(entry + 16)  # noqa: F821
            K = load_f64(entry + 24)  # noqa: F821
            ac = load_f64(entry + 32)  # noqa: F821
            dp = addr(d)  # noqa: F821
            v = load_f64(load_i64(dp + load_i64(c + 8)) + 8 * dof)  # noqa: F821
            q, p = law(v, K, ac)  # noqa: F821
            slot = load_i64(dp + load_i64(c + 16)) + 8 * dof  # noqa: F821
            store_f64(slot, load_f64(slot) + q)  # noqa: F821
            if ctrl >= 0:
                store_f64(load_i64(dp + load_i64(c + 24)) + 8 * ctrl, p)  # noqa: F821
            # no return: a model with several damped hinges has one entry per hinge

    return blasius_passive


def registered_models() -> list[int]:
    """Addresses of the models currently registered (for diagnostics and tests)."""
    with _LOCK:
        n = int(_REG[0])
        keys = (int(_REG[1 + _ENTRY * i]) for i in range(n))
        return [k for k in keys if k != 0]


def _register(model_address: int, entries: list[tuple[int, int, float, float]]) -> None:
    """Add one entry per (dof, ctrl, K, a_c) (caller holds ``_LOCK``): payload first, then the
    key, then n."""
    if model_address in _PY_REG:
        raise ValueError("Blasius damping is already installed for this model")
    n = int(_REG[0])
    free = [i for i in range(n) if _REG[1 + _ENTRY * i] == 0]
    slots = (free + list(range(n, _CAPACITY)))[:len(entries)]
    if len(slots) < len(entries):
        from analytic.errors import AmapsError

        raise AmapsError(f"more than {_CAPACITY} hinges with Blasius damping at once (every "
                         "MuJoCo model of this process that is stepping counts); run fewer "
                         "models together")
    for slot, (dof, ctrl, K, ac) in zip(slots, entries, strict=True):
        base = 1 + _ENTRY * slot
        _REG[base + 1:base + 3] = (dof, ctrl)
        _REG_F[base + 3] = K
        _REG_F[base + 4] = ac
        _REG[base] = model_address  # publish the entry after it is complete
        if slot >= int(_REG[0]):
            _REG[0] = slot + 1
    _PY_REG[model_address] = list(entries)


def _unregister(model_address: int) -> None:
    """Remove an entry (caller holds ``_LOCK``) by clearing its key alone."""
    _PY_REG.pop(model_address, None)
    n = int(_REG[0])
    for i in range(n):
        base = 1 + _ENTRY * i
        if int(_REG[base]) == model_address:
            _REG[base] = 0
    if not _PY_REG:
        _REG[:] = 0  # nothing registered: no reader can match any slot


def _resolve_dof(model: mujoco.MjModel, dof: int | str) -> int:
    if isinstance(dof, str):
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, dof)
        if jid < 0:
            raise ValueError(f"model has no joint named {dof!r}")
        if int(model.jnt_type[jid]) not in (int(mujoco.mjtJoint.mjJNT_HINGE),
                                             int(mujoco.mjtJoint.mjJNT_SLIDE)):
            raise ValueError(f"joint {dof!r} is not a hinge (one dof)")
        return int(model.jnt_dofadr[jid])
    dof = int(dof)
    if not 0 <= dof < model.nv:
        raise ValueError(f"dof {dof} out of range: model has nv={model.nv}")
    return dof


def _resolve_energy(model: mujoco.MjModel, act: int | str | None) -> int:
    if act is None:
        return -1
    if isinstance(act, str):
        uid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, act)
        if uid < 0:
            raise ValueError(f"model has no actuator named {act!r}")
    else:
        uid = int(act)
        if not 0 <= uid < model.nu:
            raise ValueError(f"actuator {uid} out of range: model has nu={model.nu}")
    problems = []
    if int(model.actuator_dyntype[uid]) != int(mujoco.mjtDyn.mjDYN_INTEGRATOR):
        problems.append("dyntype is not integrator")
    if model.actuator_actnum[uid] != 1:
        problems.append("it has not exactly one activation")
    if int(model.actuator_gaintype[uid]) != int(mujoco.mjtGain.mjGAIN_FIXED) or np.any(
            model.actuator_gainprm[uid] != 0.0):
        problems.append("its gain is not fixed zero (it would apply a force)")
    if int(model.actuator_biastype[uid]) != int(mujoco.mjtBias.mjBIAS_NONE):
        problems.append("it has a bias force")
    if model.actuator_ctrllimited[uid] or model.actuator_actlimited[uid]:
        problems.append("ctrl or act is clamped")
    if problems:
        raise ValueError(f"actuator {uid} cannot hold the dissipated energy: "
                         + "; ".join(problems) + " (use add_energy_state)")
    return uid


@dataclass(frozen=True)
class BlasiusDamping:
    """What :func:`blasius_damping` installed for one model."""

    K: float
    """The friction law's coefficient (Blasius: N m s^(7/4))."""
    dof: int
    """Address of the slug hinge dof in qvel / qfrc_passive."""
    actuator: int
    """Id of the energy-state actuator (its ctrl carries P), or -1."""
    act_adr: int
    """Index in ``data.act`` of the dissipated energy E (J), or -1."""
    native: bool
    """True: numba cfunc; False: the Python callable."""
    crossover_rate: float = 0.0
    """The law's crossover slug rate a_c, rad/s (0 for Blasius)."""
    friction_law: str = DEFAULT_FRICTION_LAW
    """The law's name (:data:`analytic.slug.FRICTION_LAWS`)."""

    def energy(self, data: mujoco.MjData) -> float:
        """Energy dissipated since act was last set (J): E = integral of K|a'|^(11/4) dt."""
        if self.act_adr < 0:
            raise ValueError("no energy state: pass energy_act to blasius_damping")
        return float(data.act[self.act_adr])

    def torque(self, alpha_dot: float) -> float:
        """Q of the installed law (Blasius: -K sign(a')|a'|^(7/4)), N m, for a slug rate
        in rad/s, as the callback computes it."""
        law = slug.friction_law(self.friction_law).callback_law
        return float(law(float(alpha_dot), self.K, self.crossover_rate)[0])


@contextlib.contextmanager
def blasius_damping(model: mujoco.MjModel, K: float, *, dof: int | str,
                    energy_act: int | str | None = None, native: bool = True,
                    friction_law: str = DEFAULT_FRICTION_LAW,
                    crossover_rate: float = 0.0) -> Iterator[BlasiusDamping]:
    """Install the Blasius slug friction for ``model`` for the duration of a ``with`` block.

    Adds Q = -K sign(a')|a'|^(7/4) (N m) to ``qfrc_passive[dof]``, a' = ``qvel[dof]``
    (rad/s), and, if ``energy_act`` is given, writes P = K|a'|^(11/4) (W) into that
    actuator's ctrl so its activation integrates the dissipated energy (J).

    Args:
        model: the compiled model; keep it alive inside the block.
        K: Blasius coefficient, N m s^(7/4), finite and >= 0.
        dof: the slug hinge, as a dof address or a joint name.
        energy_act: the energy-state actuator (id or name, see :func:`add_energy_state`),
            or None for no energy state.
        native: True for the numba cfunc, False for the Python reference callable.
        friction_law: the law of :data:`analytic.slug.FRICTION_LAWS` (``AmapsConfig.
            friction_law``); K is then that law's coefficient.
        crossover_rate: the law's crossover slug rate a_c, rad/s, finite and >= 0
            (``AmapsConfig.friction_crossover_rate_rad_s``; Blasius ignores it).

    Other registered models keep their damping; unregistered models get none. Blocks may
    overlap and end in any order, on any threads: the first open block installs the
    callback, the last one to close restores the ``mjcb_passive`` installed before it
    (or None), also on exceptions. Native and Python blocks, or blocks of two friction
    laws, cannot be open together (one callback serves all models).
    """
    with blasius_dampers(model, [(K, dof, energy_act, crossover_rate)], native=native,
                         friction_law=friction_law) as handles:
        yield handles[0]


@contextlib.contextmanager
def blasius_dampers(model: mujoco.MjModel, dampers, *, native: bool = True,
                    friction_law: str = DEFAULT_FRICTION_LAW
                    ) -> Iterator[tuple[BlasiusDamping, ...]]:
    """:func:`blasius_damping` for several hinges of one model (docs/model.md §15): one
    registry entry per ``(K, dof, energy_act)`` or ``(K, dof, energy_act, crossover_rate)``
    of ``dampers``, each hinge with its own coefficient, crossover rate (rad/s, default 0)
    and energy state, applied by the same one callback (no Python in the step). Yields
    one :class:`BlasiusDamping` per entry, in order."""
    if friction_law not in slug.FRICTION_LAWS:
        raise ValueError(f"unknown friction_law {friction_law!r}; choose one of "
                         f"{', '.join(slug.FRICTION_LAWS)}")
    needs_crossover = (slug.friction_law(friction_law).crossover_rate
                       is not slug.no_crossover_rate)
    handles = []
    for K, dof, energy_act, *rest in dampers:
        K = float(K)
        if not (math.isfinite(K) and K >= 0.0):
            raise ValueError(f"K must be finite and >= 0, got {K!r}")
        crossover_rate = float(rest[0]) if rest else 0.0
        if not (math.isfinite(crossover_rate) and crossover_rate >= 0.0):
            raise ValueError(f"crossover_rate must be finite and >= 0, got {crossover_rate!r}")
        if needs_crossover and crossover_rate <= 0.0:
            raise ValueError(f"friction law {friction_law!r} needs a crossover_rate > 0 rad/s")
        dof_adr = _resolve_dof(model, dof)
        uid = _resolve_energy(model, energy_act)
        handles.append(BlasiusDamping(
            K=K, dof=dof_adr, actuator=uid,
            act_adr=int(model.actuator_actadr[uid]) if uid >= 0 else -1, native=bool(native),
            crossover_rate=crossover_rate, friction_law=friction_law))
    if len({h.dof for h in handles}) != len(handles):
        raise ValueError("a hinge is damped twice")
    handles = tuple(handles)
    entries = [(h.dof, h.actuator, h.K, h.crossover_rate) for h in handles]
    key = model._address
    with _LOCK:
        if _STATE.count and _STATE.native != bool(native):
            raise ValueError("native and Python Blasius damping cannot be active at the same "
                             "time (one mjcb_passive serves all models)")
        if _STATE.count and _STATE.friction_law != friction_law:
            raise ValueError(f"friction law {friction_law!r} cannot be active at the same "
                             f"time as {_STATE.friction_law!r} (one mjcb_passive serves all "
                             "models)")
        _register(key, entries)
        if _STATE.count == 0:
            try:
                callback = native_callback(friction_law).ctypes if native else python_passive
                previous = mujoco.get_mjcb_passive()
                mujoco.set_mjcb_passive(callback)
            except BaseException:
                _unregister(key)
                raise
            _STATE.previous, _STATE.native, _STATE.callback = previous, bool(native), callback
            _STATE.friction_law = friction_law
            _STATE.law = slug.friction_law(friction_law).callback_law
        _STATE.count += 1
    try:
        yield handles
    finally:
        with _LOCK:
            _unregister(key)
            _STATE.count -= 1
            if _STATE.count == 0:
                mujoco.set_mjcb_passive(_STATE.previous)
                _STATE.previous = _STATE.native = _STATE.callback = None
                _STATE.friction_law = _STATE.law = None


def add_energy_state(spec: mujoco.MjSpec, name: str = ENERGY_ACTUATOR, *,
                     joint: str = "slug") -> mujoco.MjsActuator:
    """Add the dissipated-energy state to a spec: a zero-force integrator actuator ``name``.

    ``joint`` names the slug hinge (any existing joint would do: the actuator's gain and
    bias are zero, so it applies no force; the compiler only requires a transmission
    target). Pass ``energy_act=name`` to :func:`blasius_damping`. Its activation E (J)
    obeys dE/dt = ctrl, and the Blasius callback sets
    ctrl = K|a'|^(11/4) (W). Unclamped ctrl and act, no actuator damping or armature.
    """
    gain = np.zeros(10)
    return spec.add_actuator(
        name=name,
        trntype=mujoco.mjtTrn.mjTRN_JOINT,
        target=joint,
        dyntype=mujoco.mjtDyn.mjDYN_INTEGRATOR,
        gaintype=mujoco.mjtGain.mjGAIN_FIXED,
        gainprm=gain,
        biastype=mujoco.mjtBias.mjBIAS_NONE,
        ctrllimited=mujoco.mjtLimited.mjLIMITED_FALSE,
        actlimited=mujoco.mjtLimited.mjLIMITED_FALSE,
    )
