"""The AMAPS assembly as a MuJoCo model, built with ``mujoco.MjSpec``.

Model (SI units: m, kg, s, rad; inertia kg m^2)
-----------------------------------------------
* Body ``bus`` (:data:`BUS_BODY`), child of the world, origin at the ring centre, which
  is the mass centre of the rigid bus. Body axes as in the paper: A (major) on z, B on x,
  C (minor) on y. Its joint ``bus_joint`` (:data:`BUS_JOINT`) is

  - ``ball``: the bus is held at the ring centre (world origin). This model obeys the
    analytic ``full`` fidelity exactly (docs/model.md §4.6, §8);
  - ``free``: free flight; the slug's offset mass moves the system mass centre relative
    to the bus, so the bus translates slightly.

* Body ``slug`` (:data:`SLUG_BODY`), child of the bus at the bus origin, on the hinge
  ``slug_hinge`` (:data:`SLUG_JOINT`) about bus z through the ring centre. **The hinge
  angle is alpha itself**: the slug's body frame is the bus frame turned by alpha about
  z, and in its own frame the slug occupies the arc 0 <= s <= beta, so its trailing edge
  lies at angle alpha from bus x (qpos0 = 0 is alpha = 0; set qpos to alpha0).

State layout (also from :func:`state_layout`)::

    ball: qpos = [qw, qx, qy, qz, alpha]            nq = 5
          qvel = [wx, wy, wz, alpha_dot]            nv = 4
    free: qpos = [x, y, z, qw, qx, qy, qz, alpha]   nq = 8
          qvel = [vx, vy, vz, wx, wy, wz, alpha_dot] nv = 7

The quaternion (w, x, y, z) rotates bus to world; w = (wx, wy, wz) is the bus angular
velocity in bus axes (for ball: relative to the world, which is the parent); (vx, vy, vz)
is the world-frame velocity of the bus origin (MuJoCo's joint conventions; the formulas
that rely on them are checked against MuJoCo by
tests/test_mujoco_engine.py::test_formulas_match_mujoco_after_steps).

Slug inertial (explicit, so that MuJoCo's slug equals the thin-ring formulas exactly)
------------------------------------------------------------------------------------
With lambda = rho S (kg/m), m_s = lambda beta R, centroid at distance
r_c = R sin(beta/2)/(beta/2) on the arc bisector (angle beta/2 in the slug frame). In the
frame (u, v, z) turned by beta/2 about z (u along the bisector) the thin arc is symmetric
about u, so its inertia about the centroid is diagonal::

    about the ring centre:  I_uu = lambda R^3 (beta - sin beta) / 2
                            I_vv = lambda R^3 (beta + sin beta) / 2,  I_zz = lambda R^3 beta
    about the centroid:     I_u = I_uu
                            I_v = I_vv - m_s r_c^2 = lambda R^3 f(beta),
                                  f = (beta + sin beta)/2 - 2 (1 - cos beta)/beta
                            I_z = I_u + I_v   (a flat body; = I_zz - m_s r_c^2)

f is summed as its series sum_{j>=2} (-1)^j (j-1) beta^(2j+1) / (2j+2)! for beta <= 1,
where the closed form cancels. The body gets ``ipos`` (centroid), ``iquat`` =
(cos beta/4, 0, 0, sin beta/4) and ``diaginertia`` (I_u, I_v, I_z). Rotated by alpha and
shifted back to the ring centre this gives Ix, Iy, Iz and the off-diagonal -Pxy of
docs/model.md §2.3 (tests/test_model_builder.py checks it to 1e-12).

Bus inertia
-----------
* ``paper``: the paper's B, C, A set explicitly as ``diaginertia`` on x, y, z at the
  origin; the bus mass (which the paper does not give; it matters in free flight only)
  is the total mass of the geometry; the satellites and motor are display geoms
  (mass 0, group 1).
* ``geometry``: no inertial; MuJoCo computes mass, centre and inertia from the solid
  geoms (satellites as cylinders, motor as an ellipsoid, each with its mass) of
  :mod:`amaps_mj.geometry` (group 0).

In both modes the ring housing (torus) and the slug arc are meshes for display only:
mass 0, contype 0, conaffinity 0, group 2. Options: gravity 0, contacts disabled, the
energy flag on, integrator RK4, timestep :data:`DEFAULT_TIMESTEP_S` (callers set their own).

MjSpec traps handled here (and tested): a body whose ``ipos`` is unset lets its geoms
override an explicit mass and inertia without warning, so every explicit inertial sets
``ipos`` and ``explicitinertial``; :meth:`mujoco.MjSpec.to_xml` writes 6 significant
digits unless ``compiler.savecompiled`` is off (:func:`to_xml` turns it off), and mesh
vertices are rounded to 6 digits before they enter the spec (to_xml prints them so).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from amaps_mj import geometry as geo
from analytic import paper, units
from analytic.config import AmapsConfig, case_config
from analytic.errors import AmapsError
from analytic.quaternion import quat_z_to

BUS_BODY = "bus"
SLUG_BODY = "slug"
BUS_JOINT = "bus_joint"
SLUG_JOINT = "slug_hinge"
RING_HOUSING_GEOM = "ring_housing"
SLUG_GEOM = "slug_arc"
RING_HOUSING_MESH = "ring_housing_mesh"
SLUG_MESH = "slug_arc_mesh"
ROTOR_BODY = "rotor"
ROTOR_JOINT = "rotor_hinge"
ROTOR_GEOM = "rotor_disc"
RESERVED_NAMES = (BUS_BODY, SLUG_BODY, RING_HOUSING_GEOM, SLUG_GEOM, ROTOR_BODY, ROTOR_GEOM)

ROTOR_AXIAL_FRACTION = 0.8
"""Gyrostat rotor (optional): a thin disc, axial moment J_r, transverse J_r / 2. The bus
keeps (B - J_r/2, C - J_r/2, A), which MuJoCo accepts only while J_r <= B + C - A (the
triangle inequality; 74.6 kg m^2 for the paper's nearly planar moments): J_r = 0.8 (B + C
- A), at most 0.05 A. The analytic gyrostat does not depend on J_r (constant axial
momentum h_r added to hz, A the rest of the assembly's axial moment, the rotor's
transverse moments inside B and C). The rotor spins at about h_r / J_r (20 rad/s in
case K at h_r = |H|/2); its angle is cyclic, so it sets no step limit."""
ROTOR_MASS_KG = 1.0
"""Rotor mass, kg (at the ring centre: it matters for nothing but MuJoCo's positivity
check; in paper mode it is taken from the bus mass, so the total is unchanged)."""

JOINTS = ("ball", "free")
INERTIA_MODES = ("paper", "geometry")
DEFAULT_TIMESTEP_S = 0.005
"""Timestep written into the model, s (the simulator sets its own)."""

GROUP_SOLID = 0
"""Geom group of mass-carrying parts (geometry mode)."""
GROUP_DISPLAY = 1
"""Geom group of massless display parts (paper mode)."""
GROUP_DAMPER = 2
"""Geom group of the ring housing and the slug (always massless)."""

SLUG_VISUAL_RADIUS_FRACTION = 1.5
"""Slug arc tube radius over the housing tube radius: drawn thicker than the tube so it
shows through the translucent housing (display only; its inertia is the thin ring)."""
RING_SEGMENTS = 48
TUBE_SEGMENTS = 6

RGBA_SATELLITE = (0.85, 0.70, 0.35, 1.0)
RGBA_MOTOR = (0.45, 0.45, 0.50, 1.0)
RGBA_HOUSING = (0.55, 0.65, 0.80, 0.30)
RGBA_SLUG = (0.95, 0.45, 0.15, 1.0)


class ModelBuildError(AmapsError):
    """An option the builder cannot honour (one-line message)."""


# ----------------------------------------------------------------------- slug inertial
def _flat_arc_f(beta: float) -> float:
    """f(beta) = (beta + sin beta)/2 - 2 (1 - cos beta)/beta, without cancellation.

    For beta <= 1 the series sum_{j>=2} (-1)^j (j - 1) beta^(2j+1) / (2j+2)! (terms fall
    by beta^2 / ((2j+3)(2j+4)) or faster; 12 terms reach 1e-30 relative); else the closed form.
    """
    if beta > 1.0:
        return 0.5 * (beta + math.sin(beta)) - 4.0 * math.sin(0.5 * beta) ** 2 / beta
    total = 0.0
    for j in range(13, 1, -1):  # smallest terms first
        total += (-1) ** j * (j - 1) * beta ** (2 * j + 1) / math.factorial(2 * j + 2)
    return total


@dataclass(frozen=True)
class SlugInertial:
    """The slug's explicit inertial in its own body frame (alpha = 0)."""

    mass_kg: float
    ipos_m: tuple[float, float, float]
    iquat: tuple[float, float, float, float]
    diaginertia_kg_m2: tuple[float, float, float]


