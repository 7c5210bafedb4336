"""pkm-kinematics reproduce: every file, the report's keys, the paper's numbers, bad input."""

import json
import subprocess
import sys

import numpy as np
import pytest

from pkm.reproduction.reproduce import FIGURES


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    d = tmp_path_factory.mktemp("paper")
    r = subprocess.run([sys.executable, "-m", "pkm.cli", "reproduce", "--out", str(d)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "20/20 agree" in r.stdout
    return d


def test_every_file_written(out):
    for f in (*FIGURES, "report.json", "report.md"):
        p = out / f
        assert p.is_file() and p.stat().st_size > 0, f
    for f in FIGURES:
        assert (out / f).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(out.glob(".partial-*"))


def test_report_keys_and_values(out):
    r = json.loads((out / "report.json").read_text())
    for k in ("1", "2", "3"):
        c = r["cases"][k]
        assert {"gamma_deg", "rho", "J_op", "kappa_op", "kappa_o"} <= set(c)
        assert np.array(c["J_op"]).shape == (2, 3)
        e = r["error_study"][k]
        assert {"abs_error_min", "abs_error_max", "ratio_min", "ratio_max"} <= set(e)
    assert {"gamma2_max_deg", "gamma2_deg", "gamma1_plus_deg", "gamma1_minus_deg"} <= set(r["isotropy"])
    assert {"area_Wo", "area_Wop", "l_t", "delta_rho3", "formula_area"} <= set(r["workspace"])
    assert r["cases"]["1"]["kappa_op"] == pytest.approx(2**0.5)
    assert r["cases"]["2"]["gamma_deg"][1] == pytest.approx(32.3049, abs=5e-5)
    assert r["isotropy"]["gamma2_max_deg"] == pytest.approx(32.765, abs=5e-4)
    assert r["all_agree"] is True
    md = (out / "report.md").read_text()
    assert "| J_op of case 2 (eq. 20)" in md and "**no**" not in md


@pytest.mark.parametrize(
    "extra, needle",
    [
        (["--gamma1", "95"], "gamma1"),
        (["--length", "0"], "L = 0"),
        (["--rho3-limits", "1", "-1"], "rho3: lower limit"),
    ],
)
def test_bad_design_exits_2_and_writes_nothing(tmp_path, extra, needle):
    d = tmp_path / "o"
    r = subprocess.run(
        [sys.executable, "-m", "pkm.cli", "reproduce", "--out", str(d), *extra], capture_output=True, text=True
    )
    assert r.returncode == 2 and needle in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not d.exists() or not any(d.iterdir())


def test_unwritable_out_exits_2(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    r = subprocess.run(
        [sys.executable, "-m", "pkm.cli", "reproduce", "--out", str(f / "sub")], capture_output=True, text=True
    )
    assert r.returncode == 2 and "cannot write to output folder" in r.stderr
    assert "Traceback" not in r.stderr


def test_failure_midway_leaves_no_report(tmp_path, monkeypatch):
    from pkm.reproduction import figures, reproduce

    def boom(*a, **k):
        raise RuntimeError("disk full")

    monkeypatch.setattr(figures, "plot_case", boom)
    with pytest.raises(RuntimeError):
        reproduce.reproduce(tmp_path, progress=False, cell=0.04, map_resolution=51)
    assert list(tmp_path.iterdir()) == []


def test_report_names_the_paper_design_and_links_its_figures(out):
    r = json.loads((out / "report.json").read_text())
    assert r["design"]["is_paper_design"] is True and r["design"]["name"] == "the paper's design"
    assert r["design"]["gamma1_deg"] == 45 and r["design"]["length"] == 1 and r["design"]["rho_limits"][2] == [-1, 1]
    assert r["paper_checks_not_applicable"] == [] and r["design_findings"] == []
    md = (out / "report.md").read_text()
    assert md.startswith("# Reproduction of Moreno & Pámanes (2011)")
    assert "| γ1, half the angle between the slider axes | 45° |" in md
    import re

    links = set(re.findall(r"\]\(([^)]+)\)", md))
    assert links == set(FIGURES)  # relative links, every figure, nothing else
    assert all((out / f).is_file() for f in links)


@pytest.fixture(scope="module")
def custom(tmp_path_factory):
    """A design that is not the paper's, drawn with every figure's artists recorded."""
    from pkm import Design
    from pkm.reproduction import drawer, figures, reproduce

    d = tmp_path_factory.mktemp("custom")
    design = Design.from_degrees(50, 30, 1.0, ((0, 1.2), (0.1, 1.5), (-0.5, 1)))  # a long name
    seen = {}
    save = figures._save

    def record(fig, path):
        renderer = fig.canvas.get_renderer()
        fig.draw_without_rendering()
        seen[path.name] = {
            "tight": fig.get_tightbbox(renderer),  # inches
            "size": fig.get_size_inches(),
            "titles": [ax.get_title() for ax in fig.axes if ax.get_title()],
        }
        return save(fig, path)

    mp = pytest.MonkeyPatch()
    mp.setattr(figures, "_save", record)
    mp.setattr(drawer, "WORKERS", 0)  # drawn here, where record() sees them
    try:
        rep = reproduce.reproduce(d, design=design, progress=False, cell=0.02, map_resolution=101)
    finally:
        mp.undo()
    return d, rep, seen


def test_report_for_another_design_names_it_and_says_what_does_not_apply(custom):
    d, rep, _ = custom
    r = json.loads((d / "report.json").read_text())
    assert r["design"]["is_paper_design"] is False
    assert r["design"]["name"] == "γ1 = 50°, θ1 = 30°, L = 1 m, ρ1 ∈ [0, 1.2] m, ρ2 ∈ [0.1, 1.5] m, ρ3 ∈ [-0.5, 1] m"
    assert (r["design"]["gamma1_deg"], r["design"]["theta1_deg"], r["design"]["length"]) == (50, 30, 1)
    assert r["design"]["rho_limits"] == [[0, 1.2], [0.1, 1.5], [-0.5, 1]]
    # the paper's checks that remain are those on its own cases; the rest is said not to apply
    assert {c["scope"] for c in r["paper_checks"]} == {"paper's cases"}
    assert len(r["paper_checks"]) == 18 and r["all_agree"] is True
    na = " ".join(c["quantity"] + c["why"] for c in r["paper_checks_not_applicable"])
    assert "gamma1 = 45°" in na and "Fig. 4" in na
    assert [f["quantity"] for f in r["design_findings"]][0].startswith("the paper's relation area(W_op)")
    md = (d / "report.md").read_text()
    assert md.startswith("# Design study: γ1 = 50°, θ1 = 30°, L = 1 m, ρ1 ∈ [0, 1.2] m, ρ2 ∈ [0.1, 1.5] m")
    assert "Reproduction of Moreno" not in md and "do not apply to this design" in md
    assert (
        "| ρ1 limits | [0, 1.2] m |" in md
        and "| ρ3 (table) limits | [-0.5, 1] m |" in md
        and "| θ1, direction of the table axis from x0 | 30° |" in md
    )
    for f in FIGURES:
        assert f"]({f})" in md and (d / f).is_file()


def test_figures_drawn_by_worker_processes_are_the_files_drawn_here(custom, tmp_path):
    from pkm import Design
    from pkm.reproduction import drawer, reproduce

    d, rep, _ = custom  # drawn in this process (drawer.WORKERS = 0)
    assert drawer.WORKERS > 0
    design = Design.from_degrees(50, 30, 1.0, ((0, 1.2), (0.1, 1.5), (-0.5, 1)))
    rep2 = reproduce.reproduce(tmp_path, design=design, progress=False, cell=0.02, map_resolution=101)
    for f in FIGURES:
        assert (tmp_path / f).read_bytes() == (d / f).read_bytes(), f
    assert {k: v for k, v in rep2.items() if k != "seconds"} == {k: v for k, v in rep.items() if k != "seconds"}


def test_figure_titles_fit_and_name_the_design(custom):
    _, rep, seen = custom
    assert set(seen) == set(FIGURES)
    mine = {f["file"] for f in rep["figures"] if f["design"] != "the paper's design"}
    assert mine == {"fig4a_workspace_Wo.png", "fig4b_workspace_Wop.png", "kappa_o_map.png", "kappa_op_map.png"}
    for name, s in seen.items():
        w, h = s["size"]
        b = s["tight"]
        # everything drawn (titles, labels, legends, colour bars) lies inside the figure
        assert b.x0 >= -0.01 and b.y0 >= -0.01 and b.x1 <= w + 0.01 and b.y1 <= h + 0.01, (name, b, w, h)
        title = " ".join(s["titles"])
        assert ("γ1 = 50°, θ1 = 30°" in title) == (name in mine), (name, title)


def test_report_json_numbers_are_written_cleanly(out):
    """Issue 14: no 59.99999999999996 for case 3's 60 deg: every float at 12 significant digits at most."""
    r = json.loads((out / "report.json").read_text())
    floats = []

    def walk(x):
        if isinstance(x, dict):
            for v in x.values():
                walk(v)
        elif isinstance(x, list):
            for v in x:
                walk(v)
        elif isinstance(x, float):
            floats.append(x)

    walk(r)
    assert len(floats) > 100
    assert all(float(f"{x:.12g}") == x for x in floats), [x for x in floats if float(f"{x:.12g}") != x][:5]
    assert r["cases"]["3"]["gamma_deg"] == [60, 30, 30]  # eq. (21): gamma1 = 60, gamma2 = gamma3 = 30 deg
    assert r["cases"]["3"]["kappa_op"] == 1
