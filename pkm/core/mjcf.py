"""MJCF read the way MuJoCo reads it: a Pinocchio model built from MuJoCo's compiled model.

MuJoCo (PyPI ``mujoco``, extra ``[mjcf]``) compiles the file: defaults (every
top-level ``<default>`` block and class), ``<include>``, ``<frame>``, orientations in
every form (``quat``, ``axisangle``, ``euler`` with ``eulerseq``, ``xyaxes``,
``zaxis``), ``compiler angle``, ``limited``, joint ``ref`` and ``springref``. This
module reads the compiled arrays (``body_pos``, ``body_quat``, ``jnt_type``,
``jnt_pos``, ``jnt_axis``, ``jnt_range``, ``qpos0``, ``qpos_spring``, ``eq_*``,
``site_*``) and builds the same kinematic tree with ``pin.Model.addJoint``,
``appendBodyToJoint`` and ``addFrame``, so that every body is where MuJoCo's
``mj_kinematics`` puts it at the same joint values.

Coordinates: a hinge or slide coordinate is MuJoCo's ``qpos`` (its ``ref``, the value
at which the body is in its written pose, is folded into the joint placement); a ball
joint's quaternion is Pinocchio's order (x, y, z, w), MuJoCo's (w, x, y, z) reordered;
a free joint is Pinocchio's free flyer [x, y, z, qx, qy, qz, qw] in the world.

Closures: ``<connect>`` (bodies with anchors, or sites) becomes a '3d'
``PointAnchorConstraintModel``; ``<weld>`` (bodies with ``anchor``/``relpose``, or
sites) a '6d' ``FrameAnchorConstraintModel``. ``<equality><joint>``, ``<tendon>``
and ``<flex>`` couplings are refused, never ignored.
"""

from __future__ import annotations

import threading
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from pkm.errors import ClosureSpecError, PkmError, PkmWarning
from pkm.util.text import brief

__all__ = ["MjcfModel", "build_model", "compile_mjcf", "keyframe_home", "q_from_qpos", "qpos_from_q"]

#: Mass (kg) and inertia (kg m^2) given to massless moving bodies (MuJoCo refuses them).
_BOUND_MASS, _BOUND_INERTIA = 1e-9, 1e-12
_MISSING = "loading an MJCF file needs MuJoCo: pip install 'pkm-kinematics[mjcf]' (or pip install mujoco)"


def _mujoco():
    try:
        import mujoco
    except ImportError:
        raise PkmError(_MISSING) from None
    return mujoco


def _spec(mujoco, path: Path):
    spec = mujoco.MjSpec.from_file(str(path))
    # massless moving bodies (common in kinematic files) get a tiny mass and inertia instead
    # of MuJoCo's refusal: kinematics never reads them
    if spec.compiler.boundmass <= 0:
        spec.compiler.boundmass = _BOUND_MASS
    if spec.compiler.boundinertia <= 0:
        spec.compiler.boundinertia = _BOUND_INERTIA
    return spec


def _message(exc: BaseException) -> str:
    lines = [s.strip() for s in str(exc).strip().splitlines() if s.strip()] or [type(exc).__name__]
    text = "; ".join(lines[:3])
    return text if len(text) <= 300 else text[:297] + "..."


#: MuJoCo's warning handler is process-wide: one compile at a time installs ours.
_WARN_LOCK = threading.Lock()


def compile_mjcf(path: Path, source: str):
    """MuJoCo's compiled model of the file.

    A file whose mesh files cannot be read is compiled again with each mesh geometry
    replaced by a small sphere (a :class:`~pkm.errors.PkmWarning` says so): kinematics
    never reads the meshes. MuJoCo's own warnings (e.g. "XML contains a 'NaN'") become
    :class:`~pkm.errors.PkmWarning` s naming the file, instead of MuJoCo's default of
    appending them to ``MUJOCO_LOG.TXT`` in the current folder.

    Raises:
        PkmError: MuJoCo is not installed.
        ClosureSpecError: MuJoCo refuses the file (its message; a missing, self- or empty
            include named by MuJoCo).
    """
    mujoco = _mujoco()
    said: list[str] = []
    with _WARN_LOCK:
        previous = mujoco.get_mju_user_warning()
        mujoco.set_mju_user_warning(lambda msg: said.append(str(msg).strip()))
        try:
            return _compile(mujoco, path, source)
        finally:
            mujoco.set_mju_user_warning(previous)
            for msg in dict.fromkeys(said):
                warnings.warn(f"{source}: MuJoCo warns: {msg}", PkmWarning, stacklevel=3)


