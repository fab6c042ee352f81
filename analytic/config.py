"""The frozen, validated configuration of one AMAPS run, in SI units.

Construct it from a Table 1 case (:func:`case_config`), from a TOML file
(:func:`load_toml`), or directly. Invalid values raise :class:`ConfigError`
with a one-line message; nothing downstream re-checks them.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import tomli_w

from analytic import domain, paper, rings, slug, units
from analytic.errors import AmapsError


class ConfigError(AmapsError):
    """A configuration that cannot describe a physical AMAPS run (one-line message)."""


def _vector3(value, what: str, key: str | None = None) -> tuple[float, float, float]:
    """Three finite numbers (each in DOMAINS[key] when given: analytic.domain)."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != 3:
        raise ConfigError(f"{what} must be 3 numbers, got {value!r}")
    out = []
    for x in value:
        if not domain.is_number(x) or not math.isfinite(x):
            raise ConfigError(f"{what} must be 3 finite numbers, got {value!r}")
        if key is not None:
            domain.check(key, x, what, ConfigError)
        out.append(float(x))
    return tuple(out)


@dataclass(frozen=True)
class RingDamper:
    """One ring damper at any axis and place, SI units (docs/model.md §15).

    The ring's in-plane frame (u, v, n) and the slug's moments are those of
    :mod:`analytic.rings`; the slug occupies alpha <= s <= alpha + beta from u.
    """

    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    """Ring axis in body axes (normalized here; a zero-length axis is refused)."""
    centre_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Ring centre in body axes, m (the pivot, the rigid bus's mass centre, is the origin)."""
    ring_radius_m: float = paper.CASES["K"][1] * units.FT_M
    """Mean ring radius R, m."""
    tube_diameter_m: float = paper.TUBE_DIAMETER_RATIO * paper.CASES["K"][1] * units.FT_M
    """Tube inner diameter D, m (below 2 R)."""
    slug_angle_rad: float = paper.CASES["K"][2]
    """Slug span beta, in (0, 2 pi)."""
    density_kg_m3: float = paper.RHO_LB_S2_PER_IN4 * units.LB_S2_PER_IN4_KG_M3
    """Fluid density rho (mercury by default)."""
    viscosity_m2_s: float = paper.NU_IN2_PER_S * units.IN2_PER_S_M2_PER_S
    """Fluid kinematic viscosity nu (mercury by default)."""
    alpha0_rad: float = 0.0
    """Starting angle of the slug's trailing edge from the ring's u direction."""

    def __post_init__(self):
        axis = _vector3(self.axis, "axis")
        # Scaled by its largest component first: no overflow of the norm for huge
        # components (1e300), no loss of direction for subnormal ones.
        big = max(abs(a) for a in axis)
        if not big > 0.0:
            raise ConfigError(f"axis has zero length, got {self.axis!r}")
        scaled = tuple(a / big for a in axis)
        norm = math.hypot(*scaled)
        object.__setattr__(self, "axis", tuple(a / norm for a in scaled))
        object.__setattr__(self, "centre_m", _vector3(self.centre_m, "centre_m", "centre_m"))
        # The domain of each value (analytic.domain.DOMAINS) and the tube's relation to
        # its ring: D/R in [1e-3, 2) (a tube wider than 2 R would cross the ring's axis).
        for key in ("ring_radius_m", "tube_diameter_m", "slug_angle_rad", "density_kg_m3",
                    "viscosity_m2_s", "alpha0_rad"):
            object.__setattr__(self, key, domain.check(key, getattr(self, key), key,
                                                       ConfigError))
        ratio = self.tube_diameter_m / self.ring_radius_m
        if not 1e-3 <= ratio < 2.0:
            raise ConfigError(f"tube_diameter_m {self.tube_diameter_m:g} m must lie in "
                              f"[1e-3, 2) ring radii (ring_radius_m {self.ring_radius_m:g} "
                              f"m): below the ring diameter {2.0 * self.ring_radius_m:g} m, "
                              "and not a capillary")

    @property
    def tube_diameter_ratio(self) -> float:
        """D / R."""
        return self.tube_diameter_m / self.ring_radius_m

    @property
    def frame(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(u, v, n) of :func:`analytic.rings.ring_frame`."""
        return rings.ring_frame(self.axis)

    @property
    def line_density_kg_m(self) -> float:
        """lambda = rho S = rho pi D^2 / 4, kg/m."""
        return self.density_kg_m3 * math.pi * self.tube_diameter_m**2 / 4.0

    @property
    def slug_mass_kg(self) -> float:
        """m_s = rho S beta R, kg."""
        return self.line_density_kg_m * self.slug_angle_rad * self.ring_radius_m

    @property
    def slug_Iz_kg_m2(self) -> float:
        """Iz = rho S beta R^3, the slug's moment about its ring axis, kg m^2."""
        return self.slug_mass_kg * self.ring_radius_m**2

    def friction_coefficient(self, friction_law: str = "blasius") -> float:
        """The friction law's coefficient for this slug (Blasius: K, N m s^(7/4))."""
        return slug.friction_law(friction_law).coefficient(
            self.density_kg_m3, self.viscosity_m2_s, self.ring_radius_m,
            self.slug_angle_rad, self.tube_diameter_ratio)

    def friction_crossover_rate_rad_s(self, friction_law: str = "blasius") -> float:
        """The friction law's crossover slug rate a_c of this slug, rad/s (0 for Blasius;
        docs/model.md §3.1)."""
        return slug.friction_law(friction_law).crossover_rate(
            self.viscosity_m2_s, self.ring_radius_m, self.tube_diameter_ratio)

    def reynolds(self, alpha_dot_rad_s):
        """Rn = R D |a'| / nu at a slug rate (rad/s); arrays accepted."""
        return slug.reynolds_number(alpha_dot_rad_s, self.ring_radius_m,
                                    self.tube_diameter_ratio, self.viscosity_m2_s)

    def to_mapping(self) -> dict:
        """TOML-ready mapping of this damper's fields."""
        return {f.name: (list(getattr(self, f.name)) if isinstance(getattr(self, f.name), tuple)
                         else getattr(self, f.name)) for f in dataclasses.fields(self)}


def _damper(value, index: int) -> RingDamper:
    if isinstance(value, RingDamper):
        return value
    if not isinstance(value, dict):
        raise ConfigError(f"dampers[{index}] must be a table of damper keys, got {value!r}")
    known = [f.name for f in dataclasses.fields(RingDamper)]
    unknown = sorted(set(value) - set(known))
    if unknown:
        raise ConfigError(f"dampers[{index}]: unknown key(s) {', '.join(unknown)}; "
                          f"known keys: {', '.join(known)}")
    try:
        return RingDamper(**value)
    except ConfigError as exc:
        raise ConfigError(f"dampers[{index}]: {exc}") from None


@dataclass(frozen=True)
class AmapsConfig:
    """One AMAPS assembly and its initial state, SI units (names carry the unit).

    Body axes as in the paper: A (major) about z, B (intermediate) about x,
    C (minor) about y; the ring damper lies in the body x-y plane about z.
    The initial angular momentum is H = C w0 along inertial Z (docs/model.md §6).
    """

    A_kg_m2: float
    """Major principal moment of the rigid assembly without fluid (body z)."""
    B_kg_m2: float
    """Intermediate principal moment (body x)."""
    C_kg_m2: float
    """Minor principal moment (body y)."""
    ring_radius_m: float
    """Mean radius R of the ring damper tube."""
    slug_angle_rad: float
    """Angular span beta of the mercury slug, in (0, 2 pi)."""
    spin_rate_rad_s: float
    """Initial spin rate w0 about the minor axis; |h| = C w0."""
    density_kg_m3: float = paper.RHO_LB_S2_PER_IN4 * units.LB_S2_PER_IN4_KG_M3
    """Damper fluid density rho (mercury by default)."""
    viscosity_m2_s: float = paper.NU_IN2_PER_S * units.IN2_PER_S_M2_PER_S
    """Damper fluid kinematic viscosity nu (mercury by default)."""
    tube_diameter_ratio: float = paper.TUBE_DIAMETER_RATIO
    """Tube diameter D over ring radius R."""
    theta0_rad: float = math.radians(paper.DEFAULT_THETA0_DEG)
    """Initial angle between body z and H, in [0, pi]; 90 deg is pure minor-axis spin."""
    tilt_direction_rad: float = 0.0
    """Direction of the initial tilt of body y from H, measured in the body z-x plane
    from body z toward body x; 0 (the default, docs/model.md §6) tilts about body x."""
    alpha0_rad: float = 0.0
    """Initial angle of the slug's trailing edge from body x."""
    alpha_dot0_rad_s: float = 0.0
    """Initial slug rate relative to the ring."""
    rotor_momentum_kg_m2_s: float = 0.0
    """Axial angular momentum h_r of an optional gyrostat rotor on a frictionless hinge
    about body +z (constant; 0 = no rotor). It adds to hz; its transverse inertia is
    counted in A, B, C. |h| stays C w0 for the whole assembly."""
    friction_law: str = "blasius"
    """Wall-friction law of the slug, a name in :data:`analytic.slug.FRICTION_LAWS`
    (``blasius``, or ``laminar-turbulent``: docs/model.md §3.1); resolved once by
    :attr:`friction`."""
    name: str = field(default="custom", compare=False)
    """A label: the Table 1 case letter, or 'custom'."""
    dampers: tuple[RingDamper, ...] = ()
    """Ring dampers at any axis and place (docs/model.md §15). Empty (the default): the one
    ring of the fields above, about body z through the pivot (the paper's geometry, every
    fidelity). Not empty: these rings replace it (ring_radius_m, slug_angle_rad,
    tube_diameter_ratio, the fluid and alpha0 above are then unused), ``full`` fidelity
    only. Rings whose tubes overlap are refused (:func:`analytic.rings.ring_gap_m`)."""

    def __post_init__(self):
        self._check_dampers()
        for f in dataclasses.fields(self):
            if f.name == "dampers":
                continue
            if f.name == "name":
                if not isinstance(self.name, str):
                    raise ConfigError("name must be a string")
                continue
            if f.name == "friction_law":
                if not (isinstance(self.friction_law, str)
                        and self.friction_law in slug.FRICTION_LAWS):
                    raise ConfigError(
                        f"unknown friction_law {self.friction_law!r}; choose one of "
                        f"{', '.join(slug.FRICTION_LAWS)}")
                continue
            # Each number's stated domain (analytic.domain.DOMAINS, with its reason).
            object.__setattr__(self, f.name, domain.check(f.name, getattr(self, f.name),
                                                          f.name, ConfigError))
        if not self.A_kg_m2 > self.B_kg_m2 > self.C_kg_m2:
            raise ConfigError(
                "principal moments must satisfy A > B > C (A major on z, B on x, C minor on y), "
                f"got A={self.A_kg_m2:g}, B={self.B_kg_m2:g}, C={self.C_kg_m2:g} kg m^2")
        if self.A_kg_m2 > self.B_kg_m2 + self.C_kg_m2:
            raise ConfigError(
                f"A={self.A_kg_m2:g} > B + C={self.B_kg_m2 + self.C_kg_m2:g} kg m^2: "
                "no rigid body has these principal moments (triangle inequality)")
        self._check_relations()

    def _check_relations(self) -> None:
        """The relations of :data:`analytic.domain.RELATIONS` (slug size, inertia and
        stiffness; the slug's initial rate; the rotor)."""
        law = slug.friction_law(self.friction_law)
        rate = self.spin_rate_rad_s + abs(self.alpha_dot0_rad_s)
        slugs = []
        for i, d in enumerate(self.rings):
            k = d.friction_coefficient(self.friction_law)
            a_c = d.friction_crossover_rate_rad_s(self.friction_law)
            slope = abs(float(law.slope(rate, k, a_c)))
            slugs.append((f"dampers[{i}]: " if self.dampers else "", d.slug_Iz_kg_m2,
                          d.slug_angle_rad, d.tube_diameter_m / d.ring_radius_m, slope))
        domain.check_relations(C_kg_m2=self.C_kg_m2, spin_rate_rad_s=self.spin_rate_rad_s,
                               alpha_dot0_rad_s=self.alpha_dot0_rad_s,
                               rotor_momentum_kg_m2_s=self.rotor_momentum_kg_m2_s,
                               slugs=slugs, error=ConfigError)

    def _check_dampers(self) -> None:
        value = self.dampers
        if isinstance(value, (str, bytes, dict)) or not hasattr(value, "__iter__"):
            raise ConfigError(f"dampers must be a list of ring dampers, got {value!r}")
        if hasattr(value, "__len__"):
            domain.check("dampers", len(value), "the number of dampers", ConfigError)
        ds = tuple(_damper(d, i) for i, d in enumerate(value))
        domain.check("dampers", len(ds), "the number of dampers", ConfigError)
        object.__setattr__(self, "dampers", ds)
        for i in range(len(ds)):
            for j in range(i + 1, len(ds)):
                a, b = ds[i], ds[j]
                gap = rings.ring_gap_m(a.centre_m, a.axis, a.ring_radius_m,
                                       0.5 * a.tube_diameter_m, b.centre_m, b.axis,
                                       b.ring_radius_m, 0.5 * b.tube_diameter_m)
                if gap <= 0.0:
                    raise ConfigError(f"dampers[{i}] and dampers[{j}] overlap (their tubes "
                                      f"come within {gap:.3g} m of each other); move them apart")

    # ----------------------------------------------------------------- derived
    @property
    def original_geometry(self) -> bool:
        """True for the paper's one ring about body z through the pivot (no damper list)."""
        return not self.dampers

    @property
    def rings(self) -> tuple[RingDamper, ...]:
        """The ring dampers in effect: ``dampers``, or the one ring of the scalar fields."""
        if self.dampers:
            return self.dampers
        return (RingDamper(axis=(0.0, 0.0, 1.0), centre_m=(0.0, 0.0, 0.0),
                           ring_radius_m=self.ring_radius_m,
                           tube_diameter_m=self.tube_diameter_m,
                           slug_angle_rad=self.slug_angle_rad, density_kg_m3=self.density_kg_m3,
                           viscosity_m2_s=self.viscosity_m2_s, alpha0_rad=self.alpha0_rad),)

    @property
    def fluid_mass_kg(self) -> float:
        """Total fluid mass of every ring damper, kg."""
        return sum(d.slug_mass_kg for d in self.rings)

    @property
    def beta_rad(self) -> float:
        """Alias of slug_angle_rad (the paper's beta)."""
        return self.slug_angle_rad

    @property
    def tube_diameter_m(self) -> float:
        """D = ratio * R, m."""
        return self.tube_diameter_ratio * self.ring_radius_m

    @property
    def cross_section_area_m2(self) -> float:
        """S = pi D^2 / 4, m^2."""
        return slug.cross_section_area_m2(self.ring_radius_m, self.tube_diameter_ratio)

    @property
    def wetted_perimeter_m(self) -> float:
        """P = pi D, m."""
        return slug.wetted_perimeter_m(self.ring_radius_m, self.tube_diameter_ratio)

    @property
    def ring_inertia_scale_kg_m2(self) -> float:
        """rho S R^3 / 4, the factor of the thin-ring moments, kg m^2."""
        return slug.ring_inertia_scale(self.density_kg_m3, self.ring_radius_m,
                                       self.tube_diameter_ratio)

    @property
    def slug_mass_kg(self) -> float:
        """m_s = rho S beta R, kg."""
        return slug.slug_mass_kg(self.density_kg_m3, self.ring_radius_m, self.slug_angle_rad,
                                 self.tube_diameter_ratio)

    @property
    def slug_Iz_kg_m2(self) -> float:
        """Iz = rho S beta R^3, kg m^2 (independent of alpha)."""
        return self.slug_mass_kg * self.ring_radius_m**2

    @property
    def blasius_K(self) -> float:
        """K of Q = -K sign(a')|a'|^(7/4), N m s^(7/4)."""
        return slug.blasius_coefficient(self.density_kg_m3, self.viscosity_m2_s,
                                        self.ring_radius_m, self.slug_angle_rad,
                                        self.tube_diameter_ratio)

    @property
    def friction(self) -> slug.FrictionLaw:
        """The friction law named by ``friction_law`` (its kernels and coefficient)."""
        return slug.friction_law(self.friction_law)

    @property
    def friction_coefficient(self) -> float:
        """The friction law's coefficient for this slug (Blasius: :attr:`blasius_K`)."""
        return self.friction.coefficient(self.density_kg_m3, self.viscosity_m2_s,
                                         self.ring_radius_m, self.slug_angle_rad,
                                         self.tube_diameter_ratio)

    @property
    def friction_crossover_rate_rad_s(self) -> float:
        """The friction law's crossover slug rate a_c, rad/s (0 for Blasius; the
        laminar-turbulent law: Rn = Rn_c at |a'| = a_c, docs/model.md §3.1)."""
        return self.friction.crossover_rate(self.viscosity_m2_s, self.ring_radius_m,
                                            self.tube_diameter_ratio)

    @property
    def slug_centroid_offset_m(self) -> float:
        """Distance of the slug's centre of mass from the ring centre, m."""
        return slug.slug_centroid_offset_m(self.ring_radius_m, self.slug_angle_rad)

    def reynolds(self, alpha_dot_rad_s):
        """Rn = R D |a'| / nu at a slug rate (rad/s); arrays accepted."""
        return slug.reynolds_number(alpha_dot_rad_s, self.ring_radius_m,
                                    self.tube_diameter_ratio, self.viscosity_m2_s)

    def slug_moments(self, alpha_rad):
        """(Ix, Iy, Iz, Pxy) of the slug about the ring centre at alpha, kg m^2."""
        return slug.thin_ring_moments(alpha_rad, self.slug_angle_rad,
                                      self.ring_inertia_scale_kg_m2)

    @property
    def h_mag(self) -> float:
        """|h| = C w0, the conserved angular momentum magnitude, kg m^2/s (N m s)."""
        return self.C_kg_m2 * self.spin_rate_rad_s

    @property
    def energy_final_J(self) -> float:
        """T_final = (|h| - h_r)^2 / (2 (A + Iz)): pure spin about +z (the major axis along
        +H), slug riding along; = |h|^2 / (2 (A + Iz)) without a rotor."""
        return self.energy_final_sense_J(+1)

    def energy_final_sense_J(self, sense: int) -> float:
        """Energy of pure spin about body z along sense * H (+1 or -1), slug riding along:
        (|h| - sense h_r)^2 / (2 (A + Iz)), J (the rotor's own axial energy excluded).
        With a damper list, the least energy at the conserved |h| with every slug at
        rest (:func:`analytic.multi_ring.final_energy_J`: the rings' slugs shift and tilt
        the major axis, so the one-ring formula does not hold)."""
        if self.dampers:
            from analytic import multi_ring

            return multi_ring.final_energy_J(self, sense)
        return ((self.h_mag - sense * self.rotor_momentum_kg_m2_s) ** 2
                / (2.0 * (self.A_kg_m2 + self.slug_Iz_kg_m2)))

    def h0_body(self) -> np.ndarray:
        """Initial angular momentum in body axes, kg m^2/s (docs/model.md §6).

        Body y leans from H by delta = 90 deg - theta0, in the direction
        tilt_direction (chi) of the body z-x plane:
            h(0) = |h| (sin(d) sin(chi), cos(d), sin(d) cos(chi))
        For chi = 0 this is |h| (0, sin theta0, cos theta0).
        """
        d = 0.5 * math.pi - self.theta0_rad
        chi = self.tilt_direction_rad
        return self.h_mag * np.array([math.sin(d) * math.sin(chi), math.cos(d),
                                      math.sin(d) * math.cos(chi)])

    def replace(self, **changes) -> AmapsConfig:
        """A copy with some fields changed, validated again."""
        return dataclasses.replace(self, **changes)

    # ------------------------------------------------------------------- TOML
    def to_toml(self) -> str:
        """This configuration as a TOML document of SI keys (round-trips with load_toml)."""
        body = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                if f.name != "dampers"}
        if self.dampers:
            body["dampers"] = [d.to_mapping() for d in self.dampers]
        header = (
            "# AMAPS configuration, SI units (the unit is in each key's name).\n"
            "# Body axes: A major on z, B intermediate on x, C minor on y; |h| = C w0.\n"
            "# Load with: amaps-mj simulate --config FILE ...\n"
        )
        return header + tomli_w.dumps(body)


def _field_names() -> list[str]:
    return [f.name for f in dataclasses.fields(AmapsConfig)]


def from_mapping(data: dict, source: str = "configuration") -> AmapsConfig:
    """Build a configuration from a mapping of SI keys; unknown keys are an error."""
    known = set(_field_names())
    unknown = sorted(set(data) - known)
    if unknown:
        raise ConfigError(f"{source}: unknown key(s) {', '.join(unknown)}; "
                          f"known keys: {', '.join(_field_names())}")
    required = [f.name for f in dataclasses.fields(AmapsConfig)
                if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
    missing = [k for k in required if k not in data]
    if missing:
        raise ConfigError(f"{source}: missing key(s) {', '.join(missing)}")
    return AmapsConfig(**data)


MAX_TOML_BYTES = 1 << 20
"""The largest configuration file read, bytes (1 MiB: 100 times the largest domain)."""


def read_small_text(path, what: str, error: type[Exception] = ConfigError) -> str:
    """The UTF-8 text of a small input file, at most :data:`MAX_TOML_BYTES` read: a device
    (/dev/zero) or a huge file is refused without reading it whole; every failure is one
    ``error`` line naming ``what`` and the path."""
    if not isinstance(path, (str, Path)) and not hasattr(path, "__fspath__"):
        raise error(f"path must be a file path, got {type(path).__name__} {path!r}")
    p = Path(path)
    try:
        with p.open("rb") as f:
            raw = f.read(MAX_TOML_BYTES + 1)
    except OSError as exc:
        raise error(f"cannot read {what} {p}: {exc.strerror or exc}") from None
    if len(raw) > MAX_TOML_BYTES:
        raise error(f"{what} {p} is over {MAX_TOML_BYTES // 1024} KiB; a configuration is "
                    "a few hundred bytes (16 dampers: about 8 KiB)")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        raise error(f"{what} {p} is not UTF-8 text") from None


def load_toml(path: str | Path) -> AmapsConfig:
    """Read a configuration from a TOML file of SI keys (see AmapsConfig.to_toml)."""
    p = Path(path) if isinstance(path, (str, Path)) or hasattr(path, "__fspath__") else path
    text = read_small_text(p, "config file", ConfigError)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"config file {p} is not valid TOML: {exc}") from None
    data.setdefault("name", p.stem)
    return from_mapping(data, source=str(p))


def case_config(case: str, **overrides) -> AmapsConfig:
    """The Table 1 case (A..K) converted to SI, with optional field overrides."""
    key = str(case).strip().upper()
    if key not in paper.CASES:
        raise ConfigError(f"unknown case {case!r}; Table 1 has cases {', '.join(paper.CASES)}")
    w0_rad_min, r_ft, beta_rad = paper.CASES[key]
    values = dict(
        A_kg_m2=paper.A_SLUG_FT2 * units.SLUG_FT2_KG_M2,
        B_kg_m2=paper.B_SLUG_FT2 * units.SLUG_FT2_KG_M2,
        C_kg_m2=paper.C_SLUG_FT2 * units.SLUG_FT2_KG_M2,
        ring_radius_m=r_ft * units.FT_M,
        slug_angle_rad=beta_rad,
        spin_rate_rad_s=w0_rad_min * units.RAD_PER_MIN_RAD_PER_S,
        name=key,
    )
    values.update(overrides)
    return AmapsConfig(**values)


def case_label(cfg: AmapsConfig) -> str:
    """The configuration's name, ``K-custom`` when it is named after a Table 1 case but
    differs from it (an edited ``cases --case K --toml`` file, another tilt): such a
    configuration is derived from case K, not case K."""
    name = str(cfg.name).strip()
    key = name.upper()
    if key in paper.CASES and cfg != case_config(key):
        return f"{name}-custom"
    return name


def derived_from(cfg: AmapsConfig) -> str | None:
    """The Table 1 case a configuration is named after (None: another name)."""
    key = str(cfg.name).strip().upper()
    return key if key in paper.CASES else None


def all_cases() -> list[AmapsConfig]:
    """Every Table 1 case, in order."""
    return [case_config(k) for k in paper.CASES]
