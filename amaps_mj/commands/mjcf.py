"""``amaps-mj mjcf``: write the MJCF files of every Table 1 case and the geometry model."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from analytic.errors import AmapsError


class OutputError(AmapsError):
    """The output directory cannot be written (one-line message)."""


def write_mjcf(out_dir: Path, geometry=None) -> list[tuple[Path, str]]:
    """Build every file in memory (any refusal happens before a byte is written), then
    write them; returns (path, "new" | "updated" | "unchanged") per file."""
    from amaps_mj.model_builder import mjcf_files

    files = mjcf_files(geometry)
    if out_dir.exists() and not out_dir.is_dir():
        raise OutputError(f"--out {out_dir} exists and is not a directory")
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        done = []
        for name, text in files.items():
            path = out_dir / name
            old = path.read_text(encoding="utf-8") if path.is_file() else None
            status = "new" if old is None else ("unchanged" if old == text else "updated")
            if status != "unchanged":
                path.write_text(text, encoding="utf-8")
            done.append((path, status))
    except OSError as exc:
        raise OutputError(f"cannot write to {out_dir}: {exc.strerror or exc}") from None
    return done


def register(app: typer.Typer) -> None:
    @app.command("mjcf")
    def mjcf_command(
        out: Annotated[Path, typer.Option(
            "--out", help="Directory to write into (created if missing).")] = Path("mjcf"),
        geometry: Annotated[Path | None, typer.Option(
            "--geometry", help="A TOML bus geometry (default: the built-in one).",
            show_default=False)] = None,
    ):
        """Write mjcf/amaps_case_<X>_<ball|free>.xml (paper inertia) and
        mjcf/amaps_geometry_<ball|free>.xml (geometry inertia, case K's ring)."""
        from amaps_mj import geometry as geo
        from amaps_mj.cli_common import console

        geo_obj = geo.load_geometry_toml(geometry) if geometry is not None else None
        done = write_mjcf(out, geo_obj)
        where = out.resolve()
        for path, status in done:
            console.print(f"  {status:9s} {path.name} ({path.stat().st_size} bytes)")
        n_changed = sum(1 for _, s in done if s != "unchanged")
        console.print(f"wrote {n_changed} of {len(done)} MJCF files to {where} "
                      f"({len(done) - n_changed} unchanged). Each loads alone with "
                      "mujoco.MjModel.from_xml_path; the Blasius damping is not in the files.")
