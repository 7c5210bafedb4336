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

import dataclasses
import difflib
import os
import warnings
from pathlib import Path
from types import MappingProxyType

import numpy as np
import pinocchio as pin

from pkm.core.conversions import apply_conversions
from pkm.core.robot import ClosedLoopRobot
from pkm.core.sidecar import ClosureSpec, build_constraint_models, parse_sidecar, sidecar_for
from pkm.core.xmlcheck import MAX_MOVABLE, check_mjcf, check_urdf, parse_xml
from pkm.errors import ClosureSpecError, PkmError, PkmWarning
from pkm.util.text import brief

__all__ = ["MAX_NV", "load", "load_mjcf", "load_urdf", "package_dirs_list"]

#: Most joints and velocity coordinates of a loaded model (after conversions), checked
#: before any ``createData`` (see :data:`pkm.core.xmlcheck.MAX_MOVABLE`).
MAX_NV = MAX_MOVABLE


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
    from pkm.util.files import read_text_bounded

    return read_text_bounded(path, xmlcheck.MAX_XML_BYTES, kind, ClosureSpecError)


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
    """Actuated joints must be 1-dof (nq = nv = 1), and, measured at a closed
    configuration, no more actuators than the closed mechanism's degrees of freedom."""
    m = robot.model
    for name in robot.actuated:
        jm = m.joints[m.getJointId(name)]
        if jm.nq != 1 or jm.nv != 1:
            raise ClosureSpecError(
                f"{robot.source}: actuated joint {brief(name)} is a {jm.shortname()} (nq={jm.nq}, nv={jm.nv}); "
                "pkm-kinematics drives 1-dof prismatic or revolute joints only"
            )
    if robot.constraint_models and robot.mobility_info.closed and len(robot.actuated) > robot.mobility:
        raise ClosureSpecError(
            f"{robot.source}: name_mot lists {len(robot.actuated)} actuated joint(s) but the closed-loop "
            f"mechanism has {robot.mobility} degree(s) of freedom; the actuators cannot all be independent"
        )
    return robot


def _closest(name: str, model: pin.Model) -> str:
    """``'name'`` and the closest joint names of the model (for messages)."""
    names = [n for n in model.names[1:]] + [f.name for f in model.frames if f.type == pin.FrameType.FIXED_JOINT]
    near = difflib.get_close_matches(name, names, n=3, cutoff=0.5)
    return brief(name) + (f" (closest joints: {', '.join(brief(n, 60) for n in near)})" if near else "")


def _check_freed(robot: ClosedLoopRobot, free, springs) -> None:
    """Every joint of ``free`` must mean something: an MJCF spring left free (``springs``),
    or a joint that a motion no actuator drives moves (:attr:`Mobility.undriven`; every
    passive joint of a robot without closures). Not checked when the loops did not close
    at load (the undriven motions are not known then).

    Raises:
        PkmError: names the first joint of ``free`` the actuators and loops determine.
    """
    info = robot.mobility_info
    if not robot.constraint_models or not info.closed:
        return
    for n in free:
        if n in springs or n in info.undriven:
            continue
        if n in info.idle_joints:
            why = "a joint of an idle motion (it moves no frame; resolved by minimum norm, free= does not apply)"
        elif info.undriven:
            why = "a joint the actuators and loop closures determine; the motions no actuator drives move " + ", ".join(
                brief(u, 60) for u in info.undriven[:12]
            )
        else:
            why = "a joint the actuators and loop closures determine: every motion of this robot is driven"
        raise PkmError(
            f"{robot.source}: free names {brief(n)}, {why}; free= names MJCF spring joints or joints no actuator drives"
        )


def _build(robot_class, free, *args, springs=()) -> ClosedLoopRobot:
    """``robot_class(*args)``, checked (``free`` by :func:`_check_freed`, ``springs``: the
    MJCF springs it leaves free); the undriven-motion warning is dropped when every joint
    it names is in ``free`` (the user said they are free)."""
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        robot = _checked(robot_class(*args))
    _check_freed(robot, free, set(springs))
    free = set(free)
    for w in seen:
        undriven = robot.mobility_info.undriven
        if (
            issubclass(w.category, PkmWarning)
            and "not driven by any actuator" in str(w.message)
            and undriven
            and set(undriven) <= free
        ):
            continue
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return robot


