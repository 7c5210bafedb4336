"""The generic loader: a URDF (+ closure sidecar) or an MJCF file as a :class:`ClosedLoopRobot`.

Knows no particular robot: bundled assets and design parameters are resolved
above the core (:mod:`pkm.describe.bundled`, which ``pkm.load`` points to).

Loading a URDF: the text is checked (:mod:`pkm.core.xmlcheck`: size, nesting and
chain depth, joint count, numbers, ``<mimic>``), parsed by Pinocchio, the sidecar's
``joint_name``/``joint_type`` conversions are applied
(:mod:`pkm.core.conversions`), revolute/prismatic joints whose ``<limit>`` has no
``lower``/``upper`` get limits -inf/+inf (the files mean "no limit"), and the
model is validated (finite placements and masses, nonzero axes) before any
``createData``.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path
from types import MappingProxyType

import numpy as np
import pinocchio as pin

from pkm.core.conversions import apply_conversions, lock_joints
from pkm.core.robot import ClosedLoopRobot
from pkm.core.sidecar import ClosureSpec, build_constraint_models, find_frame, parse_sidecar, sidecar_for
from pkm.core.xmlcheck import MAX_MOVABLE, check_mjcf, check_urdf, parse_xml
from pkm.errors import ClosureSpecError, PkmError, PkmWarning
from pkm.util.text import brief

__all__ = ["MAX_NV", "load", "load_mjcf", "load_urdf", "package_dirs_list"]

#: Most joints and velocity coordinates of a loaded model (after conversions), checked
#: before any ``createData`` (see :data:`pkm.core.xmlcheck.MAX_MOVABLE`).
MAX_NV = MAX_MOVABLE
_ACTUATOR_TAGS = ("position", "motor", "velocity", "general", "intvelocity", "damper", "cylinder", "muscle")


def package_dirs_list(package_dirs) -> list[str]:
    """Normalize ``package_dirs``: None, one folder (str or PathLike: ONE folder, never
    split), or a list/tuple of them.

    Raises:
        PkmError: any other type, an entry that is not a str/PathLike, or names no
            existing folder.
    """
    if package_dirs is None:
        return []
    if isinstance(package_dirs, (str, os.PathLike)):
        package_dirs = [package_dirs]
    if isinstance(package_dirs, (list, tuple)):
        out = []
        for i, d in enumerate(package_dirs):
            if not isinstance(d, (str, os.PathLike)):
                raise PkmError(f"package_dirs[{i}] must be a folder path, got {type(d).__name__}")
            d = os.fspath(d)
            if not isinstance(d, str) or not d or not os.path.isdir(d):
                raise PkmError(f"package_dirs: no folder at {brief(d)}")
            out.append(d)
        return out
    raise PkmError(f"package_dirs must be a folder path or a list of them, got {type(package_dirs).__name__}")


def _read_file(path, kind: str) -> tuple[Path, str, str]:
    """(path, its name for messages, its text) of an existing URDF/MJCF file.

    Raises:
        PkmError: no such file. ClosureSpecError: unreadable, or over the size limit.
    """
    path = Path(path)
    source = str(path)
    if not path.is_file():
        raise PkmError(f"no {kind} file at {brief(source, 200)}")
    return path, source, _read_text(path, kind)


def _read_text(path: Path, kind: str) -> str:
    """The file's text, refused before reading when larger than the XML size limit."""
    from pkm.core import xmlcheck

    try:
        if path.stat().st_size > xmlcheck.MAX_XML_BYTES:
            raise ClosureSpecError(f"{path}: {kind} larger than {xmlcheck.MAX_XML_BYTES} bytes")
        return path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ClosureSpecError(f"{path}: cannot read {kind}: {exc}") from None


