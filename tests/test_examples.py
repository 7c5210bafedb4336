"""Every file in examples/ is used: the biglide robot against its analytic model (written here, not
taken from the example script), the scripts run, the CAM part and the path description plan."""

from __future__ import annotations

import math
import re
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml

import pkm
from pkm.errors import PkmError, UnreachableError

EX = Path(__file__).resolve().parents[1] / "examples"
L = 0.5  # the biglide's link length, m (biglide.urdf)

#: every file of examples/ and the tests below that use it
USED = {
    "biglide.urdf": "test_biglide_*",
    "biglide.closures.yaml": "test_biglide_sidecar",
    "biglide.py": "test_biglide_script",
    "biglide_pocket.nc": "test_biglide_pocket_plans",
    "part.nc": "test_cam_part_*",
    "path.yaml": "test_path_description_plans",
    "plan_part.py": "test_plan_part_script",
}


def test_every_example_file_is_used():
    files = {p.name for p in EX.iterdir() if p.is_file()}
    assert files == set(USED), f"untested files: {files - set(USED)}; missing: {set(USED) - files}"


# --- the biglide -------------------------------------------------------------------------------


def biglide_c(rho1, rho2):
    """Apex C (m) of the triangle on A = (-0.3 + rho1, 0), B = (0.3 + rho2, 0), legs L (elbow up)."""
    a, b = -0.3 + rho1, 0.3 + rho2
    return np.array([(a + b) / 2, math.sqrt(L * L - (b - a) ** 2 / 4)])


@pytest.fixture(scope="module")
def biglide():
    return pkm.load(EX / "biglide.urdf")


def test_biglide_urdf_is_valid():
    exe = shutil.which("check_urdf", path=str(Path(sys.executable).parent))
    if exe is None:
        pytest.skip("check_urdf (cmeel-urdfdom, installed with pin) is not beside this interpreter")
    r = subprocess.run([exe, str(EX / "biglide.urdf")], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_biglide_sidecar():
    spec = pkm.parse_sidecar(EX / "biglide.closures.yaml")
    assert spec.pairs == (("tool", "tip_2"),) and spec.types == ("3d",) and spec.actuated == ("rho1", "rho2")


def test_biglide_loads_with_its_sidecar(biglide):
    assert biglide.actuated == ("rho1", "rho2") or list(biglide.actuated) == ["rho1", "rho2"]
    assert biglide.mobility == 2
    assert len(biglide.constraint_models) == 1


def test_biglide_forward_matches_the_triangle(biglide):
    rng = np.random.default_rng(14)
    seed = None
    for _ in range(40):
        rho = rng.uniform(-0.15, 0.15, 2)
        q = biglide.forward(rho, seed=seed)
        c = biglide.frame_position(q, "tool", "world")
        assert np.linalg.norm(c[:2] - biglide_c(*rho)) < 1e-9 and abs(c[2]) < 1e-12
        assert np.linalg.norm(c - biglide.frame_position(q, "tip_2", "world")) < 1e-9  # the loop is closed


def test_biglide_jacobian_matches_central_differences(biglide):
    """Independent of pkm's Jacobian: differences of the analytic apex (h = 1e-6 m)."""
    h = 1e-6
    for rho in ([0.0, 0.0], [0.1, -0.05], [-0.12, 0.14], [0.13, 0.12]):
        J = biglide.jacobian(biglide.forward(rho), frame="tool", reference="world")
        fd = np.column_stack(
            [(biglide_c(*(np.array(rho) + h * e)) - biglide_c(*(np.array(rho) - h * e))) / (2 * h) for e in np.eye(2)]
        )
        assert np.abs(J - fd).max() < 1e-6, (rho, J, fd)


def test_biglide_isotropic_where_the_formula_has_it(biglide):
    """At a symmetric pose J = [[1/2, 1/2], [d/4h, -d/4h]]: kappa = 1 exactly when |AB| = d = sqrt(2) L."""
    e = (math.sqrt(2) * L - 0.6) / 2
    assert pkm.kappa(biglide.jacobian(biglide.forward([-e, e]), reference="world")) == pytest.approx(1.0, abs=1e-9)
    d, hgt = 0.6, 0.4  # rho = 0: kappa = max(1/2, d/4h) / min(...) * ... = (1/2) / (3/8)
    assert pkm.kappa(biglide.jacobian(biglide.forward([0.0, 0.0]), reference="world")) == pytest.approx(
        0.5 / (d / (4 * hgt)), rel=1e-9
    )


def test_biglide_refuses_an_unreachable_pair(biglide):
    with pytest.raises(PkmError):
        biglide.forward([0.2, 0.0])  # beyond rho1's upper limit 0.15 m


def _run(script: str, *args: str, timeout: int = 600) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(EX / script), *args], capture_output=True, text=True, timeout=timeout, cwd=EX.parent
    )


def test_biglide_script():
    r = _run("biglide.py")
    assert r.returncode == 0, r.stderr[-3000:]
    assert "isotropic configuration rho = (-0.053553, 0.053553) m: kappa = 1.0000" in r.stdout, r.stdout


# --- tool paths --------------------------------------------------------------------------------


def _cam_pending(exc: Exception) -> bool:
    return bool(re.search(r"unsupported word '(O|T|S|M|Z|G9[4-9]|G4|G5|G8)", str(exc)))


