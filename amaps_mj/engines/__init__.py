"""The engines and their registry: an engine is one module of this package.

Each module defines one object that follows :class:`Engine` (name, models, options,
availability and install hint, optional column groups, versions, ``run``) and the
registry below lists it. Commands get engines here (:func:`get_engine`) and never branch
on an engine's name. Adding an engine: its module, one registry line, its tests.

Engine modules import their heavy dependencies (numba, MuJoCo) inside ``run``, so that the
registry and ``amaps-mj engines`` load fast and list an engine whose dependency is
missing as unavailable, with its install hint.
"""

from __future__ import annotations

from amaps_mj.engines import analytic_engine, basilisk, drake, mjx, mujoco_c, pinocchio, warp
from amaps_mj.engines.base import (
    Engine,
    EngineError,
    EngineUnavailable,
    OnChunk,
    check_model,
    describe,
    make_options,
)

__all__ = [
    "Engine",
    "EngineError",
    "EngineUnavailable",
    "OnChunk",
    "available_engines",
    "check_model",
    "describe",
    "get_engine",
    "make_options",
    "registry",
]

registry: dict[str, Engine] = {e.name: e for e in (
    analytic_engine.ENGINE,
    mujoco_c.ENGINE,
    mjx.ENGINE,
    warp.ENGINE,
    basilisk.ENGINE,
    pinocchio.ENGINE,
    drake.ENGINE,
)}
"""Engine name -> engine, in the order ``amaps-mj engines`` lists them."""


def get_engine(name: str) -> Engine:
    """The registered engine ``name``, refused in one line when unknown or unavailable."""
    engine = registry.get(name)
    if engine is None:
        raise EngineError(f"unknown engine {name!r}; choose one of {', '.join(registry)}")
    if not engine.available():
        raise EngineUnavailable(f"the {name} engine is not available in this environment: "
                                f"{engine.install_hint}")
    return engine


def available_engines() -> list[str]:
    """Names of the registered engines whose dependencies are installed."""
    return [n for n, e in registry.items() if e.available()]
