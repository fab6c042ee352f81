"""The MjSpec builder: names, state layout, the slug's inertia, the paper inertia, XML precision."""

import math

import mujoco
import numpy as np
import pytest

from amaps_mj import geometry as geo
from amaps_mj import model_builder as mb
from analytic.config import case_config


def _rot(q):
    m = np.zeros(9)
    mujoco.mju_quat2Mat(m, np.asarray(q, float))
    return m.reshape(3, 3)


def _slug_tensor_from_mujoco(m, d):
    """The slug's inertia about the ring centre in BUS axes, from MuJoCo's world data."""
    sid, bid = m.body(mb.SLUG_BODY).id, m.body(mb.BUS_BODY).id
    r_i = d.ximat[sid].reshape(3, 3)
    c = d.xipos[sid] - d.xpos[bid]  # the ring centre is the bus origin
    world = r_i @ np.diag(m.body_inertia[sid]) @ r_i.T + geo.shift_tensor(m.body_mass[sid], c)
    r_b = d.xmat[bid].reshape(3, 3)
    return r_b.T @ world @ r_b


def test_names_and_state_layout():
    cfg = case_config("K")
    ball = mb.build_model(cfg, joint="ball")
    free = mb.build_model(cfg, joint="free")
    for m in (ball, free):
        assert m.body(mb.BUS_BODY).id == 1 and m.body(mb.SLUG_BODY).id == 2
        assert m.joint(mb.SLUG_JOINT).type[0] == mujoco.mjtJoint.mjJNT_HINGE
        np.testing.assert_array_equal(m.jnt_axis[m.joint(mb.SLUG_JOINT).id], [0, 0, 1])
        np.testing.assert_array_equal(m.jnt_pos[m.joint(mb.SLUG_JOINT).id], [0, 0, 0])
    lb, lf = mb.state_layout(ball), mb.state_layout(free)
    assert (lb.nq, lb.nv, lb.bus_quat, lb.bus_omega, lb.alpha, lb.alpha_dot) == \
        (5, 4, slice(0, 4), slice(0, 3), 4, 3)
    assert lb.bus_pos is None and lb.bus_vel is None
    assert (lf.nq, lf.nv, lf.bus_pos, lf.bus_quat, lf.alpha) == \
        (8, 7, slice(0, 3), slice(3, 7), 7)
    assert (lf.bus_vel, lf.bus_omega, lf.alpha_dot) == (slice(0, 3), slice(3, 6), 6)
    assert ball.joint(mb.BUS_JOINT).type[0] == mujoco.mjtJoint.mjJNT_BALL
    assert free.joint(mb.BUS_JOINT).type[0] == mujoco.mjtJoint.mjJNT_FREE


def test_rigid_bus_without_slug():
    cfg = case_config("A")
    for joint, nq, nv in (("ball", 4, 3), ("free", 7, 6)):
        m = mb.build_model(cfg, joint=joint, slug=False)
        assert (m.nbody, m.nq, m.nv) == (2, nq, nv)
        lay = mb.state_layout(m)
        assert lay.alpha is None and lay.alpha_dot is None
        np.testing.assert_array_equal(m.body_inertia[1], [cfg.B_kg_m2, cfg.C_kg_m2, cfg.A_kg_m2])


def test_options_and_visual_geoms():
    cfg = case_config("K")
    spec = mb.build_spec(cfg, joint="free", inertia="paper")
    m = spec.compile()
    np.testing.assert_array_equal(m.opt.gravity, [0, 0, 0])
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    assert m.opt.enableflags & mujoco.mjtEnableBit.mjENBL_ENERGY
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert np.all(m.geom_contype == 0) and np.all(m.geom_conaffinity == 0)
    # paper mode: every geom massless, the bus mass is the explicit one (the geometry's total)
    assert all(g.mass == 0.0 for g in spec.geoms)
    assert m.body_mass[1] == geo.default_geometry().total_mass_kg
    # geometry mode: only the solids carry mass; the meshes stay massless
    gspec = mb.build_spec(cfg, inertia="geometry")
    masses = {g.name: g.mass for g in gspec.geoms}
    assert masses[mb.RING_HOUSING_GEOM] == 0.0 and masses[mb.SLUG_GEOM] == 0.0
    assert sum(masses.values()) == geo.default_geometry().total_mass_kg


@pytest.mark.parametrize("case,beta", [("B", None), ("K", None), ("K", 0.05), ("K", 3.0),
                                       ("A", 6.2)])