def _validate_model(model: pin.Model, source: str) -> None:
    """Reject what Pinocchio accepts but no mechanism has: too many joints, NaN
    placements, lower > upper limits, negative or non-finite masses, zero joint axes."""
    if model.njoints - 1 > MAX_NV or model.nv > MAX_NV:
        raise ClosureSpecError(
            f"{source}: {model.njoints - 1} joints, nv = {model.nv}; at most {MAX_NV} joints and nv = {MAX_NV}"
        )
    for j in range(1, model.njoints):
        name = model.names[j]
        if not np.all(np.isfinite(model.jointPlacements[j].homogeneous)):
            raise ClosureSpecError(f"{source}: joint {brief(name)} has a non-finite placement")
        jm = model.joints[j]
        for i in range(jm.idx_q, jm.idx_q + jm.nq):
            lo, hi = model.lowerPositionLimit[i], model.upperPositionLimit[i]
            if np.isnan(lo) or np.isnan(hi) or lo > hi:
                raise ClosureSpecError(f"{source}: joint {brief(name)} has lower limit {lo} above upper limit {hi}")
        inertia = model.inertias[j]
        if not (np.isfinite(inertia.mass) and inertia.mass >= 0 and np.all(np.isfinite(inertia.inertia))):
            raise ClosureSpecError(
                f"{source}: the body of joint {brief(name)} has mass {inertia.mass} (must be finite, >= 0)"
            )
    for f in model.frames:
        if not np.all(np.isfinite(f.placement.homogeneous)):
            raise ClosureSpecError(f"{source}: frame {brief(f.name)} has a non-finite placement")
    if model.nv:
        data = model.createData()
        pin.computeJointJacobians(model, data, pin.neutral(model))
        dead = np.flatnonzero(np.abs(data.J).max(axis=0) == 0)
        if dead.size:
            j = next(
                k
                for k in range(1, model.njoints)
                if model.joints[k].idx_v <= dead[0] < model.joints[k].idx_v + model.joints[k].nv
            )
            raise ClosureSpecError(f"{source}: joint {brief(model.names[j])} has a zero axis")


def _unlimit(model: pin.Model, names) -> None:
    """Limits -inf/+inf for the named 1-dof joints (URDF ``<limit>`` without lower/upper)."""
    lo, hi = model.lowerPositionLimit.copy(), model.upperPositionLimit.copy()
    for n in names:
        if model.existJointName(n):
            jm = model.joints[model.getJointId(n)]
            if jm.nq == 1:
                lo[jm.idx_q], hi[jm.idx_q] = -np.inf, np.inf
    model.lowerPositionLimit, model.upperPositionLimit = lo, hi


def _checked(robot: ClosedLoopRobot) -> ClosedLoopRobot:
    """Actuated joints must be 1-dof (nq = nv = 1), and no more actuators than the closed
    mechanism's degrees of freedom."""
    m = robot.model
    for name in robot.actuated:
        jm = m.joints[m.getJointId(name)]
        if jm.nq != 1 or jm.nv != 1:
            raise ClosureSpecError(
                f"{robot.source}: actuated joint {brief(name)} is a {jm.shortname()} (nq={jm.nq}, nv={jm.nv}); "
                "pkm-kinematics drives 1-dof prismatic or revolute joints only"
            )
    if robot.constraint_models and len(robot.actuated) > robot.mobility:
        raise ClosureSpecError(
            f"{robot.source}: name_mot lists {len(robot.actuated)} actuated joint(s) but the closed-loop "
            f"mechanism has {robot.mobility} degree(s) of freedom; the actuators cannot all be independent"
        )
    return robot


def _spec_of(closures, source_path: Path | None) -> ClosureSpec | None:
    """The closure spec from the ``closures`` argument, or the sidecar beside the file."""
    if closures is None:
        side = sidecar_for(source_path) if source_path is not None else None
        return parse_sidecar(side) if side is not None else None
    if isinstance(closures, ClosureSpec):
        return closures
    if isinstance(closures, dict):
        return parse_sidecar(closures)
    if isinstance(closures, bytes):
        return parse_sidecar(closures, "<text>")
    if isinstance(closures, (str, os.PathLike)):
        if isinstance(closures, str) and ("\n" in closures or ":" in closures and not Path(closures).is_file()):
            return parse_sidecar(closures, "<text>")
        p = Path(closures)
        if not p.is_file():
            raise ClosureSpecError(f"closure sidecar {brief(str(p), 200)} does not exist")
        return parse_sidecar(p)
    raise ClosureSpecError(f"closures must be a path, YAML text or mapping, got {type(closures).__name__}")


