"""Rerun recordings (.rrd) of one AMAPS run: a 3D replay of the tumbling motion and its plots.

:func:`write_recording` turns a finished run of either engine (an object with ``columns``,
the sampled time series of :mod:`analytic.integrate`, and ``cfg``) into one ``.rrd`` file,
written without a viewer and with bulk ``send_columns`` calls (no per-sample ``log``).

Entity layout (the same for both engines, so two recordings compare on one timeline)::

    world                     ViewCoordinates RIGHT_HAND_Z_UP (MuJoCo's Z-up world), static
    world/h                   angular momentum arrow, world axes (fixed: h is conserved)
    world/bus                 Transform3D per sample: the bus attitude, body to world
    world/bus/satellite_*     Cylinders3D, static, in body axes
    world/bus/kick_motor      Ellipsoids3D, static
    world/bus/ring            Mesh3D torus of the damper tube, static
    world/bus/axes            body axes x, y, z (Arrows3D, static in the bus frame)
    world/bus/omega           angular velocity arrow, body axes, per sample
    world/bus/slug            Transform3D per sample: rotation about body z by alpha
    world/bus/slug/arc        Mesh3D of the fluid slug, an arc of the ring, static
    polhode/h_dir             h/|h| in body axes per sample (traced by the blueprint)
    polhode/axes              body axes of the polhode view, static
    plots/<name>/<series>     Scalars: nutation, energy, energy lost, alpha-dot,
                              Reynolds number with the Blasius band, |h| drift
    run/parameters            TextDocument (markdown): run summary, configuration, versions

Timeline ``sim_time`` (a duration, s of simulated motion). Quaternions: the runs give
MuJoCo's (w, x, y, z) body to world; Rerun takes (x, y, z, w).

The part dimensions come from :func:`amaps_mj.geometry.default_geometry` (two
Intelsat-IV-like drums and the kick motor); the ring and slug from the run's
configuration (ring radius R, tube diameter D, slug arc angle beta).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from amaps_mj.versions import versions as _library_versions
from analytic.errors import AmapsError
from analytic.quaternion import quat_z_to, rotate

APP_ID = "amaps-mj"
TIMELINE = "sim_time"
BLASIUS_BAND = (2000.0, 1.0e5)
"""Reynolds-number range in which the Blasius friction law holds."""

PROPERTY_NAME = "amaps"
"""Name of the recording property holding the writer's versions (``/__properties/amaps``)."""

OMEGA_ARROW_M = 3.0
"""Display length of the angular velocity arrow at |w| = w0, m (display only)."""
H_ARROW_M = 4.0
"""Display length of the angular momentum arrow at |h| = |h0|, m (display only)."""
AXIS_ARROW_M = 2.0
"""Display length of the body axes, m (display only)."""
SLUG_TUBE_SCALE = 1.25
"""The slug is drawn this much thicker than the tube so that it shows over it (display only)."""

COLORS = {
    "satellite": (70, 130, 220, 255),
    "kick_motor": (230, 120, 40, 255),
    "ring": (170, 170, 170, 150),
    "slug": (40, 220, 200, 255),
    "omega": (250, 220, 40, 255),
    "h": (220, 60, 220, 255),
    "polhode": (220, 60, 220, 255),
    "axes": [(230, 60, 60, 255), (60, 200, 60, 255), (70, 110, 250, 255)],
}

REQUIRED_COLUMNS = ("t_s", "theta_rad", "T_J", "alpha_rad", "alpha_dot_rad_s", "wx_rad_s",
                    "wy_rad_s", "wz_rad_s", "hx_kg_m2_s", "hy_kg_m2_s", "hz_kg_m2_s",
                    "h_mag_kg_m2_s", "reynolds", "qw", "qx", "qy", "qz")

PLOTS = {
    # view name: (title, [(series entity, legend name, colour)])
    "nutation": ("Nutation theta, deg", [("theta_deg", "theta", (90, 160, 255, 255)),
                                         ("theta_cycle_mean_deg", "cycle mean",
                                          (255, 150, 40, 255))]),
    "energy": ("Kinetic energy T, J", [("T_J", "T", (80, 200, 120, 255))]),
    "energy_lost": ("Energy lost (T0 - T)/(T0 - Tf)",
                    [("fraction", "fraction lost", (230, 80, 80, 255))]),
    "alpha_dot": ("Slug rate alpha-dot, rad/s", [("alpha_dot_rad_s", "alpha-dot",
                                                  (40, 220, 200, 255))]),
    "reynolds": ("log10 Reynolds number; Blasius holds between the grey lines",
                 [("log10_reynolds", "log10 Rn", (200, 120, 255, 255)),
                  ("blasius_low", "Rn = 2000", (150, 150, 150, 255)),
                  ("blasius_high", "Rn = 1e5", (150, 150, 150, 255))]),
    "h_drift": ("|h| drift |h|/|h0| - 1", [("rel", "|h| drift", (220, 60, 220, 255))]),
}