def test_slug_inertia_about_ring_centre_equals_thin_ring(case, beta):
    cfg = case_config(case) if beta is None else case_config(case, slug_angle_rad=beta)
    m = mb.build_model(cfg, joint="ball")
    d = mujoco.MjData(m)
    lay = mb.state_layout(m)
    bus_quat = np.array([0.9, 0.2, -0.3, 0.25])
    bus_quat /= np.linalg.norm(bus_quat)
    for q_bus in (np.array([1.0, 0, 0, 0]), bus_quat):
        for alpha in (0.0, 0.4, 1.0, math.pi / 2, 2.5, -1.3, 7.0):
            d.qpos[lay.bus_quat] = q_bus
            d.qpos[lay.alpha] = alpha  # the hinge angle IS alpha
            mujoco.mj_forward(m, d)
            got = _slug_tensor_from_mujoco(m, d)
            ref = geo.slug_tensor_about_ring_centre(cfg, alpha)
            # 1e-12 of the largest element: rotation (ximat) and the parallel-axis shift
            # are a few double roundings (observed 6e-16); 1e-12 still flags any formula slip.
            np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * np.max(np.abs(ref)))
            # the trailing edge at alpha: the centroid lies on the bisector alpha + beta/2
            c_bus = _rot(q_bus).T @ (d.xipos[m.body(mb.SLUG_BODY).id])
            np.testing.assert_allclose(c_bus, geo.slug_centroid_m(cfg, alpha), rtol=0,
                                       atol=1e-14 * cfg.ring_radius_m)  # rounding of R


def test_slug_mass_and_inertial_frame():
    cfg = case_config("K")
    m = mb.build_model(cfg)
    sid = m.body(mb.SLUG_BODY).id
    assert m.body_mass[sid] == cfg.slug_mass_kg
    assert math.isclose(np.linalg.norm(m.body_ipos[sid]), cfg.slug_centroid_offset_m,
                        rel_tol=1e-15)  # norm of a 2-vector: one rounding
    si = mb.slug_inertial(cfg)
    # explicit diaginertia keeps its order; a flat body: I_z = I_u + I_v exactly
    np.testing.assert_array_equal(m.body_inertia[sid], si.diaginertia_kg_m2)
    assert si.diaginertia_kg_m2[2] == si.diaginertia_kg_m2[0] + si.diaginertia_kg_m2[1]


def test_flat_arc_series_and_closed_form_agree():
    for beta in (0.6, 0.9, 1.0):
        closed = 0.5 * (beta + math.sin(beta)) - 2.0 * (1.0 - math.cos(beta)) / beta
        # The closed form cancels: it keeps about log10(f/beta) fewer digits, so at
        # beta = 0.6 (f = 1.1e-4) ~1e-12; the series is exact to rounding.
        assert math.isclose(mb._flat_arc_f(beta), closed, rel_tol=1e-11)
    # tiny spans stay positive (the closed form gives noise there), leading term beta^5/720
    assert math.isclose(mb._flat_arc_f(1e-3), 1e-15 / 720, rel_tol=1e-6)  # next term ~b^2


def test_paper_inertia_survives_compile_exactly():
    for case in ("A", "K"):
        cfg = case_config(case)
        for joint in mb.JOINTS:
            m = mb.build_model(cfg, joint=joint, inertia="paper")
            b = m.body(mb.BUS_BODY).id
            # exactly B on x, C on y, A on z: an explicit diaginertia is not reordered
            assert list(m.body_inertia[b]) == [cfg.B_kg_m2, cfg.C_kg_m2, cfg.A_kg_m2]
            assert list(m.body_iquat[b]) == [1.0, 0.0, 0.0, 0.0]
            assert list(m.body_ipos[b]) == [0.0, 0.0, 0.0]


def test_trap_unset_ipos_lets_geoms_override():
    """MjSpec trap (mujoco 4.x, pinned here): without ipos, a massive geom replaces the
    explicit inertial."""

    def spec_with(set_ipos):
        s = mujoco.MjSpec()
        b = s.worldbody.add_body(name="b")
        b.add_freejoint()
        b.mass, b.inertia = 100.0, [3.0, 2.0, 4.0]
        if set_ipos:
            b.ipos = [0.0, 0.0, 0.0]
        b.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[1.0, 0, 0], mass=500.0)
        return s.compile()

    assert spec_with(False).body_mass[1] == 500.0  # the trap: the explicit 100 kg is lost
    assert spec_with(True).body_mass[1] == 100.0
    spec = mb.build_spec(case_config("K"))
    for name in (mb.BUS_BODY, mb.SLUG_BODY):
        assert np.all(np.isfinite(spec.body(name).ipos)) and spec.body(name).explicitinertial


def test_trap_to_xml_six_digits_and_exact_writer():
    cfg = case_config("K")
    spec = mb.build_spec(cfg, joint="free")
    spec.compile()
    raw = mujoco.MjModel.from_xml_string(spec.to_xml())
    ours = mujoco.MjModel.from_xml_string(mb.to_xml(spec))
    sid = raw.body(mb.SLUG_BODY).id
    raw_err = abs(raw.body_mass[sid] - cfg.slug_mass_kg) / cfg.slug_mass_kg
    # the trap: MuJoCo's writer keeps ~6 digits (if this starts failing, MuJoCo fixed it)
    assert 1e-12 < raw_err < 1e-5
    assert ours.body_mass[sid] == cfg.slug_mass_kg


