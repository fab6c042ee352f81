"""A configuration derived from a Table 1 case is reported as such, never as the case."""

import json

from amaps_mj.cli import main
from amaps_mj.output import read_metadata


def _toml(capsys, tmp_path, edit=None):
    assert main(["cases", "--case", "K", "--toml"]) == 0
    text = capsys.readouterr().out
    if edit:
        old, new = edit
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / "my.toml"
    path.write_text(text)
    return path


def _simulate(capsys, *argv):
    assert main(["simulate", *argv, "--minutes", "1", "--no-progress", "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_edited_case_toml_is_k_custom(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    from analytic.config import case_config

    r = case_config("K").ring_radius_m
    path = _toml(capsys, tmp_path, (f"ring_radius_m = {r!r}", f"ring_radius_m = {2 * r!r}"))
    res = _simulate(capsys, "--config", str(path))
    assert res["case"] == "K-custom" and res["derived_from"] == "K"
    assert res["config"] == str(path)
    assert res["out"].endswith("_K-custom.parquet")
    assert read_metadata(res["out"])["case"] == "K-custom"
    # The human summary says it too.
    assert main(["simulate", "--config", str(path), "--minutes", "1", "--no-progress",
                 "--force"]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert "case K-custom (a custom configuration derived from case K) from " in first


def test_unedited_case_toml_and_the_case_itself_are_k(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    path = _toml(capsys, tmp_path)
    res = _simulate(capsys, "--config", str(path), "--out", "a.parquet")
    assert (res["case"], res["derived_from"], res["config"]) == ("K", None, str(path))
    res = _simulate(capsys, "--case", "K", "--out", "b.parquet")
    assert (res["case"], res["derived_from"], res["config"]) == ("K", None, None)


def test_another_tilt_of_a_case_is_custom(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    res = _simulate(capsys, "--case", "K", "--theta0", "80")
    assert res["case"] == "K-custom" and res["derived_from"] == "K"
