"""Joint conversions of the closure format (``joint_name`` / ``joint_type``).

URDF has no ball or universal joint, so the community's files name joints to
convert at load time:

- ``SPHERICAL``: a ball joint (``JointModelSpherical``, nq = 4, nv = 3) replaces the
  named joint at its placement;
- ``UJOINT_ab`` (a, b in X, Y, Z, a != b): two revolutes at the joint's placement,
  about its axis a then about axis b of the first; the second keeps the joint's
  name and carries its body, children and frames; the first is ``<name>_<a>``;
- ``FIXED``: the joint is locked at 0; its frame stays, as a fixed-joint frame.

Every frame (links, joints, ``closedloop*`` frames) keeps its name, parent body and
placement, so the placement of every frame at a configuration is unchanged when the
converted joints are at the matching value (a ball joint at the rotation of the
revolute it replaces, say).
"""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin

from pkm.errors import ClosureSpecError, PkmWarning
from pkm.util.text import brief

__all__ = ["apply_conversions", "convert_joints", "lock_joints"]

#: Per-coordinate model arrays copied for unconverted joints (the first three are q-sized, the others v-sized).
_ARRAYS = (
    "lowerPositionLimit",
    "upperPositionLimit",
    "positionLimitMargin",
    "lowerEffortLimit",
    "upperEffortLimit",
    "lowerVelocityLimit",
    "upperVelocityLimit",
    "lowerDryFrictionLimit",
    "upperDryFrictionLimit",
    "armature",
    "damping",
    "rotorInertia",
    "rotorGearRatio",
)
_Q_SIZED = ("lowerPositionLimit", "upperPositionLimit", "positionLimitMargin")


def _copy_limits(src: pin.Model, dst: pin.Model, pairs, converted) -> None:
    """Copy per-coordinate arrays of the joints copied unchanged (``pairs`` of old, new
    joint ids); the converted joints (new ids) get position limits -inf/+inf (no limit)."""
    for attr in _ARRAYS:
        a, b = np.array(getattr(src, attr)), np.array(getattr(dst, attr))
        on_q = attr in _Q_SIZED
        for js, jd in pairs:
            ms, md = src.joints[js], dst.joints[jd]
            if on_q:
                b[md.idx_q : md.idx_q + md.nq] = a[ms.idx_q : ms.idx_q + ms.nq]
            else:
                b[md.idx_v : md.idx_v + md.nv] = a[ms.idx_v : ms.idx_v + ms.nv]
        if attr in ("lowerPositionLimit", "upperPositionLimit"):
            for jd in converted:
                md = dst.joints[jd]
                b[md.idx_q : md.idx_q + md.nq] = -np.inf if attr.startswith("lower") else np.inf
        setattr(dst, attr, b)


def lock_joints(model: pin.Model, names, q_ref=None) -> pin.Model:
    """A copy of ``model`` with the named joints locked at ``q_ref`` (default: the neutral
    configuration, 0 for revolute and prismatic joints); see :func:`convert_joints`.

    Args:
        model: The open-tree model.
        names: Joint names to lock (each in the model).
        q_ref: Configuration (nq,) giving the locked values.

    Returns:
        A new model (``model`` itself when ``names`` is empty).
    """
    return convert_joints(model, {n: "FIXED" for n in names}, q_ref)


