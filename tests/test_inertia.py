"""Inertia from geometry: part formulas, the parallel-axis sum against MuJoCo, checks, CLI."""

import json
import math

import mujoco
import numpy as np
import pytest

from amaps_mj import geometry as geo
from amaps_mj import model_builder as mb
from amaps_mj.cli import main
from amaps_mj.inertia_report import inertia_report, mujoco_mass_properties
from analytic import units
from analytic.config import case_config
from analytic.quaternion import quat_z_to


def _one_geom_inertia(part):
    """MuJoCo's compiled tensor (about the centroid, world axes) of one solid part."""
    spec = mujoco.MjSpec()
    b = spec.worldbody.add_body(name="b")
    b.add_freejoint()
    g = b.add_geom(mass=part.mass_kg, pos=list(part.centre_m))
    if isinstance(part, geo.Cylinder):
        g.type = mujoco.mjtGeom.mjGEOM_CYLINDER
        g.size = [part.radius_m, 0.5 * part.length_m, 0]
        g.quat = quat_z_to(part.axis)
    else:
        g.type = mujoco.mjtGeom.mjGEOM_ELLIPSOID
        g.size = list(part.semi_axes_m)
    m = spec.compile()
    r = np.zeros(9)
    mujoco.mju_quat2Mat(r, m.body_iquat[1])
    r = r.reshape(3, 3)
    return m.body_mass[1], m.body_ipos[1], r @ np.diag(m.body_inertia[1]) @ r.T


def test_part_formulas_known_values_and_mujoco():
    cyl = geo.Cylinder("c", 700.0, 1.19, 2.82, (0, 0, 0), "z")
    i = cyl.inertia_c()
    side = 700.0 * (3 * 1.19**2 + 2.82**2) / 12
    np.testing.assert_allclose(np.diag(i), [side, side, 0.5 * 700 * 1.19**2], rtol=1e-15)
    ell = geo.Ellipsoid("e", 1000.0, (0.62, 0.62, 0.5), (0, 0, 0))
    np.testing.assert_allclose(np.diag(ell.inertia_c()),
                               [200 * (0.62**2 + 0.25), 200 * (0.62**2 + 0.25), 400 * 0.62**2],
                               rtol=1e-15)
    tilted = geo.Cylinder("t", 300.0, 0.5, 2.0, (0.1, 0.2, 0.3), (1.0, 2.0, 2.0))
    for part in (cyl, ell, tilted, geo.Ellipsoid("e2", 10.0, (0.3, 0.5, 0.9), (1, 2, 3))):
        mass, ipos, tensor = _one_geom_inertia(part)
        assert math.isclose(mass, part.mass_kg, rel_tol=1e-15)  # density * volume, divided back
        np.testing.assert_allclose(ipos, part.centre_m, rtol=0, atol=1e-15)
        # MuJoCo's geom inertia is exact for cylinders and ellipsoids (closed form); its
        # frame comes from a quaternion and an eigen-decomposition: ~1e-15 of the tensor.
        ref = part.inertia_c()
        np.testing.assert_allclose(tensor, ref, rtol=0, atol=1e-13 * np.max(np.abs(ref)))


def test_parallel_axis_sum_of_two_point_like_parts():
    small = np.eye(3) * 1e-3
    parts = [geo.RigidPart("a", 2.0, np.array([1.0, 0, 0]), small),
             geo.RigidPart("b", 2.0, np.array([-1.0, 0, 0]), small)]
    mass, g, tensor = geo.composite(parts)
    assert mass == 4.0 and np.all(g == 0.0)
    # two 2 kg masses 1 m either side on x: I = diag(0, 4, 4) + the parts' own 2e-3
    np.testing.assert_allclose(tensor, np.diag([0, 4.0, 4.0]) + 2 * small, rtol=0, atol=1e-15)


