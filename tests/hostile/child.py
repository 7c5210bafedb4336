"""Run a batch of hostile cases in this (child) process and record each outcome.

Usage: ``python -m tests.hostile.child CASES.json RESULTS.jsonl WORKROOT``. Sets a memory limit
(RLIMIT_AS) first; writes ``{"start": id}`` before and one result line after each case (flushed),
so the parent can tell which case crashed or hung the process.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import math
import os
import resource
import shutil
import signal
import stat
import sys
import time
import traceback
from pathlib import Path

from tests.procs import children

MEM_LIMIT = 4 << 30  # bytes of address space for this process
MAX_MESSAGE = 2000  # longest error message accepted (no unbounded repr of user input)


class _Timeout(BaseException):
    pass


def _on_alarm(*_):
    raise _Timeout()


def tree(d: Path) -> dict:
    """{relative path: sha256 | 'dir' | 'link:<target>'} of everything under d."""
    out = {}
    for root, dirs, files in os.walk(d):
        for n in dirs + files:
            p = os.path.join(root, n)
            rel = os.path.relpath(p, d)
            if os.path.islink(p):
                out[rel] = "link:" + os.readlink(p)
            elif os.path.isdir(p):
                out[rel] = "dir"
            elif not stat.S_ISREG(os.stat(p).st_mode):
                out[rel] = "special"  # a FIFO of a case: never opened (it would block)
            else:
                with open(p, "rb") as f:
                    out[rel] = hashlib.sha256(f.read()).hexdigest()
    return out


# -- validators of a successful result --------------------------------------------------------------------
def _closes(robot, q) -> None:
    import numpy as np
    import pinocchio as pin

    q = np.asarray(q)
    assert q.dtype.kind == "f" and q.shape == (robot.model.nq,), f"q has dtype {q.dtype}, shape {q.shape}"
    assert np.isfinite(q).all(), "q is not finite"
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    for cm in robot.constraint_models:
        p1 = data.oMi[cm.joint1_id] * cm.joint1_placement
        p2 = data.oMi[cm.joint2_id] * cm.joint2_placement
        three_d = "Point" in type(cm).__name__ or getattr(cm, "type", None) == pin.ContactType.CONTACT_3D
        if three_d:
            err = float(np.linalg.norm(p1.translation - p2.translation))
        else:
            err = float(np.linalg.norm(pin.log6(p1.actInv(p2)).vector))
        assert err < 1e-8, f"the loop does not close: residual {err:.3g}"
    a = q[robot.actuated_idx_q]
    assert np.all(a >= robot.lower - 1e-12) and np.all(a <= robot.upper + 1e-12), "actuators outside their limits"


def _robot(r) -> None:
    import numpy as np

    import pkm

    assert isinstance(r, pkm.ClosedLoopRobot), f"returned {type(r).__name__}"
    m = r.model
    for i in range(m.njoints):
        M = m.jointPlacements[i]
        assert np.isfinite(M.translation).all() and np.isfinite(M.rotation).all(), "non-finite joint placement"
        Y = m.inertias[i]
        assert math.isfinite(Y.mass) and Y.mass >= 0 and np.isfinite(Y.lever).all() and np.isfinite(Y.inertia).all(), (
            "non-finite or negative inertia"
        )
    for f in m.frames:
        assert np.isfinite(f.placement.translation).all(), "non-finite frame placement"
    if len(r.actuated) and np.isfinite(r.lower).all() and np.isfinite(r.upper).all():
        mid = 0.5 * (r.lower + r.upper)
        try:
            q = r.forward(mid)
        except pkm.PkmError:
            return
        _closes(r, q)
        try:
            J = r.jacobian(q)
        except pkm.PkmError:
            return
        _finite(J)


def _mujoco_agrees(robot, path) -> None:
    """Every body and site of the MJCF is where MuJoCo's mj_kinematics puts it (1e-12) at
    qpos0 and a perturbed qpos; hinge and slide limits are MuJoCo's (none where not limited)."""
    import mujoco
    import numpy as np
    import pinocchio as pin

    from pkm.core.mjcf import q_from_qpos

    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    model = robot.model
    data = model.createData()
    for qpos in (m.qpos0.copy(), m.qpos0 + 0.3 * np.sin(np.arange(1, m.nq + 1))):
        d.qpos[:] = qpos
        mujoco.mj_kinematics(m, d)
        pin.framesForwardKinematics(model, data, q_from_qpos(m, model, qpos))
        for kind, n, xpos, xmat, obj in (
            (pin.FrameType.BODY, m.nbody, d.xpos, d.xmat, mujoco.mjtObj.mjOBJ_BODY),
            (pin.FrameType.OP_FRAME, m.nsite, d.site_xpos, d.site_xmat, mujoco.mjtObj.mjOBJ_SITE),
        ):
            for i in range(1 if kind == pin.FrameType.BODY else 0, n):
                name = mujoco.mj_id2name(m, obj, i)
                fid = next(k for k, f in enumerate(model.frames) if f.name == name and f.type == kind)
                M = data.oMf[fid]
                err = max(np.abs(M.translation - xpos[i]).max(), np.abs(M.rotation - xmat[i].reshape(3, 3)).max())
                assert err <= 1e-12, f"{name} is {err:.3g} from where MuJoCo puts it"
    for j in range(m.njnt):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j)
        if m.jnt_type[j] in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE) and model.existJointName(name):
            i = model.joints[model.getJointId(name)].idx_q
            want = tuple(m.jnt_range[j]) if m.jnt_limited[j] else (-np.inf, np.inf)
            got = (model.lowerPositionLimit[i], model.upperPositionLimit[i])
            assert np.allclose(got, want, rtol=0, atol=1e-12), f"joint {name}: limits {got}, MuJoCo's {want}"


