"""Options and helpers shared by the ``amaps-mj`` sub-commands."""

from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console, ConsoleDimensions

from analytic.config import AmapsConfig, ConfigError, case_config, load_toml

PIPED_WIDTH = 1000
"""Columns a console lays its text out in when it writes to a pipe or a file (and COLUMNS
is not set): wide enough for any table of the commands, which take only the width they
need, so that a table is whole rather than cut to rich's default of 80 columns."""


class WideWhenPiped(Console):
    """A rich Console that, not writing to a terminal, lays out :data:`PIPED_WIDTH`
    columns (or ``COLUMNS`` when set) instead of rich's 80 (or the width of another
    stream's terminal)."""

    @property
    def size(self) -> ConsoleDimensions:
        size = super().size
        if self.is_terminal or os.environ.get("COLUMNS", "").isdigit():
            return size
        return ConsoleDimensions(PIPED_WIDTH, size.height)

    @size.setter
    def size(self, new_size: tuple[int, int]) -> None:
        Console.size.fset(self, new_size)


# Human-readable output goes to stderr whenever stdout carries JSON.
console = WideWhenPiped(stderr=False, highlight=False, soft_wrap=True)
err_console = WideWhenPiped(stderr=True, highlight=False, soft_wrap=True)

CaseOption = Annotated[str | None, typer.Option(
    "--case", help="A Table 1 case, A..K.", show_default=False)]
ConfigOption = Annotated[Path | None, typer.Option(
    "--config", help="A TOML configuration file of SI keys (see `amaps-mj cases --case X --toml`).",
    show_default=False)]
JsonOption = Annotated[bool, typer.Option(
    "--json", help="Print one JSON object on stdout (progress and notes go to stderr).")]


def engines_help() -> str:
    """``--engine``'s help: the registered engines (:data:`amaps_mj.engines.registry`)."""
    from amaps_mj.engines import registry

    return f"An engine of `amaps-mj engines`: {', '.join(registry)}."


def models_help() -> str:
    """``--model``'s help: each registered engine's models, its default first."""
    from amaps_mj.engines import registry

    per_engine = "; ".join(f"{name}: {', '.join(e.models)}" for name, e in registry.items())
    return (f"The engine's model ({per_engine}; `amaps-mj engines` says what each is). "
            "Default: the engine's first.")


def complete_engine(incomplete: str) -> list[str]:
    """Shell completion of ``--engine``: the registered engines starting with the text."""
    from amaps_mj.engines import registry

    return [n for n in registry if n.startswith(incomplete)]


def complete_model(ctx: typer.Context, incomplete: str) -> list[str]:
    """Shell completion of ``--model``: the models of the ``--engine`` given before it (of
    the default engine when none is given; of every engine when the name is unknown)."""
    from amaps_mj.engines import registry

    engine = registry.get(ctx.params.get("engine") or "")
    names = engine.models if engine is not None else dict.fromkeys(
        m for e in registry.values() for m in e.models)
    return [m for m in names if m.startswith(incomplete)]


def default_model(engine: str) -> str | None:
    """The first model of a registered engine (its default); None for an unknown name,
    which the run refuses in one line."""
    from amaps_mj.engines import registry

    e = registry.get(engine)
    return None if e is None else next(iter(e.models))


def resolve_config(case: str | None, config: Path | None, theta0_deg: float | None = None,
                   default_case: str | None = None) -> AmapsConfig:
    """The configuration named by exactly one of --case / --config, with an optional tilt."""
    if case is not None and config is not None:
        raise ConfigError("give either --case or --config, not both")
    if case is None and config is None:
        if default_case is None:
            raise ConfigError("give --case A..K or --config FILE")
        case = default_case
    cfg = case_config(case) if case is not None else load_toml(config)
    if theta0_deg is not None:
        cfg = cfg.replace(theta0_rad=math.radians(theta0_deg))
    return cfg


def out_console(as_json: bool) -> Console:
    """Where human-readable lines go: stderr when stdout carries JSON."""
    return err_console if as_json else console


def emit_json(obj) -> None:
    """Write one JSON object to stdout (NaN/inf become null)."""

    def clean(x):
        if isinstance(x, float) and not math.isfinite(x):
            return None
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        if hasattr(x, "item") and callable(x.item):  # numpy scalar
            return clean(x.item())
        return x

    sys.stdout.write(json.dumps(clean(obj), indent=2) + "\n")
    sys.stdout.flush()
