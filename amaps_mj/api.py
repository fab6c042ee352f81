"""The Python API's functions (exported by :mod:`amaps_mj`): thin layers over the engine
registry (:mod:`amaps_mj.engines`), the series files (:mod:`amaps_mj.output`) and the Rerun
recordings (:mod:`amaps_mj.rerun_log`). No physics here.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from os import PathLike
from pathlib import Path
from typing import Any

from analytic.config import AmapsConfig
from analytic.errors import AmapsError
from analytic.run import Run


def config_of(cfg_or_case: AmapsConfig | str | PathLike) -> AmapsConfig:
    """A configuration from an :class:`~analytic.config.AmapsConfig` (returned as it is), a
    Table 1 case letter (``"K"``) or a TOML file of SI keys (a path ending in ``.toml``)."""
    from analytic.config import case_config, load_toml

    if isinstance(cfg_or_case, AmapsConfig):
        return cfg_or_case
    if isinstance(cfg_or_case, PathLike) or (
            isinstance(cfg_or_case, str) and cfg_or_case.lower().endswith(".toml")):
        return load_toml(cfg_or_case)
    if isinstance(cfg_or_case, str):
        return case_config(cfg_or_case)
    raise AmapsError(f"expected an AmapsConfig, a case letter or a .toml path, got "
                     f"{type(cfg_or_case).__name__} {cfg_or_case!r}")


def run(cfg_or_case: AmapsConfig | str | PathLike, engine: str = "analytic",
        model: str = "full", minutes: float = 30.0, *, sample_dt_s: float | None = None,
        on_chunk=None, **options: Any) -> Run:
    """Run one registered engine from the configuration's initial state and return its
    :class:`analytic.run.Run` (columns: :data:`analytic.run.COLUMNS`, SI units).

    ``cfg_or_case``: see :func:`config_of`. ``minutes`` of motion; ``sample_dt_s`` the
    sampling interval, s (None: the engine's default, 1/20 of the initial spin period).
    ``options`` are the engine's options by field name (``amaps-mj engines`` lists them:
    ``rtol`` for analytic; ``integrator``, ``dt_s``, ``inertia`` ... for mujoco); an option
    of another engine, an unknown engine or model is refused in one
    :class:`~analytic.errors.AmapsError` line. The same as
    ``get_engine(engine).run(cfg, model, t_end_s=60 * minutes, ...)``. Nothing is written
    to disk (:func:`write_series`, :func:`write_recording` do that).
    """
    from amaps_mj.engines import check_model, get_engine, make_options
    from analytic import domain

    if not isinstance(engine, str):
        raise AmapsError(f"engine must be an engine name, got {engine!r}")
    eng = get_engine(engine)
    cfg = config_of(cfg_or_case)
    if not isinstance(model, str):
        raise AmapsError(f"model must be a model name, got {model!r}")
    check_model(eng, model)
    if not (domain.is_number(minutes) and math.isfinite(minutes) and minutes > 0):
        raise AmapsError(f"minutes must be a positive number, got {minutes!r}")
    t_end_s = domain.check_run_length(60.0 * float(minutes), cfg.spin_rate_rad_s,
                                      "minutes x 60", AmapsError)
    if sample_dt_s is not None:
        sample_dt_s = domain.check("sample_dt_s", sample_dt_s, "sample_dt_s", AmapsError)
        if sample_dt_s > t_end_s:
            raise AmapsError(f"sample_dt_s {sample_dt_s:g} s is longer than the run "
                             f"(minutes {minutes:g} = {t_end_s:g} s)")
    if on_chunk is not None and not callable(on_chunk):
        raise AmapsError(f"on_chunk must be callable or None, got {on_chunk!r}")
    make_options(eng, **options)  # an option of another engine, or outside its domain
    return eng.run(cfg, model, t_end_s=t_end_s, sample_dt_s=sample_dt_s,
                   on_chunk=on_chunk, **options)


def _result(run: Run) -> dict:
    """What a recording's title and parameter panel show of a run."""
    return {"engine": run.engine, "model": run.model, "case": run.cfg.name,
            **run.options, "steps": run.steps, "interrupted": run.interrupted,
            **run.summary()}


def _checked(path: str | PathLike, force: bool, suffixes: tuple[str, ...],
             run: Run | None = None) -> Path:
    from amaps_mj.output import prepare_outputs

    if not isinstance(run, Run):
        raise AmapsError(f"run must be an analytic.Run (what amaps_mj.run returns), got "
                         f"{type(run).__name__}")
    if not isinstance(path, (str, PathLike)):
        raise AmapsError(f"path must be a file path, got {type(path).__name__} {path!r}")

    return prepare_outputs({"path": path}, force=force,
                           suffixes={"path": suffixes}).paths["path"]


def write_recording(run: Run, path: str | PathLike, *, force: bool = False) -> Path:
    """Write ``run`` as a Rerun recording (``.rrd``; open it with ``amaps-mj replay PATH``).

    An existing file is refused in one line unless ``force``; the file appears complete or
    not at all (written under a temporary name, then renamed).
    """
    from amaps_mj import rerun_log
    from amaps_mj.output import whole_file

    p = _checked(path, force, (".rrd",), run)
    with whole_file(p, overwrite=force) as tmp:
        rerun_log.write_recording(run, tmp, _result(run))
    return p


def write_series(run: Run, path: str | PathLike, *, force: bool = False) -> Path:
    """Write ``run``'s columns to a ``.parquet`` or ``.csv`` series file (what
    ``amaps-mj simulate --out`` writes), with the engine, model, case, configuration and
    options as metadata (:func:`load_metadata`). An existing file is refused unless
    ``force``."""
    from amaps_mj.output import SERIES_SUFFIXES, SeriesWriter

    p = _checked(path, force, SERIES_SUFFIXES, run)
    meta: dict[str, object] = {"engine": run.engine, "model": run.model, "case": run.cfg.name,
                               "config_toml": run.cfg.to_toml(),
                               **{k: repr(v) if isinstance(v, float) else v
                                  for k, v in run.options.items()},
                               "steps": run.steps, "interrupted": run.interrupted}
    with SeriesWriter(p, metadata=meta, overwrite=force) as writer:
        writer.write(run.columns)
    return p


def load_series(path: str | PathLike) -> dict:
    """The columns of a series file (``.parquet`` or ``.csv``, written by ``simulate`` or
    :func:`write_series`) as a dict of numpy arrays, name -> array (SI units)."""
    from amaps_mj.output import read_series

    return read_series(path)


def load_metadata(path: str | PathLike) -> Mapping[str, str]:
    """The metadata of a series file (engine, model, case, config_toml, options ...)."""
    from amaps_mj.output import read_metadata

    return read_metadata(path)