def _finite(x) -> None:
    import numpy as np

    a = np.asarray(x)
    assert a.dtype.kind in "iuf", f"result of dtype {a.dtype}"
    assert not np.isnan(a).any(), "result holds nan"


def validate(check, result, ns) -> None:
    import numpy as np

    import pkm

    if check is None:
        return
    if check == "design":
        assert isinstance(result, pkm.Design)
        assert 0 < result.gamma1 < math.pi / 2 and result.length > 0 and math.isfinite(result.theta1)
        assert all(type(v) is float for v in (result.gamma1, result.theta1, result.length)), "fields not float"
        assert all(type(v) is float and math.isfinite(v) for lim in result.rho_limits for v in lim)
        assert type(result.table) is bool
    elif check == "kmap":
        for a in (result.kappa_o, result.kappa_op):
            assert not np.isnan(a[result.inside]).any(), "nan inside the workspace"
    elif check == "finite":
        _finite(result)
    elif check == "matrix":
        a = np.asarray(result)
        assert a.ndim == 2, f"a Jacobian of shape {a.shape}"
        _finite(a)
    elif check == "closes":
        _closes(ns["R"], result)
    elif check in ("robot", "robot_no_entities", "no_mimic_actuator"):
        _robot(result)
        if check == "robot_no_entities":
            names = " ".join(f.name for f in result.model.frames)
            assert "aaaa" not in names and "root:" not in names, "an XML entity was expanded"
        if check == "no_mimic_actuator":
            assert "j1" not in result.actuated, "the mimicking joint became an independent actuator"
    elif check == "mujoco":
        _robot(result)
        _mujoco_agrees(result, ns["W"] / "m.xml")
    elif check == "path":
        assert isinstance(result, pkm.planning.toolpath.ToolPath)
        assert math.isfinite(result.length), "infinite path length"
        for s in result.segments:
            pts = [s.start, s.end] + ([s.center] if s.center is not None else [])
            assert all(math.isfinite(v) for p in pts for v in p), "non-finite point"
            if s.kind == "arc":
                r = math.dist(s.start, s.center)
                assert r > 0 and abs(math.dist(s.end, s.center) - r) <= 1e-6 * max(1.0, r), "bad arc radius"
            f = s.feed_m_s
            if f is not None:
                assert isinstance(f, float) and f > 0 and math.isfinite(f), f"feed_m_s {f!r}"
    elif check == "plan":
        for a in (result.t, result.rho, result.rho_dot, result.kappa_op):
            _finite(a)
            assert np.isfinite(np.asarray(a)).all(), "non-finite plan"
    else:
        raise AssertionError(f"unknown check {check}")