def slug_inertial(cfg: AmapsConfig) -> SlugInertial:
    """Mass, centroid, principal frame and principal moments of the thin-ring slug."""
    beta = cfg.slug_angle_rad
    lam_r3 = 4.0 * cfg.ring_inertia_scale_kg_m2  # rho S R^3
    rc = cfg.slug_centroid_offset_m
    i_u = 0.5 * lam_r3 * (beta - math.sin(beta))
    i_v = lam_r3 * _flat_arc_f(beta)
    i_z = i_u + i_v
    half = 0.5 * beta
    return SlugInertial(
        mass_kg=cfg.slug_mass_kg,
        ipos_m=(rc * math.cos(half), rc * math.sin(half), 0.0),
        iquat=(math.cos(0.5 * half), 0.0, 0.0, math.sin(0.5 * half)),
        diaginertia_kg_m2=(i_u, i_v, i_z),
    )


def damper_inertial(d) -> SlugInertial:
    """:func:`slug_inertial` of one :class:`analytic.config.RingDamper`, in its slug body's
    frame (x = the ring's u, z = its axis n, origin at the ring centre)."""
    beta = d.slug_angle_rad
    lam_r3 = d.line_density_kg_m * d.ring_radius_m**3
    half = 0.5 * beta
    rc = d.ring_radius_m * math.sin(half) / half
    i_u = 0.5 * lam_r3 * (beta - math.sin(beta))
    i_v = lam_r3 * _flat_arc_f(beta)
    return SlugInertial(
        mass_kg=d.slug_mass_kg,
        ipos_m=(rc * math.cos(half), rc * math.sin(half), 0.0),
        iquat=(math.cos(0.5 * half), 0.0, 0.0, math.sin(0.5 * half)),
        diaginertia_kg_m2=(i_u, i_v, i_u + i_v),
    )