def _check_actuated_names(model: pin.Model, names, fixed, source: str) -> None:
    for j in names:
        if j == "universe":
            raise ClosureSpecError(f"{source}: name_mot names 'universe', the fixed world, not a joint")
        if j in fixed:
            raise ClosureSpecError(f"{source}: name_mot names {brief(j)}, a fixed joint")
        if not model.existJointName(j):
            raise ClosureSpecError(f"{source}: name_mot names unknown joint {brief(j)}")


def _warn_closure_frames(model: pin.Model, source: str, where: str) -> None:
    names = sorted({f.name for f in model.frames if f.name.lower().startswith("closedloop")})
    if names:
        shown = ", ".join(brief(n, 40) for n in names[:4]) + (" ..." if len(names) > 4 else "")
        warnings.warn(
            f"{source}: frames {shown} look like loop-closure frames but no closure sidecar was found "
            f"({where}); loaded as a serial robot",
            PkmWarning,
            stacklevel=4,
        )


def load_urdf(urdf, closures=None, package_dirs=None, *, robot_class=ClosedLoopRobot) -> ClosedLoopRobot:
    """Load a URDF (path or text) with its loop closures.

    Args:
        urdf: Path to a ``.urdf`` file, or URDF text (starting with ``<``).
        closures: Closure sidecar (path, YAML text, mapping or ClosureSpec). Default:
            ``X.closures.yaml``, else ``X.yaml``, beside ``X.urdf``; without one the
            robot is serial and every movable joint is actuated.
        package_dirs: Mesh search folder(s) (str/PathLike or a list); default the
            URDF's folder. Kinematics never reads the meshes.
        robot_class: The robot class to build (a layer above may pass a subclass).

    Returns:
        The robot.

    Raises:
        PkmError: missing file, bad ``package_dirs``.
        ClosureSpecError: malformed or unsupported URDF or sidecar (file named).
    """
    dirs = package_dirs_list(package_dirs)
    if isinstance(urdf, str) and urdf.lstrip().startswith("<"):
        xml, path, source = urdf, None, "<urdf text>"
    else:
        if not isinstance(urdf, (str, os.PathLike)):
            raise PkmError(f"expected a URDF path or URDF text, got {type(urdf).__name__}")
        path, source, xml = _read_file(urdf, "URDF")
        if not dirs:
            dirs = [str(path.resolve().parent)]
    spec = _spec_of(closures, path)
    return build_from_urdf(xml, source, spec, dirs, robot_class=robot_class)


def build_from_urdf(
    xml: str, source: str, spec: ClosureSpec | None, package_dirs=None, *, robot_class=ClosedLoopRobot
) -> ClosedLoopRobot:
    """The robot of URDF text and a parsed spec (see :func:`load_urdf`)."""
    facts = check_urdf(parse_xml(xml, source), source)
    try:
        model = pin.buildModelFromXML(xml)
    except (RuntimeError, ValueError, TypeError) as exc:
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise ClosureSpecError(f"{source}: Pinocchio cannot parse this URDF: {brief(first, 200)}") from None
    if spec is not None:
        if len(spec.joint_names) > 0:
            model = apply_conversions(model, spec.joint_names, spec.joint_types, spec.source)
        _check_actuated_names(model, spec.actuated, facts.fixed_joints, spec.source)
    else:
        _warn_closure_frames(
            model,
            source,
            "pass closures=" if source.startswith("<") else "looked for X.closures.yaml and X.yaml beside the URDF",
        )
    _unlimit(model, facts.unlimited)
    _validate_model(model, source)
    cms = build_constraint_models(model, spec) if spec is not None else ()
    return _checked(robot_class(model, cms, spec, xml, package_dirs_list(package_dirs), source))


def _remap_constraints(old: pin.Model, new: pin.Model, cms) -> list:
    """Constraint models of ``old`` rebuilt on ``new`` (a reduced model): a side on a
    locked joint moves to the fixed frame that replaced it."""
    out = []
    for cm in cms:
        sides = []
        for jid, M in ((cm.joint1_id, cm.joint1_placement), (cm.joint2_id, cm.joint2_placement)):
            name = old.names[jid]
            if jid == 0:
                sides += [0, M]
            elif new.existJointName(name):
                sides += [new.getJointId(name), M]
            else:
                f = next(f for f in new.frames if f.name == name and f.type == pin.FrameType.FIXED_JOINT)
                sides += [f.parentJoint, f.placement * M]
        c = type(cm)(new, *sides)
        c.name = cm.name
        out.append(c)
    return out


