"""The AMAPS bus as solid parts, and an independent parallel-axis sum of its inertia.

This module is the *reference* side of the inertia validation: numpy only, no MuJoCo.
:mod:`amaps_mj.model_builder` turns the same parts into MuJoCo geoms and lets the
compiler compute the inertia; :mod:`amaps_mj.inertia_report` compares the two.

Units are SI throughout (m, kg, kg m^2). Body axes as in the paper: A (major) about z,
B (intermediate) about x, C (minor) about y; the ring damper is a circle of radius R in
the body x-y plane about z, centred at the mass centre of the rigid bus.

Formulas (solid, uniform parts; I about the part's own centroid)
----------------------------------------------------------------
Solid cylinder, mass m, radius r, length h, unit axis a::

    I_c = m (3 r^2 + h^2) / 12 (E - a a^T) + m r^2 / 2 a a^T

Solid ellipsoid, mass m, semi-axes (a, b, c) along body x, y, z::

    I_c = diag(m (b^2 + c^2) / 5, m (a^2 + c^2) / 5, m (a^2 + b^2) / 5)

Parallel-axis (Huygens-Steiner) shift of a part of mass m with centroid c to a point O::

    I_O = I_c + m (|c - O|^2 E - (c - O)(c - O)^T)

Composite about the system mass centre G = sum(m_i c_i) / sum(m_i)::

    I_G = sum_i [ I_c,i + m_i (|c_i - G|^2 E - (c_i - G)(c_i - G)^T) ]

The slug (thin-ring, docs/model.md §2.3) about the ring centre, from :mod:`analytic.slug`; the
tensor's xy element is -Pxy (Pxy = integral of x y dm)::

    I_ring = [[Ix, -Pxy, 0], [-Pxy, Iy, 0], [0, 0, Iz]]
    centroid c_s = R sin(b/2)/(b/2) (cos(alpha + b/2), sin(alpha + b/2), 0)
    I_c,slug = I_ring - m_s (|c_s|^2 E - c_s c_s^T)

The default geometry (why these numbers)
----------------------------------------
Two Intelsat-IV-like solid drums (2.38 m diameter, 2.82 m long) of 700 kg each, side by
side along body y with their drum axes along body x, and a 1000 kg ellipsoidal kick motor
(semi-axes 0.62, 0.62, 0.50 m; symmetric about body z, its thrust axis, which is the
major axis the spin ends on) at the centre, inside the ring.

* Masses: Intelsat IV weighed about 1400 kg at launch including its own apogee motor and
  propellant, about 700 kg on station. AMAPS removes the satellites' own apogee motors
  (the shared kick motor replaces them), so 700 kg each. The kick motor is taken at
  1000 kg (mean density of the envelope 1240 kg/m^3); a full GTO-to-GEO burn for 1400 kg
  of satellites would need about 1.5 t, but the motor sits at the centre and changes A, B,
  C by only M a^2 / 5 (13 to 15 kg m^2 per 100 kg).
* Layout: y must carry the largest mass spread (C, about y, is the minor moment), z the
  smallest (A = Sxx + Syy is the major moment; B - C = Syy - Sxx, A - B = Sxx - Szz with
  Sxx = sum(m x^2) etc.). Drums along x put their length into Sxx and only r^2/4 into
  Szz, the only orientation giving A > B with the drums on the y axis. The drums clear the
  largest ring of Table 1 (R = 4.35 ft, tube radius 0.03 R) by 4.4 cm: centres at
  y = +-2.60 m. The motor fits inside the smallest ring (R = 3.26 ft) with 0.34 m to spare.
* Residual: A, B, C = 11041, 10582, 1550 kg m^2 against the paper's 9382, 7037, 2420
  (+18 %, +50 %, -36 %). A constrained least-squares fit of the relative residuals
  (satellite mass 700..1400 kg, motor 300..1000 kg, motor density 1000..1900 kg/m^3,
  semi-axes inside the smallest ring, aspect ratio <= 2, A > B > C with 2 % margins)
  ends on the bounds (700 kg, 1000 kg, drums at the ring clearance) with +16.5 %,
  +47.3 %, -32.1 %: the round-number layout above is within 4 percentage points of the
  best plausible one.
  Two facts force the residual. (1) B + C - A = 2 sum(m z^2): two solid drums of radius
  r with axes in the x-y plane give at least 2 * 2 m r^2/4 = 991 kg m^2 for 700 kg drums,
  while the paper's set has 74.6 kg m^2 (55 slug ft^2): it is almost planar, which solid
  Intelsat-size parts cannot be (docs/model.md §13). (2) The drums must sit outside the ring, so
  Syy >= 2 m (d^2 + r^2/4) with d >= 2.58 m: about 9800 kg m^2 > the paper's
  B = 7037 kg m^2. Hence the testbed keeps two inertia modes (paper and geometry).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from analytic.errors import AmapsError

AXES = ("x", "y", "z")
"""Body axis names, in index order."""

ALIGNMENT_TOL_RAD = 1e-9
"""Largest accepted angle between a principal axis of the rigid bus and its body axis.