def damper_names(k: int) -> dict[str, str]:
    """Body, joint, geom and mesh names of damper k (k = 0: the one-ring names)."""
    sfx = "" if k == 0 else f"_{k}"
    return {"body": SLUG_BODY + sfx, "joint": SLUG_JOINT + sfx,
            "geom": SLUG_GEOM + sfx, "mesh": SLUG_MESH + sfx,
            "housing": RING_HOUSING_GEOM + sfx, "housing_mesh": RING_HOUSING_MESH + sfx}


def _ring_quat(d) -> list[float]:
    """Quaternion of the rotation whose columns are the ring's (u, v, n)."""
    import mujoco

    u, v, n = d.frame
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.column_stack([u, v, n]).ravel())
    return [float(x) for x in q]


def _add_dampers(spec, bus, cfg: AmapsConfig, slug: bool) -> None:
    """One housing geom on the bus and one slug body on its own hinge per damper of the
    list (docs/model.md §15): the slug body sits at the ring centre, turned so that its
    x, y, z are the ring's u, v, n; the hinge about its z is alpha."""
    import mujoco

    for k, d in enumerate(cfg.dampers):
        names = damper_names(k)
        quat = _ring_quat(d)
        tube = 0.5 * d.tube_diameter_m
        v, f = tube_mesh(d.ring_radius_m, tube, 2.0 * math.pi, RING_SEGMENTS)
        _add_mesh(spec, names["housing_mesh"], v, f)
        housing = bus.add_geom(name=names["housing"], type=mujoco.mjtGeom.mjGEOM_MESH,
                               meshname=names["housing_mesh"])
        housing.pos = list(d.centre_m)
        housing.quat = quat
        housing.mass = 0.0
        housing.contype = 0
        housing.conaffinity = 0
        housing.group = GROUP_DAMPER
        housing.rgba = list(RGBA_HOUSING)
        if not slug:
            continue
        si = damper_inertial(d)
        body = bus.add_body(name=names["body"])
        body.pos = list(d.centre_m)
        body.quat = quat
        body.add_joint(name=names["joint"], type=mujoco.mjtJoint.mjJNT_HINGE,
                       pos=[0.0, 0.0, 0.0], axis=[0.0, 0.0, 1.0])
        body.explicitinertial = True
        body.mass = si.mass_kg
        body.ipos = list(si.ipos_m)
        body.iquat = list(si.iquat)
        body.inertia = list(si.diaginertia_kg_m2)
        n = max(4, math.ceil(RING_SEGMENTS * d.slug_angle_rad / (2.0 * math.pi)))
        v, f = tube_mesh(d.ring_radius_m, SLUG_VISUAL_RADIUS_FRACTION * tube,
                         d.slug_angle_rad, n)
        _add_mesh(spec, names["mesh"], v, f)
        _add_visual_mesh_geom(body, names["geom"], names["mesh"], RGBA_SLUG)