def _compile(mujoco, path: Path, source: str):
    try:
        spec = _spec(mujoco, path)
        return spec.compile()
    except Exception as exc:  # MuJoCo's parse and compile errors (ValueError, mujoco.FatalError)
        first = _message(exc)
    try:
        spec = _spec(mujoco, path)
        if len(spec.meshes):
            for g in spec.geoms:
                if g.type == mujoco.mjtGeom.mjGEOM_MESH:
                    g.type, g.meshname = mujoco.mjtGeom.mjGEOM_SPHERE, ""
                    g.size = [0.001, 0.0, 0.0]
            for mesh in list(spec.meshes):
                spec.delete(mesh)
            compiled = spec.compile()
            warnings.warn(
                f"{source}: MuJoCo cannot read its meshes ({first}); loaded with the mesh geometries replaced by "
                "small spheres (kinematics never reads them; masses taken from meshes are not those of the file)",
                PkmWarning,
                stacklevel=5,
            )
            return compiled
    except Exception:  # noqa: BLE001 - the first error is the one to report
        pass
    raise ClosureSpecError(f"{source}: MuJoCo cannot compile this MJCF: {first}")


@dataclass
class MjcfModel:
    """What :func:`build_model` made of a compiled MJCF.

    Attributes:
        model: The Pinocchio model (open tree; locked joints folded into placements).
        constraint_models: One anchor constraint per active ``<connect>``/``<weld>``.
        closure_names: A name per closure (the equality's name, else ``connect i``).
        actuated: Joints driven by the file's ``<actuator>`` elements (joint transmission),
            in order, each once.
        springs: Unactuated spring joints locked: name -> (value, lower, upper, hinge)
            (value and range in MuJoCo's qpos units, rad or m).
        texts: ``<custom><text>`` entries, name -> data.
        joint_names: MuJoCo joint id -> the joint's name in the Pinocchio model.
        body_names: MuJoCo body id -> its frame name.
        freed: Spring joints named in ``free`` (left free instead of locked), in file order.
    """

    model: pin.Model
    constraint_models: list
    closure_names: list
    actuated: tuple
    springs: dict
    texts: dict
    joint_names: list = field(default_factory=list)
    body_names: list = field(default_factory=list)
    freed: tuple = ()


def _name(mujoco, m, kind, i: int, fallback: str) -> str:
    n = mujoco.mj_id2name(m, kind, i)
    return n if n else fallback


def _quat_wxyz(q) -> pin.Quaternion:
    w, x, y, z = (float(v) for v in q)
    quat = pin.Quaternion(w, x, y, z)
    quat.normalize()
    return quat


def _se3(pos, quat_wxyz) -> pin.SE3:
    return pin.SE3(_quat_wxyz(quat_wxyz).matrix(), np.asarray(pos, dtype=float).copy())


def _trans(p) -> pin.SE3:
    return pin.SE3(np.eye(3), np.asarray(p, dtype=float).copy())


def _rot(axis, angle: float) -> pin.SE3:
    return pin.SE3(pin.AngleAxis(float(angle), np.asarray(axis, dtype=float)).matrix(), np.zeros(3))


def _actuated(mujoco, m, source: str, names: list) -> tuple:
    out: list[str] = []
    for a in range(m.nu):
        trn = int(m.actuator_trntype[a])
        aname = _name(mujoco, m, mujoco.mjtObj.mjOBJ_ACTUATOR, a, f"actuator {a}")
        if trn not in (int(mujoco.mjtTrn.mjTRN_JOINT), int(mujoco.mjtTrn.mjTRN_JOINTINPARENT)):
            kind = mujoco.mjtTrn(trn).name.removeprefix("mjTRN_").lower()
            raise ClosureSpecError(
                f"{source}: actuator {brief(aname)} drives a {kind}, not a joint; pkm-kinematics drives joints: "
                "pass actuated=[...] (CLI --actuated) naming the driven joints"
            )
        j = names[int(m.actuator_trnid[a, 0])]
        if j not in out:
            out.append(j)
    return tuple(out)


