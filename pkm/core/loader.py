"""``pkm.load``: a URDF (+ closure sidecar) as a :class:`ClosedLoopRobot`."""

from __future__ import annotations

import os
from pathlib import Path

import pinocchio as pin

from pkm.describe.assets import asset_path
from pkm.core.sidecar import ClosureSpec, build_constraint_models, parse_sidecar, sidecar_for
from pkm.paper.design import Design
from pkm.errors import ClosureSpecError, PkmError
from pkm.describe.fivebar import FIVEBAR_NAME
from pkm.core.robot import ClosedLoopRobot
from pkm.describe.urdf_gen import ASSET_NAMES, design_for_asset, sidecar_text, urdf_text

__all__ = ["load", "load_design"]

_DESIGN_KEYS = ("gamma1_deg", "theta1_deg", "length", "rho_limits")


def _validate_model(model: pin.Model, source: str) -> None:
    """Reject what Pinocchio accepts but no mechanism has: NaN placements, lower > upper
    limits, negative or non-finite masses, zero joint axes."""
    import numpy as np

    for j in range(1, model.njoints):
        name = model.names[j]
        if not np.all(np.isfinite(model.jointPlacements[j].homogeneous)):
            raise ClosureSpecError(f"{source}: joint '{name}' has a non-finite placement")
        jm = model.joints[j]
        for i in range(jm.idx_q, jm.idx_q + jm.nq):
            lo, hi = model.lowerPositionLimit[i], model.upperPositionLimit[i]
            if np.isnan(lo) or np.isnan(hi) or lo > hi:
                raise ClosureSpecError(f"{source}: joint '{name}' has lower limit {lo} above upper limit {hi}")
        I = model.inertias[j]
        if not (np.isfinite(I.mass) and I.mass >= 0 and np.all(np.isfinite(I.inertia))):
            raise ClosureSpecError(f"{source}: the body of joint '{name}' has mass {I.mass} (must be finite, >= 0)")
    for f in model.frames:
        if not np.all(np.isfinite(f.placement.homogeneous)):
            raise ClosureSpecError(f"{source}: frame '{f.name}' has a non-finite placement")
    if model.nv:
        data = model.createData()
        pin.computeJointJacobians(model, data, pin.neutral(model))
        dead = np.flatnonzero(np.abs(data.J).max(axis=0) == 0)
        if dead.size:
            j = next(k for k in range(1, model.njoints) if model.joints[k].idx_v <= dead[0] < model.joints[k].idx_v + model.joints[k].nv)
            raise ClosureSpecError(f"{source}: joint '{model.names[j]}' has a zero axis")


def _build(urdf_xml: str, source: str, spec: ClosureSpec | None, package_dirs) -> ClosedLoopRobot:
    try:
        model = pin.buildModelFromXML(urdf_xml)
    except (RuntimeError, ValueError, TypeError) as exc:
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise ClosureSpecError(f"{source}: Pinocchio cannot parse this URDF: {first}") from None
    _validate_model(model, source)
    cms = build_constraint_models(model, spec) if spec is not None else ()
    return _checked(ClosedLoopRobot(model, cms, spec, urdf_xml, package_dirs, source))


def _checked(robot: ClosedLoopRobot) -> ClosedLoopRobot:
    """Actuated joints must be 1-dof (nq = nv = 1), and a closed-loop robot must be exactly
    actuated: as many actuators as degrees of freedom."""
    m = robot.model
    for name in robot.actuated:
        jm = m.joints[m.getJointId(name)]
        if jm.nq != 1 or jm.nv != 1:
            raise ClosureSpecError(
                f"{robot.source}: actuated joint '{name}' is a {jm.shortname()} (nq={jm.nq}, nv={jm.nv}); "
                "pkm-kinematics drives 1-dof prismatic or bounded revolute joints only"
            )
    if robot.constraint_models and len(robot.actuated) > robot.mobility:
        raise ClosureSpecError(
            f"{robot.source}: name_mot lists {len(robot.actuated)} actuated joint(s) but the closed-loop "
            f"mechanism has {robot.mobility} degree(s) of freedom; forward kinematics would not be unique"
        )
    return robot


def _load_mjcf(path: Path, package_dirs) -> ClosedLoopRobot:
    """An MJCF file: closures from its <equality> (Pinocchio's parser), actuated joints
    from its <actuator> elements in order, the design from <custom><text name="pkm_design">."""
    import json
    import xml.etree.ElementTree as ET

    try:
        xml = path.read_text(encoding="utf-8")
        root = ET.fromstring(xml)
    except (OSError, UnicodeDecodeError, ET.ParseError) as exc:
        raise ClosureSpecError(f"{path}: cannot read MJCF: {exc}") from None
    try:
        model, points, frames = pin.buildModelAndConstraintsFromMJCF(str(path))
    except (RuntimeError, ValueError, TypeError) as exc:
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise ClosureSpecError(f"{path}: Pinocchio cannot parse this MJCF: {first}") from None
    _validate_model(model, str(path))
    act = tuple(a.get("joint") for a in root.iter() if a.get("joint") and a.tag in
                ("position", "motor", "velocity", "general", "intvelocity", "damper"))
    design = None
    for t in root.iter("text"):
        if t.get("name") == "pkm_design":
            try:
                design = Design.from_dict(json.loads(t.get("data", "")))
            except (ValueError, PkmError) as exc:
                raise ClosureSpecError(f"{path}: custom text pkm_design: {exc}") from None
    if not act:
        act = tuple(model.names[j] for j in range(1, model.njoints) if model.joints[j].nv > 0) if not (
            len(points) or len(frames)) else ()
    if not act:
        raise ClosureSpecError(f"{path}: a closed-loop MJCF needs <actuator> elements naming the actuated joints")
    spec = ClosureSpec((), (), act, design, str(path))
    for j in act:
        if not model.existJointName(j):
            raise ClosureSpecError(f"{path}: actuator on unknown joint '{j}'")
    return _checked(ClosedLoopRobot(model, list(points) + list(frames), spec, xml, package_dirs, str(path)))


