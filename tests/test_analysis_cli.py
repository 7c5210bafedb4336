"""``pkm-kinematics analyze``: analysis.json, figures, staging and one-line errors."""

from __future__ import annotations

import json

import pytest

from pkm.cli.main import main

KEYS = {"samples", "workspace_area_m2", "kappa_min", "kappa_min_actuated", "kappa_min_point", "gci", "singularities",
        "robot", "frame", "reference", "rows", "grid", "actuated_units"}


def test_writes_analysis_json_and_figures(tmp_path, capsys):
    out = tmp_path / "res"
    assert main(["analyze", "orthoglide_2dof", "--frame", "tool", "--grid", "16", "--out", str(out), "--json",
                 "--quiet"]) == 0
    printed = json.loads(capsys.readouterr().out)
    doc = json.loads((out / "analysis.json").read_text())
    assert KEYS <= set(doc)
    assert {k: printed[k] for k in KEYS} == {k: doc[k] for k in KEYS}
    assert doc["robot"] == "orthoglide_2dof" and doc["frame"] == "tool" and doc["reference"] == "world"
    assert doc["rows"] == "xy" and doc["grid"]["shape"] == [16, 16] and doc["actuated_units"] == ["m", "m"]
    assert doc["samples"]["total"] == 256 and doc["samples"]["solved"] > 240
    assert 2.1 < doc["workspace_area_m2"] < 2.4  # W_o = 2.235 m^2 (test_analysis_orthoglide checks it closely)
    assert abs(doc["kappa_min"] - 1.0) < 1e-6 and len(doc["kappa_min_actuated"]) == 2
    assert len(doc["kappa_min_point"]) == 2 and 0 < doc["gci"] < 1
    assert set(doc["singularities"]) >= {"serial", "parallel"}
    for f in ("workspace.png", "kappa_map.png", "best_configuration.png"):
        assert (out / f).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in out.iterdir()) == sorted(["analysis.json", "workspace.png", "kappa_map.png",
                                                            "best_configuration.png"])


def test_summary_in_degrees_free_units_and_rows_xyz(tmp_path, capsys):
    out = tmp_path / "fb"
    assert main(["analyze", "fivebar", "--frame", "tool", "--rows", "xyz", "--grid", "12", "--out", str(out),
                 "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "fivebar: tool in world, rows xyz" in text and " rad" in text and "wrote analysis.json" in text
    doc = json.loads((out / "analysis.json").read_text())
    assert doc["workspace_area_m2"] is None and doc["actuated_units"] == ["rad", "rad"]
    assert all(v is not None for v in doc["kappa_min_actuated_deg"]) and len(doc["kappa_min_point"]) == 3


def test_existing_files_need_force(tmp_path, capsys):
    out = tmp_path / "res"
    args = ["analyze", "orthoglide_2dof", "--frame", "tool", "--grid", "8", "--out", str(out), "--quiet"]
    assert main(args) == 0
    before = (out / "analysis.json").read_bytes()
    capsys.readouterr()
    assert main(args + ["--grid", "9"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pkm-kinematics: error: ") and "--force" in err and err.count("\n") == 1
    assert (out / "analysis.json").read_bytes() == before
    assert main(args + ["--grid", "9", "--force"]) == 0
    assert json.loads((out / "analysis.json").read_text())["grid"]["shape"] == [9, 9]


@pytest.mark.parametrize("args, needle", [
    (["nosuchrobot", "--frame", "tool"], "unknown asset"),
    (["orthoglide_2dof", "--frame", "nosuchframe"], "unknown frame 'nosuchframe'"),
    (["orthoglide_2dof", "--frame", "tool", "--reference", "x" * 500], "unknown reference"),
    (["orthoglide_2dof", "--frame", "tool", "--grid", "1"], "--grid"),
    (["orthoglide_2dof", "--frame", "tool", "--rows", "xz"], "invalid choice"),
    (["orthoglide_2dof", "--frame", "tool", "--bounds", "rho9", "0", "1"], "unknown joint"),
    (["orthoglide_2dof", "--frame", "tool", "--bounds", "rho1", "0", "2"], "rho1"),
    (["orthoglide_2dof", "--frame", "tool", "--bounds", "rho1", "a", "1"], "must be numbers"),
    (["orthoglide_2dof", "--frame", "tool", "--bounds", "rho1", "1", "0.5"], "lo < hi"),
    (["orthoglide_2dof"], "--frame"),
])
def test_bad_input_is_one_line_status_2_and_writes_nothing(tmp_path, capsys, args, needle):
    out = tmp_path / "never"
    assert main_status(["analyze", *args, "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pkm-kinematics: error: ") and err.count("\n") == 1 and needle in err
    assert len(err) < 600  # user input is truncated in messages
    assert not out.exists() or not any(out.iterdir())


def main_status(argv):
    try:
        return main(argv)
    except SystemExit as exc:  # argparse errors exit 2 from the parser
        return exc.code


def test_bounds_narrow_the_grid(tmp_path, capsys):
    out = tmp_path / "b"
    assert main(["analyze", "orthoglide_2dof", "--frame", "tool", "--grid", "6", "--bounds", "rho1", "0.5", "1.0",
                 "--out", str(out), "--json", "--quiet"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["grid"]["lower"] == [0.5, 0.0] and doc["grid"]["upper"] == [1.0, 1.5]


def test_help_has_an_example(capsys):
    with pytest.raises(SystemExit):
        main(["analyze", "--help"])
    assert "example: pkm-kinematics analyze" in capsys.readouterr().out