# -- running one case ------------------------------------------------------------------------------------------
def _fixtures():
    import numpy as np
    import yaml

    import pkm
    import pkm.describe.export
    import pkm.paper.batch
    import pkm.planning.path_file
    import pkm.planning.planner
    import pkm.planning.toolpath
    import pkm.reproduction.cases
    import pkm.reproduction.report_jacobian
    import pkm.reproduction.reproduce

    R = pkm.load("assisted_pkm")
    return {
        "pkm": pkm,
        "np": np,
        "yaml": yaml,
        "R": R,
        "D": pkm.Design(),
        "Q0": R.forward([0.8, 0.9, 0.1]),
        "LINE": pkm.planning.toolpath.from_description({"polyline": [[0.0, 0.0], [0.005, 0.0]]}),
    }


def _setup(W: Path, files: dict) -> None:
    """Create a case's files: text, None (a folder), {"fifo": True} or {"symlink": target} ({W} in the
    target is the work folder)."""
    for rel, content in sorted(files.items(), key=lambda kv: kv[0].count("/")):
        p = W / rel
        if isinstance(content, dict):
            p.parent.mkdir(parents=True, exist_ok=True)
            if content.get("fifo"):
                os.mkfifo(p)
            else:
                os.symlink(str(content["symlink"]).replace("{W}", str(W)), p)
        elif content is None:
            p.mkdir(parents=True, exist_ok=True)
        else:
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_text(content, encoding="utf-8", errors="surrogatepass")


def _cli(case, W: Path) -> tuple[bool, str]:
    from pkm.cli.main import main

    argv = [a.replace("{W}", str(W)) for a in case["argv"]]
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main(argv)
        except SystemExit as exc:  # main must not exit by itself
            rc = f"SystemExit({exc.code})"
    o, e = out.getvalue(), err.getvalue()
    if "Traceback" in o + e:
        return False, "traceback printed: " + (o + e)[-300:]
    if rc == 0:
        return (case["expect"] == "any"), ("ok" if case["expect"] == "any" else f"accepted (status 0): {o[-200:]!r}")
    if rc != 2:
        return False, f"status {rc}: {(o + e).strip()[-300:]!r}"
    if "--json" in argv:
        try:
            d = json.loads(o)
        except ValueError:
            return False, f"--json error is not one JSON object: {o[-200:]!r}"
        if not (isinstance(d, dict) and isinstance(d.get("error"), str) and "type" in d):
            return False, f"--json error without error/type: {o[-200:]!r}"
        msg = d["error"]
    else:
        # a progress bar may precede the message: it must be the one line naming the program, and the last
        lines = [ln for ln in e.replace("\r", "\n").splitlines() if ln.strip()]
        named = [ln for ln in lines if ln.startswith("pkm-kinematics")]
        if (
            not lines
            or len(named) != 1
            or lines[-1] is not named[0]
            or not named[0].startswith("pkm-kinematics: error: ")
        ):
            return False, f"not one error line: {e[-300:]!r}"
        msg = lines[-1]
    if len(msg) > MAX_MESSAGE:
        return False, f"message of {len(msg)} characters"
    return True, "error: " + msg[:160]


