"""The documentation cannot drift from the code: the generated CLI and API pages cover everything,
the numbers of docs/model.md are the ones the code computes, the sidecar examples parse, and (with
the [docs] extra) the site builds with ``mkdocs build --strict``."""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import pkgutil
import re
import shlex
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


def _project_texts():
    """(path, text) of every file of the project that may cite the model: code, tests, notebooks, docs."""
    pats = (
        "pkm/**/*.py",
        "viz/**/*.py",
        "tests/**/*.py",
        "tools/**/*.py",
        "bench/**/*.py",
        "examples/*",
        "notebooks/*.ipynb",
        "docs/*.md",
        "*.md",
        "tests/*.md",
        "bench/*.md",
    )
    seen = set()
    for pat in pats:
        for path in sorted(ROOT.glob(pat)):
            if path.is_file() and path not in seen and "__pycache__" not in path.parts:
                seen.add(path)
                yield path.relative_to(ROOT), path.read_text(encoding="utf-8", errors="replace")


def test_no_reference_to_a_file_outside_the_project():
    """The paper's model is docs/model.md; the reconstruction it was written from is not in the project."""
    outside = "PAPER" + ".md"
    hits = [
        f"{rel}:{i}" for rel, text in _project_texts() for i, ln in enumerate(text.splitlines(), 1) if outside in ln
    ]
    assert not hits, hits


def test_cited_model_sections_and_equations_exist():
    """Every 'docs/model.md section N' (or 'sections N-M', 'N and M') names a section of the page, and every
    equation number cited anywhere ('eq. (13)', 'eqs. 14-18', the ends of a range) is on the page."""
    sections = {int(n) for n in re.findall(r"^## (\d+)\. ", MODEL, flags=re.M)}
    on_page = {int(n) for n in re.findall(r"\((\d+)\)", MODEL)} | {
        int(n) for a, b in re.findall(r"eqs?\. (\d+)(?:, (\d+))*", MODEL) for n in (a, b) if n
    }
    cited_sections, cited_eqs = {}, {}
    for rel, text in _project_texts():
        for m in re.finditer(r"docs/model\.md,? sections? (\d+)((?:\s*(?:-|–|,|and)\s*\d+)*)", text):
            for n in re.findall(r"\d+", m.group(1) + m.group(2)):
                cited_sections.setdefault(int(n), str(rel))
        for m in re.finditer(r"\b[Ee]qs?\.\s*\(?(\d+)\)?((?:\s*(?:-|–|,|and)\s*\(?\d+\)?)*)", text):
            for n in re.findall(r"\d+", m.group(1) + m.group(2)):
                cited_eqs.setdefault(int(n), str(rel))
    assert len(cited_sections) >= 7 and len(cited_eqs) >= 10, (cited_sections, cited_eqs)  # the scan finds them
    assert not {n: r for n, r in cited_sections.items() if n not in sections}, sections
    assert not {n: r for n, r in cited_eqs.items() if n not in on_page}, sorted(on_page)
    assert {6, 10}.isdisjoint(cited_eqs)  # the page says nothing refers to them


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
    links = re.findall(r"\]\(((?:docs|examples)/[^)#]+)", readme)
    for rel in links:
        assert (ROOT / rel).is_file(), rel
    # every page of the site written by hand is linked from the README (the generated ones are on the site)
    pages = {f"docs/{p.name}" for p in DOCS.glob("*.md")} - {"docs/index.md", "docs/cli.md", "docs/changelog.md"}
    assert pages <= set(links), pages - set(links)


