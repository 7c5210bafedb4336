"""MeshCat viewer for any robot loaded with :func:`pkm.load`.

``display(actuated)`` solves the closed loop first (never a tree that flies
apart); ``display_q(q)`` shows a full configuration as given. Overlays: the
task frame's point (coloured by how well conditioned the Jacobian of the robot's task
rows is: green well conditioned, red near a singularity), its trace in the reference
frame, the velocity ellipse of the Jacobian's linear rows at the point, the closure
residual between paired frames (green closed, red open), and frame triads on demand.

Links whose shapes have no material get distinct colours of :data:`DEFAULT_COLOURS`
(one per link); the first configuration shown is framed by the camera (the bounding
box of the link geometry, :meth:`Viewer.frame_robot`).
"""

from __future__ import annotations

import math
import time

import numpy as np
import pinocchio as pin

import pkm
from pkm.core.task import axes_name
from pkm.errors import PkmError

from .server import MeshcatServer

__all__ = ["DEFAULT_COLOURS", "Viewer", "default_task", "import_meshcat", "kappa_colour"]

#: Colours (RGBA, 0-1) of links without a material, one per link in turn (Tableau 10).
DEFAULT_COLOURS = (
    (0.122, 0.467, 0.706, 1.0),
    (1.000, 0.498, 0.055, 1.0),
    (0.173, 0.627, 0.173, 1.0),
    (0.839, 0.153, 0.157, 1.0),
    (0.580, 0.404, 0.741, 1.0),
    (0.549, 0.337, 0.294, 1.0),
    (0.890, 0.467, 0.761, 1.0),
    (0.737, 0.741, 0.133, 1.0),
    (0.090, 0.745, 0.812, 1.0),
    (0.498, 0.498, 0.498, 1.0),
)
#: meshcat 0.3.2's default camera: vertical field of view, deg
_FOV_DEG = 75.0

_MISSING = "the viewer needs meshcat: pip install 'pkm-kinematics[viz]'"


def import_meshcat():
    """Import meshcat (and its geometry and transformations), with a clear message when missing."""
    import warnings

    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="zmq.eventloop.ioloop is deprecated", category=DeprecationWarning)
            import meshcat
            import meshcat.geometry  # noqa: F401
            import meshcat.transformations  # noqa: F401
            from pinocchio.visualize import MeshcatVisualizer  # noqa: F401
    except ImportError as exc:
        raise ImportError(f"{_MISSING} ({exc})") from None
    return meshcat


def kappa_colour(kappa: float) -> int:
    """0xRRGGBB from green (kappa <= 1.5) through yellow to red (kappa >= 10 or singular)."""
    if not math.isfinite(kappa):
        return 0xFF0000
    t = min(max(math.log(max(kappa, 1.0) / 1.5) / math.log(10 / 1.5), 0.0), 1.0)
    r = int(255 * min(1.0, 2 * t))
    g = int(255 * min(1.0, 2 * (1 - t)))
    return (r << 16) | (g << 8)


def _connect(meshcat, zmq_url: str):
    """meshcat.Visualizer connected to a running server, quietly and without leaking.

    meshcat 0.3.2 connects twice and drops the first ZeroMQ socket unclosed
    (a ResourceWarning); close it when it is replaced. It also prints its URL.
    """
    import contextlib
    import io

    from meshcat.visualizer import ViewerWindow

    original = ViewerWindow.connect_zmq

    def connect_zmq(window):
        old = getattr(window, "zmq_socket", None)
        if old is not None:
            old.close(linger=0)
        original(window)

    ViewerWindow.connect_zmq = connect_zmq
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            return meshcat.Visualizer(zmq_url=zmq_url)
    finally:
        ViewerWindow.connect_zmq = original


def default_task(robot, frame: str | None = None, reference: str | None = None, rows=None):
    """The viewer's task of a robot as (frame, reference, axes): each argument given, else
    the robot's own (``robot.task``: its sidecar's ``effector:``/``reference:``, the
    community's ``effector`` frame, ...; see :func:`pkm.core.inverse.resolve_task`).

    Raises:
        PkmError: an unknown frame or bad rows (naming them).
    """
    from pkm.core.inverse import resolve_task

    task = resolve_task(robot, frame, reference, rows)
    return task.frame, task.reference, tuple(task.axes)