# ----------------------------------------------------------------------------- meshes
def _round6(a: np.ndarray) -> np.ndarray:
    """Each number rounded to 6 significant digits: what to_xml prints, so it round-trips."""
    return np.array([float(f"{x:.6g}") for x in np.asarray(a, float).ravel()]).reshape(a.shape)


def tube_mesh(ring_radius_m: float, tube_radius_m: float, span_rad: float,
              n_ring: int, n_tube: int = TUBE_SEGMENTS) -> tuple[np.ndarray, np.ndarray]:
    """A closed triangle mesh of a circular tube bent along the arc 0 <= s <= span about z.

    Vertices ((R + rho cos phi) cos s, (R + rho cos phi) sin s, rho sin phi), outward
    faces; span = 2 pi gives a torus, a smaller span an arc tube with flat end caps.
    Returns (vertices N x 3 in m, faces M x 3 vertex indices).
    """
    closed = span_rad >= 2.0 * math.pi
    n_sec = n_ring if closed else n_ring + 1
    s = np.linspace(0.0, span_rad, n_sec, endpoint=not closed)
    phi = np.linspace(0.0, 2.0 * math.pi, n_tube, endpoint=False)
    rr = ring_radius_m + tube_radius_m * np.cos(phi)
    verts = np.stack([np.outer(np.cos(s), rr), np.outer(np.sin(s), rr),
                      np.broadcast_to(tube_radius_m * np.sin(phi), (n_sec, n_tube))], axis=-1)
    verts = verts.reshape(-1, 3)

    def vid(i, j):
        return (i % n_sec) * n_tube + (j % n_tube)

    faces = []
    for i in range(n_ring):
        for j in range(n_tube):
            a, b, c, d = vid(i, j), vid(i + 1, j), vid(i + 1, j + 1), vid(i, j + 1)
            faces += [(a, b, c), (a, c, d)]
    if not closed:
        c0 = len(verts)
        c1 = c0 + 1
        ends = np.array([[ring_radius_m, 0.0, 0.0],
                         [ring_radius_m * math.cos(span_rad),
                          ring_radius_m * math.sin(span_rad), 0.0]])
        verts = np.vstack([verts, ends])
        last = n_sec - 1
        for j in range(n_tube):
            faces.append((c0, vid(0, j), vid(0, j + 1)))
            faces.append((c1, vid(last, j + 1), vid(last, j)))
    return verts, np.array(faces, dtype=int)


def mesh_signed_volume(verts: np.ndarray, faces: np.ndarray) -> float:
    """sum over faces of v0 . (v1 x v2) / 6: the enclosed volume, > 0 for outward faces."""
    v = verts[faces]
    return float(np.sum(np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])))) / 6.0


def _add_mesh(spec, name: str, verts: np.ndarray, faces: np.ndarray):
    import mujoco

    mesh = spec.add_mesh(name=name)
    mesh.uservert = _round6(verts).ravel().tolist()
    mesh.userface = faces.ravel().tolist()
    mesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_EXACT
    return mesh


# ---------------------------------------------------------------------------- builder
def _add_visual_mesh_geom(body, name: str, mesh: str, rgba) -> None:
    """A massless, contact-free mesh geom of the damper group (display only)."""
    import mujoco

    g = body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mesh)
    g.mass = 0.0
    g.contype = 0
    g.conaffinity = 0
    g.group = GROUP_DAMPER
    g.rgba = list(rgba)


