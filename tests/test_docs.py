"""The documentation cannot drift from the code: the generated CLI and API pages cover everything,
the numbers of docs/model.md are the ones the code computes, the sidecar examples parse, and (with
the [docs] extra) the site builds with ``mkdocs build --strict``."""

from __future__ import annotations

import argparse
import importlib.util
import pkgutil
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import pkm

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def _hook():
    spec = importlib.util.spec_from_file_location("pkmdocs_hook", DOCS / "_hooks" / "pkmdocs.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


HOOK = _hook()


# --- generated pages ----------------------------------------------------------------------------


def test_cli_page_lists_every_subcommand_and_option():
    from pkm.cli.main import build_parser

    parser = build_parser()
    text = HOOK.cli_markdown(parser)
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    assert len(sub.choices) >= 5
    for name, p in sub.choices.items():
        assert f"## `pkm-kinematics {name}`" in text, name
        for a in p._actions:
            for opt in a.option_strings:
                if opt not in ("-h", "--help"):
                    assert f"`{opt}`" in text, f"{name} {opt}"
            if not a.option_strings and not isinstance(a, argparse._HelpAction):
                assert f"`{a.metavar or a.dest}`" in text, f"{name} {a.dest}"
    # the Markdown tables are well formed: every row has the header's two columns
    for line in text.splitlines():
        if line.startswith("| "):
            assert len(re.findall(r"(?<!\\)\|", line)) == 3, line


def test_cli_page_has_the_marker():
    assert HOOK.MARKER in (DOCS / "cli.md").read_text(encoding="utf-8")


def test_api_pages_cover_every_public_module():
    found = {"pkm"}
    for info in pkgutil.walk_packages(pkm.__path__, "pkm."):
        parts = info.name.split(".")
        if any(p.startswith("_") for p in parts):
            continue
        if parts[:2] == ["pkm", "cli"] and len(parts) == 3 and parts[2] != "main":
            continue  # subcommand modules: on the CLI page
        found.add(info.name)
    found.discard("pkm.urdf")  # the bundled URDF data (top-level urdf/), not code
    assert set(HOOK.api_modules()) == found
    assert HOOK.api_modules()[0] == "pkm"


def test_tutorials_are_the_notebooks():
    nbs = HOOK.notebooks()
    assert [p.name for p in nbs] == sorted(p.name for p in (ROOT / "notebooks").glob("*.ipynb")) and nbs
    assert (DOCS / "tutorials").resolve() == (ROOT / "notebooks").resolve()
    assert all(HOOK.notebook_title(p) for p in nbs)


def test_sphinx_roles_are_stripped():
    assert (
        HOOK.strip_sphinx_roles("see :class:<code>Design</code> and :func:<code>load</code>")
        == "see <code>Design</code> and <code>load</code>"
    )
    assert HOOK.strip_sphinx_roles("a:b <code>x</code>") == "a:b <code>x</code>"


# --- docs/model.md --------------------------------------------------------------------------------

MODEL = (DOCS / "model.md").read_text(encoding="utf-8")


def section(n: int) -> str:
    """Text of '## n. ...' up to the next '## ' heading."""
    m = re.search(rf"^## {n}\. .*?(?=^## |\Z)", MODEL, flags=re.M | re.S)
    assert m, n
    return m.group(0)


def test_model_sections_that_docstrings_cite_exist():
    """Docstrings cite 'docs/model.md section N' for N = 1..8 (the paper's own numbering)."""
    titles = {
        1: "The machine",
        2: "Frames and sign conventions",
        3: "Velocity equations",
        4: "Singularities",
        5: "Condition number and isotropy",
        6: "The three cases",
        7: "Workspace",
        8: "Velocity-error study",
    }
    for n, title in titles.items():
        assert re.search(rf"^## {n}\. {re.escape(title)}", MODEL, flags=re.M), (n, title)


def _num(s: str) -> float:
    return float(s.replace("−", "-"))


def test_model_case_table_is_what_the_code_computes():
    from pkm.reproduction.cases import cases

    text = section(6)
    rows = re.findall(r"^\| ([123]) \|.*$", text, flags=re.M)
    assert rows == ["1", "2", "3"]
    for c in cases():
        line = next(ln for ln in text.splitlines() if ln.startswith(f"| {c.number} |"))
        cells = [x.strip() for x in line.strip("|").split("|")]
        J = np.array([[_num(v) for v in row.split(",")] for row in re.findall(r"\[([^\[\]]+)\]", cells[5])])
        assert np.abs(J - c.J_op).max() < 5e-5, (c.number, J, c.J_op)  # 4 printed digits
        assert _num(cells[6]) == pytest.approx(c.kappa_op, abs=5e-5)
        assert _num(cells[7]) == pytest.approx(pkm.kappa(c.J_op[:, :2]), abs=5e-5)  # kappa_o
        assert _num(cells[2].rstrip("°")) == pytest.approx(np.degrees(c.design.gamma1), abs=1e-9)
        assert _num(cells[3].split("°")[0]) == pytest.approx(c.gamma_deg[1], abs=5e-5)


def test_model_equations_match_the_closed_form():
    """Eq. (13) as printed on the page, evaluated here, equals pkm.J_op (random angles)."""
    rng = np.random.default_rng(5)
    for _ in range(20):
        g1, g2, g3 = rng.uniform(0.2, 1.2, 3)
        d = 1 / np.sin(g2 + g3)
        page = d * np.array(
            [
                [-np.cos(g2) * np.cos(g1 - g3), np.cos(g3) * np.cos(g1 - g2), 0],
                [-np.sin(g2) * np.cos(g1 - g3), -np.sin(g3) * np.cos(g1 - g2), -np.sin(g2 + g3)],
            ]
        )
        assert np.abs(page - pkm.J_op(g1, g2, g3)).max() < 1e-12
    assert "d = 1 / sin(γ2 + γ3)" in MODEL and "−sin γ2 cos(γ1−γ3),  −sin γ3 cos(γ1−γ2),  −sin(γ2+γ3)" in MODEL


def test_model_error_study_table_is_what_the_code_computes():
    from pkm.reproduction.cases import cases
    from pkm.reproduction.error_study import error_study

    text = section(8)
    for c in cases():
        line = next(ln for ln in text.splitlines() if ln.startswith(f"| {c.number} |"))
        eps, ratio = (x.strip() for x in line.strip("|").split("|")[1:3])
        s = error_study(c.J_op)
        assert float(eps) == pytest.approx(s.abs_error.min(), abs=5e-5)
        assert np.ptp(s.abs_error) < 1e-9  # independent of alpha, as the page says
        lo, _, hi = ratio.partition(" … ")
        assert float(lo) == pytest.approx(s.ratio.min(), abs=5e-5)
        assert float(hi or lo) == pytest.approx(s.ratio.max(), abs=5e-5)


def test_model_gamma_max():
    from pkm.reproduction.isotropy import GAMMA2_MAX

    assert f"{np.degrees(GAMMA2_MAX):.3f}°" in MODEL  # 32.765°


# --- docs/sidecar.md --------------------------------------------------------------------------------


def test_sidecar_examples_parse():
    import yaml

    text = (DOCS / "sidecar.md").read_text(encoding="utf-8")
    examples = text[text.index("## The `design` extension") :]
    blocks = re.findall(r"```yaml\n(.*?)```", examples, flags=re.S)
    assert len(blocks) == 4
    specs = []
    for b in blocks:
        m = re.fullmatch(r'--8<-- "(.+)"\s*', b)
        if m:
            b = (ROOT / m.group(1)).read_text(encoding="utf-8")
        doc = yaml.safe_load(b)
        spec = pkm.parse_sidecar(doc, source="docs/sidecar.md")
        assert len(spec.pairs) == len(spec.types) >= 1 and spec.actuated
        specs.append(spec)
    # the `design` block is the bundled asset's sidecar; the core keeps the design unparsed in `extras`,
    # the paper layer reads it (pkm.paper.robot.design_of), and pkm.load of the asset carries it
    from pkm.paper.robot import PaperRobot, design_of

    design = yaml.safe_load(blocks[0])
    assert design == yaml.safe_load((ROOT / "urdf" / "assisted_pkm.closures.yaml").read_text(encoding="utf-8"))
    spec = pkm.parse_sidecar(design, source="docs/sidecar.md")
    assert not hasattr(spec, "design") and dict(spec.extras) == {"design": design["design"]}
    assert design_of(spec) == pkm.Design(gamma1=np.pi / 4, theta1=np.pi / 4, length=1.0)
    robot = pkm.load("assisted_pkm")
    assert isinstance(robot, PaperRobot) and robot.design == design_of(spec)
    # the other examples (the biglide, the community's robots) carry no design: the paper layer finds none
    assert all(design_of(s) is None and not s.extras for s in specs[1:])


def test_readme_points_to_the_docs():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "docs/model.md" in readme and "mkdocs build --strict" in readme
    for rel in re.findall(r"\]\(((?:docs|examples)/[^)#]+)", readme):
        assert (ROOT / rel).is_file(), rel


# --- the site -----------------------------------------------------------------------------------------


def test_mkdocs_build_strict(tmp_path):
    pytest.importorskip("mkdocs", reason="the [docs] extra is not installed (.ci/run builds the site)")
    pytest.importorskip("mkdocstrings", reason="the [docs] extra is not installed")
    pytest.importorskip("mkdocs_jupyter", reason="the [docs] extra is not installed")
    exe = shutil.which("mkdocs", path=str(Path(sys.executable).parent)) or "mkdocs"
    r = subprocess.run(
        [exe, "build", "--strict", "-q", "-d", str(tmp_path / "site")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
        env={**__import__("os").environ, "NO_MKDOCS_2_WARNING": "1"},
    )
    assert r.returncode == 0, r.stderr[-4000:]
    site = tmp_path / "site"
    cli = (site / "cli.html").read_text(encoding="utf-8")
    assert "pkm-kinematics plan" in cli and "--strategy" in cli
    assert (site / "api" / "pkm.core.robot.html").is_file()
    assert "ClosedLoopRobot" in (site / "api" / "pkm.core.robot.html").read_text(encoding="utf-8")
    assert (site / "tutorials" / "01_reproduce_the_paper.html").is_file()
    assert "PointAnchorConstraintModel" in (site / "model.html").read_text(encoding="utf-8")
    _renders_offline(site / "model.html", tmp_path / "model.png")


def _renders_offline(page: Path, png: Path) -> None:
    """The built page renders in headless Chromium from the file system (no network): Material's
    indigo header (#3f51b5) is on screen, so the theme's CSS loaded."""
    from .browser import chromium, colour_pixels, screenshot

    if chromium() is None:
        pytest.skip("no Chromium (apt-get install chromium): the rendering check is skipped")
    img = screenshot(page.as_uri(), png, budget_ms=3000)
    assert colour_pixels(img, (0x3F, 0x51, 0xB5), tol=20) > 10_000, "the theme's header is not on screen"
    assert (img.min(axis=-1) < 100).sum() > 5_000  # dark text on the page


def test_index_python_block_runs():
    """docs/index.md's example runs from the checkout, as the README's do (tests/test_readme.py)."""
    text = (DOCS / "index.md").read_text(encoding="utf-8")
    (code,) = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    kappa = float(re.findall(r"\]\]\s+([0-9.eE+-]+)\s*$", r.stdout, flags=re.M)[0])
    assert abs(kappa - 1.0) < 1e-6  # case 2 of the paper
