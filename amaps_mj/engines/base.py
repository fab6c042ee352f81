"""The engine protocol and the helpers every engine module shares.

An engine is one object (one module) with a name, the models it offers, a frozen
dataclass of its options (each with a default and a command-line flag), an availability
check with an install hint, the optional column groups it adds (:mod:`analytic.run`) and
``run(cfg, model, *, t_end_s, sample_dt_s, on_chunk, keep=True, **options) -> Run``,
and ``validation``: what ``amaps-mj validate`` may run on it (:class:`ValidationPlan`, None
for an engine that is a reference rather than an engine under test). Optional:
``adaptive`` (:class:`AdaptiveIntegrator`), the engine's error-controlled integrator.

Batch path (optional): an engine that can step several initial states of one model
together offers ``run_batch(cfgs, model, *, t_end_s, sample_dt_s, on_chunk, on_end,
width, **options)``: ``on_chunk(i, columns)`` for run i (True ends that run),
``on_end(i, result)`` as each run ends (result: i, steps, t_end_s, stopped, wall_s).
Callers ask :func:`batch_path` and never an engine's name (the MJX and Warp engines have
one; both on :mod:`amaps_mj.engines.batch_slots`).
"""

from __future__ import annotations

import dataclasses
import importlib.util
from collections.abc import Callable, Mapping
from importlib import metadata
from typing import Any, Protocol, runtime_checkable

from analytic import domain
from analytic.config import AmapsConfig
from analytic.errors import AmapsError
from analytic.run import Run

OnChunk = Callable[[dict], bool | None]
"""on_chunk(columns) gets the t = 0 sample first, then each chunk; True stops the run."""


class EngineError(AmapsError):
    """An engine asked for something it cannot do (one-line message)."""


class EngineUnavailable(EngineError):
    """An engine whose optional dependency is missing (the message names the install)."""


def option(default, flag: str | None, help: str):
    """A field of an engine's options dataclass: its default, command-line flag and help.

    ``flag`` None: the option has no flag of its own and is given on the command line as
    ``-O NAME=VALUE`` (so a new engine needs no change to the commands).
    """
    return dataclasses.field(default=default, metadata={"flag": flag, "help": help})


@dataclasses.dataclass(frozen=True)
class Threshold:
    """A value threshold of ``amaps-mj validate`` and the reason for it."""

    value: float
    reason: str


@dataclasses.dataclass(frozen=True)
class Band:
    """An accepted range of a measured order (validate's ``*_order_*`` thresholds) and the
    reason for it."""

    band: tuple[float, float]
    reason: str


FLOAT64_ROUNDING_FLOOR = Threshold(
    1e-13, "relative rounding accumulated over 1e5..1e6 steps in double precision "
           "(1e-16 per step, random-walk); also the exact solution's accuracy.")
"""The error floor of a float64 engine (validate's ``rounding_floor`` threshold)."""


@dataclasses.dataclass(frozen=True)
class ValidationPlan:
    """What ``amaps-mj validate`` (:mod:`amaps_mj.reports.validate`) may run on an engine.

    validate runs the engine through :meth:`Engine.run` only, with
    ``{integrator_option: integrator, step_option: dt}`` for each declared integrator and
    each step of its order's grid, and applies these checks (the references: docs/model.md §12):

    * ``rigid_model``: the engine's model of the bus alone on a ball joint, no slug
      (torque-free rigid body), held against the exact solution (w, attitude, T and |h|
      drift, measured orders, RK4's a-priori phase bound, first-order energy-drift signs);
    * ``damped_model``: the engine's model of the analytic ``full`` model (ball-jointed bus,
      hinged slug, slug friction), held against the analytic engine's ``full`` run
      (T, theta, alpha, w, attitude, measured orders);
    * ``energy_balance``: the damped run's |T + E - T0| / T0 (E the dissipated energy the
      engine integrates) and its order, and the cost per accuracy read from it.

    None for a check the engine cannot run. Orders are measured above the error floor
    (``rounding_floor``, ``error_floors``: float64 rounding unless the engine declares
    its own); ``thresholds`` replace validate's value thresholds for this engine only;
    ``full_grid``/``quick_grid`` its own steps and windows.
    """

    integrators: tuple[tuple[str, int], ...]
    """(integrator value, its nominal order) pairs, e.g. (("RK4", 4), ("Euler", 1))."""
    integrator_option: str = "integrator"
    """The name of the options field that takes the integrator."""
    step_option: str = "dt_s"
    """The name of the options field that takes the step, s."""
    rigid_model: str | None = "rigid"
    damped_model: str | None = "full"
    energy_balance: bool = True
    short_grid: bool = False
    """True for an engine slow per step (or one that compiles per step size): validate
    uses the quick step grid in full mode too."""
    note: str = ""
    """One line for the report: what the engine's validation leaves out and why."""
    rounding_floor: Threshold = FLOAT64_ROUNDING_FLOOR
    """The relative error floor of the engine's arithmetic: validate measures an order only
    on step pairs whose finer error is ``floor_factor`` times above it (and above the
    reference's own error), and draws it in the figures. An engine in float32 declares
    its own, with its reason."""
    error_floors: tuple[tuple[str, float], ...] = ()
    """(``kind/error``, floor) pairs (e.g. ``("damped/attitude", 3e-4)``) that raise the
    floor of one error of one check above ``rounding_floor`` (in float32 the attitude and
    the damped model's state errors carry more rounding than the invariants); the reason
    is ``rounding_floor``'s."""
    thresholds: tuple[tuple[str, Threshold | Band], ...] = ()
    """(name, threshold) pairs that replace validate's value thresholds (or, as a
    :class:`Band`, its order bands) of the same name on this engine (e.g.
    ``damped_T_agreement`` in float32), or add the optional
    ``damped_energy_balance`` (the damped run's energy balance at the finest step of the
    highest-order integrator); empty: validate's thresholds as they are."""
    full_grid: Mapping | None = None
    """The engine's own steps and windows in full mode, in the form of validate's ``FULL``
    (``rigid_steps``, ``damped_steps``: {nominal order: steps s}; ``rigid_periods``,
    ``damped_window_s``: a number or {nominal order: number}); None: validate's grid."""
    quick_grid: Mapping | None = None
    """The same for quick mode (each quick step pair a full one, the same windows)."""
    cost_factor: float = 1.0
    """Cost of a step relative to the C engine's (validate's scheduling weight only)."""

    @property
    def integrator_names(self) -> tuple[str, ...]:
        return tuple(i for i, _ in self.integrators)

    def order(self, integrator: str) -> int:
        """The nominal order of an integrator."""
        return dict(self.integrators)[integrator]