def load_design(design: Design) -> ClosedLoopRobot:
    """The paper's machine for any design, generated in memory (no files written)."""
    xml = urdf_text(design)
    spec = parse_sidecar(sidecar_text(design), source=f"<generated {design.as_dict()}>")
    return _build(xml, f"<generated {xml.splitlines()[5].strip()}>", spec, None)


def load(name_or_urdf_path, closures=None, package_dirs=None, **design) -> ClosedLoopRobot:
    """Load a robot with its loop closures.

    Args:
        name_or_urdf_path: A bundled asset name (``"assisted_pkm"``,
            ``"orthoglide_2dof"``, ``"fivebar"``), a path to a URDF file, or a
            path to an MJCF file (``.xml``: closures from its ``<equality>``,
            actuated joints from its ``<actuator>`` elements).
        closures: A closure sidecar (path, YAML text or mapping). Default: the
            ``X.closures.yaml`` beside ``X.urdf``; without one the robot is
            serial and every movable joint is actuated.
        package_dirs: Folders to resolve mesh paths (kept for viewers).
        **design: For a bundled asset, design parameters that regenerate it
            in memory: ``gamma1_deg``, ``theta1_deg`` (deg), ``length`` (m),
            ``rho_limits`` (((lo, hi),) * 3, m).

    Returns:
        A :class:`ClosedLoopRobot`.

    Raises:
        PkmError: unknown asset or missing file; DesignError for a bad design;
            ClosureSpecError for a malformed URDF or sidecar (file named).

    Example:
        >>> robot = pkm.load("assisted_pkm", gamma1_deg=60, theta1_deg=30)
        >>> q = robot.forward([0.5774, 0.5774, 0.0])
    """
    unknown = set(design) - set(_DESIGN_KEYS)
    if unknown:
        raise PkmError(f"unknown design option(s) {sorted(unknown)}; allowed: {', '.join(_DESIGN_KEYS)}")
    if isinstance(name_or_urdf_path, str) and name_or_urdf_path == FIVEBAR_NAME:
        if design:
            raise PkmError("design parameters apply only to " + ", ".join(ASSET_NAMES))
        path = asset_path(FIVEBAR_NAME)
    elif isinstance(name_or_urdf_path, str) and name_or_urdf_path in ASSET_NAMES:
        name = name_or_urdf_path
        if design:
            base = design_for_asset(name)
            d = Design.from_degrees(
                design.get("gamma1_deg", base.gamma1_deg),
                design.get("theta1_deg", base.theta1_deg),
                design.get("length", base.length),
                design.get("rho_limits", base.rho_limits),
                table=base.table,
            )
            if closures is not None:
                raise PkmError("give either design parameters or a closure sidecar, not both")
            return load_design(d)
        path = asset_path(name)
    else:
        if design:
            raise PkmError("design parameters apply only to the bundled assets " + ", ".join(ASSET_NAMES))
        if isinstance(name_or_urdf_path, str) and "/" not in name_or_urdf_path and not name_or_urdf_path.endswith(
                (".urdf", ".xml")):
            raise PkmError(f"unknown asset '{name_or_urdf_path}'; bundled: {', '.join((*ASSET_NAMES, FIVEBAR_NAME))}")
        if not isinstance(name_or_urdf_path, (str, os.PathLike)):
            raise PkmError(f"expected an asset name or a URDF path, got {name_or_urdf_path!r}")
        path = Path(name_or_urdf_path)
        if not path.is_file():
            raise PkmError(
                f"no URDF file at '{path}' and no bundled asset of that name (bundled: {', '.join(ASSET_NAMES)})"
            )
    if path.suffix.lower() == ".xml":
        if closures is not None:
            raise PkmError("an MJCF file carries its own closures: do not pass a sidecar")
        return _load_mjcf(path, package_dirs)
    try:
        xml = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ClosureSpecError(f"{path}: cannot read URDF: {exc}") from None
    if closures is None:
        side = sidecar_for(path)
        spec = parse_sidecar(side) if side is not None else None
    elif isinstance(closures, (dict, ClosureSpec)):
        spec = closures if isinstance(closures, ClosureSpec) else parse_sidecar(closures)
    elif isinstance(closures, (str, os.PathLike)):
        p = Path(closures)
        if isinstance(closures, str) and "\n" in closures:
            spec = parse_sidecar(closures, "<text>")
        elif not p.is_file():
            raise ClosureSpecError(f"closure sidecar '{p}' does not exist")
        else:
            spec = parse_sidecar(p)
    else:
        raise ClosureSpecError(f"closures must be a path, YAML text or mapping, got {type(closures).__name__}")
    return _build(xml, str(path), spec, package_dirs)
