"""Ring-damper lists in the configuration: defaults, checks, TOML and the command line."""

import json
import math

import numpy as np
import pytest

from amaps_mj.cli import main
from analytic.config import ConfigError, RingDamper, case_config, load_toml


def _second_ring(**kw):
    base = dict(axis=(1.0, 0.0, 0.0), centre_m=(0.0, 0.0, 1.5), ring_radius_m=0.5,
                tube_diameter_m=0.03, slug_angle_rad=2.0)
    base.update(kw)
    return RingDamper(**base)


def test_no_list_is_the_papers_ring_about_z_through_the_pivot():
    cfg = case_config("K")
    assert cfg.original_geometry and cfg.dampers == ()
    (ring,) = cfg.rings
    assert ring.axis == (0.0, 0.0, 1.0) and ring.centre_m == (0.0, 0.0, 0.0)
    assert ring.ring_radius_m == cfg.ring_radius_m
    assert ring.tube_diameter_m == cfg.tube_diameter_m
    # The damper's own formulas (line density, not the thin-ring scale) give the same slug.
    assert ring.slug_mass_kg == pytest.approx(cfg.slug_mass_kg, rel=1e-14)
    assert ring.slug_Iz_kg_m2 == pytest.approx(cfg.slug_Iz_kg_m2, rel=1e-14)
    assert ring.friction_coefficient() == pytest.approx(cfg.blasius_K, rel=1e-14)


def test_axis_is_normalized_and_the_ring_frame_is_right_handed():
    d = _second_ring(axis=(0.0, 3.0, 4.0))
    assert d.axis == pytest.approx((0.0, 0.6, 0.8), abs=1e-16)
    u, v, n = d.frame
    assert np.allclose(np.cross(u, v), n, atol=1e-15)
    assert abs(u @ n) < 1e-15 and abs(v @ n) < 1e-15
    # The paper's ring: u = x, v = y, so alpha is the paper's angle from body x.
    u, v, _ = RingDamper().frame
    assert tuple(u) == (1.0, 0.0, 0.0) and tuple(v) == (0.0, 1.0, 0.0)


@pytest.mark.parametrize(("change", "message"), [
    (dict(axis=(0.0, 0.0, 0.0)), "dampers\\[1\\]: axis has zero length"),
    (dict(axis=(1.0, 0.0)), "dampers\\[1\\]: axis must be 3 numbers"),
    (dict(slug_angle_rad=0.0), "dampers\\[1\\]: slug_angle_rad .* \\[0.001, 6.28319\\) rad"),
    (dict(slug_angle_rad=2.0 * math.pi),
     "dampers\\[1\\]: slug_angle_rad .* \\[0.001, 6.28319\\) rad"),
    (dict(ring_radius_m=-1.0), "dampers\\[1\\]: ring_radius_m must lie in \\[0.01, 100\\] m"),
    (dict(tube_diameter_m=1.0), "dampers\\[1\\]: tube_diameter_m .* below the ring diameter"),
    (dict(colour="red"), "dampers\\[1\\]: unknown key"),
])
def test_bad_dampers_get_one_line(change, message):
    cfg = case_config("K")
    second = {k: (list(v) if isinstance(v, tuple) else v)
              for k, v in _second_ring().to_mapping().items()}
    second.update(change)
    with pytest.raises(ConfigError, match=message) as exc:
        cfg.replace(dampers=[cfg.rings[0].to_mapping(), second])
    assert "\n" not in str(exc.value)


def test_overlapping_rings_are_refused_and_clear_ones_pass():
    cfg = case_config("K")
    axial = cfg.rings[0]
    # The same ring twice, and a coplanar ring whose circle crosses the axial one: overlap.
    with pytest.raises(ConfigError, match="dampers\\[0\\] and dampers\\[1\\] overlap"):
        cfg.replace(dampers=(axial, axial))
    cut = _second_ring(centre_m=(axial.ring_radius_m, 0.0, 0.0), axis=(0.0, 0.0, 1.0))
    with pytest.raises(ConfigError, match="overlap"):
        cfg.replace(dampers=(axial, cut))
    # Linked like two chain links (circle 2 around a point of circle 1, perpendicular):
    # the circles stay 0.5 m apart, so thin tubes do not overlap.
    linked = _second_ring(centre_m=(axial.ring_radius_m, 0.0, 0.0), axis=(0.0, 1.0, 0.0))
    assert len(cfg.replace(dampers=(axial, linked)).dampers) == 2
    # Coaxial rings whose tubes are 5 mm apart do not overlap (the bound is pi R / 4096,
    # 1 mm here).
    gap = 0.005 + 0.5 * (axial.tube_diameter_m + 0.03)
    inner = _second_ring(axis=(0.0, 0.0, 1.0), centre_m=(0.0, 0.0, 0.0),
                         ring_radius_m=axial.ring_radius_m - gap)
    assert len(cfg.replace(dampers=(axial, inner)).dampers) == 2
    # A ring 1 mm closer than touching is refused.
    touching = _second_ring(axis=(0.0, 0.0, 1.0), centre_m=(0.0, 0.0, 0.0),
                            ring_radius_m=axial.ring_radius_m - gap + 0.006)
    with pytest.raises(ConfigError, match="overlap"):
        cfg.replace(dampers=(axial, touching))


def test_toml_round_trip_with_dampers_and_old_files_unchanged(tmp_path):
    cfg = case_config("K")
    old = cfg.to_toml()
    assert "dampers" not in old  # a configuration without a list writes what it wrote before
    path = tmp_path / "K.toml"
    path.write_text(old)
    assert load_toml(path) == cfg and load_toml(path).dampers == ()
    two = cfg.replace(dampers=(cfg.rings[0], _second_ring()))
    path = tmp_path / "two.toml"
    path.write_text(two.to_toml())
    back = load_toml(path)
    assert back == two and back.dampers[1].centre_m == (0.0, 0.0, 1.5)


def test_simulate_config_file_with_two_rings(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    cfg = case_config("K")
    path = tmp_path / "two.toml"
    path.write_text(cfg.replace(dampers=(cfg.rings[0], _second_ring())).to_toml())
    assert main(["simulate", "--config", str(path), "--minutes", "0.2", "--no-progress",
                 "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["config"] == str(path)
    # The paper fidelity is refused in one line for a damper list.
    assert main(["simulate", "--config", str(path), "--minutes", "0.2", "--no-progress",
                 "--model", "paper"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("amaps-mj: error:") and "'paper' fidelity" in err
    assert len(err.splitlines()) == 1


def test_sweeps_refuse_varying_the_one_rings_alpha0_for_a_damper_list():
    from amaps_mj.ambiguity.spec import SweepSpec, parse_vary
    from analytic.errors import AmapsError

    cfg = case_config("K")
    listed = cfg.replace(dampers=(cfg.rings[0], _second_ring()))
    with pytest.raises(AmapsError, match="--vary alpha0") as exc:
        SweepSpec(listed, vary=parse_vary("alpha0")).validate()
    assert "\n" not in str(exc.value)
    SweepSpec(listed, vary=parse_vary("tilt-direction,theta0")).validate()
    SweepSpec(cfg, vary=parse_vary("alpha0")).validate()