def build_model(m, source: str, *, actuated=None, free=()) -> MjcfModel:
    """The Pinocchio model and closures of a compiled MJCF (see the module docstring).

    Args:
        m: ``mujoco.MjModel``.
        source: The file, for messages.
        actuated: Actuated joint names overriding the file's ``<actuator>`` (None: the file's).
        free: Unactuated joints to leave free: springs (stiffness > 0; the other springs are
            locked at their ``springref``), or joints no actuator drives (named, no warning).

    Raises:
        ClosureSpecError: an equality coupling joints, tendons or flexes; an actuator on
            something else than a joint (without ``actuated``); a spring locked outside its
            range.
        PkmError: ``free`` naming an actuated or unknown joint.
    """
    mujoco = _mujoco()
    J = mujoco.mjtJoint
    jnames = [_name(mujoco, m, mujoco.mjtObj.mjOBJ_JOINT, j, f"joint{j}") for j in range(m.njnt)]
    if len(set(jnames)) != len(jnames):
        dup = next(n for n in jnames if jnames.count(n) > 1)
        raise ClosureSpecError(f"{source}: two joints named {brief(dup)} (unnamed joints are named jointN)")
    bnames = [_name(mujoco, m, mujoco.mjtObj.mjOBJ_BODY, b, f"body{b}") for b in range(m.nbody)]
    for e in range(m.neq):
        t = int(m.eq_type[e])
        if t not in (int(mujoco.mjtEq.mjEQ_CONNECT), int(mujoco.mjtEq.mjEQ_WELD)):
            kind = mujoco.mjtEq(t).name.removeprefix("mjEQ_").lower()
            ename = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_EQUALITY, e) or f"number {e}"
            raise ClosureSpecError(
                f"{source}: <equality><{kind}> {brief(ename)} couples two {kind}s; pkm-kinematics supports "
                "<connect> and <weld> closures only (couplings are not supported)"
            )
    if actuated is None:
        act = _actuated(mujoco, m, source, jnames)
    else:
        act = tuple(actuated)
    free = tuple(free)
    springs: dict[str, tuple] = {}
    freed: list[str] = []
    locked: dict[int, np.ndarray] = {}
    for j in range(m.njnt):
        name = jnames[j]
        t = int(m.jnt_type[j])
        adr = int(m.jnt_qposadr[j])
        if name in free:
            if name in act:
                raise PkmError(f"free names {brief(name)}, an actuated joint")
            if m.jnt_stiffness[j] > 0 and t in (int(J.mjJNT_HINGE), int(J.mjJNT_SLIDE), int(J.mjJNT_BALL)):
                freed.append(name)
            continue
        if m.jnt_stiffness[j] > 0 and name not in act and t in (int(J.mjJNT_HINGE), int(J.mjJNT_SLIDE)):
            v = float(m.qpos_spring[adr])
            hinge = t == int(J.mjJNT_HINGE)
            lo, hi = (float(x) for x in m.jnt_range[j]) if m.jnt_limited[j] else (-np.inf, np.inf)
            if not lo - 1e-12 <= v <= hi + 1e-12:
                unit, k = ("deg", 180 / np.pi) if hinge else ("m", 1.0)
                raise ClosureSpecError(
                    f"{source}: spring joint {brief(name)} would be held at its springref {v * k:.6g} {unit}, outside "
                    f"its range [{lo * k:.6g}, {hi * k:.6g}] {unit}; pass free=[{name!r}] (CLI --free {name}) "
                    "to leave it free, or actuated= to drive it"
                )
            springs[name] = (v, lo, hi, hinge)
            locked[j] = np.array([v])
        elif m.jnt_stiffness[j] > 0 and name not in act and t == int(J.mjJNT_BALL):
            springs[name] = (m.qpos_spring[adr : adr + 4].copy(), -np.inf, np.inf, False)
            locked[j] = m.qpos_spring[adr : adr + 4].copy()
    unknown = [n for n in free if n not in jnames]
    if unknown:
        raise PkmError(f"free names unknown joint {brief(unknown[0])}")

    model = pin.Model()
    raw = bytes(m.names)
    model.name = raw.split(b"\0", 1)[0].decode("utf-8", "replace") or "mjcf"
    lo_q: dict[int, tuple] = {}  # pin joint id -> (lower, upper) per q coordinate
    # per MuJoCo body: (pin joint id, placement of the body frame in that joint's frame, its frame id)
    where: list[tuple[int, pin.SE3, int]] = [(0, pin.SE3.Identity(), 0)]
    for b in range(1, m.nbody):
        pj, off, pframe = where[int(m.body_parentid[b])]
        off = off * _se3(m.body_pos[b], m.body_quat[b])
        for j in range(int(m.body_jntadr[b]), int(m.body_jntadr[b]) + int(m.body_jntnum[b])):
            t = int(m.jnt_type[j])
            adr = int(m.jnt_qposadr[j])
            p = m.jnt_pos[j].astype(float)
            axis = m.jnt_axis[j].astype(float)
            ref = float(m.qpos0[adr])
            if t == int(J.mjJNT_FREE):
                if pj != 0:
                    raise ClosureSpecError(f"{source}: free joint {brief(jnames[j])} on a body that is not top-level")
                jm: pin.JointModel = pin.JointModelFreeFlyer()
                # MuJoCo places a free body at its qpos in the world (body_pos only sets qpos0)
                placement, after = off.inverse(), pin.SE3.Identity()
                limits = (np.full(7, -np.inf), np.full(7, np.inf))
            elif j in locked:
                held = locked[j]
                if t == int(J.mjJNT_HINGE):
                    off = off * _trans(p) * _rot(axis, float(held[0]) - ref) * _trans(-p)
                elif t == int(J.mjJNT_SLIDE):
                    off = off * _trans(axis * (float(held[0]) - ref))
                else:  # ball
                    off = off * _trans(p) * pin.SE3(_quat_wxyz(held).matrix(), np.zeros(3)) * _trans(-p)
                continue
            elif t == int(J.mjJNT_BALL):
                jm = pin.JointModelSpherical()
                placement, after = _trans(p), _trans(-p)
                limits = (np.full(4, -np.inf), np.full(4, np.inf))
            else:
                hinge = t == int(J.mjJNT_HINGE)
                jm = pin.JointModelRevoluteUnaligned(axis) if hinge else pin.JointModelPrismaticUnaligned(axis)
                placement = _trans(p) * (_rot(axis, -ref) if hinge else _trans(-axis * ref))
                after = _trans(-p)
                rng = (float(m.jnt_range[j, 0]), float(m.jnt_range[j, 1])) if m.jnt_limited[j] else (-np.inf, np.inf)
                limits = (np.array([rng[0]]), np.array([rng[1]]))
            jid = model.addJoint(pj, jm, off * placement, jnames[j])
            lo_q[jid] = limits
            pframe = model.addJointFrame(jid, pframe)
            pj, off = jid, after
        for j in range(int(m.body_jntadr[b]), int(m.body_jntadr[b]) + int(m.body_jntnum[b])):
            if j in locked:
                model.addFrame(pin.Frame(jnames[j], pj, pframe, off, pin.FrameType.FIXED_JOINT), False)
        inertia = pin.Inertia(
            float(m.body_mass[b]),
            m.body_ipos[b].astype(float),
            _quat_wxyz(m.body_iquat[b]).matrix()
            @ np.diag(m.body_inertia[b].astype(float))
            @ _quat_wxyz(m.body_iquat[b]).matrix().T,
        )
        model.appendBodyToJoint(pj, inertia, off)
        fid = model.addFrame(pin.Frame(bnames[b], pj, pframe, off, pin.FrameType.BODY), False)
        where.append((pj, off, fid))
    lower, upper = model.lowerPositionLimit.copy(), model.upperPositionLimit.copy()
    for jid, (lo, hi) in lo_q.items():
        jm = model.joints[jid]
        lower[jm.idx_q : jm.idx_q + jm.nq], upper[jm.idx_q : jm.idx_q + jm.nq] = lo, hi
    model.lowerPositionLimit, model.upperPositionLimit = lower, upper

    def site(s: int) -> tuple[int, pin.SE3]:
        pj, off, _ = where[int(m.site_bodyid[s])]
        return pj, off * _se3(m.site_pos[s], m.site_quat[s])

    snames = [_name(mujoco, m, mujoco.mjtObj.mjOBJ_SITE, s, f"site{s}") for s in range(m.nsite)]
    for s in range(m.nsite):
        pj, M = site(s)
        model.addFrame(pin.Frame(snames[s], pj, where[int(m.site_bodyid[s])][2], M, pin.FrameType.OP_FRAME), False)
    cms, cnames = [], []
    for e in range(m.neq):
        t = int(m.eq_type[e])
        connect = t == int(mujoco.mjtEq.mjEQ_CONNECT)
        ename = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_EQUALITY, e)
        if not m.eq_active0[e]:
            continue
        o1, o2 = int(m.eq_obj1id[e]), int(m.eq_obj2id[e])
        d = m.eq_data[e].astype(float)
        if int(m.eq_objtype[e]) == int(mujoco.mjtObj.mjOBJ_SITE):
            (j1, M1), (j2, M2) = site(o1), site(o2)
            label = f"{snames[o1]}={snames[o2]}"
        else:
            (j1, B1, _), (j2, B2, _) = where[o1], where[o2]
            if connect:
                M1, M2 = B1 * _trans(d[0:3]), B2 * _trans(d[3:6])
            else:  # body2 * anchor = body1 * (relpose position of the anchor, relpose rotation)
                M1, M2 = B1 * _se3(d[3:6], d[6:10]), B2 * _trans(d[0:3])
            label = f"{bnames[o1]}={bnames[o2]}"
        if j1 == j2:
            raise ClosureSpecError(
                f"{source}: <equality><{'connect' if connect else 'weld'}> {brief(ename or label)} joins two "
                "frames on one rigid body (locked springs included)"
            )
        cls = pin.PointAnchorConstraintModel if connect else pin.FrameAnchorConstraintModel
        cm = cls(model, j1, M1, j2, M2)
        cm.name = ename or label
        cms.append(cm)
        cnames.append(cm.name)
    texts = {}
    for i in range(m.ntext):
        n = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_TEXT, i)
        if n:
            adr, size = int(m.text_adr[i]), int(m.text_size[i])
            texts[n] = bytes(m.text_data[adr : adr + size]).split(b"\0", 1)[0].decode("utf-8", "replace")
    return MjcfModel(model, cms, cnames, act, springs, texts, jnames, bnames, tuple(freed))


