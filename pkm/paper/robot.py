"""The paper's machine as a loaded robot: a :class:`ClosedLoopRobot` with its design.

The core robot knows no design; this subclass reads the sidecar's raw
``extras["design"]`` (or MJCF ``pkm_design``) into a :class:`Design` and adds the
paper's pose angles.
"""

from __future__ import annotations

import json

from pkm.core.robot import ClosedLoopRobot
from pkm.core.task import Task, parse_axes
from pkm.errors import ClosureSpecError, PkmError
from pkm.paper.design import Design

__all__ = ["PaperRobot", "design_of", "pose_angles"]


def design_of(spec) -> Design | None:
    """The design carried by a closure spec (``extras["design"]``), or None.

    Raises:
        ClosureSpecError: the design entry is not a valid design mapping (names the source).
    """
    raw = spec.extras.get("design") if spec is not None else None
    if raw is None and spec is not None and "pkm_design" in spec.extras:  # MJCF: <custom><text name="pkm_design">
        try:
            raw = json.loads(spec.extras["pkm_design"])
        except (TypeError, ValueError) as exc:
            raise ClosureSpecError(f"{spec.source}: custom text pkm_design is not JSON: {exc}") from None
    if raw is None:
        return None
    if isinstance(raw, Design):
        return raw
    if not isinstance(raw, dict):
        raise ClosureSpecError(f"{spec.source}: 'design' must be a mapping")
    try:
        return Design.from_dict(raw)
    except PkmError as exc:
        raise ClosureSpecError(f"{spec.source}: design: {exc}") from None


class PaperRobot(ClosedLoopRobot):
    """A robot whose sidecar carries the paper's design.

    Attributes:
        design: The :class:`Design` (gamma1, theta1, L, slider limits).
        seed_function: The machine's analytic working mode
            (:func:`pkm.paper.seed.working_mode_seed`), the seed of ``forward``
            without a seed.
    """

    design: Design | None

    def __init__(self, model, constraint_models, spec, urdf_xml, package_dirs=None, source="<xml>"):
        design = design_of(spec)
        super().__init__(model, constraint_models, spec, urdf_xml, package_dirs, source)
        self.design = design
        if design is not None:
            from pkm.paper.seed import working_mode_seed

            self.seed_function = working_mode_seed  # this robot's, not registered globally

    @property
    def task(self) -> Task:
        """The default task: point C in the table frame T, rows xy (J_op, eq. 13): the
        sidecar's ``effector`` / ``reference`` (``tool`` / ``table``), else (an MJCF
        file) ``tool`` in ``table``; the rows are the sidecar's ``rows:`` when it
        declares them (``xyz``: J_op with the zero z row of the planar machine), else xy."""
        if self.design is None:
            return super().task
        t = self.__dict__.get("_task")
        if t is None:
            spec = self.spec
            frame = (spec.effector if spec is not None else None) or "tool"
            ref = (spec.reference if spec is not None else None) or (
                "table" if self.model.existFrame("table") else "world"
            )
            rows = spec.rows if spec is not None and spec.rows is not None else "xy"
            t = self.__dict__["_task"] = Task(frame, ref, parse_axes(rows))
        return t

    def pose_angles(self, q) -> tuple[float, float]:
        """The paper's pose angles (gamma2, gamma3), rad; see :func:`pose_angles`."""
        return pose_angles(self, q)


def pose_angles(robot, q) -> tuple[float, float]:
    """The paper's pose angles (gamma2, gamma3) in rad read off a configuration q
    (directions of links BC and AC from the table axis).

    Raises:
        PkmError: the robot is not the paper's machine (no design).
    """
    from pkm.paper.analytic import gammas

    design = getattr(robot, "design", None)
    if design is None:
        raise PkmError(f"{robot.name}: pose angles exist only for the paper's machine (no design)")
    q = robot.check_q(q)
    a = q[robot.actuated_idx_q]
    C = robot.frame_position(q, "tool", "world")[:2]
    g2, g3 = gammas(design, a[0], a[1], C)
    return float(g2), float(g3)