The analytic models put A, B, C exactly on z, x, y; a tilt of 1e-6 rad already shows as a
1e-6 relative disagreement, far above the integrator precision the ball-joint model is
held to. Rounding in the eigenvectors of a symmetric layout is ~1e-15 rad, so 1e-9 rad
refuses only genuine products of inertia.
"""

RING_SAMPLES = 4096
"""Points on the ring circle at which the part clearances are evaluated (see ring_clearance_m)."""


class GeometryError(AmapsError):
    """A bus geometry that cannot stand for the AMAPS assembly (one-line message)."""


def _vec3(value, what: str) -> np.ndarray:
    try:
        v = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise GeometryError(f"{what} must be 3 numbers, got {value!r}") from None
    if v.shape != (3,):
        raise GeometryError(f"{what} must be 3 numbers, got {value!r}")
    if not np.all(np.isfinite(v)):
        raise GeometryError(f"{what} must be finite, got {value!r}")
    return v


def _positive(value, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise GeometryError(f"{what} must be a number, got {value!r}")
    x = float(value)
    if not math.isfinite(x) or x <= 0.0:
        raise GeometryError(f"{what} must be positive and finite, got {value!r}")
    return x


def _axis(value, what: str) -> np.ndarray:
    if isinstance(value, str):
        key = value.strip().lower()
        if key not in AXES:
            raise GeometryError(f"{what} must be x, y, z or 3 numbers, got {value!r}")
        a = np.zeros(3)
        a[AXES.index(key)] = 1.0
        return a
    a = _vec3(value, what)
    n = float(np.linalg.norm(a))
    if n == 0.0:
        raise GeometryError(f"{what} must not be the zero vector")
    return a / n


def shift_tensor(mass: float, offset) -> np.ndarray:
    """Parallel-axis term m (|c|^2 E - c c^T) for a point mass at offset c (m), kg m^2."""
    c = np.asarray(offset, dtype=float)
    return mass * (float(c @ c) * np.eye(3) - np.outer(c, c))


@dataclass(frozen=True)
class RigidPart:
    """A rigid part reduced to its mass properties: mass (kg), centroid (m, body axes)
    and inertia tensor about its centroid (kg m^2, body axes)."""

    name: str
    mass_kg: float
    centroid_m: np.ndarray
    inertia_c_kg_m2: np.ndarray
    kind: str = "rigid"

    def inertia_about(self, point) -> np.ndarray:
        """I about a point O: I_c + m (|c - O|^2 E - (c - O)(c - O)^T), kg m^2."""
        return self.inertia_c_kg_m2 + shift_tensor(self.mass_kg,
                                                   self.centroid_m - np.asarray(point, float))


@dataclass(frozen=True)
class Cylinder:
    """A solid uniform cylinder: mass (kg), radius and length (m), centre (m) and axis."""

    name: str
    mass_kg: float
    radius_m: float
    length_m: float
    centre_m: np.ndarray
    axis: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))
    kind = "cylinder"

    def __post_init__(self):
        object.__setattr__(self, "mass_kg", _positive(self.mass_kg, f"{self.name}: mass_kg"))
        object.__setattr__(self, "radius_m", _positive(self.radius_m, f"{self.name}: radius_m"))
        object.__setattr__(self, "length_m", _positive(self.length_m, f"{self.name}: length_m"))
        object.__setattr__(self, "centre_m", _vec3(self.centre_m, f"{self.name}: centre_m"))
        object.__setattr__(self, "axis", _axis(self.axis, f"{self.name}: axis"))

    @property
    def volume_m3(self) -> float:
        """pi r^2 h, m^3."""
        return math.pi * self.radius_m**2 * self.length_m

    def inertia_c(self) -> np.ndarray:
        """m (3 r^2 + h^2)/12 (E - a a^T) + m r^2/2 a a^T about the centroid, kg m^2."""
        m, r, h, a = self.mass_kg, self.radius_m, self.length_m, self.axis
        aa = np.outer(a, a)
        return m * (3.0 * r * r + h * h) / 12.0 * (np.eye(3) - aa) + 0.5 * m * r * r * aa

    def half_extents(self) -> np.ndarray:
        """Half sizes of the axis-aligned bounding box: h/2 |a_i| + r sqrt(1 - a_i^2), m."""
        a = np.abs(self.axis)
        return 0.5 * self.length_m * a + self.radius_m * np.sqrt(np.clip(1.0 - a * a, 0.0, 1.0))

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Euclidean distance from each point (N x 3, m) to the solid (0 inside), m."""
        q = np.asarray(points, float) - self.centre_m
        t = q @ self.axis
        radial = np.linalg.norm(q - np.outer(t, self.axis), axis=1)
        dx = np.maximum(np.abs(t) - 0.5 * self.length_m, 0.0)
        dr = np.maximum(radial - self.radius_m, 0.0)
        return np.hypot(dx, dr)

    def moved(self, offset) -> Cylinder:
        return Cylinder(self.name, self.mass_kg, self.radius_m, self.length_m,
                        self.centre_m + offset, self.axis)

    def to_dict(self) -> dict:
        return {"name": self.name, "kind": self.kind, "mass_kg": self.mass_kg,
                "radius_m": self.radius_m, "length_m": self.length_m,
                "centre_m": [float(v) for v in self.centre_m],
                "axis": _axis_to_toml(self.axis)}