def entity_paths(geometry=None) -> list[str]:
    """The entity paths every recording holds (the part names come from the geometry)."""
    geometry = _geometry() if geometry is None else geometry
    paths = ["world", "world/h", "world/bus", "world/bus/ring", "world/bus/axes",
             "world/bus/omega", "world/bus/slug", "world/bus/slug/arc", "polhode/h_dir",
             "polhode/axes", "run/parameters"]
    paths += [f"world/bus/{p.name}" for p in geometry.parts]
    for view, (_, series) in PLOTS.items():
        paths += [f"plots/{view}/{s}" for s, _, _ in series]
    return paths


def versions() -> dict[str, str]:
    """Versions of the libraries a recording is written with (:mod:`amaps_mj.versions`)."""
    v = _library_versions()
    return {k: v[k] for k in ("rerun_sdk", "numpy", "amaps_mj", "mujoco")}


# ------------------------------------------------------------------ geometry helpers
def _geometry():
    from amaps_mj.geometry import default_geometry

    return default_geometry().centred()


def quat_wxyz_to_xyzw(q: np.ndarray) -> np.ndarray:
    """(N, 4) quaternions (w, x, y, z) -> (x, y, z, w)."""
    q = np.asarray(q, dtype=float)
    return np.ascontiguousarray(q[..., [1, 2, 3, 0]])


def rotate_wxyz(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate body vectors v (N, 3) by unit quaternions q (N, 4, w first): world vectors."""
    return rotate(q, v)


def _quat_z_to(axis) -> list[float]:
    """The xyzw quaternion turning +Z onto the unit vector ``axis`` (the rotation the
    model builder uses, in Rerun's order)."""
    a = np.asarray(axis, dtype=float)
    return list(quat_wxyz_to_xyzw(np.array(quat_z_to(a / np.linalg.norm(a)))))


def tube_mesh_with_normals(radius_m: float, tube_radius_m: float, span_rad: float,
                           n_major: int):
    """The model builder's tube mesh (one generator for MuJoCo and Rerun) with outward
    vertex normals: the unit vector from the tube's centre line (or, for the end-cap
    centres, along the arc's tangent) to each vertex."""
    from amaps_mj.model_builder import tube_mesh

    verts, faces = tube_mesh(radius_m, tube_radius_m, span_rad, n_major)
    s = np.mod(np.arctan2(verts[:, 1], verts[:, 0]), 2.0 * math.pi)
    centre = radius_m * np.stack([np.cos(s), np.sin(s), np.zeros_like(s)], axis=-1)
    normals = verts - centre
    length = np.linalg.norm(normals, axis=1)
    cap = length < 0.5 * tube_radius_m  # the two end-cap centres lie on the centre line
    tangent = np.stack([-np.sin(s), np.cos(s), np.zeros_like(s)], axis=-1)
    normals[cap] = tangent[cap] * np.where(s[cap] > 0.5 * span_rad, 1.0, -1.0)[:, None]
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    return verts, normals, faces.astype(np.uint32)


# ------------------------------------------------------------------ the recording
def blueprint(play_state: str | None = None, whole_run_plots: bool = True):
    """The default layout: the 3D view beside the plots, on the ``sim_time`` timeline.

    ``play_state`` (paused, playing, following) is left to the viewer unless given;
    ``following`` puts the time cursor at the end of the run (used for screenshots).
    The plots show the whole run, or (``whole_run_plots=False``) the viewer's default
    window about the cursor, which loads faster (headless screenshots).
    """
    import rerun as rr
    import rerun.blueprint as rrb

    trace = rr.VisibleTimeRange(TIMELINE, start=rrb.TimeRangeBoundary.infinite(),
                                end=rrb.TimeRangeBoundary.cursor_relative())
    whole_run = rrb.TimeAxis(view_range=rr.TimeRange(
        start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.infinite())
    ) if whole_run_plots else None
    plots = [rrb.TimeSeriesView(origin=f"plots/{view}", name=title, axis_x=whole_run)
             for view, (title, _) in PLOTS.items()]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(origin="world", name="spacecraft (world, Z up)"),
                rrb.Horizontal(
                    rrb.Spatial3DView(origin="polhode", name="polhode: h/|h| in body axes",
                                      time_ranges=trace),
                    rrb.TextDocumentView(origin="run/parameters", name="run"),
                ),
                row_shares=[3, 2],
            ),
            rrb.Vertical(*plots),
            column_shares=[3, 2],
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline=TIMELINE, state="collapsed", play_state=play_state),
    )


