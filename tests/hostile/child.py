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

ROOT = Path(__file__).resolve().parents[2]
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


# -- round 4: helpers the new surfaces' cases call (inverse, batch, home and task, pickling, threads) ----------
def _placement(robot, q, task):
    """(p, R) of the task frame in its reference, by Pinocchio's own frame placements."""
    import numpy as np
    import pinocchio as pin

    m = robot.model
    d = m.createData()
    pin.framesForwardKinematics(m, d, np.asarray(q, dtype=float))
    Mf = d.oMf[robot.frame_id(task.frame)]
    M = Mf if task.reference == "world" else d.oMf[robot.frame_id(task.reference)].actInv(Mf)
    return M.translation.copy(), M.rotation.copy()


def _hits(robot, q, target, task) -> None:
    """q closes (every loop, through Pinocchio), lies in the limits and puts the task frame on target."""
    import numpy as np
    import pinocchio as pin

    _closes(robot, q)
    p, Rm = _placement(robot, q, task)
    order = list(task.indices)
    if isinstance(target, pin.SE3):
        err = max(np.abs(p - target.translation).max(), np.linalg.norm(pin.log3(target.rotation.T @ Rm)))
    else:
        t = np.asarray(target, dtype=float).reshape(-1)
        lin = [k for k, i in enumerate(order) if i < 3]
        ang = [k for k, i in enumerate(order) if i >= 3]
        err = np.abs(p[[order[k] for k in lin]] - t[lin]).max() if lin else 0.0
        if len(ang) == 3:
            phi = np.zeros(3)
            for k in ang:
                phi[order[k] - 3] = t[k]
            err = max(err, np.linalg.norm(pin.log3(pin.exp3(phi).T @ Rm)))
        elif ang:
            phi = pin.log3(Rm)
            d = np.array([phi[order[k] - 3] - t[k] for k in ang])
            err = max(err, np.abs((d + math.pi) % (2 * math.pi) - math.pi).max())
    assert err <= 1e-8, f"the task frame is {err:.3g} from the target"


def _state(robot):
    import numpy as np

    m = robot.model
    h = robot._home_or_none()
    return (
        None if h is None else h.tobytes(),
        robot.task,
        robot.actuated,
        m.lowerPositionLimit.tobytes(),
        m.upperPositionLimit.tobytes(),
        np.asarray(robot.lower).tobytes(),
        len(robot.constraint_models),
    )


def guard(robot, call, *arrays):
    """call(): the robot (home, task, limits, closures) and the input arrays must be unchanged after it,
    whatever it returns or raises."""
    import numpy as np

    before = _state(robot)
    copies = [np.array(a, copy=True) for a in arrays]
    try:
        return call()
    finally:
        for a, c in zip(arrays, copies, strict=True):
            if not np.array_equal(np.asarray(a), c, equal_nan=c.dtype.kind in "fc"):
                raise AssertionError("an input array was modified")
        if _state(robot) != before:
            raise AssertionError("the robot was modified")


def ik(robot, target, *args, **kw):
    """robot.inverse under :func:`guard`; the result carries what the 'ik' check needs."""
    from pkm.core.inverse import resolve_task

    arrays = [a for a in (target, kw.get("seed")) if hasattr(a, "__array__") and not hasattr(a, "translation")]
    q = guard(robot, lambda: robot.inverse(target, *args, **kw), *arrays)
    names = ("frame", "reference", "rows")
    given = dict(zip(names, args, strict=False)) | {k: v for k, v in kw.items() if k in names}
    return ("ik", robot, q, target, resolve_task(robot, given.get("frame"), given.get("reference"), given.get("rows")))


def ik_path(robot, targets, *args, **kw):
    from pkm.core.inverse import resolve_task

    arrays = [targets] if hasattr(targets, "__array__") else []
    res = guard(robot, lambda: robot.inverse_path(targets, *args, **kw), *arrays)
    names = ("frame", "reference", "rows")
    given = dict(zip(names, args, strict=False)) | {k: v for k, v in kw.items() if k in names}
    task = resolve_task(robot, given.get("frame"), given.get("reference"), given.get("rows"))
    return ("ik_path", robot, res, targets, task)


def fmany(robot, A, *args, **kw):
    arrays = [a for a in (A, kw.get("seeds")) if hasattr(a, "__array__")]
    Q, ok = guard(robot, lambda: robot.forward_many(A, *args, **kw), *arrays)
    return ("fmany", robot, (Q, ok), A, None)


def jmany(robot, Q, *args, **kw):
    arrays = [Q] if hasattr(Q, "__array__") else []
    J = guard(robot, lambda: robot.jacobians(Q, *args, **kw), *arrays)
    return ("jmany", robot, J, Q, (args, kw))


