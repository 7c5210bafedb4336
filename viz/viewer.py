"""MeshCat viewer for any robot loaded with :func:`pkm.load`.

``display(actuated)`` solves the closed loop first (never a tree that flies
apart); ``display_q(q)`` shows a full configuration as given. Overlays: the
tool point (coloured by how well conditioned J_op is: green well conditioned,
red near a singularity), its trace on the workpiece, the velocity ellipse of
J_op at the tool in the table plane, the closure residual between paired
frames (green closed, red open), and frame triads on demand.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pinocchio as pin

import pkm
from pkm.errors import PkmError

from .server import MeshcatServer

__all__ = ["Viewer", "import_meshcat", "kappa_colour"]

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


class Viewer:
    """A MeshCat scene of a closed-loop robot.

    Args:
        robot: A :class:`pkm.ClosedLoopRobot`.
        server: A running :class:`viz.server.MeshcatServer` to share; default a
            new loopback-only server owned (and stopped) by this viewer.
        ellipse_scale: Drawing scale of the velocity ellipse, m per (m/s).
        frame: Tool frame (default ``tool``); reference: frame the tool moves on
            (default ``table`` when the robot has one, else ``world``).

    Use as a context manager, or call :meth:`close`, to stop the server.
    """

    def __init__(
        self,
        robot,
        server: MeshcatServer | None = None,
        ellipse_scale: float = 0.3,
        frame: str = "tool",
        reference: str | None = None,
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
        self._frame, self._reference = frame, reference
        self.set_robot(robot)
        self.set_camera_top()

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
        self.reference = self._reference or ("table" if robot.model.existFrame("table") else "world")
        self.frame = self._frame if robot.model.existFrame(self._frame) else robot.model.frames[-1].name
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
        self.pviz = MeshcatVisualizer(robot.model, collision, visual)
        self.pviz.initViewer(viewer=self.vis)
        self.pviz.loadViewerModel(rootNodeName="pinocchio")
        self.trace = []
        self.q = None

    def set_camera_top(self, height: float = 2.6) -> None:
        """Look down on the machine's plane (meshcat 0.3.2 has no camera calls: set the
        camera object's position under /Cameras/default/rotated, whose y is world z)."""
        self.vis["/Cameras/default"].set_transform(self._tf.translation_matrix([0.0, 0.0, 0.0]))
        self.vis["/Cameras/default/rotated/<object>"].set_property("position", [0.0, height, 0.3])
        self.vis["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
        self.vis["/Background"].set_property("bottom_color", [0.92, 0.92, 0.95])
        self.vis["/Grid"].set_property("visible", False)
        self.vis["/Axes"].set_property("visible", False)

    def frame_robot(self, q=None, direction=(1.0, -1.0, 0.7), margin: float = 4.0) -> None:
        """Point the camera at the robot, from ``direction`` (world, any length), at
        ``margin`` times the radius (m) of its body frames at q (default the shown one):
        for robots of any size (a community five-bar is 0.3 m across, the paper's
        machine 2 m).

        meshcat 0.3.2: the camera rig ``/Cameras/default`` is translated to the centre
        (the orbit target); the camera object sits in its rotated frame, whose axes are
        world (x, z, -y).
        """
        model = self.robot.model
        q = self.q if q is None else self.robot.check_q(q)
        q = pin.neutral(model) if q is None else q
        data = model.createData()
        pin.framesForwardKinematics(model, data, q)
        pts = np.array([data.oMf[i].translation for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY])
        centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
        radius = max(float(np.linalg.norm(pts - centre, axis=1).max()), 0.05)
        d = np.asarray(direction, float)
        d = d / np.linalg.norm(d) * margin * radius
        self.vis["/Cameras/default"].set_transform(self._tf.translation_matrix(centre))
        self.vis["/Cameras/default/rotated/<object>"].set_property("position", [float(d[0]), float(d[2]), float(-d[1])])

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
        # conditioning of J at the tool
        try:
            J = self.robot.jacobian(q, frame=self.frame, reference=self.reference, rows="xy")
            k = pkm.kappa(J)
        except PkmError:
            J, k = None, math.inf
        self.kappa = k
        self.vis["overlays/tool"].set_object(g.Sphere(0.03), g.MeshLambertMaterial(color=kappa_colour(k)))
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
        # velocity ellipse {J u : |u| <= 1} in the reference plane, at the tool
        if J is not None and math.isfinite(k):
            U, s, _ = np.linalg.svd(J)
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
                J = self.robot.jacobian(q, frame=self.frame, reference=self.reference)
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


def case_viewer(number: int, server: MeshcatServer | None = None) -> Viewer:
    """A viewer showing one of the paper's three cases."""
    from pkm.reproduction.cases import case

    c = case(number)
    v = Viewer(pkm.load_design(c.design), server=server)
    v.display(c.rho)
    return v