def test_default_geometry_values():
    cfg = case_config("K")
    summary = geo.check_geometry(geo.default_geometry(), cfg)
    A, B, C = summary["principal"].as_ABC()
    # by hand: Sxx = 2*700*2.82^2/12 + 1000*0.62^2/5, Syy = 2*700*(1.19^2/4 + 2.6^2) +
    # 1000*0.62^2/5, Szz = 2*700*1.19^2/4 + 1000*0.5^2/5; A = Sxx+Syy, B = Syy+Szz, C = Sxx+Szz
    sxx = 2 * 700 * 2.82**2 / 12 + 1000 * 0.62**2 / 5
    syy = 2 * 700 * (1.19**2 / 4 + 2.6**2) + 1000 * 0.62**2 / 5
    szz = 2 * 700 * 1.19**2 / 4 + 1000 * 0.5**2 / 5
    for got, want in ((A, sxx + syy), (B, syy + szz), (C, sxx + szz)):
        assert math.isclose(got, want, rel_tol=1e-13)  # summation order only
    assert summary["principal"].ordering_ok and summary["principal"].body_axes == ("z", "x", "y")
    assert summary["mass_kg"] == 2400.0
    for gap in summary["ring_clearance_m"].values():
        assert gap > 0.0


@pytest.mark.parametrize("case", ["A", "K"])
@pytest.mark.parametrize("mode", ["paper", "geometry"])
def test_mujoco_equals_parallel_axis_sum(case, mode):
    cfg = case_config(case)
    rep = inertia_report(cfg, mode=mode)
    # Both sides evaluate exact formulas in double precision; MuJoCo diagonalizes the
    # summed geom inertia (geometry mode). 1e-10 relative is the project's bound; observed 5e-15.
    assert rep["mujoco_vs_parallel_axis_rel"] < 1e-10
    assert rep["ordering_ok"]
    assert rep["principal_axis_misalignment_rad"] <= geo.ALIGNMENT_TOL_RAD
    # an independent second look: the compiled bus tensor against geometry.composite
    m = mb.build_model(cfg, inertia=mode)
    mj = mujoco_mass_properties(m)
    if mode == "geometry":
        _, _, ref = geo.composite(geo.default_geometry().rigid_parts())
    else:
        ref = np.diag([cfg.B_kg_m2, cfg.C_kg_m2, cfg.A_kg_m2])
    np.testing.assert_allclose(mj["bus_tensor_kg_m2"], ref, rtol=0,
                               atol=1e-10 * np.max(np.abs(ref)))
    assert math.isclose(mj["subtree_mass_kg"], 2400.0 + cfg.slug_mass_kg, rel_tol=1e-15)


def test_report_sets_and_margins():
    rep = inertia_report(case_config("K"), mode="geometry")
    paper, geom = rep["paper"], rep["geometry"]
    for d in (paper, geom):
        assert {"A", "B", "C", "ordering_ok"} <= set(d) and d["ordering_ok"]
    margin = paper["realizability_margin"]
    # B + C - A = 6920 - 5190 - 1785... with A = 6920: 5190 + 1785 - 6920 = 55 slug ft^2
    assert math.isclose(margin["B+C-A_slug_ft2"], 55.0, rel_tol=1e-12)  # unit round trip
    assert math.isclose(margin["B+C-A_kg_m2"], 55.0 * units.SLUG_FT2_KG_M2, rel_tol=1e-12)
    # the planarity floor: the parts' own z spread is all there is (they sit at z = 0)
    assert math.isclose(geom["planarity_floor_B+C-A_kg_m2"],
                        geom["triangle_margins"]["B+C-A"]["kg_m2"], rel_tol=1e-12)
    assert geom["triangle_margins"]["B+C-A"]["kg_m2"] > 10 * margin["B+C-A_kg_m2"]
    res = geom["residual_vs_paper"]
    assert res["A"]["relative"] > 0 and res["B"]["relative"] > 0 and res["C"]["relative"] < 0
    names = [p["name"] for p in rep["parts"]]
    assert names == ["satellite_1", "satellite_2", "kick_motor", mb.RING_HOUSING_GEOM, "slug"]
    slug = rep["parts"][-1]
    cfg = case_config("K")
    assert slug["mass_kg"] == cfg.slug_mass_kg
    assert math.isclose(np.linalg.norm(slug["centroid_m"]), cfg.slug_centroid_offset_m,
                        rel_tol=1e-15)
    assert set(rep["triangle_margins"]) >= {"B+C-A", "A+C-B", "A+B-C"}