def keyframe_home(m, built: MjcfModel, names) -> np.ndarray | None:
    """The ``qpos`` of the joints ``names`` in the compiled model's keyframe named ``home``
    (MuJoCo's: keys of ``<include>``d files, joint sizes from default classes, entries
    the key leaves out filled with ``qpos0``), or None without such a key or where a name
    is not a 1-coordinate joint of the file (m or rad)."""
    mujoco = _mujoco()
    k = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home")
    if k < 0:
        return None
    out = []
    for n in names:
        if n not in built.joint_names:
            return None
        j = built.joint_names.index(n)
        if int(m.jnt_type[j]) not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
            return None
        out.append(float(m.key_qpos[k, int(m.jnt_qposadr[j])]))
    return np.array(out)


def qpos_from_q(m, model: pin.Model, q: np.ndarray, qpos_locked=None) -> np.ndarray:
    """MuJoCo's qpos of a Pinocchio configuration of a model built by :func:`build_model`
    (joints matched by name; locked joints at ``qpos_locked`` values, default MuJoCo's
    ``qpos_spring``)."""
    mujoco = _mujoco()
    qpos = m.qpos_spring.copy() if qpos_locked is None else np.array(qpos_locked, dtype=float)
    for j in range(m.njnt):
        name = _name(mujoco, m, mujoco.mjtObj.mjOBJ_JOINT, j, f"joint{j}")
        if not model.existJointName(name):
            continue
        jm = model.joints[model.getJointId(name)]
        adr, v = int(m.jnt_qposadr[j]), q[jm.idx_q : jm.idx_q + jm.nq]
        t = int(m.jnt_type[j])
        if t == int(mujoco.mjtJoint.mjJNT_FREE):
            qpos[adr : adr + 7] = [*v[:3], v[6], v[3], v[4], v[5]]
        elif t == int(mujoco.mjtJoint.mjJNT_BALL):
            qpos[adr : adr + 4] = [v[3], v[0], v[1], v[2]]
        else:
            qpos[adr] = v[0]
    return qpos


def q_from_qpos(m, model: pin.Model, qpos: np.ndarray) -> np.ndarray:
    """The Pinocchio configuration of a MuJoCo qpos (the inverse of :func:`qpos_from_q`)."""
    mujoco = _mujoco()
    q = pin.neutral(model)
    for j in range(m.njnt):
        name = _name(mujoco, m, mujoco.mjtObj.mjOBJ_JOINT, j, f"joint{j}")
        if not model.existJointName(name):
            continue
        jm = model.joints[model.getJointId(name)]
        adr = int(m.jnt_qposadr[j])
        t = int(m.jnt_type[j])
        if t == int(mujoco.mjtJoint.mjJNT_FREE):
            w, x, y, z = qpos[adr + 3 : adr + 7]
            q[jm.idx_q : jm.idx_q + 7] = [*qpos[adr : adr + 3], x, y, z, w]
        elif t == int(mujoco.mjtJoint.mjJNT_BALL):
            w, x, y, z = qpos[adr : adr + 4]
            q[jm.idx_q : jm.idx_q + 4] = [x, y, z, w]
        else:
            q[jm.idx_q] = qpos[adr]
    return q
