"""Inertia validation: the parallel-axis sum of :mod:`amaps_mj.geometry` against MuJoCo.

:func:`inertia_report` returns one JSON-ready dict (SI: kg, m, kg m^2, rad):

* ``parts``: each satellite, the kick motor, the ring housing (display only, mass 0)
  and the slug at alpha = 0, with mass, centroid and inertia about the centroid;
* ``paper`` and ``geometry``: the two inertia sets, each with A, B, C, ``ordering_ok``
  (A > B > C on z, x, y), triangle margins and second moments
  Sxx = (A + C - B)/2, Syy = (A + B - C)/2, Szz = (B + C - A)/2 (= sum m x^2, ...);
  the paper's realizability margin; the geometry's principal axes, residual against the
  paper, and its planarity floor 2 sum_i Szz_c,i (the smallest B + C - A its parts allow);
* ``bus`` (rigid bus of the chosen mode) and ``system_alpha0`` (bus + slug at alpha = 0):
  the parallel-axis sum next to MuJoCo's compiled values (body_mass, body_ipos,
  body_iquat, body_inertia; body_subtreemass and subtree_com after mj_forward), with
  relative differences;
* ``mujoco_vs_parallel_axis_rel`` (largest of them), ``principal_axis_misalignment_rad``,
  ``ring_axis_major_axis_angle_rad``, ``ordering_ok``, ``triangle_margins`` (chosen mode).

Relative differences: masses by the mass; tensors by their largest element; centres of
mass by the radius of gyration sqrt(trace(I_G) / (2 M)) (a length of the body's size).
"""

from __future__ import annotations

import numpy as np

from amaps_mj import geometry as geo
from amaps_mj import model_builder as mb
from analytic import units
from analytic.config import AmapsConfig
from analytic.quaternion import quat_to_matrix


def _principal_dict(pr: geo.Principal) -> dict:
    return {
        "moments_kg_m2": [float(v) for v in pr.moments],
        "axes_columns": pr.axes.tolist(),
        "body_axis_of_each": list(pr.body_axes),
        "angle_to_body_axis_rad": [float(v) for v in pr.angles_to_body_axes()],
    }


def _second_moments(A: float, B: float, C: float) -> dict:
    return {"Sxx_kg_m2": 0.5 * (A + C - B), "Syy_kg_m2": 0.5 * (A + B - C),
            "Szz_kg_m2": 0.5 * (B + C - A)}


def _part_dict(p: geo.RigidPart, role: str) -> dict:
    return {"name": p.name, "kind": p.kind, "role": role, "mass_kg": p.mass_kg,
            "centroid_m": [float(v) for v in p.centroid_m],
            "inertia_about_centroid_kg_m2": p.inertia_c_kg_m2.tolist()}


def _rel(a, b, scale: float) -> float:
    return float(np.max(np.abs(np.asarray(a, float) - np.asarray(b, float)))) / scale


def mujoco_mass_properties(model, alpha_rad: float = 0.0) -> dict:
    """MuJoCo's compiled bus inertial and the bus subtree at alpha (ball/free at qpos0).

    Bus tensor in bus axes: R(body_iquat) diag(body_inertia) R^T at body_ipos. Subtree
    tensor about subtree_com, world = bus axes at qpos0: sum over bodies of
    ximat diag(body_inertia) ximat^T + m (|c|^2 E - c c^T), c = xipos - subtree_com.
    """
    import mujoco

    d = mujoco.MjData(model)
    lay = mb.state_layout(model)
    if lay.alpha is not None:
        d.qpos[lay.alpha] = alpha_rad
    mujoco.mj_forward(model, d)
    bus = model.body(mb.BUS_BODY).id
    iquat = np.asarray(model.body_iquat[bus], float)
    rot = quat_to_matrix(iquat / np.linalg.norm(iquat))
    tensor = rot @ np.diag(model.body_inertia[bus]) @ rot.T
    com = d.subtree_com[bus].copy()
    sub = np.zeros((3, 3))
    for b in range(1, model.nbody):
        r = d.ximat[b].reshape(3, 3)
        sub += r @ np.diag(model.body_inertia[b]) @ r.T
        sub += geo.shift_tensor(float(model.body_mass[b]), d.xipos[b] - com)
    return {
        "body_mass_kg": float(model.body_mass[bus]),
        "body_ipos_m": [float(v) for v in model.body_ipos[bus]],
        "body_iquat": [float(v) for v in model.body_iquat[bus]],
        "body_inertia_kg_m2": [float(v) for v in model.body_inertia[bus]],
        "bus_tensor_kg_m2": tensor,
        "subtree_mass_kg": float(model.body_subtreemass[bus]),
        "subtree_com_m": com,
        "subtree_tensor_kg_m2": 0.5 * (sub + sub.T),
    }