@dataclass(frozen=True)
class Ellipsoid:
    """A solid uniform ellipsoid: mass (kg), semi-axes along body x, y, z (m), centre (m)."""

    name: str
    mass_kg: float
    semi_axes_m: np.ndarray
    centre_m: np.ndarray
    kind = "ellipsoid"

    def __post_init__(self):
        object.__setattr__(self, "mass_kg", _positive(self.mass_kg, f"{self.name}: mass_kg"))
        s = _vec3(self.semi_axes_m, f"{self.name}: semi_axes_m")
        if np.any(s <= 0.0):
            raise GeometryError(f"{self.name}: semi_axes_m must be positive, got {list(s)}")
        object.__setattr__(self, "semi_axes_m", s)
        object.__setattr__(self, "centre_m", _vec3(self.centre_m, f"{self.name}: centre_m"))

    @property
    def volume_m3(self) -> float:
        """4/3 pi a b c, m^3."""
        return 4.0 / 3.0 * math.pi * float(np.prod(self.semi_axes_m))

    def inertia_c(self) -> np.ndarray:
        """diag(m (b^2 + c^2)/5, m (a^2 + c^2)/5, m (a^2 + b^2)/5) about the centroid, kg m^2."""
        a2 = self.semi_axes_m**2
        m = self.mass_kg
        return np.diag([m * (a2[1] + a2[2]) / 5.0, m * (a2[0] + a2[2]) / 5.0,
                        m * (a2[0] + a2[1]) / 5.0])

    def half_extents(self) -> np.ndarray:
        return self.semi_axes_m.copy()

    def distance(self, points: np.ndarray) -> np.ndarray:
        """A lower bound of the distance from each point (N x 3, m) to the solid, m.

        With T = diag(1/a, 1/b, 1/c) mapping the ellipsoid onto the unit ball and
        g = |T (p - centre)|: |p - x| >= min(a, b, c) (g - 1) for every point x of the
        ellipsoid, since |T v| <= |v| / min(a, b, c). Exact for a sphere.
        """
        q = (np.asarray(points, float) - self.centre_m) / self.semi_axes_m
        g = np.linalg.norm(q, axis=1)
        return np.maximum(float(np.min(self.semi_axes_m)) * (g - 1.0), 0.0)

    def moved(self, offset) -> Ellipsoid:
        return Ellipsoid(self.name, self.mass_kg, self.semi_axes_m, self.centre_m + offset)

    def to_dict(self) -> dict:
        return {"name": self.name, "kind": self.kind, "mass_kg": self.mass_kg,
                "semi_axes_m": [float(v) for v in self.semi_axes_m],
                "centre_m": [float(v) for v in self.centre_m]}


