"""The description of a loaded robot: any :class:`pkm.ClosedLoopRobot` as links, joints,
shapes and closures, so that the URDF and MJCF writers can write it.

Read from the robot's ``pin.Model`` (joint placements, kinds, axes, limits, inertias), its
visual geometry (Pinocchio's ``GeometryModel`` of the URDF or MJCF it was loaded from:
boxes, cylinders, spheres, capsules, meshes, with their colours) and its closure
constraint models (the frames they join, '3d' or '6d'):

- every body frame becomes a link (the body moved by a joint, or a link fixed to one:
  a fixed joint of the same name as Pinocchio's fixed-joint frame); operational frames
  (MJCF sites, frames added by hand) become links fixed to their body;
- a joint's placement is written relative to its parent link, its axis in the joint
  frame (read from the joint's motion subspace, so unaligned axes are kept);
- Pinocchio merges the inertia of fixed links into their joint's body: the merged
  inertia goes on that body, the fixed links get none;
- a closure's sides keep their frame names (the sidecar's) when the frames sit where the
  constraint model acts; otherwise fixed links ``closure<k>_a``/``closure<k>_b`` are added.

Lengths in m, angles in rad, masses in kg, inertias in kg m^2.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from pkm.core.home import home_values
from pkm.describe.description import Description, Joint, Link, Shape
from pkm.errors import DesignError, UnreachableError
from pkm.util.text import brief

__all__ = ["describe_robot", "visual_model"]

_REVOLUTE = ("RX", "RY", "RZ", "RevoluteUnaligned")
_CONTINUOUS = ("RUBX", "RUBY", "RUBZ", "RevoluteUnboundedUnaligned")
_PRISMATIC = ("PX", "PY", "PZ", "PrismaticUnaligned")


def visual_model(robot) -> pin.GeometryModel:
    """Pinocchio's visual geometry of a robot (from its URDF text or its MJCF file)."""
    if robot.source.endswith((".xml", ".mjcf")):
        return pin.buildGeomFromMJCF(robot.model, robot.source, pin.GeometryType.VISUAL)
    dirs = robot.package_dirs or None
    return pin.buildGeomFromUrdfString(robot.model, robot.urdf_xml, pin.GeometryType.VISUAL, package_dirs=dirs)


def _rpy(M: pin.SE3) -> tuple:
    return tuple(float(v) for v in pin.rpy.matrixToRpy(M.rotation))


def _xyz(M: pin.SE3) -> tuple:
    return tuple(float(v) for v in M.translation)


def _kind(jm) -> str:
    short = jm.shortname().replace("JointModel", "")
    if short in _REVOLUTE:
        return "revolute"
    if short in _CONTINUOUS:
        return "continuous"
    if short in _PRISMATIC:
        return "prismatic"
    if short == "Spherical":
        return "spherical"
    if short == "FreeFlyer":
        return "floating"
    raise DesignError(f"joint type {short} cannot be described (revolute, prismatic, ball and free joints can)")


def _axis(model: pin.Model, j: int, kind: str) -> tuple | None:
    """Unit axis of a 1-dof joint in its frame, from its motion subspace."""
    if kind not in ("revolute", "continuous", "prismatic"):
        return None
    jm = model.joints[j]
    jd = jm.createData()
    jm.calc(jd, pin.neutral(model))
    S = np.asarray(jd.S).reshape(6, -1)[:, 0]
    a = S[:3] if kind == "prismatic" else S[3:]
    a = a / np.linalg.norm(a)
    return tuple(float(round(v, 15)) + 0.0 for v in a)


def _limits(model: pin.Model, j: int, kind: str) -> tuple | None:
    if kind in ("fixed", "floating", "spherical"):
        return None
    jm = model.joints[j]
    i, k = jm.idx_q, jm.idx_v
    eff = float(model.effortLimit[k]) if k < len(model.effortLimit) else 0.0
    vel = float(model.velocityLimit[k]) if k < len(model.velocityLimit) else 0.0
    eff, vel = (x if math.isfinite(x) else 0.0 for x in (eff, vel))
    if kind == "continuous":
        return (-math.inf, math.inf, eff, vel)
    lo, hi = float(model.lowerPositionLimit[i]), float(model.upperPositionLimit[i])
    if lo == hi or not (math.isfinite(lo) and math.isfinite(hi)) or max(abs(lo), abs(hi)) > 1e300:
        lo, hi = -math.inf, math.inf
    return (lo, hi, eff, vel)


