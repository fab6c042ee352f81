"""``amaps-mj stability``: is spin about each principal axis linearly unstable at all?

Eigenvalues of the linearized discrete-parameter model about steady spin about
body x, y and z (analytic/stability.py), for the rigid body, the frictionless
slug, the slug under each friction law (Blasius: no linear damping, Q'(0) = 0;
laminar-turbulent: the laminar slope -K a_c^(3/4) at a' = 0, a linear damper) and an
equivalent linear viscous damper.
"""

from __future__ import annotations

from typing import Annotated

import typer

from amaps_mj.cli_common import (
    CaseOption,
    ConfigOption,
    JsonOption,
    emit_json,
    out_console,
    resolve_config,
)
from analytic.errors import AmapsError


def register(app: typer.Typer) -> None:
    @app.command("stability")
    def stability_command(
        case: CaseOption = None,
        config: ConfigOption = None,
        fidelity: Annotated[str, typer.Option(help="paper (Pxy neglected) or full.")] = "full",
        as_json: JsonOption = False,
    ):
        """Eigenvalues of steady spin about each principal axis, for each damper model."""
        from analytic.stability import MODELS, stability_report

        if fidelity not in ("paper", "full"):
            raise AmapsError(f"unknown fidelity {fidelity!r}; choose paper or full")
        cfg = resolve_config(case, config, default_case="K")
        rows = []
        for model in MODELS:
            for axis, results in stability_report(cfg, model, fidelity).items():
                for r in results:
                    rows.append({
                        "model": model, "axis": axis, "label": r.label,
                        "slug_position": r.slug_position, "alpha_rad": r.alpha_rad,
                        "spin_rate_rad_s": r.spin_rate_rad_s,
                        "eigenvalues": [[float(e.real), float(e.imag)] for e in r.eigenvalues],
                        "max_real_part": r.max_real_part, "verdict": r.verdict,
                        "note": r.note})
        if as_json:
            emit_json({"case": cfg.name, "fidelity": fidelity, "axes": rows})
            return
        from rich.table import Table

        con = out_console(False)
        tab = Table(title=f"Linear stability of steady spin, case {cfg.name}, fidelity "
                          f"{fidelity} (eigenvalues 1/s)")
        for col in ("model", "axis", "slug", "max Re", "verdict"):
            tab.add_column(col)
        tab.add_column("eigenvalues", overflow="fold")
        for r in rows:
            eig = ", ".join(f"{re:+.4f}{im:+.4f}i" for re, im in r["eigenvalues"])
            tab.add_row(r["model"], r["label"], r["slug_position"], f"{r['max_real_part']:+.2e}",
                        r["verdict"], eig)
        con.print(tab)
        con.print("The Blasius law has zero slope at a' = 0, so it adds no linear damping; the "
                  "viscous row uses c = K w0^(3/4) to show the sign dissipation gives.",
                  markup=False)
