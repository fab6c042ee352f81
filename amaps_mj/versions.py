"""Versions of the package, its engines and the libraries the results depend on.

Read from the installed distributions' metadata (``importlib.metadata``), so asking
costs no import of MuJoCo, numba or Rerun. One home for every writer that records
versions: the time-series files (:mod:`amaps_mj.output`), the Rerun recordings, the
reports and ``amaps-mj --version``.
"""

from __future__ import annotations

import os
import platform
from importlib import metadata

NOT_INSTALLED = "not installed"

# Key in the returned dict -> distribution name. The keys are the names the
# reports and the Rerun recordings have always used.
LIBRARIES = {
    "amaps_mj": "amaps-mj",
    "mujoco": "mujoco",
    "numpy": "numpy",
    "scipy": "scipy",
    "numba": "numba",
    "CyRK": "CyRK",
    "pyarrow": "pyarrow",
    "rerun_sdk": "rerun-sdk",
    "matplotlib": "matplotlib",
}

# Engines (or engine back-ends) that are optional: listed by `--version` when installed.
OPTIONAL_ENGINES = {
    "mujoco_mjx": "mujoco-mjx",
    "warp": "warp-lang",
    "jax": "jax",
    "basilisk": "bsk",
    "drake": "drake",
}


def version_of(distribution: str) -> str:
    """The installed version of ``distribution``, or ``"not installed"``."""
    try:
        return metadata.version(distribution)
    except metadata.PackageNotFoundError:
        return NOT_INSTALLED


def versions(optional: bool = False) -> dict:
    """Python, platform, CPU count and the version of each library in :data:`LIBRARIES`.

    ``optional``: also the optional engines of :data:`OPTIONAL_ENGINES` that are installed.
    """
    out: dict = {"python": platform.python_version()}
    out.update({key: version_of(dist) for key, dist in LIBRARIES.items()})
    if optional:
        for key, dist in OPTIONAL_ENGINES.items():
            v = version_of(dist)
            if v != NOT_INSTALLED:
                out[key] = v
    out["platform"] = platform.platform()
    out["cpus"] = os.cpu_count()
    return out


def version_text() -> str:
    """The ``amaps-mj --version`` text: the package, its engines and their libraries."""
    v = versions(optional=True)
    lines = [f"amaps-mj {v['amaps_mj']}",
             f"  engines: analytic (CyRK {v['CyRK']}, numba {v['numba']}, scipy {v['scipy']}),"
             f" MuJoCo {v['mujoco']}"]
    extra = [f"{k} {v[k]}" for k in OPTIONAL_ENGINES if k in v]
    if extra:
        lines.append("  optional: " + ", ".join(extra))
    lines.append(f"  numpy {v['numpy']}, pyarrow {v['pyarrow']}, rerun-sdk {v['rerun_sdk']}, "
                 f"matplotlib {v['matplotlib']}; Python {v['python']}")
    return "\n".join(lines)