def _check_options(joint: str, inertia: str) -> None:
    if joint not in JOINTS:
        raise ModelBuildError(f"joint must be one of {', '.join(JOINTS)}, got {joint!r}")
    if inertia not in INERTIA_MODES:
        raise ModelBuildError(
            f"inertia must be one of {', '.join(INERTIA_MODES)}, got {inertia!r}")


def rotor_inertia(cfg: AmapsConfig) -> tuple[float, float]:
    """(transverse J_t, axial J_r) of the optional gyrostat rotor, kg m^2."""
    jr = min(ROTOR_AXIAL_FRACTION * (cfg.B_kg_m2 + cfg.C_kg_m2 - cfg.A_kg_m2),
             0.05 * cfg.A_kg_m2)
    return 0.5 * jr, jr


def build_spec(cfg: AmapsConfig, joint: str = "ball", inertia: str = "paper",
               slug: bool = True, geometry: geo.BusGeometry | None = None,
               rotor: bool = False):
    """The AMAPS assembly as a ``mujoco.MjSpec`` (see the module docstring).

    ``joint``: "ball" (bus held at the ring centre) or "free"; ``inertia``: "paper" (A, B, C
    of cfg) or "geometry" (from the parts of ``geometry``, default
    :func:`amaps_mj.geometry.default_geometry`); ``slug=False`` leaves out the slug (the
    rigid bus alone). ``rotor=True`` adds the gyrostat rotor: body ``rotor`` on the
    frictionless hinge ``rotor_hinge`` about bus z at the ring centre, moments
    (J_t, J_t, J_r) of :func:`rotor_inertia`, and the bus gets (B - J_t, C - J_t, A) so
    that the assembly's transverse moments stay B, C (paper inertia only; the caller
    sets the hinge rate for the axial momentum h_r). Raises :class:`ModelBuildError` or
    :class:`amaps_mj.geometry.GeometryError` (one line) for options or geometry it refuses.
    """
    import mujoco

    _check_options(joint, inertia)
    if rotor and inertia != "paper":
        raise ModelBuildError("the gyrostat rotor is built with the paper inertia only")
    geometry = (geometry or geo.default_geometry())
    clash = sorted({p.name for p in geometry.parts} & set(RESERVED_NAMES))
    if clash:
        raise geo.GeometryError(f"part name(s) {', '.join(clash)} are reserved by the model")
    solid = inertia == "geometry"
    geo.check_geometry(geometry, cfg, need_ordering=solid,
                       need_ring_clearance=solid and cfg.original_geometry)
    if solid and not cfg.original_geometry:
        geo.check_damper_clearance(geometry, cfg.dampers)
    if rotor and not cfg.original_geometry:
        raise ModelBuildError("the gyrostat rotor is built with the original ring only")
    parts = geometry.centred().parts

    spec = mujoco.MjSpec()
    spec.modelname = f"amaps_{cfg.name}_{joint}_{inertia}" + ("" if slug else "_rigid")
    spec.compiler.degree = False
    opt = spec.option
    opt.gravity = [0.0, 0.0, 0.0]
    opt.timestep = DEFAULT_TIMESTEP_S
    opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY

    light = spec.worldbody.add_light(name="sun")
    light.type = mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
    light.pos = [0.0, 0.0, 10.0]
    light.dir = [0.0, 0.0, -1.0]

    bus = spec.worldbody.add_body(name=BUS_BODY)
    bus.pos = [0.0, 0.0, 0.0]
    if joint == "free":
        bus.add_freejoint(name=BUS_JOINT)
    else:
        bus.add_joint(name=BUS_JOINT, type=mujoco.mjtJoint.mjJNT_BALL, pos=[0.0, 0.0, 0.0])

    if inertia == "paper":
        # Explicit inertial: ipos MUST be set, or the geoms silently override it.
        bus.explicitinertial = True
        bus.mass = geometry.total_mass_kg
        bus.ipos = [0.0, 0.0, 0.0]
        bus.iquat = [1.0, 0.0, 0.0, 0.0]
        bus.inertia = [cfg.B_kg_m2, cfg.C_kg_m2, cfg.A_kg_m2]  # on x, y, z
        if rotor:
            jt, jr = rotor_inertia(cfg)
            bus.mass = geometry.total_mass_kg - ROTOR_MASS_KG
            bus.inertia = [cfg.B_kg_m2 - jt, cfg.C_kg_m2 - jt, cfg.A_kg_m2]
            rb = bus.add_body(name=ROTOR_BODY)
            rb.pos = [0.0, 0.0, 0.0]
            rb.add_joint(name=ROTOR_JOINT, type=mujoco.mjtJoint.mjJNT_HINGE,
                         pos=[0.0, 0.0, 0.0], axis=[0.0, 0.0, 1.0])
            rb.explicitinertial = True
            rb.mass = ROTOR_MASS_KG
            rb.ipos = [0.0, 0.0, 0.0]
            rb.iquat = [1.0, 0.0, 0.0, 0.0]
            rb.inertia = [jt, jt, jr]
            disc = rb.add_geom(name=ROTOR_GEOM, type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                               size=[0.5, 0.05, 0.0])
            disc.mass = 0.0
            disc.contype = 0
            disc.conaffinity = 0
            disc.group = GROUP_DISPLAY
            disc.rgba = [0.3, 0.8, 0.3, 1.0]
    else:
        bus.explicitinertial = False

    carries_mass = inertia == "geometry"
    for p in parts:
        g = bus.add_geom(name=p.name)
        g.pos = [float(v) for v in p.centre_m]
        if isinstance(p, geo.Cylinder):
            g.type = mujoco.mjtGeom.mjGEOM_CYLINDER
            g.size = [p.radius_m, 0.5 * p.length_m, 0.0]
            g.quat = quat_z_to(p.axis)
            g.rgba = list(RGBA_SATELLITE)
        else:
            g.type = mujoco.mjtGeom.mjGEOM_ELLIPSOID
            g.size = [float(v) for v in p.semi_axes_m]
            g.rgba = list(RGBA_MOTOR)
        g.mass = p.mass_kg if carries_mass else 0.0
        g.group = GROUP_SOLID if carries_mass else GROUP_DISPLAY
        g.contype = 0
        g.conaffinity = 0

    if not cfg.original_geometry:
        _add_dampers(spec, bus, cfg, slug)
        return spec
    tube = geo.ring_tube_radius_m(cfg)
    v, f = tube_mesh(cfg.ring_radius_m, tube, 2.0 * math.pi, RING_SEGMENTS)
    _add_mesh(spec, RING_HOUSING_MESH, v, f)
    _add_visual_mesh_geom(bus, RING_HOUSING_GEOM, RING_HOUSING_MESH, RGBA_HOUSING)

    if slug:
        si = slug_inertial(cfg)
        body = bus.add_body(name=SLUG_BODY)
        body.pos = [0.0, 0.0, 0.0]
        body.add_joint(name=SLUG_JOINT, type=mujoco.mjtJoint.mjJNT_HINGE,
                       pos=[0.0, 0.0, 0.0], axis=[0.0, 0.0, 1.0])
        body.explicitinertial = True
        body.mass = si.mass_kg
        body.ipos = list(si.ipos_m)  # set, or the arc mesh would override the inertial
        body.iquat = list(si.iquat)
        body.inertia = list(si.diaginertia_kg_m2)
        n = max(4, math.ceil(RING_SEGMENTS * cfg.slug_angle_rad / (2.0 * math.pi)))
        v, f = tube_mesh(cfg.ring_radius_m, SLUG_VISUAL_RADIUS_FRACTION * tube,
                         cfg.slug_angle_rad, n)
        _add_mesh(spec, SLUG_MESH, v, f)
        _add_visual_mesh_geom(body, SLUG_GEOM, SLUG_MESH, RGBA_SLUG)
    return spec


