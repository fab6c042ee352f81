"""``amaps-mj cases``: Table 1 with its derived quantities, in paper units and SI."""

from __future__ import annotations

import math
import sys

import typer

from amaps_mj.cli_common import CaseOption, ConfigOption, JsonOption, console, emit_json
from analytic import paper, units
from analytic.config import AmapsConfig, ConfigError, all_cases, case_config, load_toml


def describe(cfg: AmapsConfig) -> dict:
    """A configuration and its derived quantities, in SI and in the paper's units."""
    return {
        "case": cfg.name,
        "si": {
            "A_kg_m2": cfg.A_kg_m2, "B_kg_m2": cfg.B_kg_m2, "C_kg_m2": cfg.C_kg_m2,
            "w0_rad_s": cfg.spin_rate_rad_s,
            "R_m": cfg.ring_radius_m, "beta_rad": cfg.slug_angle_rad,
            "D_m": cfg.tube_diameter_m,
            "rho_kg_m3": cfg.density_kg_m3, "nu_m2_s": cfg.viscosity_m2_s,
            "slug_mass_kg": cfg.slug_mass_kg, "Iz_kg_m2": cfg.slug_Iz_kg_m2,
            "K_N_m_s74": cfg.blasius_K,
            "centroid_offset_m": cfg.slug_centroid_offset_m,
            "h_kg_m2_s": cfg.h_mag,
            "theta0_deg": math.degrees(cfg.theta0_rad),
        },
        "paper_units": {
            "A_slug_ft2": cfg.A_kg_m2 / units.SLUG_FT2_KG_M2,
            "B_slug_ft2": cfg.B_kg_m2 / units.SLUG_FT2_KG_M2,
            "C_slug_ft2": cfg.C_kg_m2 / units.SLUG_FT2_KG_M2,
            "w0_rad_min": cfg.spin_rate_rad_s / units.RAD_PER_MIN_RAD_PER_S,
            "R_ft": cfg.ring_radius_m / units.FT_M, "beta_rad": cfg.slug_angle_rad,
            "slug_mass_slug": cfg.slug_mass_kg / units.SLUG_KG,
            "Iz_slug_ft2": cfg.slug_Iz_kg_m2 / units.SLUG_FT2_KG_M2,
            "K_lb_ft_s74": cfg.blasius_K / units.LB_FT_S74_N_M_S74,
            "centroid_offset_ft": cfg.slug_centroid_offset_m / units.FT_M,
        },
        "reynolds_at_1_rad_s": float(cfg.reynolds(1.0)),
        "reynolds_at_w0": float(cfg.reynolds(cfg.spin_rate_rad_s)),
        "blasius_rate_range_rad_s": [lim / float(cfg.reynolds(1.0))
                                     for lim in paper.BLASIUS_RN_RANGE],
    }


def register(app: typer.Typer) -> None:
    @app.command("cases")
    def cases_command(
        case: CaseOption = None,
        config: ConfigOption = None,
        toml: bool = typer.Option(False, "--toml", help="Print the case as an editable TOML file."),
        as_json: JsonOption = False,
    ):
        """Print Table 1 with the derived slug mass, Iz, K, centroid offset and Reynolds numbers."""
        if case is not None and config is not None:
            raise ConfigError("give either --case or --config, not both")
        if toml and as_json:
            raise ConfigError("give either --toml or --json, not both")
        if config is not None:
            cfgs = [load_toml(config)]
        elif case is not None:
            cfgs = [case_config(case)]
        else:
            cfgs = all_cases()
        if toml:
            if len(cfgs) != 1:
                raise typer.BadParameter("--toml needs --case X or --config FILE")
            sys.stdout.write(cfgs[0].to_toml())
            return
        if any(not c.original_geometry for c in cfgs):
            raise ConfigError("cases describes the paper's one ring; this configuration has a "
                              "damper list (docs/model.md §15): use --toml to print it, or "
                              "simulate it")
        rows = [describe(c) for c in cfgs]
        if as_json:
            emit_json({"cases": rows})
            return
        from rich.table import Table

        paper_tab = Table(title="Table 1 and derived quantities, paper units")
        for col in ("case", "w0 rad/min", "R ft", "beta rad", "m_s slug", "Iz slug ft2",
                    "K lb ft s^7/4", "offset ft", "Rn at a'=w0"):
            paper_tab.add_column(col, justify="right")
        si_tab = Table(title="The same in SI")
        for col in ("case", "w0 rad/s", "R m", "D m", "m_s kg", "Iz kg m2", "K N m s^7/4",
                    "offset m", "|h| kg m2/s", "Blasius a' rad/s"):
            si_tab.add_column(col, justify="right")
        for r in rows:
            p, s = r["paper_units"], r["si"]
            lo, hi = r["blasius_rate_range_rad_s"]
            paper_tab.add_row(
                r["case"], f"{p['w0_rad_min']:g}", f"{p['R_ft']:g}", f"{s['beta_rad']:g}",
                f"{p['slug_mass_slug']:.2f}", f"{p['Iz_slug_ft2']:.1f}",
                f"{p['K_lb_ft_s74']:.2f}", f"{p['centroid_offset_ft']:.3f}",
                f"{r['reynolds_at_w0']:.3g}")
            si_tab.add_row(
                r["case"], f"{s['w0_rad_s']:.4f}", f"{s['R_m']:.5f}", f"{s['D_m']:.5f}",
                f"{s['slug_mass_kg']:.2f}", f"{s['Iz_kg_m2']:.1f}", f"{s['K_N_m_s74']:.2f}",
                f"{s['centroid_offset_m']:.4f}", f"{s['h_kg_m2_s']:.1f}",
                f"{lo:.2g}..{hi:.2g}")
        console.print(paper_tab)
        console.print(si_tab)
        c0 = cfgs[0]
        console.print(
            f"A, B, C = {c0.A_kg_m2:.2f}, {c0.B_kg_m2:.2f}, {c0.C_kg_m2:.2f} kg m^2; "
            f"rho = {c0.density_kg_m3:.1f} kg/m^3, nu = {c0.viscosity_m2_s:.4e} m^2/s, "
            f"D/R = {c0.tube_diameter_ratio:g}.")
