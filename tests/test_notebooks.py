"""The notebooks execute without error (nbclient, a fresh kernel each), are stored without outputs and as
tools/make_notebooks.py writes them; notebook 2's animation plays in its static export."""

import base64
import html
import re
import sys
from pathlib import Path

import numpy as np
import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("meshcat")

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))


@pytest.fixture(scope="module")
def executed(tmp_path_factory):
    """Each notebook executed once (lazily), by name."""
    done = {}

    def run(path):
        if path.name not in done:
            nb = nbformat.read(path, as_version=4)
            client = nbclient.NotebookClient(
                nb,
                timeout=300,
                kernel_name="python3",
                resources={"metadata": {"path": str(tmp_path_factory.mktemp("nb"))}},
            )
            client.execute()
            done[path.name] = nb
        return done[path.name]

    return run


def test_there_are_four_notebooks():
    assert len(NOTEBOOKS) == 4


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_stored_without_outputs(path):
    nb = nbformat.read(path, as_version=4)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None, f"{path.name}: strip outputs"


def test_stored_as_the_generator_writes_them():
    sys.path.insert(0, str(ROOT / "tools"))
    try:
        import make_notebooks
    finally:
        sys.path.pop(0)
    books = {
        "01_reproduce_the_paper.ipynb": make_notebooks.PAPER,
        "02_poses_in_meshcat.ipynb": make_notebooks.POSES,
        "03_your_own_closed_loop_robot.ipynb": make_notebooks.OWN,
        "04_designing_a_fivebar.ipynb": make_notebooks.DESIGN,
    }
    for name, cells in books.items():
        stored = nbformat.read(ROOT / "notebooks" / name, as_version=4)
        assert [c.source for c in stored.cells] == [c.source for c in make_notebooks.nb(cells).cells], (
            f"{name}: run python tools/make_notebooks.py"
        )


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_executes(path, executed):
    nb = executed(path)
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.output_type == "error"]
    assert not errors
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.outputs)
    assert "Traceback" not in text


def _animation_page(executed) -> tuple[str, list[dict]]:
    """The exported page of notebook 2 that carries an animation, and its decoded MeshCat commands."""
    import umsgpack  # meshcat's own dependency

    nb = executed(ROOT / "notebooks" / "02_poses_in_meshcat.ipynb")
    found = []
    for c in nb.cells:
        for o in c.get("outputs", []):
            h = o.get("data", {}).get("text/html")
            if not h:
                continue
            m = re.search(r'srcdoc="([^"]*)"', h)  # render_static(): the page sits in an iframe's srcdoc
            if not m:
                continue
            page = html.unescape(m.group(1))
            cmds = [
                umsgpack.unpackb(base64.b64decode(m))
                for m in re.findall(r'data:application/octet-binary;base64,([^"]+)"', page)
            ]
            if any(cmd["type"] == "set_animation" for cmd in cmds):
                found.append((page, cmds))
    assert len(found) == 1, "exactly one exported scene carries the animation"
    return found[0]


def test_notebook2_exports_a_real_animation(executed):
    _, cmds = _animation_page(executed)
    (anim,) = [c for c in cmds if c["type"] == "set_animation"]
    assert anim["options"]["play"] is True
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    table = clips["/meshcat/pinocchio/visuals/table_0"]
    pos = [t for t in table["tracks"] if t["name"] == ".position"][0]["keys"]
    assert len(pos) == 40 and [k["time"] for k in pos] == list(range(40))
    # the notebook moves rho3 from -0.6 m to 0.6 m: the table travels 1.2 m along its axis (45 deg)
    p0, p1 = np.array(pos[0]["value"]), np.array(pos[-1]["value"])
    assert np.linalg.norm(p1 - p0) == pytest.approx(1.2, abs=1e-9)
    assert (p1 - p0)[:2] / 1.2 == pytest.approx([2**-0.5, 2**-0.5], abs=1e-9)
    # the sliders move too, and the trace rides on the table
    assert (
        len(
            {
                tuple(k["value"])
                for t in clips["/meshcat/pinocchio/visuals/slider1_0"]["tracks"]
                if t["name"] == ".position"
                for k in t["keys"]
            }
        )
        > 30
    )
    trace = [t for t in clips["/meshcat/overlays/trace"]["tracks"] if t["name"] == ".position"][0]["keys"]
    assert [k["value"][:2] for k in trace] == [k["value"][:2] for k in pos]  # the table's visual sits lower in z


def test_notebook2_animation_plays_in_a_browser(executed, tmp_path):
    from .browser import chromium, screenshot

    if chromium() is None:
        pytest.skip("no Chromium")
    page, _ = _animation_page(executed)
    f = tmp_path / "anim.html"
    f.write_text(page)
    # the scene is drawn (not a blank page) and it moved between the two virtual times; on a
    # loaded machine Chromium may take both shots before the player starts (both at the first
    # frame: seen once with the suite on two workers), so a second pair waits longer
    for late_ms in (4000, 8000):
        early = screenshot(f.as_uri(), tmp_path / "early.png", budget_ms=1200)
        late = screenshot(f.as_uri(), tmp_path / "late.png", budget_ms=late_ms)
        assert (early.astype(int).sum(-1) < 600).sum() > 5000
        changed = np.any(np.abs(early.astype(int) - late.astype(int)) > 40, axis=-1).sum()
        if changed > 2000:
            break
    assert changed > 2000, changed


def test_description_writers_used_by_notebook3_match_the_bundled_fivebar():
    import yaml

    from pkm.describe.fivebar import describe_fivebar, fivebar_sidecar_text, fivebar_urdf_text
    from pkm.describe.urdf_gen import description_sidecar_text, description_urdf_text

    urdf = description_urdf_text(describe_fivebar())
    own = fivebar_urdf_text()
    body = lambda t: [ln for ln in t.splitlines() if not ln.lstrip().startswith(("<!--", "Loop closure"))]  # noqa: E731
    assert body(urdf) == body(own)
    assert yaml.safe_load(description_sidecar_text(describe_fivebar())) == yaml.safe_load(fivebar_sidecar_text())


def test_notebook3_builds_its_robot_with_the_description_api():
    """Issue 14: notebook 3 describes its robot with pkm.describe (Description, Joint, Link) and writes the
    files with its writers, instead of URDF text in f-strings."""
    import json

    nb = json.loads((ROOT / "notebooks" / "03_your_own_closed_loop_robot.ipynb").read_text())
    code = "\n".join("".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "code")
    assert re.search(r"^from pkm\.describe\.description import .*\bDescription\b", code, flags=re.M)
    assert "description_urdf_text(" in code and "description_sidecar_text(" in code
    assert "Joint(" in code and "Link(" in code
    assert not re.search(r"<\s*(robot|link|joint|origin|axis)\b", code), "URDF written by hand"
