"""MeshCat animation of a planned trajectory, as a self-contained HTML page.

Registered as the ``pkm_kinematics.plan_animations`` entry point used by
``pkm-kinematics plan``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

import pkm

from .viewer import Viewer, import_meshcat

__all__ = ["plan_animation_html", "write_plan_animation"]


def plan_animation_html(design, plan, max_frames: int = 150, fps: int = 20) -> str:
    """HTML page animating ``plan`` (a :class:`pkm.planning.planner.Plan`) on ``design``'s machine,
    with the path drawn on the table."""
    meshcat = import_meshcat()
    from meshcat.animation import Animation

    robot = pkm.load_design(design)
    idx = np.unique(np.linspace(0, plan.t.size - 1, min(max_frames, plan.t.size)).round().astype(int))
    with Viewer(robot) as v:
        q = v.display(plan.rho[idx[0]])
        v.vis["overlays"].delete()  # static overlays would stay at the first frame
        g = meshcat.geometry
        pts = np.vstack([plan.points.T, np.full((1, plan.points.shape[0]), 0.005)]).astype(np.float32)
        v.vis["plan/path"].set_object(g.Line(g.PointsGeometry(pts), g.LineBasicMaterial(color=0xAA00AA, linewidth=3)))
        model, vm = robot.model, v.pviz.visual_model
        data, vdata = model.createData(), pin.GeometryData(vm)
        tid = model.getFrameId("table")
        anim = Animation(default_framerate=fps)
        for f, k in enumerate(idx):
            q = robot.forward(plan.rho[k], seed=q)
            pin.forwardKinematics(model, data, q)
            pin.updateFramePlacements(model, data)
            pin.updateGeometryPlacements(model, data, vm, vdata)
            with anim.at_frame(v.vis, f) as frame:
                for i, go in enumerate(vm.geometryObjects):
                    frame[v.pviz.getViewerNodeName(go, pin.GeometryType.VISUAL)].set_transform(vdata.oMg[i].homogeneous)
                frame["plan/path"].set_transform(data.oMf[tid].homogeneous)
        v.vis.set_animation(anim, play=True, repetitions=0)
        return v.static_html()


def write_plan_animation(design, plan, path) -> Path:
    """Write :func:`plan_animation_html` to ``path``."""
    path = Path(path)
    path.write_text(plan_animation_html(design, plan))
    return path