Part = Cylinder | Ellipsoid


def _axis_to_toml(a: np.ndarray):
    for i, name in enumerate(AXES):
        if a[i] == 1.0:
            return name
    return [float(v) for v in a]


def as_rigid(part: Part) -> RigidPart:
    """The mass properties of a solid part."""
    return RigidPart(part.name, part.mass_kg, part.centre_m.copy(), part.inertia_c(), part.kind)


@dataclass(frozen=True)
class BusGeometry:
    """The solid parts of the rigid bus (satellites, kick motor), SI units.

    Positions are relative to any reference point: :meth:`centred` shifts the parts so
    that their common mass centre is at the origin, which is where the ring centre and
    the MuJoCo bus origin are.
    """

    parts: tuple[Part, ...]
    description: str = "custom geometry"

    def __post_init__(self):
        parts = tuple(self.parts)
        if not parts:
            raise GeometryError("the bus geometry needs at least one part")
        names = [p.name for p in parts]
        for n in names:
            if not isinstance(n, str) or not n or not n.replace("_", "").isalnum():
                raise GeometryError(
                    f"part name {n!r} must be letters, digits and underscores")
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise GeometryError(f"part names must be unique, repeated: {', '.join(dup)}")
        object.__setattr__(self, "parts", parts)

    @property
    def total_mass_kg(self) -> float:
        return float(sum(p.mass_kg for p in self.parts))

    def mass_centre_m(self) -> np.ndarray:
        """G = sum(m_i c_i) / sum(m_i), m."""
        return sum(p.mass_kg * p.centre_m for p in self.parts) / self.total_mass_kg

    def centred(self) -> BusGeometry:
        """The same parts moved so that their mass centre is the origin."""
        g = self.mass_centre_m()
        if not np.any(g):
            return self
        return BusGeometry(tuple(p.moved(-g) for p in self.parts), self.description)

    def rigid_parts(self) -> list[RigidPart]:
        return [as_rigid(p) for p in self.parts]

    def to_toml(self) -> str:
        import tomli_w

        header = ("# AMAPS bus geometry, SI units (m, kg). Parts: kind = cylinder\n"
                  "# (radius_m, length_m, axis = x|y|z or 3 numbers) or ellipsoid\n"
                  "# (semi_axes_m along x, y, z).\n"
                  "# The assembly is shifted so its mass centre is the ring centre.\n"
                  "# Use with: amaps-mj inertia --mode geometry --geometry FILE\n")
        return header + tomli_w.dumps({"description": self.description,
                                       "parts": [p.to_dict() for p in self.parts]})


# --------------------------------------------------------------------- default geometry
INTELSAT_IV_DIAMETER_M = 2.38
"""Intelsat IV drum diameter, m."""
INTELSAT_IV_DRUM_HEIGHT_M = 2.82
"""Intelsat IV drum height, m."""
SATELLITE_MASS_KG = 700.0
"""Each satellite: Intelsat IV on-station class (no apogee motor of its own under AMAPS)."""
SATELLITE_OFFSET_Y_M = 2.60
"""Distance of each drum's centre from the ring centre along body y, m."""
KICK_MOTOR_MASS_KG = 1000.0
"""The shared ellipsoidal apogee kick motor, kg."""
KICK_MOTOR_SEMI_AXES_M = (0.62, 0.62, 0.50)
"""Kick motor semi-axes along body x, y, z, m (symmetric about z, its thrust axis)."""


