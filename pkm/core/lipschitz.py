"""A Lipschitz bound of the closure residual and the task position: how far they can move.

For a robot of revolute and prismatic joints (one coordinate each) with '3d' closures and
a translational task in the world, every row of

    F(q) = [r(q) (every closure row); p_f(q) - t (the task rows)]

changes by at most ``L * D`` (m) when every free coordinate moves by at most ``D`` (rad or
m) from q, with ``L`` from the robot's geometry (:meth:`ResidualBound.lipschitz`). Each
partial derivative is bounded by a length of the kinematic tree:

- a '3d' closure's residual ``r = R1^T (p2 - p1)`` (``p1``, ``R1`` the closure frame on
  joint1, ``p2`` the point on joint2: Pinocchio's PointAnchorConstraintModel) has
  ``dr/dq_j = R1^T (w_j x (p2 - c_j))`` for a revolute joint j (unit world axis ``w_j``
  through ``c_j``, its joint origin) supporting joint2 only, ``-R1^T (w_j x (p2 - c_j))``
  for one supporting joint1 only, 0 for one supporting both (a rigid motion of the two
  sides) or neither; a prismatic joint's derivative is a unit vector or 0. So each row's
  partial is at most |p2 - c_j| (revolute) or 1 (prismatic);
- the task point ``p_f`` has ``dp_f/dq_j = w_j x (p_f - c_j)`` (revolute j supporting the
  frame's joint), the unit axis (prismatic), else 0;
- |p2 - c_j| is at most the sum of the joint placements' offsets and the prismatic
  displacements (|q_k| + D) along the tree from c_j to p2 (through the deepest joint
  supporting both sides when j supports joint1 only), plus the point's offset on its
  joint; likewise for ``p_f``.

Used by the inverse kinematics' Newton iteration (:mod:`pkm.core.inverse`) to stop an
iteration that cannot converge: its steps must halve, so all its future iterates lie
within a known distance of the current one, and a residual larger than ``L`` times that
distance plus the tolerance cannot fall to the tolerance.
"""

from __future__ import annotations

import numpy as np

from pkm.core.joints import PRISMATIC, REVOLUTE

__all__ = ["ResidualBound", "residual_bound"]


class ResidualBound:
    """The bound of the module docstring for one robot and task frame, for the coordinates
    ``free`` that move (the others held), as ``L = max_g (a_g + W_g . (|q| + D))`` over the
    row groups g (each closure's three rows, the task rows): ``a_g`` the fixed lengths (m)
    and prismatic counts, ``W_g`` how many lever arms each prismatic coordinate lengthens.
    Immutable.

    Attributes:
        nv: Coordinates (q = v).
        floor: A lower bound of :meth:`lipschitz` at any q and radius (m per rad or m):
            its value at q = 0, radius 0.
    """

    def __init__(self, nv: int, fixed: np.ndarray, arms: np.ndarray):
        self.nv = nv
        self._fixed, self._arms = fixed, arms
        self.floor = float(fixed.max()) if fixed.size else 0.0

    def lipschitz(self, q: np.ndarray, radius: float) -> float:
        """L (m per rad or m): |F_i(q') - F_i(q'')| <= L |q' - q''|_inf for every row i and
        every q', q'' within ``radius`` (rad or m, each coordinate) of q that differ only in
        the free coordinates.

        Args:
            q: A configuration (nq = nv).
            radius: The half-width of the box about q (rad or m).
        """
        if not self._fixed.size:
            return 0.0
        extent = np.abs(q)
        extent += radius  # a bound of |q_k| in the box (the prismatic coordinates' terms)
        return float((self._fixed + self._arms @ extent).max())


def _chain(model, lo: int, hi: int, prismatic: set[int]) -> tuple[float, list[int]]:
    """(sum of the placement offsets, prismatic joints' coordinates) of the joints on the
    tree's path after joint ``lo`` down to joint ``hi`` (``lo`` an ancestor of ``hi``)."""
    length, arm = 0.0, []
    j = hi
    while j != lo:
        length += float(np.linalg.norm(model.jointPlacements[j].translation))
        if j in prismatic:
            arm.append(int(model.joints[j].idx_q))
        j = int(model.parents[j])
    return length, arm


def residual_bound(robot, frame_id: int | None, free=None) -> ResidualBound | None:
    """The :class:`ResidualBound` of ``robot``'s '3d' closures and the position of frame
    ``frame_id`` (None: closures only) when the coordinates ``free`` move (indices; None:
    all), or None where the module's bound does not apply (a joint other than a
    one-coordinate revolute or prismatic, a floating base, a closure that is not '3d')."""
    m = robot.model
    if robot.floating or m.nq != m.nv or any(k != "3d" for k in robot.constraints.kinds):
        return None
    prismatic = set()
    for j in range(1, m.njoints):
        jm = m.joints[j]
        name = jm.shortname()
        if jm.nq != 1 or jm.nv != 1 or jm.idx_q != jm.idx_v:
            return None
        if name in PRISMATIC:
            prismatic.add(j)
        elif name not in REVOLUTE:
            return None
    moves = np.zeros(m.nv, dtype=bool)
    moves[np.arange(m.nv) if free is None else np.asarray(free, dtype=int)] = True
    supports = [set(int(k) for k in m.supports[j]) for j in range(m.njoints)]
    sides = []  # (joint of the point, its offset m, the other side's supports, the deepest common joint)
    for cm in robot.constraints.models:
        j1, j2 = int(cm.joint1_id), int(cm.joint2_id)
        common = max(supports[j1] & supports[j2], key=lambda k: len(supports[k]))
        sides.append((j2, float(np.linalg.norm(cm.joint2_placement.translation)), supports[j1], common))
    if frame_id is not None:
        f = m.frames[frame_id]
        sides.append((int(f.parentJoint), float(np.linalg.norm(f.placement.translation)), {0}, 0))
    fixed = np.zeros(len(sides))
    arms = np.zeros((len(sides), m.nv))
    for g, (end, point, others, common) in enumerate(sides):
        for j in sorted(supports[end] ^ others):  # the joints moving one side only
            iq = int(m.joints[j].idx_q)
            if j == 0 or not moves[iq]:
                continue
            if j in prismatic:
                fixed[g] += 1.0
                continue
            if j in supports[end]:  # c_j and the point on one chain
                length, arm = _chain(m, j, end, prismatic)
            else:  # through the deepest joint supporting both sides
                l1, a1 = _chain(m, common, end, prismatic)
                l2, a2 = _chain(m, common, j, prismatic)
                length, arm = l1 + l2, a1 + a2
            fixed[g] += length + point
            for k in arm:
                arms[g, k] += 1.0
    return ResidualBound(m.nv, fixed, arms)