@pytest.fixture(scope="module")
def cam_path():
    from pkm.planning.toolpath import parse_gcode

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            path = parse_gcode((EX / "part.nc").read_text())
        except PkmError as exc:
            if _cam_pending(exc):
                pytest.xfail(f"this branch's G-code reader refuses CAM words (planning work, issue 14): {exc}")
            raise
    return path, caught


def test_cam_part_reads_as_the_slot(cam_path):
    """2 x 2200 mm straight + 2 half circles of radius 30 mm, plus the rapids (0,0)->(30,-1100)->(0,0)."""
    path, caught = cam_path
    z_warnings = [w for w in caught if "Z" in str(w.message)]
    assert len(z_warnings) <= 1, [str(w.message) for w in caught]  # Z words: one warning at most
    cut = sum(s.length for s in path.segments if not s.rapid)
    assert cut == pytest.approx(2 * 2.2 + 2 * math.pi * 0.03, abs=1e-9)
    rapid = sum(s.length for s in path.segments if s.rapid)
    assert rapid == pytest.approx(2 * math.hypot(0.03, 1.1), abs=1e-9)
    ys = np.concatenate([s.at(np.linspace(0, s.length, 50))[:, 1] for s in path.segments])
    assert ys.min() == pytest.approx(-1.13, abs=1e-4) and ys.max() == pytest.approx(1.13, abs=1e-4)


def test_cam_part_is_longer_than_the_pkm_reaches(cam_path):
    from pkm.planning.planner import plan

    path, _ = cam_path
    with pytest.raises(UnreachableError):
        plan(pkm.Design(), path, "fixed", dt=0.2)  # the table never moves: W_o alone is too short
    p = plan(pkm.Design(), path, "optimal", dt=0.2)
    assert np.ptp(p.rho[:, 2]) > 0.1  # the table did relocate the workpiece
    lims = np.array(pkm.Design().rho_limits)
    assert np.all(p.rho >= lims[:, 0] - 1e-9) and np.all(p.rho <= lims[:, 1] + 1e-9)


def test_plan_part_script(cam_path):
    r = _run("plan_part.py", "--dt", "0.2")
    assert r.returncode == 0, r.stderr[-3000:]
    assert re.search(r"^fixed\s+cannot follow the path", r.stdout, flags=re.M), r.stdout
    assert re.search(r"^optimal\s+max kappa_op", r.stdout, flags=re.M), r.stdout


def test_path_description_plans():
    from pkm.planning.planner import plan
    from pkm.planning.toolpath import from_description

    desc = yaml.safe_load((EX / "path.yaml").read_text())
    path = from_description(desc)
    # slot: 2 x 1.6 m + 2 half circles r = 0.05 m; link line to (0.1, 0); circle r = 0.1 m
    expected = 2 * 1.6 + 2 * math.pi * 0.05 + math.hypot(0.05, 0.8) + 2 * math.pi * 0.1
    assert path.length == pytest.approx(expected, abs=1e-9)
    feeds = [s.feed_m_s for s in path.segments]
    assert feeds == [0.08] * 5 + [0.04]
    p = plan(pkm.Design(), path, "optimal", dt=0.2)
    assert p.summary["kappa_op_max"] < 2.0
    r = _run("plan_part.py", str(EX / "path.yaml"), "--dt", "0.2")
    assert r.returncode == 0 and re.search(r"^optimal\s+max kappa_op", r.stdout, flags=re.M), r.stderr[-2000:]


def test_biglide_pocket_plans(biglide):
    """The biglide's tool along the pocket of biglide_pocket.nc (mm, zero at the tool's home point):
    every sample's analytic apex on the square or the circle (or the rapid moves between)."""
    from pkm.planning.path_file import read_path
    from pkm.planning.robot_plan import plan_robot

    path = read_path(EX / "biglide_pocket.nc")
    kinds = [(s.kind, s.rapid) for s in path.segments]
    assert kinds.count(("line", False)) == 4 and kinds.count(("arc", False)) == 1
    p = plan_robot(biglide, path, "tool")
    home = biglide.frame_position(biglide.home, "tool", "world")[:2]
    rel = np.array([biglide_c(*v) for v in p.values]) - home
    a, r = 0.015, 0.005
    on_square = np.abs(np.maximum(np.abs(rel[:, 0]), np.abs(rel[:, 1])) - a) <= 1e-6
    on_circle = np.abs(np.linalg.norm(rel, axis=1) - r) <= 1e-6

    def on_line(p, q):
        p, q = np.array(p), np.array(q)
        u = np.clip((rel - p) @ (q - p) / ((q - p) @ (q - p)), 0, 1)
        return np.linalg.norm(rel - (p + u[:, None] * (q - p)), axis=1) <= 1e-6

    # the rapid moves: to the square's corner, from it to the circle, back to the zero
    on_rapid = on_line((0, 0), (-a, -a)) | on_line((-a, -a), (r, 0)) | on_line((r, 0), (0, 0))
    assert np.all(on_square | on_circle | on_rapid)
    assert on_square.sum() > 50 and on_circle.sum() > 20
    assert max(p.summary["peak_rate"][:2]) <= 0.5  # the sliders' URDF limit, m/s