def convert_joints(model: pin.Model, kinds: dict[str, str], q_ref=None) -> pin.Model:
    """A copy of ``model`` with the named joints replaced by ball joints (``"SPHERICAL"``),
    U-joints (``"UJOINT_ab"``) or locked (``"FIXED"``, at their value in ``q_ref``,
    default neutral); other joints are copied unchanged.

    (``pin.buildReducedModel`` is not used: it refuses models where a body and a joint
    share a name, as MJCF files often do.)

    Args:
        model: The open-tree model.
        kinds: Joint name -> conversion (names in the model).
        q_ref: Configuration of ``model`` giving the locked values.

    Returns:
        A new model; frames keep their names, parent bodies and placements; a locked
        joint's own frame becomes a fixed-joint frame.
    """
    if not kinds:
        return model
    q_ref = pin.neutral(model) if q_ref is None else np.asarray(q_ref, dtype=float)
    new = pin.Model()
    new.name = model.name
    new.gravity = model.gravity
    # old joint id -> (new joint id, placement of the old joint frame in the new joint frame)
    where = {0: (0, pin.SE3.Identity())}
    same = []  # (old joint, new joint) copied unchanged
    extra_frames = []  # joint frames of the first revolute of each U-joint
    converted = []  # new ids of the joints that replace converted ones
    locked = set()
    for j in range(1, model.njoints):
        name = model.names[j]
        parent, pre = where[model.parents[j]]
        M = pre * model.jointPlacements[j]
        kind = kinds.get(name)
        if kind == "FIXED":
            jm = model.joints[j]
            jd = jm.createData()
            jm.calc(jd, q_ref)
            where[j] = (parent, M * pin.SE3(jd.M))
            new.appendBodyToJoint(parent, model.inertias[j], where[j][1])
            locked.add(j)
            continue
        if kind == "SPHERICAL":
            nj = new.addJoint(parent, pin.JointModelSpherical(), M, name)
            converted.append(nj)
        elif kind is not None and kind.startswith("UJOINT_"):
            a, b = kind[7], kind[8]
            first = f"{name}_{a}"
            j1 = new.addJoint(parent, getattr(pin, f"JointModelR{a}")(), M, first)
            nj = new.addJoint(j1, getattr(pin, f"JointModelR{b}")(), pin.SE3.Identity(), name)
            extra_frames.append((first, j1, name))
            converted += [j1, nj]
        else:
            nj = new.addJoint(parent, model.joints[j], M, name)
            same.append((j, nj))
        new.appendBodyToJoint(nj, model.inertias[j], pin.SE3.Identity())
        where[j] = (nj, pin.SE3.Identity())
    _copy_limits(model, new, same, converted)
    for f in list(model.frames)[1:]:  # frame 0 is the universe, already in new
        nj, pre = where[f.parentJoint]
        kind = f.type
        if f.parentJoint in locked and kind == pin.FrameType.JOINT and f.name == model.names[f.parentJoint]:
            kind = pin.FrameType.FIXED_JOINT
        new.addFrame(pin.Frame(f.name, nj, f.parentFrame, pre * f.placement, kind, f.inertia), False)
    for first, j1, name in extra_frames:  # appended last: the other frame ids stay as they were
        own = [f for f in new.frames if f.name == name and f.type == pin.FrameType.JOINT]
        parent_frame = own[0].parentFrame if own else 0
        new.addFrame(pin.Frame(first, j1, parent_frame, pin.SE3.Identity(), pin.FrameType.JOINT), False)
    return new


def apply_conversions(model: pin.Model, names, kinds, source: str = "<sidecar>") -> pin.Model:
    """Apply the sidecar's ``joint_name`` / ``joint_type`` conversions to ``model``.

    A name that is not a movable joint of the model is skipped with a
    :class:`~pkm.errors.PkmWarning` naming it (``FIXED`` on a URDF fixed joint is
    already satisfied and skipped silently).

    Args:
        model: The open-tree model from the URDF.
        names: Joint names (``joint_name``).
        kinds: Conversions (``joint_type``, upper case), same length.
        source: For messages.

    Returns:
        The converted model (``model`` itself when there is nothing to convert).

    Raises:
        ClosureSpecError: a SPHERICAL or UJOINT conversion of a joint that is not a
            1-dof joint, or of a URDF fixed joint.
    """
    fixed, other, missing = [], {}, []
    for name, kind in zip(names, kinds, strict=False):
        if not model.existJointName(name) or name == "universe":
            fid = [f for f in model.frames if f.name == name and f.type == pin.FrameType.FIXED_JOINT]
            if fid and kind == "FIXED":
                continue
            if fid:
                raise ClosureSpecError(
                    f"{source}: joint {brief(name)} is a fixed joint in the URDF; cannot make it {kind}"
                )
            missing.append(name)
            continue
        jm = model.joints[model.getJointId(name)]
        if kind != "FIXED" and (jm.nq != 1 or jm.nv != 1):
            raise ClosureSpecError(
                f"{source}: joint {brief(name)} is a {jm.shortname()}; only 1-dof joints convert to {kind}"
            )
        if kind == "FIXED":
            fixed.append(name)
        else:
            other[name] = kind
    if missing:
        shown = ", ".join(brief(n, 60) for n in missing[:5]) + (" ..." if len(missing) > 5 else "")
        warnings.warn(
            f"{source}: joint_name lists {len(missing)} joint(s) not in the URDF, ignored: {shown}",
            PkmWarning,
            stacklevel=3,
        )
    return convert_joints(model, {**other, **{n: "FIXED" for n in fixed}})
