"""``pkm-kinematics analyze``: analysis.json, figures, staging and one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys

from pkm.cli.main import main

KEYS = {
    "samples",
    "workspace_area_m2",
    "kappa_min",
    "kappa_min_actuated",
    "kappa_min_point",
    "gci",
    "singularities",
    "robot",
    "frame",
    "reference",
    "rows",
    "grid",
    "actuated_units",
}


def test_writes_analysis_json_and_figures(tmp_path, capsys):
    out = tmp_path / "res"
    assert (
        main(["analyze", "orthoglide_2dof", "--frame", "tool", "--grid", "16", "--out", str(out), "--json", "--quiet"])
        == 0
    )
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
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [".pkm-outputs.json", "analysis.json", "workspace.png", "kappa_map.png", "best_configuration.png"]
    )


def test_summary_in_degrees_free_units_and_rows_xyz(tmp_path, capsys):
    out = tmp_path / "fb"
    assert (
        main(["analyze", "fivebar", "--frame", "tool", "--rows", "xyz", "--grid", "12", "--out", str(out), "--quiet"])
        == 0
    )
    text = capsys.readouterr().out
    assert "fivebar: tool in world, rows xyz" in text and " rad" in text and "wrote analysis.json" in text
    doc = json.loads((out / "analysis.json").read_text())
    assert doc["workspace_area_m2"] is None and doc["actuated_units"] == ["rad", "rad"]
    assert all(v is not None for v in doc["kappa_min_actuated_deg"]) and len(doc["kappa_min_point"]) == 3


def test_existing_files_need_force(tmp_path, capsys):
    """A re-run replaces the files analyze wrote there (its manifest); a user's file of the same
    name needs --force and is left unchanged without it."""
    out = tmp_path / "res"
    args = ["analyze", "orthoglide_2dof", "--frame", "tool", "--grid", "8", "--out", str(out), "--quiet"]
    assert main(args) == 0
    assert main(args + ["--grid", "9"]) == 0
    assert json.loads((out / "analysis.json").read_text())["grid"]["shape"] == [9, 9]
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "analysis.json").write_text("my notes\n")
    capsys.readouterr()
    user = ["analyze", "orthoglide_2dof", "--frame", "tool", "--grid", "8", "--out", str(mine), "--quiet"]
    assert main(user) == 2
    err = capsys.readouterr().err
    assert err.startswith("pkm-kinematics: error: ") and "--force" in err and err.count("\n") == 1
    assert (mine / "analysis.json").read_text() == "my notes\n" and sorted(p.name for p in mine.iterdir()) == [
        "analysis.json"
    ]
    assert main(user + ["--force"]) == 0
    assert json.loads((mine / "analysis.json").read_text())["grid"]["shape"] == [8, 8]


def test_help_has_an_example(capsys):
    main(["analyze", "--help"])
    assert "Example: pkm-kinematics analyze" in capsys.readouterr().out


def test_progress_bar_on_a_terminal(tmp_path, capsys, monkeypatch):
    """analyze draws its tqdm bar on a terminal (off a terminal and with --quiet: tests/test_progress.py)."""
    import io
    import sys

    class Tty(io.StringIO):
        def isatty(self):
            return True

    tty = Tty()
    monkeypatch.setattr(sys, "stderr", tty)
    assert main(["analyze", "orthoglide_2dof", "--frame", "tool", "--grid", "8", "--out", str(tmp_path / "o")]) == 0
    text = tty.getvalue()
    assert "100%" in text and "13/13" in text and "\r" in text, text
    capsys.readouterr()


def test_frame_defaults_to_the_robots_own_task(tmp_path, capsys):
    """Without --frame, analyze takes the robot's task (robot.task: frame, reference, rows), as
    view and plan do; --reference and --rows replace its parts. With --frame given, the task is
    the caller's: in world, rows xy, unless given (the paper's designs analyse as before)."""
    from pathlib import Path

    biglide = str(Path(__file__).resolve().parents[1] / "examples" / "biglide.urdf")

    def doc(*argv):
        out = tmp_path / f"o{len(list(tmp_path.iterdir()))}"
        assert main(["analyze", *argv, "--grid", "6", "--out", str(out), "--quiet", "--json"]) == 0
        d = json.loads(capsys.readouterr().out)
        del d["out"], d["seconds"]  # where it was written, how long it took
        return d

    own = doc("orthoglide_2dof")  # its sidecar: effector tool, reference table
    assert (own["frame"], own["reference"], own["rows"]) == ("tool", "table", "xy")
    assert own == doc("orthoglide_2dof", "--frame", "tool", "--reference", "table")
    given = doc("orthoglide_2dof", "--frame", "tool")
    assert (given["frame"], given["reference"], given["rows"]) == ("tool", "world", "xy")
    big = doc(biglide)  # chosen by the loader: the last frame of the longest branch, in world
    assert (big["frame"], big["reference"], big["rows"]) == ("tool", "world", "xy")
    assert big == doc(biglide, "--frame", "tool")
    x = doc(biglide, "--rows", "x")
    assert (x["frame"], x["reference"], x["rows"]) == ("tool", "world", "x")


def test_a_default_task_that_cannot_move_is_refused_in_one_line(tmp_path):
    """A sidecar ``effector: base_link``: the load warns, the analysis exits 2 naming the frame
    and writes nothing."""
    from pathlib import Path

    src = Path(__file__).resolve().parents[1] / "urdf" / "fivebar.urdf"
    (tmp_path / "fb.urdf").write_text(src.read_text())
    (tmp_path / "fb.closures.yaml").write_text(
        src.with_name("fivebar.closures.yaml").read_text() + "effector: base_link\n"
    )
    out = tmp_path / "o"
    argv = ["analyze", str(tmp_path / "fb.urdf"), "--grid", "4", "--out", str(out), "--quiet"]
    r = subprocess.run([sys.executable, "-m", "pkm.cli", *argv], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    err = r.stderr.splitlines()
    assert len(err) == 2 and err[-1].startswith(
        "pkm-kinematics: error: frame 'base_link' cannot move relative to 'world'"
    )
    assert any(e.startswith("pkm-kinematics: warning: ") and "'base_link' cannot move" in e for e in err[:-1])
    assert not out.exists()