def test_cli_inertia_json(capsys):
    assert main(["inertia", "--case", "K", "--mode", "geometry", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("paper", "geometry", "mujoco_vs_parallel_axis_rel",
                "principal_axis_misalignment_rad", "triangle_margins"):
        assert key in out
    for key in ("A", "B", "C", "ordering_ok"):
        assert key in out["paper"] and key in out["geometry"]
    assert out["mujoco_vs_parallel_axis_rel"] < 1e-10
    assert main(["inertia", "--case", "A"]) == 0
    text = capsys.readouterr().out
    assert "parallel-axis sum" in text and "55 slug ft^2" in text


def test_geometry_toml_round_trip(tmp_path, capsys):
    assert main(["inertia", "--geometry-toml"]) == 0
    path = tmp_path / "g.toml"
    path.write_text(capsys.readouterr().out, encoding="utf-8")
    loaded = geo.load_geometry_toml(path)
    assert [p.to_dict() for p in loaded.parts] == \
        [p.to_dict() for p in geo.default_geometry().parts]


def _geometry_file(tmp_path, parts, name="bad.toml"):
    import tomli_w

    path = tmp_path / name
    path.write_text(tomli_w.dumps({"parts": parts}), encoding="utf-8")
    return path


def _sat(name, centre, axis="x", radius=1.19):
    return {"name": name, "kind": "cylinder", "mass_kg": 700.0, "radius_m": radius,
            "length_m": 2.82, "centre_m": list(centre), "axis": axis}


MOTOR = {"name": "kick_motor", "kind": "ellipsoid", "mass_kg": 1000.0,
         "semi_axes_m": [0.62, 0.62, 0.5], "centre_m": [0.0, 0.0, 0.0]}

BAD_GEOMETRIES = {
    # drum axes along z: Szz > Sxx, so the largest moment is about x
    "ring off the major axis": ([_sat("s1", (0, 2.6, 0), "z"), _sat("s2", (0, -2.6, 0), "z"),
                                 MOTOR], "off the major principal axis"),
    # drums side by side along x: z stays major but y is no longer the minor axis
    "ordering broken": ([_sat("s1", (2.6, 0, 0), "y"), _sat("s2", (-2.6, 0, 0), "y"), MOTOR],
                        "break A > B > C"),
    "parts overlap": ([_sat("s1", (0, 1.0, 0)), _sat("s2", (0, -2.6, 0)), MOTOR], "overlap"),
    "ring cuts a drum": ([_sat("s1", (0, 2.2, 0)), _sat("s2", (0, -2.2, 0)), MOTOR],
                         "cuts part s1"),
    "non-positive size": ([_sat("s1", (0, 2.6, 0), radius=0.0), _sat("s2", (0, -2.6, 0)),
                           MOTOR], "radius_m must be positive"),
}


@pytest.mark.parametrize("label", sorted(BAD_GEOMETRIES))
def test_bad_geometry_refused_one_line_exit_2(label, tmp_path, capsys):
    parts, message = BAD_GEOMETRIES[label]
    path = _geometry_file(tmp_path, parts)
    out_dir = tmp_path / "out"
    for argv in (["inertia", "--mode", "geometry", "--geometry", str(path), "--json"],
                 ["inertia", "--geometry", str(path)],  # paper mode: a given file is checked
                 ["mjcf", "--out", str(out_dir), "--geometry", str(path)]):
        assert main(argv) == 2
        cap = capsys.readouterr()
        lines = cap.err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("amaps-mj: error:"), cap.err
        assert message in lines[0]
        assert cap.out == ""  # nothing on stdout
    assert not out_dir.exists()  # and no file written


def test_bad_config_refused_one_line_exit_2(tmp_path, capsys):
    cfg = case_config("K")
    path = tmp_path / "bad.toml"
    path.write_text(cfg.replace().to_toml().replace(
        f"A_kg_m2 = {cfg.A_kg_m2!r}", "A_kg_m2 = 1000.0"), encoding="utf-8")
    assert main(["inertia", "--config", str(path)]) == 2
    cap = capsys.readouterr()
    assert len(cap.err.strip().splitlines()) == 1 and "A > B > C" in cap.err
    assert cap.out == ""
    assert main(["inertia", "--mode", "cad"]) == 2
    assert "mode must be one of" in capsys.readouterr().err


def test_tilted_principal_axes_refused_in_geometry_mode():
    cfg = case_config("K")
    d = geo.default_geometry()
    # shift one drum slightly along x: a product of inertia Ixy, the axes tilt (~1e-3 rad)
    s1, s2, motor = d.parts
    tilted = geo.BusGeometry((s1.moved(np.array([0.05, 0.0, 0.0])), s2, motor))
    with pytest.raises(geo.GeometryError, match="principal axes are"):
        geo.check_geometry(tilted, cfg)
    geo.check_geometry(tilted, cfg, need_ordering=False)  # fine as a display geometry