def _mjcf_joint_attributes(root, attrs) -> dict:
    """Joint name -> {attr: value or None}, with MJCF defaults resolved: the joint's own
    attribute, else its ``class`` (or the nearest ``childclass`` of its bodies), else that
    class's ancestors up to the top-level ``<default>`` ("main")."""
    classes = {}  # class -> (parent class, {tag: attributes})

    def walk(d, parent):
        name = d.get("class", "main")
        classes[name] = (parent, {c.tag: dict(c.attrib) for c in d if c.tag != "default"})
        stack.extend((c, name) for c in d.findall("default"))

    stack: list[tuple] = [(d, None) for d in root.findall("default")]  # (element, class name or None)
    while stack:
        walk(*stack.pop())

    def lookup(cls, attr):
        seen = 0
        while cls in classes and seen <= len(classes):
            parent, own = classes[cls]
            if attr in own.get("joint", {}):
                return own["joint"][attr]
            cls, seen = parent, seen + 1
        return None

    out = {}
    stack = [(wb, "main") for wb in root.findall("worldbody")]
    while stack:
        el, active = stack.pop()
        for c in el:
            if c.tag == "body":
                stack.append((c, c.get("childclass", active)))
            elif c.tag == "joint" and c.get("name"):
                cls = c.get("class", active)
                out[c.get("name")] = {a: c.get(a) if c.get(a) is not None else lookup(cls, a) for a in attrs}
    return out