def _float_arrays(m):
    out = {}
    for name in dir(m):
        if name.startswith("_"):
            continue
        try:
            v = getattr(m, name)
        except Exception:
            continue
        if isinstance(v, np.ndarray) and v.dtype.kind == "f":
            out[name] = v
    return out


EXACT_ARRAYS = ("body_mass", "body_inertia", "body_ipos", "body_iquat", "body_pos",
                "body_quat", "body_subtreemass", "jnt_axis", "jnt_pos")


@pytest.mark.parametrize("joint,inertia", [("ball", "paper"), ("free", "geometry")])
def test_xml_round_trip_keeps_every_number(joint, inertia, tmp_path):
    cfg = case_config("K")
    spec = mb.build_spec(cfg, joint=joint, inertia=inertia)
    path = tmp_path / "m.xml"
    path.write_text(mb.to_xml(spec, "a header"), encoding="utf-8")
    direct, loaded = spec.compile(), mujoco.MjModel.from_xml_path(str(path))
    a, b = _float_arrays(direct), _float_arrays(loaded)
    assert a.keys() == b.keys() and len(a) > 50
    for name in EXACT_ARRAYS:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    for name in a:
        # Mesh-derived arrays (mesh frames, bounding boxes, dof_length) are recomputed from
        # float32 vertices along two paths and differ by ~1e-15; 1e-12 is a wide margin,
        # far inside the 10 significant digits the files must keep.
        scale = max(1.0, float(np.max(np.abs(a[name]), initial=0.0)))
        np.testing.assert_allclose(b[name], a[name], rtol=0, atol=1e-12 * scale, err_msg=name)
    np.testing.assert_array_equal(loaded.opt.gravity, [0, 0, 0])
    assert loaded.opt.timestep == mb.DEFAULT_TIMESTEP_S


def test_tube_meshes_are_closed_and_outward():
    for span in (2 * math.pi, 5.0, 1.0):
        v, f = mb.tube_mesh(1.0, 0.03, span, mb.RING_SEGMENTS)
        edges = {}
        for tri in f:
            for i in range(3):
                e = (int(tri[i]), int(tri[(i + 1) % 3]))
                edges[e] = edges.get(e, 0) + 1
        # watertight and consistently oriented: each directed edge once, its reverse once
        assert all(n == 1 and edges.get((e[1], e[0])) == 1 for e, n in edges.items())
        vol = mb.mesh_signed_volume(v, f)
        ideal = math.pi * 0.03**2 * min(span, 2 * math.pi)
        # a hexagonal tube has 0.83 of the circle's area; chords shave a little more
        assert 0.75 * ideal < vol < ideal


def test_undamped_file_conserves_energy():
    cfg = case_config("K")
    for joint in mb.JOINTS:
        m = mb.build_model(cfg, joint=joint)
        d = mujoco.MjData(m)
        lay = mb.state_layout(m)
        d.qpos[lay.alpha] = 0.3
        d.qvel[lay.bus_omega] = [0.05, cfg.spin_rate_rad_s, 0.02]
        d.qvel[lay.alpha_dot] = 0.5
        mujoco.mj_forward(m, d)
        e0 = d.energy[1]
        for _ in range(2000):
            mujoco.mj_step(m, d)
        mujoco.mj_forward(m, d)
        # RK4 truncation at dt = 5 ms, rates <= 1 rad/s: ~(w dt)^5 = 3e-12 per step, < 1e-8
        # over 2000 steps (observed 1e-14); any damping in the file would remove far more.
        assert abs(d.energy[1] - e0) < 1e-8 * e0
        assert d.energy[0] == 0.0  # gravity 0: no potential energy


def test_bad_options_refused():
    cfg = case_config("K")
    with pytest.raises(mb.ModelBuildError, match="joint must be one of"):
        mb.build_spec(cfg, joint="hinge")
    with pytest.raises(mb.ModelBuildError, match="inertia must be one of"):
        mb.build_spec(cfg, inertia="cad")


def test_display_geometry_does_not_limit_the_ring_in_paper_mode():
    big = case_config("K", ring_radius_m=2.5)  # the ring would cut the default drums
    m = mb.build_model(big, inertia="paper")  # display geoms only: accepted
    assert m.body_mass[m.body(mb.SLUG_BODY).id] == big.slug_mass_kg
    with pytest.raises(geo.GeometryError, match="cuts part satellite_1"):
        mb.build_spec(big, inertia="geometry")  # solid parts: refused
