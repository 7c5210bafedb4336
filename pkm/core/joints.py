"""Joint kinds by Pinocchio's joint model short name (``JointModel.shortname()``).

The one-coordinate joints the fast paths, the compiled lanes and the Lipschitz bound
handle; anything else takes the general path.
"""

from __future__ import annotations

__all__ = ["PRISMATIC", "REVOLUTE"]

#: Revolute joints of one coordinate (rad): about x, y, z or an unaligned axis.
REVOLUTE = frozenset({"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"})
#: Prismatic joints of one coordinate (m): along x, y, z or an unaligned axis.
PRISMATIC = frozenset({"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"})
