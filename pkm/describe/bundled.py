"""``pkm.load`` and ``pkm.load_design``: bundled assets, design parameters, and files.

Resolves what the generic core does not know (bundled asset names, the paper's
design parameters) and calls :mod:`pkm.core.loader`. A robot whose sidecar (or
MJCF ``pkm_design``) carries a paper design is a :class:`pkm.paper.robot.PaperRobot`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import cast

from pkm.core import loader as core_loader
from pkm.core.robot import ClosedLoopRobot
from pkm.core.sidecar import parse_sidecar
from pkm.describe.assets import asset_path
from pkm.describe.fivebar import FIVEBAR_NAME
from pkm.describe.urdf_gen import ASSET_NAMES, design_for_asset, sidecar_text, urdf_text
from pkm.errors import PkmError
from pkm.paper.design import Design
from pkm.paper.robot import PaperRobot
from pkm.util.text import brief

__all__ = ["DESIGN_KEYS", "load", "load_design"]

#: Design parameters accepted by :func:`load` for a bundled asset.
DESIGN_KEYS = ("gamma1_deg", "theta1_deg", "length", "rho_limits")


class _AutoRobot:
    """Robot factory: a PaperRobot when the spec carries a design, else a ClosedLoopRobot."""

    def __new__(cls, model, cms, spec, xml, package_dirs=None, source="<xml>"):
        has = spec is not None and (spec.extras.get("design") is not None or "pkm_design" in spec.extras)
        k = PaperRobot if has else ClosedLoopRobot
        return k(model, cms, spec, xml, package_dirs, source)


def load_design(design: Design) -> PaperRobot:
    """The paper's machine for any design, generated in memory (no files written).

    Args:
        design: A :class:`Design`.

    Returns:
        The robot (its ``design`` is ``design``).
    """
    if not isinstance(design, Design):
        raise PkmError(f"expected a Design, got {type(design).__name__}")
    return _load_design(design)


def _load_design(design: Design, actuated=None, free=()) -> PaperRobot:
    """:func:`load_design` with ``actuated`` / ``free`` as :func:`pkm.core.loader.load_urdf` takes them."""
    xml = urdf_text(design)
    spec = parse_sidecar(sidecar_text(design), source=f"<generated {design.as_dict()}>")
    robot = core_loader.build_from_urdf(
        xml,
        f"<generated {xml.splitlines()[5].strip()}>",
        spec,
        None,
        robot_class=PaperRobot,
        actuated=actuated,
        free=free,
    )
    return cast(PaperRobot, robot)  # built by robot_class=PaperRobot


def load(name_or_urdf_path, closures=None, package_dirs=None, *, actuated=None, free=(), **design) -> ClosedLoopRobot:
    """Load a robot with its loop closures.

    Args:
        name_or_urdf_path: A bundled asset name (``"assisted_pkm"``,
            ``"orthoglide_2dof"``, ``"fivebar"``), a path to a URDF file, URDF text,
            or a path to an MJCF file (``.xml``: closures from its ``<equality>``,
            actuated joints from its ``<actuator>`` elements).
        closures: A closure sidecar (path, YAML text or mapping). Default: the
            ``X.closures.yaml`` (else ``X.yaml``) beside ``X.urdf``; without one the
            robot is serial and every movable joint is actuated.
        package_dirs: Folder(s) to resolve mesh paths (a str/PathLike or a list of
            them; default the file's folder). Kinematics never needs the meshes.
        actuated: Actuated joint names replacing the sidecar's ``name_mot`` or the
            MJCF's ``<actuator>`` joints (None: keep them); bundled names take it as
            their URDF file does.
        free: Joints to leave free: MJCF spring joints (with stiffness) instead of
            holding them at their ``springref``, or joints that only motions no
            actuator drives move (under-actuated robots: no warning about them). A
            joint the loops determine (a fully driven robot's passive joints) is
            refused (see :func:`pkm.core.loader.load_urdf`).
        **design: For a bundled asset, design parameters that regenerate it
            in memory: ``gamma1_deg``, ``theta1_deg`` (deg), ``length`` (m),
            ``rho_limits`` (((lo, hi),) * 3, m).

    Returns:
        A :class:`ClosedLoopRobot` (a :class:`PaperRobot` for the paper's machine).

    Raises:
        PkmError: unknown asset or missing file; DesignError for a bad design;
            ClosureSpecError for a malformed URDF or sidecar (file named).

    Example:
        >>> robot = pkm.load("assisted_pkm", gamma1_deg=60, theta1_deg=30)
        >>> q = robot.forward([0.5774, 0.5774, 0.0])
    """
    unknown = set(design) - set(DESIGN_KEYS)
    if unknown:
        shown = brief(sorted(unknown), 200)
        raise PkmError(f"unknown design option(s) {shown}; allowed: {', '.join(DESIGN_KEYS)}")
    src = name_or_urdf_path
    if isinstance(src, str) and src == FIVEBAR_NAME:
        if design:
            raise PkmError("design parameters apply only to " + ", ".join(ASSET_NAMES))
        src = asset_path(FIVEBAR_NAME)
    elif isinstance(src, str) and src in ASSET_NAMES:
        if design:
            if closures is not None:
                raise PkmError("give either design parameters or a closure sidecar, not both")
            base = design_for_asset(src)
            return _load_design(
                Design.from_degrees(
                    design.get("gamma1_deg", base.gamma1_deg),
                    design.get("theta1_deg", base.theta1_deg),
                    design.get("length", base.length),
                    design.get("rho_limits", base.rho_limits),
                    table=base.table,
                ),
                actuated,
                free,
            )
        src = asset_path(src)
    else:
        if design:
            raise PkmError("design parameters apply only to the bundled assets " + ", ".join(ASSET_NAMES))
        if not isinstance(src, (str, os.PathLike)):
            raise PkmError(f"expected an asset name, a URDF path or URDF text, got {brief(src)}")
        is_text = isinstance(src, str) and src.lstrip().startswith("<")
        if (
            isinstance(src, str)
            and not is_text
            and "/" not in src
            and os.sep not in src
            and not src.endswith((".urdf", ".xml", ".mjcf"))
        ):
            raise PkmError(f"unknown asset {brief(src)}; bundled: {', '.join((*ASSET_NAMES, FIVEBAR_NAME))}")
        if not is_text and not Path(src).is_file():
            raise PkmError(
                f"no URDF file at {brief(str(src), 200)} and no bundled asset of that name "
                f"(bundled: {', '.join((*ASSET_NAMES, FIVEBAR_NAME))})"
            )
    return core_loader.load(src, closures, package_dirs, actuated=actuated, free=free, robot_class=_AutoRobot)