DEFAULT_GEOMETRY_NOTES = (
    "Masses: Intelsat IV was about 1400 kg at launch with its own apogee motor, about "
    "700 kg on station; AMAPS replaces the satellites' apogee motors by the shared kick "
    "motor, so 700 kg each; the motor is 1000 kg (it sits at the centre: +100 kg changes "
    "A, B, C by 13 to 15 kg m^2).",
    "Layout: C (minor, about y) needs the largest mass spread along y, A (major, about z) "
    "the smallest along z: drums side by side along y, drum axes along x (the only drum "
    "orientation giving A > B), the motor inside the ring, symmetric about z (its thrust "
    "axis, the axis the spin ends on).",
    "Closest plausible fit: least squares of the relative residuals with satellites "
    "700..1400 kg, motor 300..1000 kg of density 1000..1900 kg/m^3 inside the smallest "
    "ring, drums clear of the largest ring, A > B > C, ends on the bounds (700 kg, 1000 kg, "
    "drums at the ring clearance) with A, B, C off by +16.5 %, +47.3 %, -32.1 %; this round-number "
    "layout is within 4 percentage points of it.",
    "Why solid parts cannot match: B + C - A = 2 sum(m z^2) is at least twice the parts' "
    "own z spread (the planarity floor), about 1.1e3 kg m^2 here against the paper's "
    "74.6 kg m^2 (55 slug ft^2); and drums outside a 1.33 m ring put "
    "sum(m y^2) near 1e4 kg m^2 against the paper's 7.0e3.",
)
"""Why the default geometry is what it is (printed by ``amaps-mj inertia``)."""


def default_geometry() -> BusGeometry:
    """Two Intelsat-IV-like drums along body y (axes along x) and a kick motor at the centre."""
    r = 0.5 * INTELSAT_IV_DIAMETER_M
    h = INTELSAT_IV_DRUM_HEIGHT_M
    d = SATELLITE_OFFSET_Y_M
    return BusGeometry(
        (
            Cylinder("satellite_1", SATELLITE_MASS_KG, r, h, (0.0, d, 0.0), "x"),
            Cylinder("satellite_2", SATELLITE_MASS_KG, r, h, (0.0, -d, 0.0), "x"),
            Ellipsoid("kick_motor", KICK_MOTOR_MASS_KG, KICK_MOTOR_SEMI_AXES_M, (0.0, 0.0, 0.0)),
        ),
        description=("two Intelsat-IV-like solid drums (2.38 m x 2.82 m, 700 kg, axes along x) "
                     "at y = +-2.60 m and a 1000 kg ellipsoidal kick motor at the centre"),
    )


def _part_from_mapping(data: dict, where: str) -> Part:
    if not isinstance(data, dict):
        raise GeometryError(f"{where}: each [[parts]] entry must be a table")
    data = dict(data)
    kind = str(data.pop("kind", "")).strip().lower()
    name = data.pop("name", None)
    if not isinstance(name, str):
        raise GeometryError(f"{where}: every part needs a name")
    if kind == "cylinder":
        known = {"mass_kg", "radius_m", "length_m", "centre_m", "axis"}
    elif kind == "ellipsoid":
        known = {"mass_kg", "semi_axes_m", "centre_m"}
    else:
        raise GeometryError(f"{where}: part {name!r} kind must be cylinder or ellipsoid, "
                            f"got {kind!r}")
    unknown = sorted(set(data) - known)
    missing = sorted(known - set(data) - {"axis"})
    if unknown:
        raise GeometryError(f"{where}: part {name!r} has unknown key(s) {', '.join(unknown)}")
    if missing:
        raise GeometryError(f"{where}: part {name!r} misses key(s) {', '.join(missing)}")
    if kind == "cylinder":
        return Cylinder(name, data["mass_kg"], data["radius_m"], data["length_m"],
                        data["centre_m"], data.get("axis", "x"))
    return Ellipsoid(name, data["mass_kg"], data["semi_axes_m"], data["centre_m"])


