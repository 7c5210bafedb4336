"""pkm.core.joints: the joint kinds are Pinocchio's own short names."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from pkm.core.joints import PRISMATIC, REVOLUTE


def test_the_names_are_pinocchios():
    axis = np.array([0.6, 0.0, 0.8])
    revolute = [pin.JointModelRX(), pin.JointModelRY(), pin.JointModelRZ(), pin.JointModelRevoluteUnaligned(axis)]
    prismatic = [pin.JointModelPX(), pin.JointModelPY(), pin.JointModelPZ(), pin.JointModelPrismaticUnaligned(axis)]
    assert {j.shortname() for j in revolute} == REVOLUTE
    assert {j.shortname() for j in prismatic} == PRISMATIC
    assert all(j.nq == j.nv == 1 for j in revolute + prismatic)  # one coordinate each (rad, m)
    others = [pin.JointModelRUBX(), pin.JointModelSpherical(), pin.JointModelFreeFlyer(), pin.JointModelTranslation()]
    assert not {j.shortname() for j in others} & (REVOLUTE | PRISMATIC)