def _shape(obj, rel: pin.SE3) -> Shape | None:
    g = obj.geometry
    name = type(g).__name__
    rgba = tuple(float(c) for c in obj.meshColor) if obj.overrideMaterial else None
    xyz, rpy = _xyz(rel), _rpy(rel)
    if name == "Box":
        return Shape("box", xyz, rpy, tuple(float(2 * h) for h in g.halfSide), rgba=rgba)
    if name == "Cylinder":
        return Shape("cylinder", xyz, rpy, (float(g.radius), float(2 * g.halfLength)), rgba=rgba)
    if name == "Capsule":
        return Shape("capsule", xyz, rpy, (float(g.radius), float(2 * g.halfLength)), rgba=rgba)
    if name == "Sphere":
        return Shape("sphere", xyz, rpy, (float(g.radius),), rgba=rgba)
    path = str(obj.meshPath or "")
    if path and path.upper() not in ("BOX", "CYLINDER", "SPHERE", "CAPSULE", "NONE"):
        return Shape("mesh", xyz, rpy, tuple(float(s) for s in obj.meshScale), rgba=rgba, mesh=path)
    return None  # a shape no writer knows (cone, ellipsoid, plane...): left out


class _Builder:
    """Collects the links and joints of a robot's tree, parents before children."""

    def __init__(self, robot):
        self.robot = robot
        self.model = model = robot.model
        self.frames = list(model.frames)
        self.body_of: dict[int, str] = {}  # frame id -> link name (body frames and the links made)
        self.main: dict[int, tuple[str, pin.SE3]] = {}  # joint id -> (link, placement in the joint frame)
        self.links: dict[str, dict] = {}
        self.order: list = []  # ("link", name) / Joint
        self.placement: dict[str, tuple[int, pin.SE3]] = {}  # link -> (joint, placement in the joint frame)

    def _unique(self, name: str) -> str:
        base, k = name, 1
        while name in self.links:
            name, k = f"{base}_{k}", k + 1
        return name

    def add_link(self, name: str, joint: int, M: pin.SE3) -> str:
        name = self._unique(name)
        self.links[name] = {"shapes": [], "inertia": None}
        self.placement[name] = (joint, M)
        self.order.append(("link", name))
        return name

    def main_links(self) -> None:
        """The link each joint moves: its body frame at the joint frame, else one made for it."""
        model = self.model
        for j in range(model.njoints):
            pick = None
            for i, f in enumerate(self.frames):
                if f.type == pin.FrameType.BODY and f.parentJoint == j and f.placement.isIdentity(1e-12):
                    pf = self.frames[f.parentFrame] if 0 <= f.parentFrame < len(self.frames) else None
                    if j == 0 or (pf is not None and pf.type == pin.FrameType.JOINT and pf.parentJoint == j):
                        pick = i
                        break
            name = (
                self.frames[pick].name if pick is not None else ("world_body" if j == 0 else f"{model.names[j]}_body")
            )
            self.main[j] = (name, pin.SE3.Identity())
            if pick is not None:
                self.body_of[pick] = name

    def parent_link_of_joint(self, j: int) -> tuple[str, pin.SE3]:
        """(parent link, its placement in the parent joint's frame) of joint j."""
        jf = next((f for f in self.frames if f.type == pin.FrameType.JOINT and f.parentJoint == j), None)
        if jf is not None and jf.parentFrame in self.body_of:
            name = self.body_of[jf.parentFrame]
            if self.placement.get(name, (None,))[0] == self.model.parents[j]:
                return name, self.placement[name][1]
        name = self.main[self.model.parents[j]][0]
        return name, self.placement[name][1]

    def fixed_child(self, name: str, joint_name: str, parent: str, M_in_joint: pin.SE3, jid: int) -> str:
        """A link fixed to ``parent`` (both on joint ``jid``) at ``M_in_joint`` (joint frame)."""
        link = self.add_link(name, jid, M_in_joint)
        rel = self.placement[parent][1].actInv(M_in_joint)
        self.order.append(Joint(joint_name, "fixed", parent, link, _xyz(rel), _rpy(rel)))
        return link