def _parameters_markdown(cfg, result: dict, vers: dict) -> str:
    summary = {k: v for k, v in (result or {}).items() if k != "config_toml"}
    lines = [
        f"# AMAPS run: {summary.get('engine', '?')} engine, model {summary.get('model', '?')}, "
        f"case {summary.get('case', getattr(cfg, 'name', '?'))}",
        "",
        "## Versions",
        "",
        *[f"- {k}: {v}" for k, v in vers.items()],
        "",
        "## Summary",
        "",
        "```json",
        json.dumps(summary, indent=1, default=str, sort_keys=True),
        "```",
        "",
        "## Configuration (SI)",
        "",
        "```toml",
        cfg.to_toml() if hasattr(cfg, "to_toml") else repr(cfg),
        "```",
    ]
    return "\n".join(lines)


def _columns(run) -> dict[str, np.ndarray]:
    cols = getattr(run, "columns", None)
    if not isinstance(cols, dict):
        raise AmapsError("cannot write a Rerun recording: the run has no sampled columns")
    missing = [k for k in REQUIRED_COLUMNS if k not in cols]
    if missing:
        raise AmapsError(f"cannot write a Rerun recording: the run lacks {', '.join(missing)}")
    out = {k: np.asarray(cols[k], dtype=float) for k in cols}
    n = out["t_s"].size
    if n == 0:
        raise AmapsError("cannot write a Rerun recording of a run without samples")
    bad = [k for k in REQUIRED_COLUMNS if out[k].shape != (n,)]
    if bad:
        raise AmapsError(f"cannot write a Rerun recording: columns of unequal length: {bad}")
    return out


