"""The ``amaps-mj`` command line: one sub-command per module in :mod:`amaps_mj.commands`.

User errors (:class:`analytic.errors.AmapsError`) print one line on stderr and
exit with status 2; no traceback reaches the user. ``-h`` is ``--help`` on every command;
shell completion is typer's: ``amaps-mj --install-completion`` (bash, zsh, fish,
PowerShell) or ``--show-completion`` to print the script.
"""

from __future__ import annotations

import importlib
import os
import pkgutil
import sys

import typer

import amaps_mj.commands
from analytic.errors import AmapsError

app = typer.Typer(
    name="amaps-mj",
    help="AMAPS testbed: MuJoCo held against analytic spacecraft attitude dynamics.",
    no_args_is_help=True,
    add_completion=True,  # --install-completion, --show-completion (typer's own)
    context_settings={"help_option_names": ["-h", "--help"]},  # inherited by every command
    pretty_exceptions_enable=False,
)

PROG = "amaps-mj"
COMPLETE_VAR = "_AMAPS_MJ_COMPLETE"
"""The environment variable the shell completion script sets when it asks for completions
(typer's name for it: ``_<PROG>_COMPLETE``)."""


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

_registered = False


def register_commands() -> typer.Typer:
    """Register every sub-command (once) and return the app.

    Every module of amaps_mj.commands registers its own sub-command; modules keep heavy
    imports (mujoco, numba, rerun) inside their functions so that start-up stays fast.
    Done by :func:`main` rather than at import, so that an interrupt while the command
    modules load is answered like any other (one line, exit status 130)."""
    global _registered
    if not _registered:
        for info in sorted(pkgutil.iter_modules(amaps_mj.commands.__path__),
                           key=lambda i: i.name):
            importlib.import_module(f"amaps_mj.commands.{info.name}").register(app)
        _registered = True
    return app


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status.

    0 success; 2 a user error (one ``amaps-mj: error:`` line); 130 an interrupt (SIGINT,
    or SIGTERM, which is handled as SIGINT while a command runs): a command that stops
    cleanly says what it kept, else one ``amaps-mj: interrupted`` line. ``typer.Exit``
    codes of the commands are returned as they are. ``argv`` None: the process's own
    command line (the console script, ``python -m amaps_mj``), which ends after this call,
    so a process that is stopping ignores further signals to its end (its status stays
    130; :func:`amaps_mj.interrupts.terminate_as_interrupt`).
    """
    from amaps_mj.interrupts import forget_unhandled_interrupt, terminate_as_interrupt

    try:
        with terminate_as_interrupt(own_process=argv is None):
            register_commands()
            code = _invoke(sys.argv[1:] if argv is None else list(argv))
    except BaseException as exc:
        cause = _interrupt_in(exc)
        if cause is None:
            raise
        # Start-up (an import, a compile), or a command that does not report it itself.
        print(f"amaps-mj: {str(cause) or 'interrupted'}", file=sys.stderr)
        code = 130
    if code == 130:
        forget_unhandled_interrupt()
    return code


def _interrupt_in(exc: BaseException) -> KeyboardInterrupt | None:
    """The KeyboardInterrupt ``exc`` is or comes from (an extension module whose import
    was interrupted raises ImportError from it), else None."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return exc
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return None


def _invoke(args: list[str]) -> int:
    # typer's own main would turn KeyboardInterrupt into a silent exit 130 and drop the
    # command's exit codes; the click command is invoked directly instead.
    command = typer.main.get_command(app)
    if os.environ.get(COMPLETE_VAR):
        # A completion request of the installed script: click's own entry point answers it
        # (and exits); nothing runs.
        return command.main(args, prog_name=PROG, complete_var=COMPLETE_VAR)
    try:
        with command.make_context(PROG, args) as ctx:
            command.invoke(ctx)
    except AmapsError as exc:
        print(f"amaps-mj: error: {exc}", file=sys.stderr)
        return 2
    except typer.Exit as exc:
        return exc.exit_code
    except typer.Abort:
        print("amaps-mj: aborted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 1  # stdout closed early (| head): as typer does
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