def build_model(cfg: AmapsConfig, joint: str = "ball", inertia: str = "paper",
                slug: bool = True, geometry: geo.BusGeometry | None = None):
    """:func:`build_spec`, compiled to a ``mujoco.MjModel``."""
    return build_spec(cfg, joint, inertia, slug, geometry).compile()


# ----------------------------------------------------------------------- state layout
@dataclass(frozen=True)
class StateLayout:
    """Where the bus and slug coordinates live in qpos / qvel (indices, slices)."""

    joint: str
    nq: int
    nv: int
    bus_quat: slice
    """qpos: bus orientation (w, x, y, z), bus to world."""
    bus_omega: slice
    """qvel: bus angular velocity in bus axes, rad/s."""
    bus_pos: slice | None
    """qpos: bus origin in world, m (free only)."""
    bus_vel: slice | None
    """qvel: velocity of the bus origin in world axes, m/s (free only)."""
    alpha: int | None
    """qpos: the slug hinge angle = alpha, rad (None without a slug)."""
    alpha_dot: int | None
    """qvel: alpha-dot, rad/s (None without a slug)."""


def state_layout(model) -> StateLayout:
    """The qpos/qvel layout of a model from :func:`build_model`, read from the model."""
    import mujoco

    j = model.joint(BUS_JOINT)
    qa, da = int(j.qposadr[0]), int(j.dofadr[0])
    free = int(j.type[0]) == mujoco.mjtJoint.mjJNT_FREE
    if free:
        pos, quat, vel, omega = slice(qa, qa + 3), slice(qa + 3, qa + 7), \
            slice(da, da + 3), slice(da + 3, da + 6)
    else:
        pos, vel, quat, omega = None, None, slice(qa, qa + 4), slice(da, da + 3)
    try:
        h = model.joint(SLUG_JOINT)
        alpha, alpha_dot = int(h.qposadr[0]), int(h.dofadr[0])
    except KeyError:
        alpha = alpha_dot = None
    return StateLayout("free" if free else "ball", int(model.nq), int(model.nv),
                       quat, omega, pos, vel, alpha, alpha_dot)