def load_geometry_toml(path: str | Path) -> BusGeometry:
    """Read a bus geometry from a TOML file (see :meth:`BusGeometry.to_toml`)."""
    from analytic.config import read_small_text

    p = Path(path)
    try:
        data = tomllib.loads(read_small_text(p, "geometry file", GeometryError))
    except tomllib.TOMLDecodeError as exc:
        raise GeometryError(f"geometry file {p} is not valid TOML: {exc}") from None
    unknown = sorted(set(data) - {"description", "parts"})
    if unknown:
        raise GeometryError(f"{p}: unknown key(s) {', '.join(unknown)}; expected description "
                            "and [[parts]]")
    parts = data.get("parts")
    if not isinstance(parts, list) or not parts:
        raise GeometryError(f"{p}: needs at least one [[parts]] table")
    return BusGeometry(tuple(_part_from_mapping(d, str(p)) for d in parts),
                       str(data.get("description", p.stem)))


# ------------------------------------------------------------------ composite inertia
def composite(parts: list[RigidPart]) -> tuple[float, np.ndarray, np.ndarray]:
    """(mass kg, mass centre m, inertia about the mass centre kg m^2) by parallel axes.

    M = sum m_i;  G = sum m_i c_i / M;
    I_G = sum_i [ I_c,i + m_i (|c_i - G|^2 E - (c_i - G)(c_i - G)^T) ].
    """
    mass = float(sum(p.mass_kg for p in parts))
    g = sum(p.mass_kg * p.centroid_m for p in parts) / mass
    inertia = sum(p.inertia_about(g) for p in parts)
    return mass, g, 0.5 * (inertia + inertia.T)


@dataclass(frozen=True)
class Principal:
    """Principal moments of a tensor, largest first, and what they mean for AMAPS.

    ``axes[:, k]`` is the unit principal axis of ``moments[k]`` (k = 0 major, 1
    intermediate, 2 minor), in body axes, sign chosen so its largest component is positive.
    """

    moments: np.ndarray
    axes: np.ndarray

    @property
    def body_axes(self) -> tuple[str, str, str]:
        """The body axis each principal axis lies nearest to (major, intermediate, minor)."""
        return tuple(AXES[int(np.argmax(np.abs(self.axes[:, k])))] for k in range(3))

    def angles_to_body_axes(self) -> np.ndarray:
        """Angle (rad) of each principal axis from its nearest body axis."""
        out = np.empty(3)
        for k in range(3):
            v = np.abs(self.axes[:, k])
            i = int(np.argmax(v))
            # atan2(off-axis part, on-axis part): accurate for tiny angles, unlike acos.
            out[k] = math.atan2(float(np.linalg.norm(np.delete(v, i))), float(v[i]))
        return out

    @property
    def misalignment_rad(self) -> float:
        """The largest angle between a principal axis and its body axis, rad."""
        return float(np.max(self.angles_to_body_axes()))

    @property
    def ring_axis_angle_rad(self) -> float:
        """Angle between the ring axis (body z) and the major principal axis, rad."""
        a = self.axes[:, 0]
        return math.atan2(float(np.hypot(a[0], a[1])), abs(float(a[2])))

    @property
    def ordering_ok(self) -> bool:
        """A > B > C with A on z, B on x, C on y (and distinct moments)."""
        m = self.moments
        return self.body_axes == ("z", "x", "y") and m[0] > m[1] > m[2]

    def as_ABC(self) -> tuple[float, float, float]:
        """(A, B, C) = (major, intermediate, minor) moments, kg m^2."""
        return float(self.moments[0]), float(self.moments[1]), float(self.moments[2])


def principal(inertia: np.ndarray) -> Principal:
    """Eigen-decomposition of a symmetric inertia tensor, largest moment first."""
    w, v = np.linalg.eigh(0.5 * (inertia + inertia.T))
    order = np.argsort(w)[::-1]
    w, v = w[order], v[:, order]
    for k in range(3):
        if v[int(np.argmax(np.abs(v[:, k]))), k] < 0.0:
            v[:, k] = -v[:, k]
    return Principal(w, v)


