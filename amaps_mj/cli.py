"""The ``amaps-mj`` command line: one sub-command per module in :mod:`amaps_mj.commands`.

User errors (:class:`analytic.errors.AmapsError`) print one line on stderr and
exit with status 2; no traceback reaches the user.
"""

from __future__ import annotations

import importlib
import pkgutil
import sys

import typer

import amaps_mj.commands
from analytic.errors import AmapsError

app = typer.Typer(
    name="amaps-mj",
    help="AMAPS testbed: MuJoCo held against analytic spacecraft attitude dynamics.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _show_version(value: bool) -> None:
    if value:
        from amaps_mj.versions import version_text

        print(version_text())
        raise typer.Exit(0)


@app.callback()
def _root(
    version: bool = typer.Option(
        False, "--version", callback=_show_version, is_eager=True,
        help="Show the package, engine and library versions and exit."),
) -> None:
    """AMAPS testbed: MuJoCo held against analytic spacecraft attitude dynamics."""

# Every module of amaps_mj.commands registers its own sub-command; modules keep
# heavy imports (mujoco, numba, rerun) inside their functions so that start-up stays fast.
for _info in sorted(pkgutil.iter_modules(amaps_mj.commands.__path__), key=lambda i: i.name):
    importlib.import_module(f"amaps_mj.commands.{_info.name}").register(app)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status."""
    try:
        app(args=argv, standalone_mode=False)
    except AmapsError as exc:
        print(f"amaps-mj: error: {exc}", file=sys.stderr)
        return 2
    except typer.Abort:
        print("amaps-mj: aborted", file=sys.stderr)
        return 130
    except KeyboardInterrupt:
        print("amaps-mj: interrupted", file=sys.stderr)
        return 130
    except typer.Exit as exc:
        return exc.exit_code
    except Exception as exc:
        # Usage errors of typer's (vendored) click: a bad option value, a missing argument.
        # Recognized by their interface, since typer may bundle its own click.
        message = getattr(exc, "format_message", None)
        code = getattr(exc, "exit_code", None)
        if callable(message) and isinstance(code, int):
            hint = ""
            ctx = getattr(exc, "ctx", None)
            if ctx is not None and getattr(ctx, "command_path", None):
                hint = f" (see {ctx.command_path} --help)"
            text = " ".join(message().split())
            if text:  # empty for "no arguments: help shown"
                print(f"amaps-mj: error: {text}{hint}", file=sys.stderr)
            return code
        raise
    return 0


if __name__ == "__main__":
    sys.exit(main())