def round_trip(files: dict, main: str, gone: bool, how: str = "pickle", **kw):
    """Load ``main`` of ``files`` (written to a private folder), pickle (or deepcopy) the robot, remove the
    folder when ``gone``, unpickle: True when the copy is the same robot (class, actuators, home, task,
    forward and Jacobian at two samples)."""
    import copy
    import pickle
    import tempfile

    import numpy as np

    import pkm

    d = Path(tempfile.mkdtemp(prefix="hostile-pickle-"))
    try:
        for rel, text in files.items():
            (d / rel).parent.mkdir(parents=True, exist_ok=True)
            (d / rel).write_text(text)
        src = main if main in ("assisted_pkm", "orthoglide_2dof", "fivebar") else d / main
        r = pkm.load(src, **kw)
        blob = pickle.dumps(r) if how == "pickle" else None
        if gone:
            shutil.rmtree(d)
        r2 = pickle.loads(blob) if blob is not None else copy.deepcopy(r)
    finally:
        shutil.rmtree(d, ignore_errors=True)
    assert type(r2) is type(r) and r2.actuated == r.actuated, "another class or other actuators"
    assert r2.task == r.task, f"task {r2.task} after the round trip, {r.task} before"
    assert getattr(r2, "design", None) == getattr(r, "design", None), "another design"
    h, h2 = r._home_or_none(), r2._home_or_none()
    assert (h is None) == (h2 is None) and (h is None or np.array_equal(h, h2)), "another home"
    for f in (0.4, 0.6):
        a = r.lower + f * (r.upper - r.lower) if np.isfinite(r.lower).all() and np.isfinite(r.upper).all() else None
        if a is None:
            break
        try:
            q = r.forward(a)
        except pkm.PkmError:
            continue
        assert np.array_equal(r2.forward(a), q), "another forward"
        assert np.array_equal(r2.jacobian(q), r.jacobian(q)), "another Jacobian"
    return True


def threads_agree(robot, targets, n_threads: int = 4, reps: int = 5) -> bool:
    """inverse, inverse_path, forward_many and jacobians from several threads on one robot give the
    answers of one thread."""
    import threading

    import numpy as np

    targets = np.asarray(targets, dtype=float)
    ref = [robot.inverse(t) for t in targets]
    A = np.array([robot.actuated_values(q) for q in ref])
    Qref, _ = robot.forward_many(A)
    Jref = robot.jacobians(Qref)
    bad: list = []

    def work():
        try:
            for _ in range(reps):
                for t, q in zip(targets, ref, strict=True):
                    if not np.allclose(robot.inverse(t), q, rtol=0, atol=1e-9):
                        bad.append("inverse")
                Q, _ = robot.forward_many(A)
                if not np.allclose(Q, Qref, rtol=0, atol=1e-9) or not np.allclose(robot.jacobians(Q), Jref, atol=1e-9):
                    bad.append("batch")
                if not robot.inverse_path(targets).complete:
                    bad.append("path")
        except BaseException as exc:  # noqa: BLE001
            bad.append(f"{type(exc).__name__}: {exc}")

    ts = [threading.Thread(target=work) for _ in range(n_threads)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    assert not bad, f"threads disagree: {bad[:3]}"
    return True


def _validate_round4(result) -> None:
    import numpy as np

    kind, robot, out, given, task = result
    if kind == "ik":
        _hits(robot, out, given, task)
    elif kind == "ik_path":
        conf = np.asarray(out.configurations)
        items = list(given) if not hasattr(given, "shape") else list(np.asarray(given, dtype=float))
        assert conf.shape[0] == (len(items) if out.stopped is None else out.stopped), "configurations miscounted"
        assert out.stopped is None or isinstance(out.reason, str), "a stop without a reason"
        for q, t in zip(conf, items, strict=False):
            _hits(robot, q, t, task)
    elif kind == "fmany":
        Q, ok = out
        A = np.asarray(given, dtype=float)
        assert Q.shape == (A.shape[0], robot.model.nq) and ok.shape == (A.shape[0],), "wrong shapes"
        assert ok.dtype == bool, "solved is not boolean"
        for k in range(A.shape[0]):
            if ok[k]:
                _closes(robot, Q[k])
                assert np.allclose(Q[k][robot.actuated_idx_q], A[k], rtol=0, atol=1e-12), "actuators moved"
            else:
                assert np.isnan(Q[k]).all(), "an unsolved row that is not nan"
    elif kind == "jmany":
        args, kw = task
        Q = np.asarray(given, dtype=float)
        assert out.shape[0] == Q.shape[0], "one Jacobian per configuration"
        for k in range(Q.shape[0]):
            assert np.array_equal(out[k], robot.jacobian(Q[k], *args, **kw)), "jacobians != jacobian"
    else:
        raise AssertionError(f"unknown round-4 result {kind}")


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
    elif check == "round4":
        _validate_round4(result)
    elif check == "true":
        assert result is True, f"returned {result!r}"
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
    F = pkm.load("fivebar")
    return {
        "F": F,
        "B": pkm.load(ROOT / "examples" / "biglide.urdf"),
        "XF": F.task_coordinates(F.forward([0.2, 0.3])),
        "ik": ik,
        "ik_path": ik_path,
        "fmany": fmany,
        "jmany": jmany,
        "guard": guard,
        "round_trip": round_trip,
        "threads_agree": threads_agree,
        "pin": __import__("pinocchio"),
        "math": math,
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