def _compare(mass, com, tensor, m_mass, m_com, m_tensor) -> dict:
    gyr = float(np.sqrt(np.trace(tensor) / (2.0 * mass)))
    return {
        "mass": abs(m_mass - mass) / mass,
        "centre_of_mass": _rel(m_com, com, gyr),
        "tensor": _rel(m_tensor, tensor, float(np.max(np.abs(tensor)))),
    }


def inertia_report(cfg: AmapsConfig, mode: str = "paper",
                   geometry: geo.BusGeometry | None = None) -> dict:
    """The inertia validation of ``cfg`` in ``mode`` (paper or geometry); see the module doc.

    Raises :class:`amaps_mj.geometry.GeometryError` / ``ModelBuildError`` (one line) when the
    geometry is refused (overlap, ring cutting a part; in geometry mode also A > B > C broken,
    ring off the major axis, principal axes tilted).
    """
    if mode not in mb.INERTIA_MODES:
        raise mb.ModelBuildError(
            f"mode must be one of {', '.join(mb.INERTIA_MODES)}, got {mode!r}")
    geometry = geometry or geo.default_geometry()
    is_default = ([q.to_dict() for q in geometry.parts]
                  == [q.to_dict() for q in geo.default_geometry().parts])
    # The builder runs the geometry checks (and the ordering checks in geometry mode).
    model = mb.build_model(cfg, joint="ball", inertia=mode, slug=True, geometry=geometry)
    centred = geometry.centred()
    solid = centred.rigid_parts()
    housing = geo.RigidPart(mb.RING_HOUSING_GEOM, 0.0, np.zeros(3), np.zeros((3, 3)),
                            "torus mesh")
    slug0 = geo.slug_part(cfg, 0.0)
    role_solid = "mass (geometry mode)" if mode == "geometry" else "display only (paper mode)"
    parts = [_part_dict(p, role_solid) for p in solid]
    parts.append(_part_dict(housing, "display only"))
    parts.append(_part_dict(slug0, "mass (hinge body)"))

    # --- the paper's set
    A0, B0, C0 = cfg.A_kg_m2, cfg.B_kg_m2, cfg.C_kg_m2
    margin = B0 + C0 - A0
    paper_set = {
        "A": A0, "B": B0, "C": C0, "ordering_ok": bool(A0 > B0 > C0),
        "triangle_margins": geo.triangle_margins(A0, B0, C0),
        "second_moments": _second_moments(A0, B0, C0),
        "realizability_margin": {
            "B+C-A_kg_m2": margin,
            "B+C-A_slug_ft2": margin / units.SLUG_FT2_KG_M2,
            "relative_to_A": margin / A0,
            "sum_m_z2_kg_m2": 0.5 * margin,
            "note": ("almost planar: the mass spread along the major axis is "
                     f"{0.5 * margin:.4g} kg m^2 ({0.5 * margin / units.SLUG_FT2_KG_M2:.4g} "
                     "slug ft^2), which solid Intelsat-size parts cannot produce"),
        },
    }

    # --- the geometry's set (always computed, whatever the mode)
    g_mass, g_com, g_tensor = geo.composite(solid)
    g_pr = geo.principal(g_tensor)
    gA, gB, gC = g_pr.as_ABC()
    floor = 2.0 * sum(0.5 * (np.trace(p.inertia_c_kg_m2) - 2.0 * p.inertia_c_kg_m2[2, 2])
                      for p in solid)
    geometry_set = {
        "A": gA, "B": gB, "C": gC, "ordering_ok": bool(g_pr.ordering_ok),
        "mass_kg": g_mass,
        "principal": _principal_dict(g_pr),
        "principal_axis_misalignment_rad": g_pr.misalignment_rad,
        "ring_axis_major_axis_angle_rad": g_pr.ring_axis_angle_rad,
        "triangle_margins": geo.triangle_margins(gA, gB, gC),
        "second_moments": _second_moments(gA, gB, gC),
        "planarity_floor_B+C-A_kg_m2": float(floor),
        "residual_vs_paper": {
            k: {"kg_m2": v - v0, "relative": (v - v0) / v0}
            for k, v, v0 in (("A", gA, A0), ("B", gB, B0), ("C", gC, C0))
        },
        "description": geometry.description,
        "is_default": is_default,
        "design_notes": list(geo.DEFAULT_GEOMETRY_NOTES) if is_default else [],
        "mass_centre_shift_m": [float(v) + 0.0 for v in -geometry.mass_centre_m()],
        "parts": [p.to_dict() for p in centred.parts],
    }

    # --- the chosen mode: independent sum vs MuJoCo
    bus_parts = [geo.paper_bus_part(cfg, g_mass)] if mode == "paper" else solid
    b_mass, b_com, b_tensor = geo.composite(bus_parts)
    b_pr = geo.principal(b_tensor)
    s_mass, s_com, s_tensor = geo.composite([*bus_parts, slug0])
    s_pr = geo.principal(s_tensor)
    mj = mujoco_mass_properties(model, 0.0)
    m_bus_pr = geo.principal(mj["bus_tensor_kg_m2"])
    bus_diff = _compare(b_mass, b_com, b_tensor, mj["body_mass_kg"],
                        np.array(mj["body_ipos_m"]), mj["bus_tensor_kg_m2"])
    sys_diff = _compare(s_mass, s_com, s_tensor, mj["subtree_mass_kg"],
                        mj["subtree_com_m"], mj["subtree_tensor_kg_m2"])
    worst = max(*bus_diff.values(), *sys_diff.values())
    bus = {
        "parallel_axis": {"mass_kg": b_mass, "centre_of_mass_m": b_com.tolist(),
                          "tensor_kg_m2": b_tensor.tolist(), "principal": _principal_dict(b_pr)},
        "mujoco": {k: (v.tolist() if isinstance(v, np.ndarray) else v)
                   for k, v in mj.items() if not k.startswith("subtree")},
        "mujoco_principal": _principal_dict(m_bus_pr),
        "rel_diff": bus_diff,
    }
    system = {
        "parallel_axis": {"mass_kg": s_mass, "centre_of_mass_m": s_com.tolist(),
                          "tensor_kg_m2": s_tensor.tolist(), "principal": _principal_dict(s_pr),
                          "principal_axis_misalignment_rad": s_pr.misalignment_rad},
        "mujoco": {"subtree_mass_kg": mj["subtree_mass_kg"],
                   "subtree_com_m": mj["subtree_com_m"].tolist(),
                   "tensor_kg_m2": mj["subtree_tensor_kg_m2"].tolist()},
        "rel_diff": sys_diff,
        "note": ("bus + slug at alpha = 0, about the system mass centre; the slug's product "
                 "of inertia tilts the principal axes (physical, it changes with alpha)"),
    }
    return {
        "case": cfg.name,
        "mode": mode,
        "units": "SI: kg, m, kg m^2; angles in rad",
        "parts": parts,
        "paper": paper_set,
        "geometry": geometry_set,
        "bus": bus,
        "system_alpha0": system,
        "mujoco_vs_parallel_axis_rel": worst,
        "principal_axis_misalignment_rad": b_pr.misalignment_rad,
        "ring_axis_major_axis_angle_rad": b_pr.ring_axis_angle_rad,
        "ordering_ok": bool(b_pr.ordering_ok),
        "triangle_margins": geo.triangle_margins(*b_pr.as_ABC()),
    }
