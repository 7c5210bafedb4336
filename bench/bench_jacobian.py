"""Benchmark: generic closed-loop J_op per configuration vs a straightforward version.

The straightforward version is what one writes first: joint Jacobians, each
constraint's calc, stacked constraint Jacobians, numpy pinv of the passive
block, two frame Jacobians, column selection by fancy indexing.

Run: python bench/bench_jacobian.py [--json FILE]
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import machine, median_time  # noqa: E402

import pkm  # noqa: E402

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_BASE_BUFFERS: dict = {}  # the baseline reuses its Data too: only the algorithm differs


def straightforward_jacobian(robot, q, frame="tool", reference="table"):
    """Baseline J_op: no cached plans, pinv, vstack (same maths as pkm.core.jacobian)."""
    model = robot.model
    data, cds = _BASE_BUFFERS.setdefault(
        id(robot), (model.createData(), [cm.createData() for cm in robot.constraint_models])
    )
    pin.computeJointJacobians(model, data, q)
    Jc = []
    for cm, cd in zip(robot.constraint_models, cds, strict=True):
        cm.calc(model, data, cd)
        Jc.append(pin.getConstraintJacobian(model, data, cm, cd))
    Jc = np.vstack(Jc)
    act = [model.joints[model.getJointId(n)].idx_v for n in robot.actuated]
    pas = [i for i in range(model.nv) if i not in act]
    Sp = -np.linalg.pinv(Jc[:, pas]) @ Jc[:, act]
    fid, rid = model.getFrameId(frame), model.getFrameId(reference)
    pin.updateFramePlacements(model, data)
    Jf = pin.getFrameJacobian(model, data, fid, LWA)
    Jr = pin.getFrameJacobian(model, data, rid, LWA)
    d = data.oMf[fid].translation - data.oMf[rid].translation
    lin = Jf[:3] - Jr[:3] + pin.skew(d) @ Jr[3:]
    Jrel = data.oMf[rid].rotation.T @ lin
    return (Jrel[:, act] + Jrel[:, pas] @ Sp)[:2]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", metavar="FILE")
    ap.add_argument("--number", type=int, default=5000)
    args = ap.parse_args(argv)
    robot = pkm.load("assisted_pkm")
    rng = np.random.default_rng(0)
    qs = [robot.forward([rng.uniform(0.6, 1.1), rng.uniform(0.6, 1.1), rng.uniform(-1, 1)]) for _ in range(64)]
    for q in qs:  # same answer first
        assert np.allclose(straightforward_jacobian(robot, q), robot.jacobian(q), atol=1e-12)
    it = itertools.cycle(qs)
    t_fast = median_time(lambda: robot.jacobian(next(it)), args.number)
    t_base = median_time(lambda: straightforward_jacobian(robot, next(it)), args.number)
    rows = [
        ("generic J_op (pkm.core.jacobian)", t_fast, t_base / t_fast),
        ("straightforward baseline", t_base, 1.0),
    ]
    print(f"machine: {machine()}")
    print(f"{'what':34s} {'median us/config':>17s} {'speed-up':>9s} {'configs/s':>10s}")
    for name, t, ratio in rows:
        print(f"{name:34s} {t * 1e6:17.2f} {ratio:8.2f}x {1 / t:10.0f}")
    if args.json:
        Path(args.json).write_text(
            json.dumps(
                {"machine": machine(), "rows": [{"name": n, "median_s": t, "ratio": r} for n, t, r in rows]}, indent=2
            )
        )


if __name__ == "__main__":
    main()