def load_mjcf(
    path, closures=None, package_dirs=None, *, actuated=None, free=(), robot_class=ClosedLoopRobot
) -> ClosedLoopRobot:
    """Load an MJCF file: closures from its ``<equality>`` (``<connect>``, ``<weld>``).

    Args:
        path: The ``.xml`` file (Pinocchio's MJCF parser reads files only).
        closures: Optional sidecar: its ``name_mot`` gives the actuated joints when the
            file has no ``<actuator>``; its ``closed_loop`` pairs add closures.
        package_dirs: Mesh search folder(s) (default the file's folder).
        actuated: Actuated joint names, when the file has no ``<actuator>``.
        free: Unactuated joints with stiffness (springs) to leave free; the other
            springs are held (locked) at their reference ``springref`` (default 0; in the
            compiler's angle unit, degrees by default, for hinges).
        robot_class: The robot class to build.

    Returns:
        The robot; ``spec.extras`` holds the ``<custom><text>`` entries (name -> data).

    Raises:
        PkmError: missing file, ``actuated`` given with a file that has ``<actuator>``.
        ClosureSpecError: malformed or unsupported MJCF (element and attribute named).
    """
    if not isinstance(path, (str, os.PathLike)):
        raise PkmError(f"expected an MJCF path, got {type(path).__name__}")
    path, source, xml = _read_file(path, "MJCF")
    dirs = package_dirs_list(package_dirs) or [str(path.resolve().parent)]
    root = parse_xml(xml, source)
    check_mjcf(root, source)
    try:
        model, points, frames = pin.buildModelAndConstraintsFromMJCF(str(path))
    except (RuntimeError, ValueError, TypeError) as exc:
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise ClosureSpecError(f"{source}: Pinocchio cannot parse this MJCF: {brief(first, 200)}") from None
    cms = list(points) + list(frames)
    for cm in cms:  # what Pinocchio made of the file's <equality>: finite placements on its joints
        ok = all(0 <= j < model.njoints for j in (cm.joint1_id, cm.joint2_id)) and all(
            np.all(np.isfinite(M.homogeneous)) for M in (cm.joint1_placement, cm.joint2_placement)
        )
        if not ok:
            raise ClosureSpecError(f"{source}: Pinocchio read a closure of this MJCF with invalid joints or placements")
    side = _spec_of(closures, None) if closures is not None else None
    act = tuple(a.get("joint", "") for a in root.iter() if a.tag in _ACTUATOR_TAGS and a.get("joint"))
    if act and (actuated is not None or (side is not None and side.actuated)):
        raise PkmError(f"{source}: the file names its actuators in <actuator>; do not pass actuated= or name_mot")
    if not act and actuated is not None:
        if isinstance(actuated, str) or not all(isinstance(a, str) for a in actuated):
            raise PkmError("actuated must be a list of joint names")
        act = tuple(actuated)
    if not act and side is not None:
        act = side.actuated
    if not act and not cms and not (side and side.pairs):
        act = tuple(model.names[j] for j in range(1, model.njoints) if model.joints[j].nv == 1)
    if not act:
        raise ClosureSpecError(
            f"{source}: a closed-loop MJCF needs actuated joints: <actuator> elements, a sidecar name_mot, or actuated="
        )
    if isinstance(free, str) or not all(isinstance(a, str) for a in free):
        raise PkmError("free must be a list of joint names")
    springs = {}
    joints = _mjcf_joint_attributes(root, ("stiffness", "springref", "type"))
    comp = root.find("compiler")
    per_unit = 1.0 if comp is not None and comp.get("angle", "degree") == "radian" else np.pi / 180.0
    for name, attrs in joints.items():
        if float(attrs["stiffness"] or 0) > 0 and name not in act and name not in free:
            # MuJoCo's springref: in the compiler's angle unit (degrees by default) for hinges;
            # Pinocchio's hinge coordinate is MuJoCo's qpos (its ref is folded into the placement)
            unit = per_unit if (attrs["type"] or "hinge") == "hinge" else 1.0
            springs[name] = float(attrs["springref"] or 0) * unit
    for n in free:
        if n not in joints:
            raise PkmError(f"free names unknown joint {brief(n)}")
        if not float(joints[n]["stiffness"] or 0) > 0 or n in act:
            raise PkmError(f"free names {brief(n)}, which is not an unactuated spring joint (stiffness > 0)")
    _check_actuated_names(model, act, (), source)
    if springs:
        q = pin.neutral(model)
        for n, v in springs.items():
            if model.existJointName(n) and model.joints[model.getJointId(n)].nq == 1:
                q[model.joints[model.getJointId(n)].idx_q] = v
        reduced = lock_joints(model, [n for n in springs if model.existJointName(n)], q)
        cms = _remap_constraints(model, reduced, cms)
        model = reduced
    _validate_model(model, source)
    extras = {t.get("name"): t.get("data", "") for t in root.iter("text") if t.get("name")}  # custom texts, unparsed
    pairs, types = (side.pairs, side.types) if side is not None else ((), ())
    spec = ClosureSpec(pairs, types, act, extras=MappingProxyType(extras), source=source)
    if pairs:
        cms += list(build_constraint_models(model, spec))
    for name in act:
        if find_frame(model, name) is None or not model.existJointName(name):
            raise ClosureSpecError(f"{source}: actuator on unknown joint {brief(name)}")
    return _checked(robot_class(model, cms, spec, xml, dirs, source))


def load(
    source, closures=None, package_dirs=None, *, actuated=None, free=(), robot_class=ClosedLoopRobot
) -> ClosedLoopRobot:
    """Load a robot from a URDF (path or text) or an MJCF file (``.xml``/``.mjcf``).

    See :func:`load_urdf` and :func:`load_mjcf`; ``actuated`` and ``free`` apply to MJCF only.

    Raises:
        PkmError: a flag that does not apply (``actuated``/``free`` with a URDF).
    """
    is_mjcf = (
        isinstance(source, (str, os.PathLike))
        and not (isinstance(source, str) and source.lstrip().startswith("<"))
        and Path(source).suffix.lower() in (".xml", ".mjcf")
    )
    if is_mjcf:
        return load_mjcf(source, closures, package_dirs, actuated=actuated, free=free, robot_class=robot_class)
    if actuated is not None or tuple(free):
        raise PkmError("actuated= and free= apply to MJCF files only (a URDF's actuators are the sidecar's name_mot)")
    return load_urdf(source, closures, package_dirs, robot_class=robot_class)