def test_readme_layout_lists_every_module():
    """The README's layout names every module of every layer of pkm/ (so a new module cannot go unmentioned)."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    layout = readme[readme.index("## Layout") :]
    layout = layout[: layout.index("\n## ", 4)]
    named = set(re.findall(r"`([a-z_]+)`", layout))
    modules = {p.stem for p in (ROOT / "pkm").rglob("*.py") if not p.stem.startswith("_")}
    layers = {p.name for p in (ROOT / "pkm").iterdir() if (p / "__init__.py").is_file()}
    assert modules | layers <= named, sorted((modules | layers) - named)


# --- docs/analysis.md, docs/community.md ------------------------------------------------------------------


ANALYSIS = (DOCS / "analysis.md").read_text(encoding="utf-8")


def _numbers(text: str) -> list[float]:
    return [float(x) for x in re.findall(r"-?\d+(?:\.\d+)?(?:e[-+]?\d+)?", text)]


def _cli(args: str, cwd: Path) -> subprocess.CompletedProcess:
    exe = shutil.which("pkm-kinematics", path=str(Path(sys.executable).parent)) or "pkm-kinematics"
    return subprocess.run(
        [exe, *shlex.split(args)],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )


def test_analysis_page_example_and_keys_are_what_analyze_gives(tmp_path):
    """The page's first command, run as written, prints the page's sample output (numbers to their printed
    digits) and writes the files the page lists; every key of its analysis.json, nested ones included, is
    explained on the page, and the page explains no key the document lacks."""
    from pkm.analysis.report import SCHEMA

    cmd = "pkm-kinematics analyze orthoglide_2dof --frame tool --grid 60 --out results"
    assert cmd in ANALYSIS
    r = _cli(cmd.split(" ", 1)[1], tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    page = (DOCS / "_snippets" / "analyze_orthoglide.txt").read_text(encoding="utf-8").splitlines()
    got = r.stdout.splitlines()
    assert len(page) == len(got) == 5 and page[-1] == got[-1] == "wrote analysis.json and 3 figures to results"
    for want, line in zip(page, got, strict=True):
        assert re.sub(r"[-\d.e+]+", "#", want) == re.sub(r"[-\d.e+]+", "#", line), (want, line)
        assert _numbers(want) == pytest.approx(_numbers(line), rel=1e-4, abs=1e-6), (want, line)
    files = re.findall(r"^\| `([a-z_]+\.(?:json|png))` \|", ANALYSIS, flags=re.M)
    assert sorted(files) == sorted(p.name for p in (tmp_path / "results").iterdir() if not p.name.startswith("."))
    doc = json.loads((tmp_path / "results" / "analysis.json").read_text(encoding="utf-8"))
    assert doc["schema"] == SCHEMA and f'`"{SCHEMA}"`' in ANALYSIS

    def keys(d):
        for k, v in d.items():
            yield k
            if isinstance(v, dict):
                yield from keys(v)

    missing = [k for k in keys(doc) if f"`{k}`" not in ANALYSIS]
    assert not missing, missing
    table = ANALYSIS[ANALYSIS.index("## `analysis.json`") : ANALYSIS.index("## In Python")]
    top = re.findall(r"^\| `([a-z_0-9]+)`", table, flags=re.M)
    assert set(top) <= set(doc), set(top) - set(doc)


def test_analysis_page_finds_case_2_on_the_assisted_pkm(tmp_path):
    """The page's claim: analyze on the assisted PKM (tool on the table) finds kappa_op = 1 at
    rho1 = rho2 = 0.75579 m, case 2 of the paper (docs/model.md section 6: sin(32.3049 deg)/sin(45 deg))."""
    cmd = "pkm-kinematics analyze assisted_pkm --frame tool --reference table --grid 15 --out assisted-results"
    assert cmd in ANALYSIS
    r = _cli(cmd.split(" ", 1)[1] + " --json --quiet", tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    doc = json.loads(r.stdout)
    rho_case2 = np.sin(np.radians(32.3049)) / np.sin(np.radians(45))
    assert doc["kappa_min"] == pytest.approx(1.0, abs=1e-6)
    assert doc["kappa_min_actuated"][:2] == pytest.approx([rho_case2, rho_case2], abs=1e-4)
    assert "0.75579" in ANALYSIS


def test_analysis_page_python_block_runs():
    (code,) = re.findall(r"```python\n(.*?)```", ANALYSIS, flags=re.S)
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    kappa = float(r.stdout.split()[0])
    assert abs(kappa - 1.0) < 1e-6  # the Orthoglide is isotropic where its links are perpendicular


COMMUNITY = (DOCS / "community.md").read_text(encoding="utf-8")
SHARED_ROBOTS = ROOT.parent / "shared" / "robots"


def test_community_page_table_is_the_tests_ground_truth():
    from tests.test_community_robots import TRUTH

    rows = re.findall(r"^\| `([a-zA-Z0-9_]+)` \| (.*)$", COMMUNITY, flags=re.M)
    assert [name for name, _ in rows] == list(TRUTH)
    for name, rest in rows:
        nq, nv, n_rows, rank, mobility, motors, idle, _ = TRUTH[name]
        cells = [c.strip() for c in rest.strip(" |").split("|")]
        first = [int(re.match(r"\d+", c).group(0)) for c in cells]
        assert nq == nv and first == [nq, n_rows, rank, mobility, motors, idle], (name, first)


@pytest.mark.skipif(not SHARED_ROBOTS.is_dir(), reason=f"community robots not found at {SHARED_ROBOTS}")
def test_community_page_examples_run_on_the_community_robots(tmp_path):
    (code,) = re.findall(r"```python\n(.*?)```", COMMUNITY, flags=re.S)
    r = subprocess.run(
        [sys.executable, "-c", code],
        cwd=SHARED_ROBOTS,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    assert r.stdout.splitlines()[0] == "('mot1', 'mot2') 3 1", r.stdout
    assert "idle motion" in r.stderr and "closedloop1_A" in r.stderr  # the warning names the joints
    (cmd,) = re.findall(r"```bash\n(pkm-kinematics analyze 5bar.*?)```", COMMUNITY, flags=re.S)
    argv = shlex.split(cmd.replace("\\\n", " "))
    exe = shutil.which("pkm-kinematics", path=str(Path(sys.executable).parent))
    argv = [exe, *argv[1:]]
    argv[argv.index("5bar_linkage/robot.urdf")] = str(SHARED_ROBOTS / "5bar_linkage" / "robot.urdf")
    argv[argv.index("--out") + 1] = str(tmp_path / "out")
    r = subprocess.run(argv, capture_output=True, text=True, timeout=300, env={**os.environ, "MPLBACKEND": "Agg"})
    assert r.returncode == 0, r.stderr[-3000:]
    assert (tmp_path / "out" / "analysis.json").is_file()
    # without the bounds: the message the page quotes
    argv = [a for a in argv if a not in ("--bounds", "mot1", "mot2", "-0.5", "0.5")]
    r = subprocess.run(argv, capture_output=True, text=True, timeout=300, env={**os.environ, "MPLBACKEND": "Agg"})
    assert r.returncode == 2
    quoted = re.search(r"stops with `(.*?)`", COMMUNITY.replace("\n", " ")).group(1)
    assert quoted in r.stderr, r.stderr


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