def _api(case, W: Path, ns: dict) -> tuple[bool, str]:
    import pkm

    env = dict(ns, W=W, Q=ns["Q0"].copy())
    try:
        result = eval(case["code"], env)  # noqa: S307 - the corpus is ours
    except pkm.PkmError as exc:
        msg = str(exc)
        if len(msg) > MAX_MESSAGE:
            return False, f"{type(exc).__name__} with a message of {len(msg)} characters"
        return True, f"{type(exc).__name__}: {msg[:160]}"
    except (_Timeout, KeyboardInterrupt):
        raise
    except RecursionError:
        return False, "RecursionError"
    except MemoryError:
        return False, "MemoryError"
    except BaseException as exc:  # noqa: BLE001
        return False, f"plain {type(exc).__name__}: {str(exc)[:200]}"
    if case["expect"] == "error":
        return False, f"accepted: returned {type(result).__name__}"
    try:
        validate(case.get("check"), result, env)
    except AssertionError as exc:
        return False, f"wrong answer: {exc}"
    except Exception as exc:  # noqa: BLE001
        return False, f"result unusable: {type(exc).__name__}: {str(exc)[:200]}"
    return True, "ok"


def run_case(case, root: Path, ns: dict) -> dict:
    W = Path(root) / case["id"]
    shutil.rmtree(W, ignore_errors=True)
    W.mkdir(parents=True)
    _setup(W, case["files"])
    before = tree(W)
    t0 = time.perf_counter()
    os.chdir(W)  # relative paths given by a case land in its work folder
    signal.setitimer(signal.ITIMER_REAL, case["timeout"])
    try:
        if case["kind"] in ("api", "load"):
            ok, why = _api(case, W, ns)
        elif case["kind"] == "cli":
            ok, why = _cli(case, W)
        elif case["kind"] == "script":
            from tests.hostile import scripts

            try:
                getattr(scripts, case["script"])(W)
                ok, why = True, "ok"
            except AssertionError as exc:
                ok, why = False, str(exc)[:400]
        else:
            ok, why = False, f"unknown kind {case['kind']}"
    except _Timeout:
        ok, why = False, f"hang: no answer within {case['timeout']} s"
    except MemoryError:
        ok, why = False, "MemoryError"
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        os.chdir(root)
    secs = time.perf_counter() - t0
    after = tree(W)
    changed = [p for p, h in before.items() if after.get(p) != h]
    if changed:
        ok, why = False, f"pre-existing file changed or removed: {changed[0]} ({why})"
    elif not why.startswith("ok") and after != before:
        new = sorted(set(after) - set(before))
        ok, why = False, f"a failing call left files: {new[:3]} ({why})"
    for name in case.get("absent", []):
        if (W / name).exists():
            ok, why = False, f"'{name}' was created (code execution)"
    left = children(os.getpid())
    if left:
        ok, why = False, f"process(es) left behind: {left}"
        for pid in left:
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGKILL)
        for pid in left:  # reaped here, so that the next case of the batch does not see them
            with contextlib.suppress(OSError):
                os.waitpid(pid, 0)
    shutil.rmtree(W, ignore_errors=True)
    return {"id": case["id"], "ok": ok, "why": why, "seconds": round(secs, 3)}


def main() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEM_LIMIT, MEM_LIMIT))
    cases = json.loads(Path(sys.argv[1]).read_text())
    results = open(sys.argv[2], "a", buffering=1)
    root = Path(sys.argv[3])
    os.environ.setdefault("MPLBACKEND", "Agg")
    import warnings

    warnings.simplefilter("ignore")
    signal.signal(signal.SIGALRM, _on_alarm)
    ns = _fixtures()
    for case in cases:
        results.write(json.dumps({"start": case["id"]}) + "\n")
        try:
            r = run_case(case, root, ns)
        except BaseException as exc:  # noqa: BLE001 - the runner itself must survive
            r = {
                "id": case["id"],
                "ok": False,
                "why": f"runner: {type(exc).__name__}: " + traceback.format_exc()[-300:],
                "seconds": 0,
            }
        results.write(json.dumps(r) + "\n")
    results.close()


if __name__ == "__main__":
    main()
