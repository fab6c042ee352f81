"""The MuJoCo side of the AMAPS testbed: model building, the Blasius damping
callback, simulation, diagnostics, Rerun logging and the ``amaps-mj`` CLI.

Builds on :mod:`analytic` (configuration and shared physics); never the reverse.

The public names (``__all__``) load lazily (PEP 562): ``import amaps_mj`` loads no MuJoCo,
numba, Rerun or matplotlib until a name that needs them is used::

    import amaps_mj
    import analytic

    cfg = analytic.case_config("K").replace(theta0_rad=0.2)
    a = amaps_mj.run(cfg, engine="analytic", minutes=5)   # an analytic.Run
    m = amaps_mj.run(cfg, engine="mujoco", minutes=5)
    a.columns["theta_rad"], m.to_dataframe()                # numpy arrays; pandas (optional)
    amaps_mj.write_recording(m, "m.rrd")                    # then: amaps-mj replay m.rrd

The registered engines are :func:`available_engines` (the name ``amaps_mj.engines`` is the
registry's subpackage: :func:`get_engine` and its objects).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from analytic._lazy import lazy_exports

# name -> (module, attribute in that module)
_EXPORTS: dict[str, tuple[str, str]] = {
    "run": ("amaps_mj.api", "run"),
    "config_of": ("amaps_mj.api", "config_of"),
    "write_recording": ("amaps_mj.api", "write_recording"),
    "write_series": ("amaps_mj.api", "write_series"),
    "load_series": ("amaps_mj.api", "load_series"),
    "load_metadata": ("amaps_mj.api", "load_metadata"),
    "available_engines": ("amaps_mj.engines", "available_engines"),
    "get_engine": ("amaps_mj.engines", "get_engine"),
    "EngineError": ("amaps_mj.engines", "EngineError"),
    "SimulationOptions": ("amaps_mj.simulation", "SimulationOptions"),
    "run_simulation": ("amaps_mj.simulation", "run_simulation"),
    # the analytic names a notebook needs beside these, so one import does
    "AmapsConfig": ("analytic.config", "AmapsConfig"),
    "AmapsError": ("analytic.errors", "AmapsError"),
    "case_config": ("analytic.config", "case_config"),
    "load_toml": ("analytic.config", "load_toml"),
    "Run": ("analytic.run", "Run"),
    "COLUMNS": ("analytic.run", "COLUMNS"),
}

__all__ = sorted(_EXPORTS)

if TYPE_CHECKING:  # for type checkers and editors; at run time __getattr__ loads these
    from amaps_mj.api import (  # noqa: F401
        config_of,
        load_metadata,
        load_series,
        run,
        write_recording,
        write_series,
    )
    from amaps_mj.engines import EngineError, available_engines, get_engine  # noqa: F401
    from amaps_mj.simulation import SimulationOptions, run_simulation  # noqa: F401
    from analytic.config import AmapsConfig, case_config, load_toml  # noqa: F401
    from analytic.errors import AmapsError  # noqa: F401
    from analytic.run import COLUMNS, Run  # noqa: F401


__getattr__, __dir__ = lazy_exports("amaps_mj", _EXPORTS, globals())