def _names(value, what: str) -> tuple:
    """A sequence of joint names (``actuated=``, ``free=``) as a tuple.

    Raises:
        PkmError: a string, a non-iterable (None, a number), entries that are not strings,
            or a name listed twice (named).
    """
    try:
        items = tuple(value) if not isinstance(value, (str, bytes)) else None
    except TypeError:
        items = None
    if items is None or not all(isinstance(a, str) for a in items):
        raise PkmError(f"{what} must be a list of joint names, got {brief(value)}")
    seen: set[str] = set()
    for a in items:
        if a in seen:
            raise PkmError(f"{what} lists joint {brief(a)} twice")
        seen.add(a)
    return items


def _check_free(model: pin.Model, spec: ClosureSpec | None, free, source: str) -> tuple:
    free = _names(free, "free")
    act = set(spec.actuated) if spec is not None else set()
    for n in free:
        if not model.existJointName(n) or n == "universe":
            raise PkmError(f"free names unknown joint {_closest(n, model)}")
        if n in act:
            raise PkmError(f"free names {brief(n)}, an actuated joint")
    return tuple(free)


def _misnamed_sidecar(path: Path) -> None:
    """Refuse a URDF without a sidecar of the right name when a closure sidecar of another
    name lies beside it (``X.closure.yaml``, ``X.closures.yml``, ...)."""
    stem, folder = path.stem, path.parent
    try:
        entries = sorted(folder.iterdir())[:1000]
    except OSError:
        return
    # sidecars of the folder's other URDFs (Y.closures.yaml beside Y.urdf) are theirs, not misnamed
    others = [f.stem.lower() for f in entries if f.suffix.lower() == ".urdf" and f.name != path.name]
    for f in entries:
        low = f.name.lower()
        if f.suffix.lower() not in (".yaml", ".yml") or not (low.startswith(stem.lower()) or "closure" in low):
            continue
        if any(
            low.startswith(o) and len(o) > len(stem) or not low.startswith(stem.lower()) and low.startswith(o)
            for o in others
        ):
            continue
        try:
            if not f.is_file() or f.stat().st_size > 1_000_000 or "closed_loop" not in f.read_text("utf-8", "replace"):
                continue
        except OSError:
            continue
        raise ClosureSpecError(
            f"{path}: no closure sidecar found, but found {f.name}; sidecars are named {stem}.closures.yaml or "
            f"{stem}.yaml (robot.yaml beside robot.urdf), or pass closures="
        )


def _spec_of(closures, source_path: Path | None) -> ClosureSpec | None:
    """The closure spec from the ``closures`` argument, or the sidecar beside the file."""
    if closures is None:
        side = sidecar_for(source_path) if source_path is not None else None
        if side is None and source_path is not None:
            _misnamed_sidecar(source_path)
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
            raise ClosureSpecError(f"{source}: name_mot names unknown joint {_closest(j, model)}")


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