def _tree(b: _Builder, desc_closures: list) -> None:
    model = b.model
    b.main_links()
    root = b.main[0][0]
    b.add_link(root, 0, pin.SE3.Identity())
    done = {0}

    def fixed_frames_on(j: int) -> None:
        """Body and operational frames on joint j other than its main link, parents first."""
        pending = [
            i
            for i, f in enumerate(b.frames)
            if f.parentJoint == j
            and f.type in (pin.FrameType.BODY, pin.FrameType.OP_FRAME)
            and i not in b.body_of
            and f.name != "universe"
        ]
        guard = 0
        while pending and guard < 10 * len(b.frames):
            guard += 1
            i = pending.pop(0)
            f = b.frames[i]
            # the parent link: the body frame before this frame's fixed-joint frame, else the main link
            parent = b.main[j][0]
            joint_name = f"{f.name}_fixed"
            pf = b.frames[f.parentFrame] if 0 <= f.parentFrame < len(b.frames) else None
            if pf is not None and pf.type == pin.FrameType.FIXED_JOINT and pf.parentJoint == j:
                joint_name = pf.name
                gp = pf.parentFrame
                if gp in b.body_of:
                    parent = b.body_of[gp]
                elif 0 <= gp < len(b.frames) and b.frames[gp].type == pin.FrameType.BODY and gp in pending:
                    pending.append(i)  # its parent link comes first
                    continue
            elif (
                pf is not None and pf.type == pin.FrameType.BODY and pf.parentJoint == j and f.parentFrame in b.body_of
            ):
                parent = b.body_of[f.parentFrame]
            b.body_of[i] = b.fixed_child(f.name, joint_name, parent, f.placement, j)

    fixed_frames_on(0)
    for j in range(1, model.njoints):
        jm = model.joints[j]
        kind = _kind(jm)
        if kind == "floating" and model.parents[j] != 0:
            raise DesignError(f"joint {brief(model.names[j])}: a free joint must be the root joint")
        parent, Mp = b.parent_link_of_joint(j)
        rel = Mp.actInv(model.jointPlacements[j])
        child = b.main[j][0]
        # write the joint before its child link (the URDF writer keeps this order)
        b.order.append(
            Joint(
                model.names[j],
                kind,
                parent,
                child,
                _xyz(rel),
                _rpy(rel),
                _axis(model, j, kind),
                _limits(model, j, kind),
            )
        )
        b.add_link(child, j, pin.SE3.Identity())
        done.add(j)
        fixed_frames_on(j)
    # closure sides: the named frames, or links made where the constraint acts
    spec_pairs = tuple(b.robot.spec.pairs) if b.robot.spec is not None else ()
    for k, cm in enumerate(b.robot.constraint_models):
        kind = "3d" if isinstance(cm, pin.PointAnchorConstraintModel) else "6d"
        names = []
        for side, (jid, M) in enumerate(((cm.joint1_id, cm.joint1_placement), (cm.joint2_id, cm.joint2_placement))):
            named = spec_pairs[k][side] if k < len(spec_pairs) else None
            fid = _frame_at(b, named, jid, M)
            if fid is not None and fid in b.body_of:
                names.append(b.body_of[fid])
                continue
            suffix = "ab"[side]
            names.append(
                b.fixed_child(f"closure{k + 1}_{suffix}", f"closure{k + 1}_{suffix}_fixed", b.main[jid][0], M, jid)
            )
        desc_closures.append((names[0], names[1], kind))


def _frame_at(b: _Builder, name, jid: int, M: pin.SE3) -> int | None:
    """Id of the frame ``name`` (body or operational) when it sits at (jid, M)."""
    if name is None:
        return None
    for i, f in enumerate(b.frames):
        if f.name == name and f.parentJoint == jid and f.placement.isApprox(M, 1e-12):
            if i in b.body_of:
                return i
            if f.type in (pin.FrameType.JOINT, pin.FrameType.FIXED_JOINT):
                # a joint frame: the link at the same place on the same joint, if any
                for k, g in enumerate(b.frames):
                    if k in b.body_of and g.parentJoint == jid and g.placement.isApprox(M, 1e-12):
                        return k
    return None


def _inertias(b: _Builder) -> None:
    for j in range(b.model.njoints):
        Y = b.model.inertias[j]
        name = b.main[j][0]
        if name in b.links and (Y.mass > 0 or np.abs(Y.inertia).max() > 0):
            b.links[name]["inertia"] = Y


