"""The parameter module and the validated configuration object."""

import math

import pytest

from analytic import paper, units
from analytic.config import AmapsConfig, ConfigError, case_config, from_mapping, load_toml

# Reference values printed in docs/model.md §2.5 (paper units), to the digits printed.
MODEL_DOC_REFERENCE = {
    3.26: {"m_s": 12.90, "Iz": 137.1, "K": 13.51, "Rn1": 5.1e5},
    4.35: {"m_s": 30.64, "Iz": 579.9, "K": 49.46, "Rn1": 9.1e5},
}


@pytest.mark.parametrize("case", ["A", "K"])
def test_derived_quantities_match_the_model_doc_reference_values(case):
    cfg = case_config(case)
    r_ft = cfg.ring_radius_m / units.FT_M
    ref = MODEL_DOC_REFERENCE[round(r_ft, 2)]
    # docs/model.md §2.5 prints 4 significant digits (2 for Rn): compare to one unit in the
    # last one (half a unit for rounding, the other half for an intermediate value rounded
    # in printing).
    assert cfg.slug_mass_kg / units.SLUG_KG == pytest.approx(ref["m_s"], abs=0.01)
    assert cfg.slug_Iz_kg_m2 / units.SLUG_FT2_KG_M2 == pytest.approx(ref["Iz"], abs=0.05)
    assert cfg.blasius_K / units.LB_FT_S74_N_M_S74 == pytest.approx(ref["K"], abs=0.005)
    assert float(cfg.reynolds(1.0)) == pytest.approx(ref["Rn1"], rel=0.01)


def test_si_conversion_of_the_paper_constants():
    cfg = case_config("K")
    # docs/model.md §2.1 and §2.2 print the SI values to 6 significant digits.
    assert cfg.A_kg_m2 == pytest.approx(9382.26, abs=0.005)
    assert cfg.B_kg_m2 == pytest.approx(7036.70, abs=0.005)
    assert cfg.C_kg_m2 == pytest.approx(2420.14, abs=0.005)
    assert cfg.density_kg_m3 == pytest.approx(13572, abs=0.5)
    assert cfg.viscosity_m2_s == pytest.approx(1.1613e-7, rel=1e-4)
    assert cfg.spin_rate_rad_s == pytest.approx(1.0, rel=1e-15)  # 60 rad/min


def test_every_table1_case_builds_and_keeps_its_paper_values():
    for key, (w0, r_ft, beta) in paper.CASES.items():
        cfg = case_config(key)
        assert cfg.name == key
        assert cfg.spin_rate_rad_s * 60.0 == pytest.approx(w0, rel=1e-15)
        assert cfg.ring_radius_m / units.FT_M == pytest.approx(r_ft, rel=1e-15)
        assert cfg.slug_angle_rad == beta


def test_initial_momentum_is_C_w0_with_the_requested_tilt():
    cfg = case_config("K", theta0_rad=math.radians(80.0))
    h = cfg.h0_body()
    assert math.hypot(*h) == pytest.approx(cfg.C_kg_m2 * cfg.spin_rate_rad_s, rel=1e-15)
    assert math.degrees(math.acos(h[2] / cfg.h_mag)) == pytest.approx(80.0, abs=1e-12)
    assert h[0] == 0.0  # default tilt about body x


BAD = [
    ({"A_kg_m2": -1.0}, "A_kg_m2 must lie in [1e-06, 1e+12] kg m^2, got -1.0"),
    ({"ring_radius_m": 0.0}, "ring_radius_m must lie in [0.01, 100] m, got 0.0"),
    ({"density_kg_m3": -5.0}, "density_kg_m3 must lie in [1e-09, 100000] kg/m^3"),
    ({"spin_rate_rad_s": 0.0}, "spin_rate_rad_s must lie in [0.0001, 100] rad/s"),
    ({"slug_angle_rad": 0.0}, "slug_angle_rad must lie in [0.001, 6.28319) rad"),
    ({"slug_angle_rad": 2 * math.pi}, "slug_angle_rad must lie in [0.001, 6.28319) rad"),
    ({"B_kg_m2": 9500.0}, "A > B > C"),
    ({"C_kg_m2": 8000.0}, "A > B > C"),
    ({"A_kg_m2": 20000.0}, "triangle inequality"),
    ({"theta0_rad": math.radians(181.0)}, "theta0_rad must lie in [0, 180] deg"),
    ({"theta0_rad": -0.01}, "theta0_rad must lie in [0, 180] deg"),
    ({"tube_diameter_ratio": 1.5}, "tube_diameter_ratio must lie in [0.001, 1)"),
    ({"viscosity_m2_s": float("nan")}, "viscosity_m2_s must be finite"),
    ({"alpha0_rad": "zero"}, "alpha0_rad must be a number"),
]