# ------------------------------------------------------------------------ XML writer
def to_xml(spec, header: str | None = None) -> str:
    """MJCF text of ``spec`` with every number exact, and an optional comment.

    With ``compiler.savecompiled`` off, :meth:`mujoco.MjSpec.to_xml` writes the MjSpec's
    own doubles with full precision (MuJoCo's default writes 6 significant digits);
    mesh vertices (float32 in MuJoCo) are still printed with 6 digits, so the builder
    rounds them to 6 digits before they enter the spec (:func:`_round6`). A model loaded
    from the text equals ``spec.compile()`` in every array (tests/test_mjcf_files.py).
    The spec is compiled first (to_xml needs it), so no Python passive callback may be
    installed at the time. ``header`` becomes an XML comment before the root element.
    """
    saved = spec.compiler.savecompiled
    spec.compiler.savecompiled = False
    try:
        spec.compile()  # to_xml needs a compiled spec; also validates
        text = spec.to_xml()
    finally:
        spec.compiler.savecompiled = saved
    if header:
        if "--" in header:
            raise ValueError("an XML comment cannot contain '--'")
        text = "<!--\n" + header.rstrip() + "\n-->\n" + text
    return text


# ------------------------------------------------------------------------ MJCF files
def mjcf_header(cfg: AmapsConfig, joint: str, inertia: str, title: str,
                geometry: geo.BusGeometry | None = None) -> str:
    """The comment block at the top of a generated MJCF file."""
    lay = ("qpos = [bus quat w x y z, alpha], qvel = [bus angular velocity in bus axes, "
           "alpha_dot]" if joint == "ball" else
           "qpos = [bus position x y z, bus quat w x y z, alpha], qvel = [bus origin "
           "velocity in world axes, bus angular velocity in bus axes, alpha_dot]")
    si = slug_inertial(cfg)
    bus = ("the paper's A, B, C set explicitly (satellites and motor are massless display "
           "geoms)" if inertia == "paper" else
           "computed by MuJoCo from the solid geoms (two Intelsat-IV-like drums and an "
           "ellipsoidal kick motor, with their masses)")
    lines = [
        f"AMAPS testbed model: {title}.",
        "Generated by amaps_mj.model_builder (the 'amaps-mj mjcf' command); do not edit,",
        "regenerate. Units: SI (m, kg, s, rad; inertia in kg m^2).",
        "",
        f"Ring radius R = {cfg.ring_radius_m!r} m ({cfg.ring_radius_m / units.FT_M:g} ft), "
        f"slug span beta = {cfg.slug_angle_rad!r} rad,",
        f"tube diameter D = {cfg.tube_diameter_m!r} m, fluid density rho = {cfg.density_kg_m3!r} "
        "kg/m^3;",
        f"slug mass m_s = rho S beta R = {si.mass_kg!r} kg, Iz = {cfg.slug_Iz_kg_m2!r} kg m^2.",
        f"Paper moments: A = {cfg.A_kg_m2!r} (z), B = {cfg.B_kg_m2!r} (x), "
        f"C = {cfg.C_kg_m2!r} (y) kg m^2.",
        f"Bus inertia ({inertia}): {bus}.",
        *_geometry_moments_line(inertia, geometry),
        "",
        "Body axes as in the paper: A (major) on z, B on x, C (minor) on y. The ring damper",
        "lies about bus z, centred at the bus origin (the ring centre = the mass centre of",
        "the rigid bus). Joint bus_joint: "
        + ("ball, the bus held at the ring centre (the analytic 'full' fidelity)."
           if joint == "ball" else "free flight (the bus translates as the slug moves)."),
        "The slug is the body 'slug' on the hinge slug_hinge about bus z through the ring",
        "centre; the hinge angle IS alpha, the angle of the slug's trailing edge from bus x.",
        lay + ".",
        "Its explicit inertial makes its inertia about the ring centre equal the thin-ring",
        "Ix, Iy, Iz, Pxy (the tensor's xy element is -Pxy).",
        "",
        "Damping: the Blasius wall friction Q = -K sign(a')|a'|^(7/4), "
        f"K = {cfg.blasius_K!r} N m s^(7/4),",
        "is NOT in this file: the amaps_mj package adds it through MuJoCo's passive-force",
        "callback. This file alone simulates an UNDAMPED slug (energy is conserved).",
        "Initial state: none stored (qpos0 = identity, alpha = 0, at rest); the simulator",
        "sets it. Meshes (ring housing, slug arc) are for display: mass 0, no contacts.",
        "Gravity 0, contacts disabled, energy flag on, RK4.",
    ]
    return "\n".join("  " + ln if ln else "" for ln in lines)