def triangle_margins(A: float, B: float, C: float) -> dict:
    """Margins of the triangle inequalities of principal moments, kg m^2 and relative to A.

    B + C - A = 2 sum(m z^2) (0 for a body flat in the x-y plane), A + C - B = 2 sum(m x^2),
    A + B - C = 2 sum(m y^2): a rigid body needs all three >= 0.
    """
    out = {}
    for key, val in (("B+C-A", B + C - A), ("A+C-B", A + C - B), ("A+B-C", A + B - C)):
        out[key] = {"kg_m2": val, "relative_to_A": val / A}
    out["smallest_kg_m2"] = min(v["kg_m2"] for k, v in out.items() if isinstance(v, dict))
    return out


# ------------------------------------------------------------------------ the slug
def slug_tensor_about_ring_centre(cfg, alpha_rad: float) -> np.ndarray:
    """The slug's inertia tensor about the ring centre in bus axes (thin ring), kg m^2.

    [[Ix, -Pxy, 0], [-Pxy, Iy, 0], [0, 0, Iz]] from :func:`analytic.slug.thin_ring_moments`.
    """
    ix, iy, iz, pxy = cfg.slug_moments(alpha_rad)
    return np.array([[ix, -pxy, 0.0], [-pxy, iy, 0.0], [0.0, 0.0, iz]], dtype=float)


def slug_centroid_m(cfg, alpha_rad: float) -> np.ndarray:
    """Slug mass centre in bus axes: R sin(b/2)/(b/2) along the arc bisector alpha + b/2, m."""
    rc = cfg.slug_centroid_offset_m
    phi = alpha_rad + 0.5 * cfg.slug_angle_rad
    return np.array([rc * math.cos(phi), rc * math.sin(phi), 0.0])


def slug_part(cfg, alpha_rad: float = 0.0) -> RigidPart:
    """The slug at alpha as a rigid part: I_c = I_ring - m_s (|c|^2 E - c c^T)."""
    c = slug_centroid_m(cfg, alpha_rad)
    m = cfg.slug_mass_kg
    i_c = slug_tensor_about_ring_centre(cfg, alpha_rad) - shift_tensor(m, c)
    return RigidPart("slug", m, c, i_c, "slug (thin ring)")


def paper_bus_part(cfg, mass_kg: float) -> RigidPart:
    """The rigid bus of the paper: diag(B, C, A) on x, y, z about the origin, given mass."""
    return RigidPart("bus (paper A, B, C)", float(mass_kg), np.zeros(3),
                     np.diag([cfg.B_kg_m2, cfg.C_kg_m2, cfg.A_kg_m2]), "paper")


# ------------------------------------------------------------------------ checks
def ring_tube_radius_m(cfg) -> float:
    """Outer radius of the damper tube, D/2, m (the housing wall is not modelled)."""
    return 0.5 * cfg.tube_diameter_m


def _ring_points(radius_m: float, n: int = RING_SAMPLES) -> np.ndarray:
    s = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    return np.column_stack([radius_m * np.cos(s), radius_m * np.sin(s), np.zeros(n)])


def ring_clearance_m(part: Part, ring_radius_m: float, tube_radius_m: float) -> float:
    """A lower bound of the gap between the ring tube and a part, m (< 0: they overlap).

    The distance (or its lower bound, for an ellipsoid) is evaluated at RING_SAMPLES points
    of the ring circle; both are 1-Lipschitz in the point, so the minimum over the whole
    circle is at least the sampled minimum less half the chord, pi R / N.
    """
    d = part.distance(_ring_points(ring_radius_m))
    return float(np.min(d)) - math.pi * ring_radius_m / RING_SAMPLES - tube_radius_m