def _middle(robot) -> np.ndarray:
    """Actuated values (m or rad) at 0 where the limits allow, else the middle of the limits."""
    out = []
    for lo, hi in zip(robot.lower.tolist(), robot.upper.tolist(), strict=True):
        if lo <= 0.0 <= hi:
            out.append(0.0)
        elif math.isfinite(lo) and math.isfinite(hi):
            out.append(0.5 * (lo + hi))
        else:
            out.append(lo if math.isfinite(lo) else hi)
    return np.array(out, float)


class Viewer:
    """A MeshCat scene of a closed-loop robot.

    Args:
        robot: A :class:`pkm.ClosedLoopRobot`.
        server: A running :class:`viz.server.MeshcatServer` to share; default a
            new loopback-only server owned (and stopped) by this viewer.
        ellipse_scale: Drawing scale of the velocity ellipse, m per (m/s).
        frame: Task frame; reference: frame it moves in; rows: task rows (any spelling
            of :func:`pkm.core.task.parse_axes`), the rows of kappa. Defaults: the robot's
            task (:func:`default_task`).

    Use as a context manager, or call :meth:`close`, to stop the server.
    """

    def __init__(
        self,
        robot,
        server: MeshcatServer | None = None,
        ellipse_scale: float = 0.3,
        frame: str | None = None,
        reference: str | None = None,
        rows=None,
    ):
        meshcat = import_meshcat()
        self._g = meshcat.geometry
        self._tf = meshcat.transformations
        self._own = server is None
        self.server = server or MeshcatServer()
        self.vis = _connect(meshcat, self.server.zmq_url)
        self.ellipse_scale = float(ellipse_scale)
        self.frames_shown: set[str] = set()
        self.trace: list[np.ndarray] = []
        self.q: np.ndarray | None = None
        self._frame, self._reference, self._rows = frame, reference, rows
        self._framed = False
        try:
            self.set_camera_top()
            self.set_robot(robot)
        except BaseException:
            self.close()  # no server or socket left behind by a robot the viewer cannot show
            raise

    # -- scene ----------------------------------------------------------------------
    @property
    def url(self) -> str:
        """The page to open (loopback)."""
        return self.server.web_url

    def set_robot(self, robot) -> None:
        """Show another robot in the same scene (e.g. a case with another design)."""
        from pinocchio.visualize import MeshcatVisualizer

        if getattr(self, "pviz", None) is not None:
            self.vis["pinocchio"].delete()
            self.vis["overlays"].delete()
        self.robot = robot
        self.frame, self.reference, self.axes = default_task(robot, self._frame, self._reference, self._rows)
        self.rows = axes_name(self.axes)
        if robot.source.endswith(".xml"):
            visual = pin.buildGeomFromMJCF(robot.model, robot.source, pin.GeometryType.VISUAL)
            collision = pin.buildGeomFromMJCF(robot.model, robot.source, pin.GeometryType.COLLISION)
        else:
            dirs = robot.package_dirs or None
            visual = pin.buildGeomFromUrdfString(
                robot.model, robot.urdf_xml, pin.GeometryType.VISUAL, package_dirs=dirs
            )
            collision = pin.buildGeomFromUrdfString(
                robot.model, robot.urdf_xml, pin.GeometryType.COLLISION, package_dirs=dirs
            )
        self.default_coloured = _colour_links(visual)
        self.visual_model = visual
        self.pviz = MeshcatVisualizer(robot.model, collision, visual)
        self.pviz.initViewer(viewer=self.vis)
        self.pviz.loadViewerModel(rootNodeName="pinocchio")
        self.trace = []
        self.q = None
        self._framed = False

    def set_camera_top(self, height: float = 2.6) -> None:
        """Look down on the machine's plane (meshcat 0.3.2 has no camera calls: set the
        camera object's position under /Cameras/default/rotated, whose y is world z)."""
        self.vis["/Cameras/default"].set_transform(self._tf.translation_matrix([0.0, 0.0, 0.0]))
        self.vis["/Cameras/default/rotated/<object>"].set_property("position", [0.0, height, 0.3])
        self.vis["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
        self.vis["/Background"].set_property("bottom_color", [0.92, 0.92, 0.95])
        self.vis["/Grid"].set_property("visible", False)
        self.vis["/Axes"].set_property("visible", False)

    def geometry_box(self, q=None) -> tuple[np.ndarray, np.ndarray] | None:
        """(lower, upper) corners (m, world) of the box around the link geometry at q
        (default the shown configuration, else the neutral one); None without geometry."""
        model = self.robot.model
        q = self.q if q is None else self.robot.check_q(q)
        q = pin.neutral(model) if q is None else q
        data = model.createData()
        gdata = self.visual_model.createData()
        pin.updateGeometryPlacements(model, data, self.visual_model, gdata, q)
        corners = []
        signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)
        for obj, M in zip(self.visual_model.geometryObjects, gdata.oMg, strict=True):
            g = obj.geometry
            try:
                g.computeLocalAABB()
                box = g.aabb_local
                lo, hi = np.array(box.min_), np.array(box.max_)
            except (AttributeError, RuntimeError):
                continue
            if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
                continue
            c, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
            corners.append((M.rotation @ (c + signs * h).T).T + M.translation)
        if not corners:
            return None
        pts = np.vstack(corners)
        return pts.min(axis=0), pts.max(axis=0)

    def frame_robot(self, q=None, direction=None, margin: float = 1.05) -> None:
        """Point the camera at the robot so that the whole of it is in view.

        The target is the centre of the box around its link geometry at q (default the
        shown configuration; the body frames' origins when it has no geometry), moved to the
        origin of the scene (the robot and its overlays are shifted by minus the centre); the
        camera looks from ``direction`` (world, any length; default from above for a
        flat robot, else obliquely from (1, -1, 0.5)) at the distance where every corner
        of the box is inside meshcat's 75 deg field of view (of a 4:3 window), times ``margin``.

        meshcat 0.3.2: the camera looks at the world origin (its orbit target cannot be
        set); the camera object sits in the rotated frame of ``/Cameras/default``, whose axes
        are world (x, z, -y).
        """
        model = self.robot.model
        q = self.q if q is None else self.robot.check_q(q)
        q = pin.neutral(model) if q is None else q
        box = self.geometry_box(q)
        if box is None:
            data = model.createData()
            pin.framesForwardKinematics(model, data, q)
            pts = np.array(
                [data.oMf[i].translation for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY]
            )
            box = pts.min(axis=0), pts.max(axis=0)
        lo, hi = box
        centre = 0.5 * (lo + hi)
        size = np.maximum(hi - lo, 1e-3)
        if direction is None:
            flat = size[2] < 0.25 * max(size[0], size[1])
            direction = (0.0, -0.25, 1.0) if flat else (1.0, -1.0, 0.5)
        back = np.asarray(direction, float)
        back = back / np.linalg.norm(back)  # from the target towards the camera
        up = np.array([0.0, 0.0, 1.0]) - back[2] * back  # meshcat's camera keeps world z up
        up = up / np.linalg.norm(up) if np.linalg.norm(up) > 1e-9 else np.array([0.0, 1.0, 0.0])
        right = np.cross(up, back)
        corners = centre + 0.5 * size * np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)])
        rel = corners - centre
        tv = math.tan(math.radians(_FOV_DEG) / 2)
        # the box, seen at the target, within the vertical field of view and the horizontal one
        # of a 4:3 window (a quarter of its depth towards the camera added)
        need = np.maximum(np.abs(rel @ up) / tv, np.abs(rel @ right) / (tv * 4 / 3)) + 0.25 * (rel @ back).max()
        distance = margin * max(float(need.max()), 0.05)
        d = back * distance
        # meshcat 0.3.2 cannot move the orbit target (the camera looks at the world origin):
        # the scene is shifted instead, the robot's box centre to the origin
        shift = self._tf.translation_matrix(-centre)
        for node in ("pinocchio", "overlays"):
            self.vis[node].set_transform(shift)
        self.vis["/Cameras/default"].set_transform(self._tf.translation_matrix([0.0, 0.0, 0.0]))
        self.vis["/Cameras/default/rotated/<object>"].set_property("position", [float(d[0]), float(d[2]), float(-d[1])])
        self.camera = {"target": centre, "position": centre + d}
        self._framed = True

    # -- configurations ------------------------------------------------------------------
    def display(self, actuated_values, seed=None) -> np.ndarray:
        """Close the loop for these actuated values (m or rad) and show it.

        Returns:
            The configuration shown. Raises the :mod:`pkm.errors` exception of
            ``robot.forward`` (scene unchanged) when the loop cannot close.
        """
        q = self.robot.forward(actuated_values, seed=seed)
        self.display_q(q)
        return q

    def display_q(self, q) -> None:
        """Show a full configuration as given (the closure overlay turns red if it does not close)."""
        q = self.robot.check_q(q)
        self.pviz.display(q)
        self.q = q
        self._overlays(q)
        if not self._framed:
            self.frame_robot(q)

    def clear_trace(self) -> None:
        """Forget the tool's trace on the workpiece."""
        self.trace = []
        self.vis["overlays/trace"].delete()

    def show_frames(self, *names: str) -> None:
        """Draw triads at these frames (validated) from now on."""
        for n in names:
            self.robot.frame_id(n)
            self.frames_shown.add(n)
        if self.q is not None:
            self._overlays(self.q)

    # -- overlays -----------------------------------------------------------------------
    def _overlays(self, q: np.ndarray) -> None:
        g = self._g
        model = self.robot.model
        data = model.createData()
        pin.framesForwardKinematics(model, data, q)
        tool = data.oMf[self.robot.frame_id(self.frame)]
        ref = pin.SE3.Identity() if self.reference == "world" else data.oMf[self.robot.frame_id(self.reference)]
        # conditioning of J at the task frame, on the task rows (angular rows scaled by the
        # task's characteristic length when it has one)
        task = self.robot.task
        try:
            J = self.robot.jacobian(q, frame=self.frame, reference=self.reference, rows=self.axes)
            k = pkm.kappa(task.scale(J) if tuple(task.axes) == self.axes and task.frame == self.frame else J)
        except PkmError:
            J, k = None, math.inf
        self.kappa = k
        box = self.geometry_box(q)
        r_dot = 0.03 if box is None else float(np.clip(0.02 * np.linalg.norm(box[1] - box[0]), 0.003, 0.03))
        self.vis["overlays/tool"].set_object(g.Sphere(r_dot), g.MeshLambertMaterial(color=kappa_colour(k)))
        self.vis["overlays/tool"].set_transform(self._tf.translation_matrix(tool.translation))
        # trace on the workpiece, drawn in the reference frame
        p_ref = ref.actInv(tool).translation
        if not self.trace or np.linalg.norm(p_ref - self.trace[-1]) > 1e-6:
            self.trace.append(p_ref.copy())
        if len(self.trace) >= 2:
            pts = np.array(self.trace).T.astype(np.float32)
            self.vis["overlays/trace"].set_object(
                g.Line(g.PointsGeometry(pts), g.LineBasicMaterial(color=0xAA00AA, linewidth=3))
            )
            self.vis["overlays/trace"].set_transform(ref.homogeneous)
        # velocity ellipse {J u : |u| <= 1} in the reference plane, at the tool (x, y rows)
        lin = [i for i, a in enumerate(self.axes) if a in ("x", "y")]
        if J is not None and math.isfinite(k) and len(lin) == 2 and J.shape[1] >= 2:
            U, s, _ = np.linalg.svd(J[lin])
            s = s[:2]
            a = np.linspace(0, 2 * np.pi, 73)
            pts2 = (U @ (s[:, None] * np.stack([np.cos(a), np.sin(a)]))) * self.ellipse_scale
            pts = np.vstack([pts2 + p_ref[:2, None], np.full((1, a.size), p_ref[2] + 0.01)]).astype(np.float32)
            self.vis["overlays/ellipse"].set_object(
                g.Line(g.PointsGeometry(pts), g.LineBasicMaterial(color=0x0055FF, linewidth=3))
            )
            self.vis["overlays/ellipse"].set_transform(ref.homogeneous)
        else:
            self.vis["overlays/ellipse"].delete()
        # closure residuals
        if self.robot.spec is not None and self.robot.spec.pairs:
            res = self.robot.constraint_residual(q)
            closed = float(np.linalg.norm(res)) <= 1e-9
            for i, (fa, fb) in enumerate(self.robot.spec.pairs):
                pa = data.oMf[self.robot.frame_id(fa)].translation  # body frame when names are shared
                pb = data.oMf[self.robot.frame_id(fb)].translation
                pts = np.stack([pa, pb], -1).astype(np.float32)
                if not closed:
                    pts[2] += 0.1
                self.vis[f"overlays/closure/{i}"].set_object(
                    g.Line(
                        g.PointsGeometry(pts), g.LineBasicMaterial(color=0x00AA00 if closed else 0xFF0000, linewidth=6)
                    )
                )
            self.closed = closed
        for n in self.frames_shown:
            self.vis[f"overlays/frames/{n}"].set_object(g.triad(0.15))
            self.vis[f"overlays/frames/{n}"].set_transform(data.oMf[self.robot.frame_id(n)].homogeneous)

    # -- motion -------------------------------------------------------------------------
    def animate(self, actuated_sequence, dt: float = 0.05, sleep: bool = True) -> list[np.ndarray]:
        """Display a sequence of actuated values (each row m or rad), ``dt`` s apart.

        Each solve is seeded with the previous configuration (no jump of
        assembly mode). Returns the configurations shown. On a bad row the
        error names its index and the scene keeps the last good frame.
        """
        qs = []
        seed = None
        for k, a in enumerate(actuated_sequence):
            try:
                q = self.robot.forward(a, seed=seed)
            except PkmError as exc:
                raise type(exc)(
                    *((exc.kind, f"frame {k}: {exc}") if hasattr(exc, "kind") else (f"frame {k}: {exc}",))
                ) from None
            self.display_q(q)
            qs.append(q)
            seed = q
            if sleep:
                time.sleep(dt)
        return qs

    def follow_path(self, points, rho0, dt: float = 0.02, z_fn=None, sleep: bool = False) -> list[np.ndarray]:
        """Move the tool through points on the reference (table) plane with eq. (7).

        Rates ``rho_dot = J^+ t + (I - J^+ J) z`` with t the segment velocity
        (m/s) and z from ``z_fn(J, t, rho)`` (default 0: least norm); the loop
        is closed again at every step, starting from ``rho0``.

        Returns:
            The configurations shown.
        """
        from pkm.analysis.redundancy import resolve_rates

        rho = np.array(rho0, float)
        q = self.display(rho)
        qs = [q]
        pts = np.asarray(points, float)
        for target in pts:
            for _ in range(50):
                p = self.robot.frame_position(q, self.frame, self.reference)[:2]
                err = target[:2] - p
                if np.linalg.norm(err) < 1e-9:
                    break
                J = self.robot.jacobian(q, frame=self.frame, reference=self.reference, rows="xy")
                t = err / dt
                z = None if z_fn is None else z_fn(J, t, rho)
                rho = rho + dt * resolve_rates(J, t, z)
                q = self.robot.forward(rho, seed=q)
            self.display_q(q)
            qs.append(q)
            if sleep:
                time.sleep(dt)
        return qs

    # -- export and life cycle -----------------------------------------------------------
    def static_html(self) -> str:
        """A self-contained HTML page of the current scene."""
        return self.vis.static_html()

    def save_static(self, path) -> None:
        """Write :meth:`static_html` to ``path``."""
        from pathlib import Path

        try:
            Path(path).write_text(self.static_html())
        except OSError as exc:
            raise PkmError(f"cannot write '{path}': {exc.strerror or exc}") from None

    def close(self) -> None:
        """Close this viewer's connection, and stop the server if it owns it (idempotent)."""
        sock = getattr(getattr(self.vis, "window", None), "zmq_socket", None)
        if sock is not None and not sock.closed:
            sock.close(linger=0)
        if self._own:
            self.server.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _colour_links(visual) -> dict:
    """Give the shapes without a material (URDF visuals without ``<material>``) the colours
    of :data:`DEFAULT_COLOURS`, one per link (parent frame) in turn; returns
    {geometry name: RGBA} of the shapes coloured."""
    out: dict = {}
    per_link: dict = {}
    for obj in visual.geometryObjects:
        if obj.overrideMaterial:
            continue
        key = obj.parentFrame
        if key not in per_link:
            per_link[key] = DEFAULT_COLOURS[len(per_link) % len(DEFAULT_COLOURS)]
        obj.meshColor = np.array(per_link[key])
        out[obj.name] = per_link[key]
    return out


def case_viewer(number: int, server: MeshcatServer | None = None) -> Viewer:
    """A viewer showing one of the paper's three cases."""
    from pkm.reproduction.cases import case

    c = case(number)
    v = Viewer(pkm.load_design(c.design), server=server)
    v.display(c.rho)
    return v
