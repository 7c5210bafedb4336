"""The stacked closure constraints of a robot: one residual, one Jacobian, every row.

Every loop closure contributes all of its rows, always: no row is dropped because
it happened to be zero somewhere (a planar loop closed by a '3d' point has a z row
that is zero only while the loop is planar; a gap out of the plane shows there).

Rows (Pinocchio 4.1 anchor constraints, frames c1 and c2 of the two closure sides):

- '3d' (``PointAnchorConstraintModel``): the position of c2 in c1, m
  (``c1Mc2.translation``); Pinocchio's constraint Jacobian is its exact derivative.
- '6d' (``FrameAnchorConstraintModel``): ``log6(c1Mc2)``, m and rad (linear part
  first). The rotation error is the angle-axis vector: it is continuous up to pi and
  its squared norm (the angle squared) is smooth there except on the cut locus itself.
  Pinocchio's constraint Jacobian is the relative twist of c2 with respect to c1 in
  c1; the exact derivative of ``log6`` is ``Jlog6(c1Mc2) Ad(c2Mc1)`` times it
  (:func:`residual_jacobian` with ``exact=True``). At a closed configuration
  (``c1Mc2`` = identity) both coincide, so velocity-level uses take ``exact=False``.

Sign: both anchor Jacobians are +d(residual)/dq (the Rigid 3D LOCAL one is not, and
is not accepted here).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from pkm.errors import ClosureSpecError

__all__ = ["RANK_RTOL", "ConstraintStack"]

#: Relative singular-value threshold of every rank decision (mobility, idle motions,
#: singularities, pseudo-inverses): singular values <= RANK_RTOL * sigma_max count as 0.
RANK_RTOL = 1e-8

_KINDS = {"PointAnchorConstraintModel": "3d", "FrameAnchorConstraintModel": "6d"}


class ConstraintStack:
    """The closures of one robot as one stacked residual and Jacobian (immutable).

    Attributes:
        models: The Pinocchio constraint models, in sidecar order.
        kinds: '3d' or '6d' per model.
        size: Total number of residual rows.
        slices: Row slice of each model in the stacked residual.
        nv: Velocity dimension of the robot's model.
    """

    def __init__(self, model: pin.Model, constraint_models):
        self.models = tuple(constraint_models)
        kinds = []
        for i, cm in enumerate(self.models):
            kind = _KINDS.get(type(cm).__name__)
            if kind is None:
                raise ClosureSpecError(
                    f"closure {i}: constraint model {type(cm).__name__} is not supported "
                    "(PointAnchorConstraintModel or FrameAnchorConstraintModel)"
                )
            kinds.append(kind)
        self.kinds = tuple(kinds)
        offs = np.cumsum([0] + [cm.residualSize() for cm in self.models]).tolist()
        self.slices = tuple(slice(a, b) for a, b in zip(offs[:-1], offs[1:], strict=True))
        self.size = int(offs[-1])
        self.nv = model.nv
        self._six = tuple(i for i, k in enumerate(self.kinds) if k == "6d")
        self._pairs = tuple(zip(self.models, self.slices, strict=True))

    def __len__(self) -> int:
        return len(self.models)

    def new_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """Fresh (residual, Jacobian) arrays of shapes (size,) and (size, nv)."""
        return np.zeros(self.size), np.zeros((self.size, self.nv))

    def residual(self, model: pin.Model, data: pin.Data, cdatas, q: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Stacked residual at q (every row of every closure), written into ``out``.

        Args:
            model: The robot's Pinocchio model.
            data: A work ``Data`` of that model.
            cdatas: The constraint datas (one per model).
            q: Configuration (nq,), Pinocchio order.
            out: Array (size,) to fill.

        Returns:
            ``out``.
        """
        pin.forwardKinematics(model, data, q)
        for (cm, sl), cd in zip(self._pairs, cdatas, strict=False):
            cm.calc(model, data, cd)
            out[sl] = cd.constraint_position_error
        return out

    def residual_jacobian(
        self, model: pin.Model, data: pin.Data, cdatas, q: np.ndarray, r: np.ndarray, J: np.ndarray, exact: bool = True
    ) -> None:
        """Stacked residual and constraint Jacobian at q, written into ``r`` and ``J``.

        Runs ``computeJointJacobians`` (which also places the joints) and each
        constraint's ``calc`` before its ``jacobian`` (a Jacobian taken without
        ``calc`` or ``computeJointJacobians`` is silently stale; ``cm.jacobian`` is
        ``pin.getConstraintJacobian`` without the dispatch). The caller guarantees ``model.nv > 0``
        (Pinocchio crashes on ``computeJointJacobians`` of a model without joints).

        Args:
            exact: True for d(residual)/dq everywhere (the '6d' rows corrected by
                ``Jlog6(c1Mc2) Ad(c2Mc1)``); False for Pinocchio's Jacobian, equal
                to it at closure (velocity-level uses).
        """
        pin.computeJointJacobians(model, data, q)
        for (cm, sl), cd in zip(self._pairs, cdatas, strict=False):
            cm.calc(model, data, cd)
            r[sl] = cd.constraint_position_error
            Jc = cm.jacobian(model, data, cd)  # = pin.getConstraintJacobian, bit for bit, cheaper
            J[sl] = Jc if Jc.ndim == 2 else Jc.reshape(-1, model.nv)  # eigenpy returns (rows,) when nv = 1
        if exact:
            for i in self._six:
                M = cdatas[i].c1Mc2
                sl = self.slices[i]
                J[sl] = (pin.Jlog6(M) @ M.inverse().action) @ J[sl]
