"""``amaps-mj mjcf``: write the MJCF files of every Table 1 case and the geometry model."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer


def write_mjcf(out_dir: Path, geometry=None, force: bool = False) -> list[tuple[Path, str]]:
    """Build every file in memory and check the folder (any refusal happens before a
    byte is written), then write each new or changed file whole (temporary file, then
    rename: :func:`amaps_mj.output.write_file`, so a full disk leaves the old file, never
    a fragment); returns (path, "new" | "updated" | "unchanged") per file. A file that
    differs from the fresh generation is replaced only with ``force``
    (:class:`amaps_mj.output.OutputError` otherwise, naming them)."""
    from amaps_mj.model_builder import mjcf_files
    from amaps_mj.output import OutputError, check_name, check_out_folder, write_file

    files = mjcf_files(geometry)
    if out_dir.exists() and not out_dir.is_dir():
        raise OutputError(f"--out {out_dir} exists and is not a directory")
    check_out_folder(out_dir, "--out")
    plan = []
    for name, text in files.items():
        path = out_dir / name
        check_name(path, "--out")
        try:
            old = path.read_text(encoding="utf-8") if path.is_file() else None
        except (OSError, UnicodeDecodeError):
            old = ""  # unreadable: it differs
        plan.append((path, text, "new" if old is None else
                     "unchanged" if old == text else "updated"))
    changed = [p.name for p, _, status in plan if status == "updated"]
    if changed and not force:
        raise OutputError(f"--out {out_dir}: {len(changed)} file(s) differ from a fresh "
                          f"generation ({', '.join(changed[:3])}"
                          f"{', ...' if len(changed) > 3 else ''}); give --force to "
                          "replace them")
    done = []
    for path, text, status in plan:
        if status != "unchanged":
            write_file(path, text, overwrite=status == "updated")
        done.append((path, status))
    return done


def register(app: typer.Typer) -> None:
    @app.command("mjcf")
    def mjcf_command(
        out: Annotated[Path, typer.Option(
            "--out", help="Directory to write into (created if missing).")] = Path("mjcf"),
        geometry: Annotated[Path | None, typer.Option(
            "--geometry", help="A TOML bus geometry (default: the built-in one).",
            show_default=False)] = None,
        force: Annotated[bool, typer.Option(
            "--force", help="Replace files that differ from a fresh generation (refused "
                            "otherwise).")] = False,
    ):
        """Write mjcf/amaps_case_<X>_<ball|free>.xml (paper inertia) and
        mjcf/amaps_geometry_<ball|free>.xml (geometry inertia, case K's ring)."""
        from amaps_mj import geometry as geo
        from amaps_mj.cli_common import console

        geo_obj = geo.load_geometry_toml(geometry) if geometry is not None else None
        done = write_mjcf(out, geo_obj, force=force)
        where = out.resolve()
        for path, status in done:
            console.print(f"  {status:9s} {path.name} ({path.stat().st_size} bytes)")
        n_changed = sum(1 for _, s in done if s != "unchanged")
        console.print(f"wrote {n_changed} of {len(done)} MJCF files to {where} "
                      f"({len(done) - n_changed} unchanged). Each loads alone with "
                      "mujoco.MjModel.from_xml_path; the Blasius damping is not in the files.")
