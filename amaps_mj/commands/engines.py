"""``amaps-mj engines``: the registered engines, their models, options and availability."""

from __future__ import annotations

import typer

from amaps_mj.cli_common import JsonOption, emit_json, out_console


def register(app: typer.Typer) -> None:
    @app.command("engines")
    def engines_command(as_json: JsonOption = False):
        """List the engines: models, options (with defaults), available or how to install."""
        from amaps_mj.engines import describe, registry

        rows = [describe(e) for e in registry.values()]
        if as_json:
            emit_json({"engines": rows})
            return
        console = out_console(False)
        for r in rows:
            state = "available" if r["available"] else f"not available: {r['install_hint']}"
            console.print(f"{r['name']}: {r['description']} ({state})", markup=False)
            for m, info in r["models"].items():
                extra = info["optional_columns"]
                console.print(f"  model {m}: {info['description']}"
                              + (f" [+ columns {', '.join(extra)}]" if extra else ""),
                              markup=False)
            for o in r["options"]:
                console.print(f"  {o['flag']} (default {o['default']}): {o['help']}",
                              markup=False)