def load_urdf(
    urdf, closures=None, package_dirs=None, *, actuated=None, free=(), robot_class=ClosedLoopRobot
) -> ClosedLoopRobot:
    """Load a URDF (path or text) with its loop closures.

    Args:
        urdf: Path to a ``.urdf`` file, or URDF text (starting with ``<``).
        closures: Closure sidecar (path, YAML text, mapping or ClosureSpec). Default:
            ``X.closures.yaml``, else ``X.yaml``, beside ``X.urdf``; without one the
            robot is serial and every movable joint is actuated.
        package_dirs: Mesh search folder(s) (str/PathLike or a list); default the
            URDF's folder. Kinematics never reads the meshes.
        actuated: Actuated joint names replacing the sidecar's ``name_mot`` (None: keep it).
        free: Joints the user knows no actuator drives: no warning about undriven
            motions when they are the only joints those move. Each must be moved by a
            motion no actuator drives (or, without closures, be passive): a joint the
            actuators and loops determine (any passive joint of a fully driven robot)
            is refused, so is a name listed twice.
        robot_class: The robot class to build (a layer above may pass a subclass).

    Returns:
        The robot.

    Raises:
        PkmError: missing file, bad ``package_dirs``, bad ``actuated`` or ``free``
            (a name listed twice, unknown, or a joint ``free`` cannot apply to).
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
    return build_from_urdf(xml, source, spec, dirs, robot_class=robot_class, actuated=actuated, free=free)


def build_from_urdf(
    xml: str,
    source: str,
    spec: ClosureSpec | None,
    package_dirs=None,
    *,
    robot_class=ClosedLoopRobot,
    actuated=None,
    free=(),
) -> ClosedLoopRobot:
    """The robot of URDF text and a parsed spec (see :func:`load_urdf`)."""
    if actuated is not None:
        actuated = _names(actuated, "actuated")
        spec = (
            dataclasses.replace(spec, actuated=tuple(actuated))
            if spec is not None
            else ClosureSpec((), (), tuple(actuated), source=source)
        )
    facts = check_urdf(parse_xml(xml, source), source)
    try:
        model = pin.buildModelFromXML(xml)
    except (RuntimeError, ValueError, TypeError) as exc:
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise ClosureSpecError(f"{source}: Pinocchio cannot parse this URDF: {brief(first, 200)}") from None
    if spec is not None:
        for i, n in enumerate(spec.joint_names):
            fixed_frame = any(f.name == n and f.type == pin.FrameType.FIXED_JOINT for f in model.frames)
            if (not model.existJointName(n) or n == "universe") and not fixed_frame:
                raise ClosureSpecError(f"{spec.source}: joint_name[{i}] names unknown joint {_closest(n, model)}")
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
    free = _check_free(model, spec, free, source)
    return _build(robot_class, free, model, cms, spec, xml, package_dirs_list(package_dirs), source)


def load_mjcf(
    path, closures=None, package_dirs=None, *, actuated=None, free=(), robot_class=ClosedLoopRobot
) -> ClosedLoopRobot:
    """Load an MJCF file as MuJoCo reads it (:mod:`pkm.core.mjcf`): closures from its
    ``<equality>`` (``<connect>``, ``<weld>``), actuated joints from its ``<actuator>``.

    Args:
        path: The ``.xml`` file.
        closures: Optional sidecar: its ``name_mot`` gives the actuated joints when the
            file has no ``<actuator>``; its ``closed_loop`` pairs add closures.
        package_dirs: Mesh search folder(s) (default the file's folder).
        actuated: Actuated joint names; they replace the file's ``<actuator>`` joints.
        free: Unactuated joints to leave free: springs (joints with stiffness; the other
            springs are held (locked) at their reference ``springref``, MuJoCo's compiled
            ``qpos_spring``: rad for hinges, m for slides), or joints no actuator drives
            (no warning about them); any other joint is refused (see :func:`load_urdf`).
        robot_class: The robot class to build.

    Returns:
        The robot; ``spec.extras`` holds the ``<custom><text>`` entries (name -> data).

    Raises:
        PkmError: missing file, MuJoCo not installed (extra ``[mjcf]``), a bad ``free``.
        ClosureSpecError: malformed or unsupported MJCF (MuJoCo's compile error, an
            equality coupling, a spring held outside its range; element named).
    """
    from pkm.core import mjcf

    if not isinstance(path, (str, os.PathLike)):
        raise PkmError(f"expected an MJCF path, got {type(path).__name__}")
    path, source, xml = _read_file(path, "MJCF")
    dirs = package_dirs_list(package_dirs) or [str(path.resolve().parent)]
    root = parse_xml(xml, source)
    check_mjcf(root, source)
    if actuated is not None:
        actuated = _names(actuated, "actuated")
    free = _names(free, "free")
    side = _spec_of(closures, None) if closures is not None else None
    compiled = mjcf.compile_mjcf(path, source)
    if compiled.njnt > MAX_NV or compiled.nv > MAX_NV:
        raise ClosureSpecError(f"{source}: {compiled.njnt} joints, nv = {compiled.nv}; at most {MAX_NV} are supported")
    given = tuple(actuated) if actuated is not None else None
    if given is None and side is not None and side.actuated:
        if compiled.nu:
            raise PkmError(
                f"{source}: the file names its actuators in <actuator>; do not pass name_mot (use actuated=)"
            )
        given = side.actuated
    built = mjcf.build_model(compiled, source, actuated=given, free=free)
    model, cms = built.model, list(built.constraint_models)
    act = built.actuated
    if not act and not cms and not (side and side.pairs):
        act = tuple(model.names[j] for j in range(1, model.njoints) if model.joints[j].nv == 1)
    if not act:
        raise ClosureSpecError(
            f"{source}: a closed-loop MJCF needs actuated joints: <actuator> elements, a sidecar name_mot, or actuated="
        )
    for name in act:
        if name in built.springs:
            continue
        if not model.existJointName(name) or name == "universe":
            raise ClosureSpecError(f"{source}: actuator on unknown joint {_closest(name, model)}")
    _validate_model(model, source)
    extras = dict(built.texts)  # custom texts, unparsed (the paper layer reads its pkm_design there)
    pairs, types = (side.pairs, side.types) if side is not None else ((), ())
    home = side.home if side is not None else None
    if home is None:
        home = _keyframe_home(compiled, built, model, act, source)
    spec = ClosureSpec(
        pairs,
        types,
        act,
        extras=MappingProxyType(extras),
        source=source,
        effector=side.effector if side is not None else None,
        reference=side.reference if side is not None else None,
        home=home,
        rows=side.rows if side is not None else None,
    )
    if pairs:
        cms += list(build_constraint_models(model, spec))
    try:
        return _build(robot_class, free, model, cms, spec, xml, dirs, source, springs=built.freed)
    except ClosureSpecError as exc:
        if not built.springs:
            raise
        held = ", ".join(
            f"{n} at {v * (180 / np.pi if hinge else 1):.6g} {'deg' if hinge else 'm'}"
            + (
                f" (range [{lo * (180 / np.pi if hinge else 1):.6g}, {hi * (180 / np.pi if hinge else 1):.6g}])"
                if np.isfinite(lo) and np.isfinite(hi)
                else ""
            )
            for n, (v, lo, hi, hinge) in list(built.springs.items())[:8]
            if np.ndim(v) == 0
        )
        raise ClosureSpecError(
            f"{exc}; {len(built.springs)} spring joint(s) of this file are held at their springref: "
            f"{held or ', '.join(built.springs)} (free=[...] / --free leaves them free)"
        ) from None


def _keyframe_home(compiled, built, model: pin.Model, act, source: str) -> tuple | None:
    """The actuator values of the MJCF's compiled keyframe ``home`` (MuJoCo's reading of it),
    or None; a key with values that are not finite or outside the joint limits is ignored,
    with a warning saying so."""
    from pkm.core import mjcf

    values = mjcf.keyframe_home(compiled, built, act)
    if values is None:
        return None
    for name, v in zip(act, values.tolist(), strict=True):
        i = model.joints[model.getJointId(name)].idx_q
        lo, hi = float(model.lowerPositionLimit[i]), float(model.upperPositionLimit[i])
        if not (np.isfinite(v) and lo - 1e-12 <= v <= hi + 1e-12):
            warnings.warn(
                f"{source}: keyframe 'home' ignored: its value {v:.6g} of '{name}' is not finite or outside "
                f"[{lo:.6g}, {hi:.6g}]",
                PkmWarning,
                stacklevel=4,
            )
            return None
    return tuple(values.tolist())


def load(
    source, closures=None, package_dirs=None, *, actuated=None, free=(), robot_class=ClosedLoopRobot
) -> ClosedLoopRobot:
    """Load a robot from a URDF (path or text) or an MJCF file (``.xml``/``.mjcf``).

    See :func:`load_urdf` and :func:`load_mjcf`. ``actuated`` replaces the actuated
    joints (the sidecar's ``name_mot``, the MJCF's ``<actuator>``); ``free`` names joints
    to leave free (MJCF springs; joints no actuator drives, without a warning).
    """
    is_mjcf = (
        isinstance(source, (str, os.PathLike))
        and not (isinstance(source, str) and source.lstrip().startswith("<"))
        and Path(source).suffix.lower() in (".xml", ".mjcf")
    )
    if is_mjcf:
        return load_mjcf(source, closures, package_dirs, actuated=actuated, free=free, robot_class=robot_class)
    return load_urdf(source, closures, package_dirs, actuated=actuated, free=free, robot_class=robot_class)