def check_damper_clearance(geometry: BusGeometry, dampers) -> dict:
    """Refuse a ring damper of a list (docs/model.md §15) whose tube cuts a part of the
    (centred) geometry; else the gaps, m, per (damper index, part name).

    The part's distance (or its lower bound) at RING_SAMPLES points of the ring circle,
    less half a chord and the tube radius, as :func:`ring_clearance_m`.
    """
    from analytic import rings

    geo = geometry.centred()
    out = {}
    for k, d in enumerate(dampers):
        pts = rings.circle_points(d.centre_m, d.axis, d.ring_radius_m, RING_SAMPLES)
        for p in geo.parts:
            gap = (float(np.min(p.distance(pts))) - math.pi * d.ring_radius_m / RING_SAMPLES
                   - 0.5 * d.tube_diameter_m)
            out[(k, p.name)] = gap
            if gap <= 0.0:
                raise GeometryError(f"ring damper {k} (R = {d.ring_radius_m:.4g} m at "
                                    f"{tuple(round(c, 4) for c in d.centre_m)} m) cuts part "
                                    f"{p.name}; move it clear of the parts")
    return out


def overlapping_pairs(geometry: BusGeometry) -> list[tuple[str, str]]:
    """Pairs of parts whose axis-aligned bounding boxes intersect.

    A conservative test: disjoint boxes mean disjoint solids. Side-by-side and stacked
    layouts (the AMAPS ones) pass it; diagonal arrangements may be refused although the
    solids do not touch.
    """
    out = []
    ps = geometry.parts
    for i in range(len(ps)):
        for j in range(i + 1, len(ps)):
            gap = np.abs(ps[i].centre_m - ps[j].centre_m) - ps[i].half_extents() \
                - ps[j].half_extents()
            if np.all(gap < 0.0):
                out.append((ps[i].name, ps[j].name))
    return out


def check_geometry(geometry: BusGeometry, cfg, need_ordering: bool = True,
                   need_ring_clearance: bool = True) -> dict:
    """Refuse a geometry that cannot be the AMAPS bus for ``cfg``'s ring; else a summary.

    Checks, each raising :class:`GeometryError` with one line: parts do not overlap
    (bounding boxes); (``need_ring_clearance``) the ring tube does not cut a part; and
    (``need_ordering``) the principal moments of the rigid bus about its mass centre have
    the major axis on the ring axis z, the intermediate on x, the minor on y, distinct,
    and every principal axis within ALIGNMENT_TOL_RAD of its body axis. The geometry is
    used centred. The builder asks for all checks in geometry mode and for the overlap
    check only in paper mode, where the parts are display geoms and the ring may have
    any radius.
    """
    geo = geometry.centred()
    pairs = overlapping_pairs(geo)
    if pairs:
        a, b = pairs[0]
        raise GeometryError(f"parts {a} and {b} overlap (their bounding boxes intersect); "
                            "move them apart")
    tube = ring_tube_radius_m(cfg)
    clearances = {}
    for p in geo.parts:
        gap = ring_clearance_m(p, cfg.ring_radius_m, tube)
        clearances[p.name] = gap
        if gap <= 0.0 and need_ring_clearance:
            raise GeometryError(
                f"the ring damper (R = {cfg.ring_radius_m:.4g} m, tube radius {tube:.3g} m) "
                f"cuts part {p.name}; move it clear of the ring")
    mass, g, inertia = composite(geo.rigid_parts())
    pr = principal(inertia)
    summary = {"mass_kg": mass, "principal": pr, "inertia": inertia,
               "ring_clearance_m": clearances, "shift_m": -geometry.mass_centre_m()}
    if need_ordering:
        A, B, C = pr.as_ABC()
        axes = pr.body_axes
        if axes[0] != "z" or pr.ring_axis_angle_rad > ALIGNMENT_TOL_RAD:
            raise GeometryError(
                f"the ring axis (body z) is off the major principal axis: the major moment "
                f"{A:.6g} kg m^2 lies along body {axes[0]}, "
                f"{pr.ring_axis_angle_rad:.3g} rad from z")
        if axes != ("z", "x", "y") or not (A > B > C):
            raise GeometryError(
                f"the moments break A > B > C on z, x, y: {A:.6g} on {axes[0]}, "
                f"{B:.6g} on {axes[1]}, {C:.6g} kg m^2 on {axes[2]}")
        if pr.misalignment_rad > ALIGNMENT_TOL_RAD:
            raise GeometryError(
                f"the principal axes are {pr.misalignment_rad:.3g} rad off the body axes "
                f"(products of inertia); the models need them aligned within "
                f"{ALIGNMENT_TOL_RAD:g} rad")
    return summary