def _geometry_moments_line(inertia: str, geometry: geo.BusGeometry | None) -> list[str]:
    if inertia != "geometry":
        return []
    g = (geometry or geo.default_geometry()).centred()
    mass, _, tensor = geo.composite(g.rigid_parts())
    A, B, C = geo.principal(tensor).as_ABC()
    return [f"Geometry moments (parallel-axis sum): A = {A!r} (z), B = {B!r} (x), "
            f"C = {C!r} (y) kg m^2, mass {mass!r} kg."]


GEOMETRY_MODEL_CASE = "K"
"""Table 1 case whose ring and slug the geometry-inertia models use."""


def mjcf_files(geometry: geo.BusGeometry | None = None) -> dict[str, str]:
    """Every committed MJCF file, name -> text (built in memory; nothing is written).

    ``amaps_case_<X>_<joint>.xml`` for the 11 Table 1 cases x {ball, free} (paper
    inertia) and ``amaps_geometry_<joint>.xml`` (geometry inertia, case K's ring).
    """
    out = {}
    for key in paper.CASES:
        cfg = case_config(key)
        w0, r_ft, beta = paper.CASES[key]
        for joint in JOINTS:
            spec = build_spec(cfg, joint=joint, inertia="paper", geometry=geometry)
            spec.modelname = f"amaps_case_{key}_{joint}"
            title = (f"Table 1 case {key} (w0 = {w0:g} rad/min, R = {r_ft:g} ft, "
                     f"beta = {beta:g} rad), joint {joint}, paper inertia")
            out[f"amaps_case_{key}_{joint}.xml"] = to_xml(
                spec, mjcf_header(cfg, joint, "paper", title))
    cfg = case_config(GEOMETRY_MODEL_CASE)
    for joint in JOINTS:
        spec = build_spec(cfg, joint=joint, inertia="geometry", geometry=geometry)
        spec.modelname = f"amaps_geometry_{joint}"
        title = (f"geometry inertia with the ring and slug of Table 1 case "
                 f"{GEOMETRY_MODEL_CASE}, joint {joint}")
        out[f"amaps_geometry_{joint}.xml"] = to_xml(
            spec, mjcf_header(cfg, joint, "geometry", title, geometry))
    return out