def write_recording(run, path, result: dict | None = None, geometry=None) -> Path:
    """Write one .rrd recording of ``run`` (see the module docstring) to ``path``."""
    import rerun as rr

    from amaps_mj.geometry import ring_tube_radius_m
    from analytic.diagnostics import cycle_mean_nutation

    cfg = run.cfg
    c = _columns(run)
    geometry = _geometry() if geometry is None else geometry
    result = dict(result or {})
    vers = versions()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)

    rec = rr.RecordingStream(APP_ID)
    name = (f"{result.get('engine', 'run')} {result.get('model', '')} case "
            f"{result.get('case', getattr(cfg, 'name', '?'))}").replace("  ", " ")
    try:
        rec.save(str(path), default_blueprint=blueprint())
    except Exception as exc:
        raise AmapsError(f"cannot write the Rerun recording {path}: {exc}") from None
    rec.send_recording_name(name)
    rec.send_property(PROPERTY_NAME, rr.AnyValues(
        writer="amaps_mj.rerun_log", timeline=TIMELINE,
        engine=str(result.get("engine", "")), model=str(result.get("model", "")),
        case=str(result.get("case", getattr(cfg, "name", ""))),
        **{f"{k}_version": v for k, v in vers.items()}))

    # ---------------------------------------------------------------- static scene
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    for part in geometry.parts:
        if part.kind == "cylinder":
            rec.log(f"world/bus/{part.name}", rr.Cylinders3D(
                lengths=[part.length_m], radii=[part.radius_m], centers=[part.centre_m],
                quaternions=[_quat_z_to(part.axis)], colors=[COLORS["satellite"]],
                fill_mode="solid", labels=[part.name.replace("_", " ")]), static=True)
        else:
            rec.log(f"world/bus/{part.name}", rr.Ellipsoids3D(
                half_sizes=[part.semi_axes_m], centers=[part.centre_m],
                colors=[COLORS["kick_motor"]], fill_mode="solid",
                labels=[part.name.replace("_", " ")]), static=True)
    R = float(cfg.ring_radius_m)
    r_tube = ring_tube_radius_m(cfg)
    v, nrm, tri = tube_mesh_with_normals(R, r_tube, 2.0 * math.pi, 128)
    rec.log("world/bus/ring", rr.Mesh3D(vertex_positions=v, vertex_normals=nrm,
                                        triangle_indices=tri,
                                        albedo_factor=COLORS["ring"]), static=True)
    beta = float(cfg.slug_angle_rad)
    v, nrm, tri = tube_mesh_with_normals(R, SLUG_TUBE_SCALE * r_tube, beta,
                                         max(8, int(64 * beta / math.pi)))
    rec.log("world/bus/slug/arc", rr.Mesh3D(vertex_positions=v, vertex_normals=nrm,
                                            triangle_indices=tri,
                                            albedo_factor=COLORS["slug"]), static=True)
    eye = np.eye(3)
    for ent, length in (("world/bus/axes", AXIS_ARROW_M), ("polhode/axes", 1.2)):
        rec.log(ent, rr.Arrows3D(vectors=length * eye, colors=COLORS["axes"],
                                 labels=["x (B)", "y (C)", "z (A)"], radii=0.02 * length),
                static=True)
    # Per-sample entities: their style is static, their data temporal (never the same
    # component both ways: static data would shadow the samples).
    rec.log("world/bus/omega", rr.Arrows3D.from_fields(colors=[COLORS["omega"]], radii=[0.04],
                                                       labels=["omega"]), static=True)
    rec.log("world/h", rr.Arrows3D.from_fields(colors=[COLORS["h"]], radii=[0.05],
                                               labels=["h"]), static=True)
    rec.log("polhode/h_dir", rr.Points3D.from_fields(colors=[COLORS["polhode"]], radii=[0.01]),
            static=True)
    for view, (_, series) in PLOTS.items():
        for ent, label, colour in series:
            rec.log(f"plots/{view}/{ent}", rr.SeriesLines(names=label, colors=colour),
                    static=True)
    rec.log("run/parameters", rr.TextDocument(_parameters_markdown(cfg, result, vers),
                                              media_type=rr.MediaType.MARKDOWN), static=True)

    # ---------------------------------------------------------------- per sample
    t = c["t_s"]
    n = t.size
    times = [rr.TimeColumn(TIMELINE, duration=t)]
    zeros = np.zeros((n, 3))
    q_wxyz = np.stack([c["qw"], c["qx"], c["qy"], c["qz"]], axis=1)
    rec.send_columns("world/bus", indexes=times, columns=rr.Transform3D.columns(
        translation=zeros, quaternion=quat_wxyz_to_xyzw(q_wxyz)))
    half = 0.5 * c["alpha_rad"]
    q_slug = np.stack([np.zeros(n), np.zeros(n), np.sin(half), np.cos(half)], axis=1)
    rec.send_columns("world/bus/slug", indexes=times, columns=rr.Transform3D.columns(
        translation=zeros, quaternion=q_slug))
    w = np.stack([c["wx_rad_s"], c["wy_rad_s"], c["wz_rad_s"]], axis=1)
    w_ref = float(getattr(cfg, "spin_rate_rad_s", 0.0)) or float(np.linalg.norm(w[0])) or 1.0
    rec.send_columns("world/bus/omega", indexes=times,
                     columns=rr.Arrows3D.columns(vectors=w * (OMEGA_ARROW_M / w_ref)))
    h_body = np.stack([c["hx_kg_m2_s"], c["hy_kg_m2_s"], c["hz_kg_m2_s"]], axis=1)
    h_mag = c["h_mag_kg_m2_s"]
    h0 = float(h_mag[0]) or 1.0
    h_world = rotate_wxyz(q_wxyz, h_body)
    rec.send_columns("world/h", indexes=times,
                     columns=rr.Arrows3D.columns(vectors=h_world * (H_ARROW_M / h0)))
    with np.errstate(invalid="ignore", divide="ignore"):
        h_dir = h_body / h_mag[:, None]
    rec.send_columns("polhode/h_dir", indexes=times,
                     columns=rr.Points3D.columns(positions=h_dir))

    def scalars(entity: str, values, tt=None):
        idx = times if tt is None else [rr.TimeColumn(TIMELINE, duration=tt)]
        rec.send_columns(entity, indexes=idx,
                         columns=rr.Scalars.columns(scalars=np.asarray(values, float)))

    scalars("plots/nutation/theta_deg", np.degrees(c["theta_rad"]))
    t_mid, mean = cycle_mean_nutation(t, c["theta_rad"])
    if t_mid.size:
        scalars("plots/nutation/theta_cycle_mean_deg", np.degrees(mean), t_mid)
    T = c["T_J"]
    scalars("plots/energy/T_J", T)
    t_f = float(getattr(cfg, "energy_final_J", T[-1]))
    denom = T[0] - t_f
    scalars("plots/energy_lost/fraction", (T[0] - T) / denom if denom else np.zeros(n))
    scalars("plots/alpha_dot/alpha_dot_rad_s", c["alpha_dot_rad_s"])
    scalars("plots/reynolds/log10_reynolds", np.log10(np.maximum(c["reynolds"], 1.0)))
    ends = np.array([t[0], t[-1]])
    scalars("plots/reynolds/blasius_low", np.full(2, math.log10(BLASIUS_BAND[0])), ends)
    scalars("plots/reynolds/blasius_high", np.full(2, math.log10(BLASIUS_BAND[1])), ends)
    scalars("plots/h_drift/rel", h_mag / h0 - 1.0)

    rec.flush()
    rec.disconnect()
    return path