@pytest.mark.parametrize(("change", "message"), BAD)
def test_bad_configurations_are_rejected_with_one_line(change, message):
    with pytest.raises(ConfigError) as info:
        case_config("K", **change)
    text = str(info.value)
    assert message in text
    assert "\n" not in text


def test_unknown_case():
    with pytest.raises(ConfigError, match="unknown case 'Z'"):
        case_config("Z")


def test_config_is_frozen():
    cfg = case_config("A")
    with pytest.raises(AttributeError):
        cfg.A_kg_m2 = 1.0


def test_toml_round_trip_is_exact(tmp_path):
    cfg = case_config("J", theta0_rad=1.2345678901234567, alpha0_rad=0.3)
    path = tmp_path / "j.toml"
    path.write_text(cfg.to_toml())
    back = load_toml(path)
    assert back == cfg  # every float survives repr() exactly


def test_friction_law_is_in_the_toml_and_round_trips(tmp_path):
    cfg = case_config("K")
    assert cfg.friction_law == "blasius"
    assert 'friction_law = "blasius"' in cfg.to_toml().splitlines()
    path = tmp_path / "k.toml"
    path.write_text(cfg.to_toml())
    assert load_toml(path) == cfg


def test_a_toml_written_before_friction_law_existed_loads_with_blasius(tmp_path):
    """Old files (no friction_law key) keep meaning what they meant: the Blasius law."""
    cfg = case_config("K")
    old = [ln for ln in cfg.to_toml().splitlines() if not ln.startswith("friction_law")]
    path = tmp_path / "old.toml"
    path.write_text("\n".join(old) + "\n")
    back = load_toml(path)
    assert back.friction_law == "blasius" and back == cfg


@pytest.mark.parametrize("law", ["laminar", "", 3, None])
def test_unknown_friction_law_is_refused_with_one_line(law, tmp_path):
    with pytest.raises(ConfigError, match="unknown friction_law") as err:
        case_config("K", friction_law=law)
    assert "\n" not in str(err.value) and "blasius" in str(err.value)


def test_unknown_friction_law_in_a_toml_file(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(case_config("K").to_toml().replace('"blasius"', '"laminar"'))
    with pytest.raises(ConfigError, match="unknown friction_law 'laminar'; choose one of"):
        load_toml(path)


def test_toml_unknown_key_is_an_error(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(case_config("K").to_toml() + "spin_rpm = 3.0\n")
    with pytest.raises(ConfigError, match="unknown key"):
        load_toml(path)


def test_toml_missing_required_key(tmp_path):
    path = tmp_path / "short.toml"
    path.write_text("A_kg_m2 = 3.0\nB_kg_m2 = 2.0\nC_kg_m2 = 1.5\n")
    with pytest.raises(ConfigError, match="missing key"):
        load_toml(path)


@pytest.mark.parametrize("content", [b"A_kg_m2 = = 3", b"\xff\xfe\x00garbage"])
def test_unreadable_toml(tmp_path, content):
    path = tmp_path / "x.toml"
    path.write_bytes(content)
    with pytest.raises(ConfigError, match=str(path)):
        load_toml(path)


def test_missing_file():
    with pytest.raises(ConfigError, match="cannot read config file"):
        load_toml("/nonexistent/amaps.toml")


def test_from_mapping_defaults_are_mercury_and_the_default_initial_state():
    cfg = from_mapping({"A_kg_m2": 3.0, "B_kg_m2": 2.0, "C_kg_m2": 1.5, "ring_radius_m": 1.0,
                        "slug_angle_rad": 1.0, "spin_rate_rad_s": 1.0})
    assert isinstance(cfg, AmapsConfig)
    assert math.degrees(cfg.theta0_rad) == pytest.approx(89.0, abs=1e-12)
    assert cfg.alpha0_rad == 0.0 and cfg.alpha_dot0_rad_s == 0.0
