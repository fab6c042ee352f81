"""MuJoCo-free reference physics for the AMAPS testbed.

Everything here is numpy/scipy (plus numba for compiled right-hand sides, whose
machine code a later process loads without numba, :mod:`analytic._native`, and
sympy for the symbolic derivation). Nothing in this package imports MuJoCo:
it is the independent reference the engine is checked against.

The public names (``__all__``) load lazily (PEP 562): ``import analytic`` loads no
numba, scipy or sympy until a name that needs them is used::

    import analytic
    cfg = analytic.case_config("K").replace(theta0_rad=0.2)   # SI, validated again
    run = analytic.integrate_model(cfg, "full", t_end_s=300.0)  # an analytic.Run
    run.columns["theta_rad"]                                    # see analytic.COLUMNS

Some functions are exported under a name other than their own, because the package
attribute of the same name is the submodule once that is imported (``analytic.integrate``,
``analytic.energy_sink`` and ``analytic.run`` are modules): :func:`integrate_model` is
:func:`analytic.integrate.integrate`, :func:`energy_sink_model` is
:func:`analytic.energy_sink.energy_sink`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from analytic._lazy import lazy_exports

# name -> (module, attribute in that module)
_EXPORTS: dict[str, tuple[str, str]] = {
    # configuration (analytic.config): a Table 1 case, a TOML file, a changed parameter
    "AmapsConfig": ("analytic.config", "AmapsConfig"),
    "ConfigError": ("analytic.config", "ConfigError"),
    "all_cases": ("analytic.config", "all_cases"),
    "case_config": ("analytic.config", "case_config"),
    "from_mapping": ("analytic.config", "from_mapping"),
    "load_toml": ("analytic.config", "load_toml"),
    "AmapsError": ("analytic.errors", "AmapsError"),
    # one run of any engine and its column contract (analytic.run, docs/columns.md)
    "COLUMNS": ("analytic.run", "COLUMNS"),
    "COLUMN_NAMES": ("analytic.run", "COLUMN_NAMES"),
    "OPTIONAL_COLUMNS": ("analytic.run", "OPTIONAL_COLUMNS"),
    "Column": ("analytic.run", "Column"),
    "Run": ("analytic.run", "Run"),
    # the reference physics
    "integrate_model": ("analytic.integrate", "integrate"),
    "RigidSolution": ("analytic.rigid_exact", "RigidSolution"),
    "rigid_solution": ("analytic.rigid_exact", "rigid_solution"),
    "SinkResult": ("analytic.energy_sink", "SinkResult"),
    "energy_sink_model": ("analytic.energy_sink", "energy_sink"),
    "AxisStability": ("analytic.stability", "AxisStability"),
    "spin_stability": ("analytic.stability", "spin_stability"),
    "stability_report": ("analytic.stability", "stability_report"),
    # measures of a run (docs/model.md: theta, separatrix crossing, final sense)
    "cycle_mean_nutation": ("analytic.diagnostics", "cycle_mean_nutation"),
    "final_sense": ("analytic.diagnostics", "final_sense"),
    "nutation_angle": ("analytic.diagnostics", "nutation_angle"),
    "separatrix_time": ("analytic.diagnostics", "separatrix_time"),
}

__all__ = sorted(_EXPORTS)

if TYPE_CHECKING:  # for type checkers and editors; at run time __getattr__ loads these
    from analytic.config import (  # noqa: F401
        AmapsConfig,
        ConfigError,
        all_cases,
        case_config,
        from_mapping,
        load_toml,
    )
    from analytic.diagnostics import (  # noqa: F401
        cycle_mean_nutation,
        final_sense,
        nutation_angle,
        separatrix_time,
    )
    from analytic.energy_sink import SinkResult  # noqa: F401
    from analytic.energy_sink import energy_sink as energy_sink_model  # noqa: F401
    from analytic.errors import AmapsError  # noqa: F401
    from analytic.integrate import integrate as integrate_model  # noqa: F401
    from analytic.rigid_exact import RigidSolution, rigid_solution  # noqa: F401
    from analytic.run import COLUMN_NAMES, COLUMNS, OPTIONAL_COLUMNS, Column, Run  # noqa: F401
    from analytic.stability import (  # noqa: F401
        AxisStability,
        spin_stability,
        stability_report,
    )


__getattr__, __dir__ = lazy_exports("analytic", _EXPORTS, globals())