@dataclasses.dataclass(frozen=True)
class AdaptiveIntegrator:
    """An engine's error-controlled integrator, declared as data (``Engine.adaptive``):
    the option that takes its tolerance and the options that select it. Studies that
    sweep a tolerance (``amaps-mj benchmarks``) read it instead of an engine's name."""

    tolerance_option: str = "rtol"
    """The options field of the relative tolerance."""
    select: tuple[tuple[str, str], ...] = ()
    """(options field, value) pairs that select the integrator (empty: it is the only one)."""


@dataclasses.dataclass(frozen=True)
class PeerRuns:
    """What the cross-engine table (:mod:`amaps_mj.reports.cross_engine`) may run on an
    engine: which of its models is which system, and which options select what.

    The table runs every engine through :meth:`Engine.run` on the same configurations and
    decides by these facts only (the engines' model and option names differ).
    """

    free_model: str | None = None
    """The model with the bus in free flight about the system mass centre (MuJoCo's
    ``free``); None: the engine has none."""
    pinned_model: str | None = None
    """The model with the bus pinned at the ring centre (the analytic ``full``), or the
    engine's nearest form of it (``pinned_limit``); None: none."""
    pinned_limit: str = ""
    """Empty when ``pinned_model`` is the pinned system itself; otherwise what it is
    instead and how it approaches it (e.g. a heavy hub, the gap falling as 1 / mass)."""
    frictionless: Mapping | None = None
    """Options that leave the slug frictionless (e.g. ``{"friction": "none"}``); None:
    the engine has no such option (the damped runs use its default, the configuration's
    friction law)."""
    fixed_step: Mapping | None = None
    """Options that select the engine's classical fixed-step RK4, its step given by
    ``step_option``; None: the engine has no fixed-step RK4 (error-controlled only)."""
    step_option: str = "dt_s"
    """The option that takes the fixed step, s."""
    precision: str = "float64"
    """The arithmetic of the engine's state: ``float64`` or ``float32``."""
    friction_every_stage: bool = True
    """True when the friction torque is evaluated at every derivative evaluation; False
    when it is held over each step (first order in the step whatever the integrator)."""
    tighter: tuple[Mapping, ...] = ()
    """Option sets of increasing accuracy beside the default (e.g. tighter tolerances),
    run to show the default's own error."""


@runtime_checkable
class Engine(Protocol):
    """What the registry holds (one object per engine module)."""

    name: str
    """The ``--engine`` name."""
    description: str
    """One line: what integrates what."""
    models: Mapping[str, str]
    """Model name -> one-line description, the first the default."""
    options: type
    """A frozen dataclass of the engine's options, each made with :func:`option`."""
    install_hint: str
    """What to install when :meth:`available` is False."""
    validation: ValidationPlan | None
    """What ``amaps-mj validate`` may run on the engine; None: validate skips it."""
    peers: PeerRuns
    """What the cross-engine table may run on the engine (:class:`PeerRuns`)."""

    def available(self) -> bool:
        """True when the engine's dependencies import (checked without importing them)."""
        ...

    def optional_columns(self, model: str) -> tuple[str, ...]:
        """The optional column groups (:data:`analytic.run.OPTIONAL_COLUMNS`) of a model."""
        ...

    def versions(self) -> dict[str, str]:
        """Versions of the packages the engine runs on (for ``simulate --json``)."""
        ...

    def run(self, cfg: AmapsConfig, model: str, *, t_end_s: float,
            sample_dt_s: float | None = None, on_chunk: OnChunk | None = None,
            keep: bool = True, **options: Any) -> Run:
        """Run ``model`` from the configuration's initial state for t_end_s, s.

        ``keep=False`` allows the engine to keep no trajectory (bounded memory): the
        Run's columns may then hold only the last block (``Run.kept`` False), but
        ``Run.summary()`` and ``extra_summary`` must cover every sample given to
        on_chunk, as with keep=True (the streaming forms of :mod:`analytic.streaming`).
        An engine may ignore it and keep everything.
        """
        ...


