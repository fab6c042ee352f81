"""``amaps-mj inertia``: the bus inertia from geometry (parallel axes) against MuJoCo."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from amaps_mj.cli_common import CaseOption, ConfigOption, JsonOption, emit_json, out_console

GeometryOption = Annotated[Path | None, typer.Option(
    "--geometry", help="A TOML bus geometry (see --geometry-toml); default: the built-in one.",
    show_default=False)]


def _v(x, fmt=".6g") -> str:
    return " ".join(f"{float(c):{fmt}}" for c in x)


def render(report: dict, console) -> None:
    """The human-readable report."""
    from rich.table import Table

    mode = report["mode"]
    console.print(f"[bold]AMAPS inertia, case {report['case']}, mode {mode}[/bold] "
                  f"({report['units']})")
    t = Table(title="Parts: inertia about each part's centroid, body axes, kg m^2")
    for col in ("part", "mass kg", "centroid m", "Ixx Iyy Izz", "Ixy Ixz Iyz"):
        t.add_column(col, justify="right", no_wrap=(col == "part"))
    for p in report["parts"]:
        i = p["inertia_about_centroid_kg_m2"]
        t.add_row(p["name"], f"{p['mass_kg']:.6g}", _v(p["centroid_m"], ".4g"),
                  _v((i[0][0], i[1][1], i[2][2]), ".6g"), _v((i[0][1], i[0][2], i[1][2]), ".4g"))
    console.print(t)
    console.print("Roles: " + "; ".join(f"{p['name']}: {p['kind']}, {p['role']}"
                                        for p in report["parts"]) + ".")

    pa, ge = report["paper"], report["geometry"]
    s = Table(title="Inertia sets, kg m^2 (A on z, B on x, C on y)")
    for col in ("set", "A B C", "A>B>C", "B+C-A A+C-B A+B-C", "Sxx Syy Szz"):
        s.add_column(col, justify="right")
    for name, d in (("paper", pa), ("geometry", ge)):
        tm, sm = d["triangle_margins"], d["second_moments"]
        s.add_row(name, _v((d["A"], d["B"], d["C"]), ".6g"), "yes" if d["ordering_ok"] else "NO",
                  _v([tm[k]["kg_m2"] for k in ("B+C-A", "A+C-B", "A+B-C")], ".5g"),
                  _v([sm[k] for k in ("Sxx_kg_m2", "Syy_kg_m2", "Szz_kg_m2")], ".5g"))
    console.print(s)
    rm = pa["realizability_margin"]
    console.print(f"Paper set: B + C - A = {rm['B+C-A_kg_m2']:.4g} kg m^2 = "
                  f"{rm['B+C-A_slug_ft2']:.4g} slug ft^2 ({100 * rm['relative_to_A']:.2f} % "
                  f"of A): {rm['note']}.")
    res = ge["residual_vs_paper"]
    console.print(
        f"Geometry ({ge['description']}; {ge['mass_kg']:.6g} kg): residual against the paper "
        + ", ".join(f"{k} {res[k]['kg_m2']:+.5g} kg m^2 ({100 * res[k]['relative']:+.1f} %)"
                    for k in ("A", "B", "C"))
        + f"; planarity floor B + C - A >= {ge['planarity_floor_B+C-A_kg_m2']:.5g} kg m^2.")
    pr = ge["principal"]
    console.print("Geometry principal axes: " + "; ".join(
        f"{m:.6g} along [{_v([row[k] for row in pr['axes_columns']], '.3g')}] = body {ax}"
        for k, (m, ax) in enumerate(zip(pr["moments_kg_m2"], pr["body_axis_of_each"],
                                        strict=True))))
    for note in ge["design_notes"]:
        console.print(f"  - {note}")

    b, sy = report["bus"], report["system_alpha0"]
    bp, bm = b["parallel_axis"], b["mujoco"]
    sp, sm_ = sy["parallel_axis"], sy["mujoco"]
    c = Table(title=f"{mode} bus, and bus + slug at alpha = 0: parallel-axis sum | MuJoCo")
    for col in ("quantity", "parallel-axis sum", "MuJoCo", "rel diff"):
        c.add_column(col, justify="right")
    c.add_row("bus mass kg", f"{bp['mass_kg']:.12g}", f"{bm['body_mass_kg']:.12g}",
              f"{b['rel_diff']['mass']:.1e}")
    c.add_row("bus centre m", _v(bp["centre_of_mass_m"], ".4g"), _v(bm["body_ipos_m"], ".4g"),
              f"{b['rel_diff']['centre_of_mass']:.1e}")
    c.add_row("A B C | body_inertia", _v(bp["principal"]["moments_kg_m2"], ".12g"),
              _v(bm["body_inertia_kg_m2"], ".12g"), f"{b['rel_diff']['tensor']:.1e}")
    c.add_row("on body axes", " ".join(bp["principal"]["body_axis_of_each"]),
              " ".join(b["mujoco_principal"]["body_axis_of_each"])
              + " (iquat " + _v(bm["body_iquat"], ".4g") + ")", "")
    c.add_row("subtree mass kg", f"{sp['mass_kg']:.12g}", f"{sm_['subtree_mass_kg']:.12g}",
              f"{sy['rel_diff']['mass']:.1e}")
    c.add_row("subtree centre m", _v(sp["centre_of_mass_m"], ".6g"),
              _v(sm_["subtree_com_m"], ".6g"), f"{sy['rel_diff']['centre_of_mass']:.1e}")
    c.add_row("subtree tensor", "(about its centre)", "(from body data)",
              f"{sy['rel_diff']['tensor']:.1e}")
    console.print(c)
    tm = report["triangle_margins"]
    console.print(
        f"Checks ({mode} bus): A > B > C on z, x, y: {'yes' if report['ordering_ok'] else 'NO'}; "
        f"ring axis to major axis {report['ring_axis_major_axis_angle_rad']:.2g} rad; "
        f"principal axes to body axes {report['principal_axis_misalignment_rad']:.2g} rad; "
        f"triangle margins B+C-A {tm['B+C-A']['kg_m2']:.5g}, A+C-B {tm['A+C-B']['kg_m2']:.5g}, "
        f"A+B-C {tm['A+B-C']['kg_m2']:.5g} kg m^2; MuJoCo vs parallel-axis sum: "
        f"{report['mujoco_vs_parallel_axis_rel']:.1e} (largest relative difference).")
    console.print(f"With the slug at alpha = 0 the principal axes tilt by "
                  f"{sy['parallel_axis']['principal_axis_misalignment_rad']:.3g} rad "
                  "(the slug's product of inertia; it changes with alpha).")


def register(app: typer.Typer) -> None:
    @app.command("inertia")
    def inertia_command(
        case: CaseOption = None,
        config: ConfigOption = None,
        mode: Annotated[str, typer.Option(
            "--mode", help="Bus inertia to validate against MuJoCo: paper or geometry.")] = "paper",
        geometry: GeometryOption = None,
        geometry_toml: Annotated[bool, typer.Option(
            "--geometry-toml", help="Print the bus geometry as an editable TOML file.")] = False,
        as_json: JsonOption = False,
    ):
        """Bus inertia: parts, parallel-axis sum vs MuJoCo's compiled values, and checks.

        Default case K. Both inertia sets (paper, geometry) are always reported; --mode
        picks the one compiled into MuJoCo and checked against the parallel-axis sum.
        """
        from amaps_mj import geometry as geo
        from amaps_mj.cli_common import resolve_config
        from amaps_mj.inertia_report import inertia_report

        geo_obj = geo.load_geometry_toml(geometry) if geometry is not None else None
        if geometry_toml:
            sys.stdout.write((geo_obj or geo.default_geometry()).to_toml())
            return
        cfg = resolve_config(case, config, default_case="K")
        if not cfg.original_geometry:
            from analytic.config import ConfigError

            raise ConfigError("inertia validates the paper's one ring; this configuration has a "
                              "damper list (docs/model.md §15)")
        if geo_obj is not None:
            geo.check_geometry(geo_obj, cfg)  # a given geometry is checked fully, any mode
        report = inertia_report(cfg, mode=mode, geometry=geo_obj)
        if as_json:
            emit_json(report)
            return
        render(report, out_console(False))