def _shapes(b: _Builder) -> None:
    try:
        geom = visual_model(b.robot)
    except (RuntimeError, ValueError, OSError):  # meshes missing: the kinematics still describes
        return
    for obj in geom.geometryObjects:
        fid = obj.parentFrame
        link = b.body_of.get(fid) if 0 <= fid < len(b.frames) and b.frames[fid].parentJoint == obj.parentJoint else None
        if link is None:
            link = b.main[obj.parentJoint][0]
        M = b.placement[link][1].actInv(obj.placement)
        s = _shape(obj, M)
        if s is not None:
            b.links[link]["shapes"].append(s)


def describe_robot(robot, name: str | None = None) -> Description:
    """The description of a loaded robot (see the module docstring).

    Args:
        robot: A :class:`pkm.ClosedLoopRobot`.
        name: Robot name (default the robot's).

    Returns:
        A :class:`~pkm.describe.description.Description` with its closures, actuated joints
        and shapes, and the robot's default task (``robot.task``: its frame, reference and
        rows) and home actuator values (:func:`pkm.core.home.home_values`: the sidecar's
        ``home:``, an MJCF keyframe's, else the loader's); written by
        :func:`pkm.describe.urdf_gen.description_urdf_text` and
        :func:`pkm.describe.urdf_gen.description_sidecar_text`, it loads back with the same
        kinematics (frame placements at every configuration, closures, actuators), the same
        ``robot.task`` and the same home (:func:`pkm.describe.mjcf_gen.description_mjcf_text`
        writes the kinematics and the closed home as keyframe ``home``; MJCF has no place for
        the task).

    Raises:
        DesignError: a joint type no writer knows (a helical or a composite joint, say).
    """
    b = _Builder(robot)
    closures: list = []
    _tree(b, closures)
    _inertias(b)
    _shapes(b)
    elements: list = []
    for item in b.order:
        if isinstance(item, Joint):
            elements.append(item)
            continue
        info = b.links[item[1]]
        Y = info["inertia"]
        if Y is None:
            elements.append(Link(item[1], tuple(info["shapes"])))
        else:
            inertia = np.asarray(Y.inertia)
            elements.append(
                Link(
                    item[1],
                    tuple(info["shapes"]),
                    tuple(float(v) for v in Y.lever),
                    float(Y.mass),
                    (float(inertia[0, 0]), float(inertia[1, 1]), float(inertia[2, 2])),
                    (float(inertia[0, 1]), float(inertia[0, 2]), float(inertia[1, 2])),
                )
            )
    effector = getattr(robot, "effector", None)
    task = getattr(robot, "task", None)
    if effector is None and task is not None:
        effector = getattr(task, "frame", None)
    reference = getattr(task, "reference", None)
    rows = getattr(task, "axes", None)
    return Description(
        name or robot.name,
        None,
        tuple(elements),
        closure=closures[0][:2] if closures else (),
        closure_type=closures[0][2] if closures else "3d",
        actuated=tuple(robot.actuated),
        closures=tuple(closures),
        materials={},
        effector=effector if isinstance(effector, str) else None,
        reference=reference if isinstance(reference, str) else None,
        rows=tuple(rows) if rows is not None else None,
        home=tuple(float(v) for v in home_values(robot)),
        home_joints=_home_joints(robot),
    )


def _home_joints(robot) -> dict:
    """Joint name -> coordinates of the robot's home, as an MJCF keyframe holds them (hinges
    rad, slides m, balls the quaternion w, x, y, z): every joint of the closed home, or the
    actuated joints' home values alone when the robot does not close there; a floating base is
    left out (its pose is an input, never part of home)."""
    model = robot.model
    values = home_values(robot).tolist()
    try:
        q = robot.home
    except UnreachableError:
        return {n: (float(v),) for n, v in zip(robot.actuated, values, strict=True)}
    out: dict = {}
    for j in range(1, model.njoints):
        jm = model.joints[j]
        if robot.floating and j == 1:
            continue
        c = [float(x) for x in q[jm.idx_q : jm.idx_q + jm.nq]]
        if jm.nq == 2:  # continuous: (cos, sin)
            c = [math.atan2(c[1], c[0])]
        elif jm.nq == 4:  # ball: Pinocchio (x, y, z, w)
            c = [c[3], c[0], c[1], c[2]]
        out[model.names[j]] = tuple(c)
    for n, v in zip(robot.actuated, values, strict=True):
        out[n] = (float(v),)  # the home values exactly (the closure solve leaves them as they are)
    return out