def batch_path(engine: Engine) -> Callable | None:
    """The engine's ``run_batch`` (module docstring), None when it has none."""
    fn = getattr(engine, "run_batch", None)
    return fn if callable(fn) else None


# --------------------------------------------------------------------------- helpers
def modules_available(*modules: str) -> bool:
    """True when every module can be found (without importing it)."""
    return all(importlib.util.find_spec(m) is not None for m in modules)


def package_versions(*distributions: str) -> dict[str, str]:
    """Installed versions of distributions (missing ones left out)."""
    out = {}
    for d in distributions:
        try:
            out[d] = metadata.version(d)
        except metadata.PackageNotFoundError:
            pass
    return out


def _flag(f: dataclasses.Field) -> str:
    return f.metadata.get("flag") or f"-O {f.name}=VALUE"


def flag(engine: Engine, name: str) -> str:
    """The command-line flag of an option field."""
    for f in dataclasses.fields(engine.options):
        if f.name == name:
            return _flag(f)
    return f"-O {name}=VALUE"


def _coerce(engine: Engine, f: dataclasses.Field, value):
    """A value given as text (``-O NAME=VALUE``) converted to the field's type."""
    if not isinstance(value, str):
        return value
    kind = str(f.type)
    try:
        if "float" in kind:
            return float(value)
        if "int" in kind:
            return int(value)
        if "bool" in kind:
            if value.lower() not in ("true", "false", "1", "0", "yes", "no"):
                raise ValueError(value)
            return value.lower() in ("true", "1", "yes")
    except ValueError:
        raise EngineError(f"{_flag(f)} of the {engine.name} engine takes a value of type "
                          f"{kind}, got {value!r}") from None
    return value


def check_model(engine: Engine, model: str) -> None:
    """Refuse a model the engine does not offer, in one line (with the reason, for a model
    name in the engine's optional ``refused_models``: name -> why it cannot be built)."""
    if model not in engine.models:
        why = (getattr(engine, "refused_models", None) or {}).get(model)
        raise EngineError(f"--model {model!r} is not a model of the {engine.name} engine"
                          + (f" ({why})" if why else "")
                          + f"; choose one of {', '.join(engine.models)}")


def make_options(engine: Engine, **given: Any):
    """The engine's options dataclass from the given options (None = the default).

    An option that does not belong to the engine is refused in one line (an option meant
    for another engine is never silently ignored).
    """
    names = [f.name for f in dataclasses.fields(engine.options)]
    unknown = [k for k in given if k not in names]
    if unknown:
        theirs = ", ".join(flag(engine, n) for n in names) or "none"
        raise EngineError(f"{', '.join(_flag_of_any(k) for k in unknown)} does not apply to "
                          f"the {engine.name} engine (its options: {theirs})")
    fields = {f.name: f for f in dataclasses.fields(engine.options)}
    values = {k: _coerce(engine, fields[k], v) for k, v in given.items() if v is not None}
    for k, v in values.items():
        if k in domain.DOMAINS:  # the option's stated domain (docs/domains.md)
            f = fields[k]
            shown = k if not f.metadata.get("flag") else f"{k} ({f.metadata['flag']})"
            values[k] = domain.check(k, v, shown, EngineError)
    return engine.options(**values)


def _flag_of_any(name: str) -> str:
    """The flag an option has in whichever registered engine declares it."""
    from amaps_mj.engines import registry

    for e in registry.values():
        if name in {f.name for f in dataclasses.fields(e.options)}:
            return flag(e, name)
    return f"option {name!r}"


def describe(engine: Engine) -> dict:
    """The engine as plain data (``amaps-mj engines --json``)."""
    ok = engine.available()
    return {
        "name": engine.name,
        "description": engine.description,
        "available": ok,
        "install_hint": None if ok else engine.install_hint,
        "models": {m: {"description": d, "optional_columns": list(engine.optional_columns(m))}
                   for m, d in engine.models.items()},
        "options": [{"name": f.name, "flag": _flag(f),
                     "default": f.default, "help": f.metadata.get("help", "")}
                    for f in dataclasses.fields(engine.options)],
    }
