"""``amaps-mj simulate``: placeholder until the analytic engine lands."""

import typer


def register(app: typer.Typer) -> None:
    @app.command("simulate")
    def simulate_command():
        """Integrate one run (being built)."""
        raise typer.Exit(1)
