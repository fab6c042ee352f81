"""Compatibility names of the MuJoCo engine, which now lives in three modules.

:mod:`amaps_mj.physics` (the named wrapper :class:`AmapsPhysics`), :mod:`amaps_mj.step_size`
(the step-size rule) and :mod:`amaps_mj.engines.mujoco_c` (the run loop, :func:`simulate`
and the registry's engine). The free-vs-ball experiment is
:mod:`amaps_mj.reports.free_vs_ball`.

This module only re-exports the old names for callers not yet switched to the engine
registry (the ambiguity package and command use ``simulate`` and ``AmapsPhysics``); new
code gets the engine from :func:`amaps_mj.engines.get_engine`. Remove it once no caller
imports it.
"""

from __future__ import annotations

from amaps_mj.engines.mujoco_c import DEFAULT_CHUNK_S, SampledRun, run_loop, simulate
from amaps_mj.engines.mujoco_c import MODEL_JOINTS as MODELS
from amaps_mj.free_flight import MassProperties, free_momentum_energy
from amaps_mj.physics import AmapsPhysics, MujocoEngineError
from amaps_mj.step_size import DT_DEFAULT_RAD, DT_LIMIT_RAD, INTEGRATORS
from analytic.discrete_model import pivot_momentum_energy
from analytic.run import Run as MujocoRun

__all__ = [
    "DEFAULT_CHUNK_S",
    "DT_DEFAULT_RAD",
    "DT_LIMIT_RAD",
    "INTEGRATORS",
    "MODELS",
    "AmapsPhysics",
    "MassProperties",
    "MujocoEngineError",
    "MujocoRun",
    "SampledRun",
    "free_momentum_energy",
    "pivot_momentum_energy",
    "run_loop",
    "simulate",
]
