"""Meshcat viewer of the robots: configurations, equilibria, trajectories and overlays.

The robot is drawn from the visual elements of its URDF (cylinders and spheres with the
URDF colours: proximal links dark grey, distal links (i, 2) blue and (i, 3) orange, the
preload bar green, the leg tips red), placed by Pinocchio's forward kinematics
(``updateGeometryPlacements``). The plane of motion is (x, z) with z up; the camera
looks along +y from the -y side, so the robot is seen face-on with x to the right, as in
the paper's figures.

Scene layout (meshcat paths)::

    /meshcat/<prefix>                 root, shifted so that ``view_center`` is at the
                                      viewer's origin (the orbit target of the camera)
    /meshcat/<prefix>/robot/<geom>    one node per URDF visual (e.g. ``link_12_0``)
    /meshcat/<prefix>/overlays/<name> polylines, ellipses, the IFMD, markers

Overlays lie slightly behind the plane of the links (at +y) so that the robot is drawn
in front of them. By default the viewer starts its own meshcat server bound to
127.0.0.1 (:mod:`rmin_pin.viz.meshcat_backends`); ``server=False`` keeps the scene in the
process and only exports HTML.
"""

from __future__ import annotations

import contextlib
import io
import math
import time
import warnings
import webbrowser
from pathlib import Path

import numpy as np
import pinocchio as pin

from rmin_pin.core.robot import Robot
from rmin_pin.errors import ModelError
from rmin_pin.statics.equilibrium import (
    Equilibrium,
    forward_geometrico_static,
    inverse_geometrico_static,
)
from rmin_pin.viz.meshcat_backends import LocalServer, OfflineWindow, start_local_server

__all__ = ["RobotViewer", "motor_sliders"]

_OVERLAY_DEPTH = 0.03  # [m] overlays are drawn at y = +0.03, behind the links (|y| <= 0.015)
_FOV = 30.0  # [deg] vertical field of view of the camera
_MESHCAT_CYLINDER_TO_URDF = np.array(  # meshcat cylinders lie along y, URDF ones along z
    [[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)


def _meshcat():
    """meshcat, imported lazily (its server module warns about a pyzmq deprecation)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=DeprecationWarning)
        import meshcat
        import meshcat.animation
        import meshcat.geometry
    return meshcat


def _color(value) -> int:
    """0xRRGGBB from an int or an (r, g, b) tuple in [0, 1]."""
    if isinstance(value, (int, np.integer)):
        if not 0 <= int(value) <= 0xFFFFFF:
            raise ValueError(f"colour {value!r} is not 0xRRGGBB")
        return int(value)
    rgb = np.asarray(value, dtype=float)
    if rgb.shape not in ((3,), (4,)) or np.any(rgb < 0) or np.any(rgb > 1):
        raise ValueError(f"colour must be 0xRRGGBB or (r, g, b) in [0, 1], got {value!r}")
    r, g, b = (int(round(255 * c)) for c in rgb[:3])
    return (r << 16) | (g << 8) | b


def _xz_points(points, name: str, min_points: int) -> np.ndarray:
    arr = np.asarray(points, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < min_points:
        raise ValueError(
            f"{name} must have shape (k, 2) with k >= {min_points} (x, z rows), got {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr


def _translation(x: float, y: float, z: float) -> np.ndarray:
    t = np.eye(4)
    t[:3, 3] = (x, y, z)
    return t


def _ribbon(points: np.ndarray, width: float, depth: float):
    """Triangles of a flat band of ``width`` along a polyline in the (x, z) plane."""
    verts, faces = [], []
    for a, b in zip(points[:-1], points[1:], strict=True):
        t = b - a
        length = math.hypot(*t)
        if length == 0.0:
            continue
        n = 0.5 * width * np.array([-t[1], t[0]]) / length
        k = len(verts)
        for p in (a + n, a - n, b - n, b + n):
            verts.append((p[0], depth, p[1]))
        faces += [(k, k + 1, k + 2), (k, k + 2, k + 3)]
    return np.array(verts, dtype=float).reshape(-1, 3), np.array(faces, dtype=int).reshape(-1, 3)


def _axis_frame(point: np.ndarray, direction: np.ndarray, offset: float, depth: float):
    """Pose putting a meshcat cylinder (axis y) along ``direction`` at ``point + offset d``."""
    d = direction
    rot = np.array([[d[1], d[0], 0.0], [0.0, 0.0, -1.0], [-d[0], d[1], 0.0]])
    pose = np.eye(4)
    pose[:3, :3] = rot
    c = point + offset * d
    pose[:3, 3] = (c[0], depth, c[1])
    return pose


class RobotViewer:
    """A meshcat viewer of one robot of the paper.

    Parameters
    ----------
    robot : Robot
        The robot (:func:`rmin_pin.load`).
    viewer : meshcat.Visualizer, optional
        Draw into this visualizer (you own its server). Default: a new one.
    open : bool
        Open the viewer's URL in a web browser.
    server : bool
        When ``viewer`` is None: True starts a meshcat server bound to 127.0.0.1 in a
        subprocess (stopped by :meth:`close`, at exit or when the viewer is collected);
        False keeps the scene in this process (no server; :meth:`static_html` works,
        :meth:`url` does not).
    view_center : (float, float)
        Point (x, z) of the plane shown at the centre of the view [m].
    view_height : float
        Height of the plane shown in the view [m].
    prefix : str, optional
        Name of the scene root (default: the robot's name); use distinct prefixes to
        show several robots in one visualizer.

    Examples
    --------
    >>> robot = rmin_pin.load("rmin")
    >>> v = RobotViewer(robot, server=False)
    >>> eq = v.display_equilibrium(inverse_geometrico_static(robot, [0.0, -0.48]))
    >>> v.save_html("rmin.html")
    """

    def __init__(
        self,
        robot: Robot,
        viewer=None,
        open: bool = False,
        *,
        server: bool = True,
        view_center: tuple[float, float] = (0.0, -0.2),
        view_height: float = 1.2,
        prefix: str | None = None,
    ) -> None:
        if not isinstance(robot, Robot):
            raise TypeError(f"robot must be a rmin_pin Robot, got {type(robot).__name__}")
        if not (math.isfinite(view_height) and view_height > 0):
            raise ValueError(f"view_height must be positive, got {view_height}")
        mc = _meshcat()
        self.robot = robot
        self.view_center = tuple(float(c) for c in view_center)
        self.view_height = float(view_height)
        self._server: LocalServer | None = None
        self._owns_visualizer = viewer is None
        if viewer is None:
            if server:
                self._server = start_local_server()
                with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL
                    viewer = mc.Visualizer(zmq_url=self._server.zmq_url)
            else:
                viewer = mc.Visualizer(window=OfflineWindow(title=f"rmin_pin: {robot.name}"))
        self.visualizer = viewer
        self.prefix = prefix or robot.name
        self._root = viewer[self.prefix]
        self._geom_model = pin.buildGeomFromUrdfString(
            robot.model, robot.urdf, pin.GeometryType.VISUAL
        )
        self._data = robot.model.createData()
        self._geom_data = self._geom_model.createData()
        self._corrections: list[np.ndarray] = []
        self._overlays: set[str] = set()
        self.equilibrium: Equilibrium | None = None  #: last equilibrium shown
        self.q: np.ndarray | None = None  #: last tree configuration shown
        self._closed = False
        self._setup_scene()
        self._load_robot()
        if open:
            webbrowser.open(self.url(), new=2)

    # ------------------------------------------------------------------ scene
    def _setup_scene(self) -> None:
        mc = _meshcat()
        vis = self.visualizer
        for key in ("top_color", "bottom_color"):
            vis["/Background"].set_property(key, [1.0, 1.0, 1.0])
        vis["/Grid"].set_property("visible", False)
        vis["/Axes"].set_property("visible", False)
        distance = 0.5 * self.view_height / math.tan(math.radians(_FOV) / 2)
        camera = mc.geometry.PerspectiveCamera(fov=_FOV, aspect=1.0, near=0.05, far=100.0)
        vis["/Cameras/default/rotated"].set_object(camera)
        # the camera frame is rotated (y up -> z up): its +z is the world's -y
        vis["/Cameras/default/rotated/<object>"].set_property("position", [0.0, 0.0, distance])
        cx, cz = self.view_center
        self._root.set_transform(_translation(-cx, 0.0, -cz))

    def _load_robot(self) -> None:
        mc = _meshcat()
        robot_vis = self._root["robot"]
        for obj in self._geom_model.geometryObjects:
            shape = obj.geometry
            kind = type(shape).__name__
            if kind == "Cylinder":
                geometry = mc.geometry.Cylinder(2.0 * shape.halfLength, shape.radius)
                correction = _MESHCAT_CYLINDER_TO_URDF
            elif kind == "Sphere":
                geometry = mc.geometry.Sphere(shape.radius)
                correction = np.eye(4)
            elif kind == "Box":
                geometry = mc.geometry.Box(list(2.0 * np.asarray(shape.halfSide)))
                correction = np.eye(4)
            else:
                raise ModelError(
                    f"visual {obj.name!r} of {self.robot.name} is a {kind}; the viewer draws "
                    "cylinders, spheres and boxes"
                )
            rgba = np.asarray(obj.meshColor, dtype=float)
            material = mc.geometry.MeshPhongMaterial(color=_color(rgba[:3]), opacity=rgba[3])
            robot_vis[obj.name].set_object(geometry, material)
            self._corrections.append(correction)

    def visual_names(self) -> list[str]:
        """Names of the robot's visual nodes (``<link>_<k>``, from the URDF)."""
        return [obj.name for obj in self._geom_model.geometryObjects]

    def _check_q(self, q) -> np.ndarray:
        arr = np.asarray(q, dtype=float)
        if arr.shape != (self.robot.nq,):
            raise ValueError(
                f"q must be a tree configuration of shape ({self.robot.nq},) "
                f"{list(self.robot.coordinate_names)}, got shape {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"q must be finite, got {arr}")
        return arr

    def visual_poses(self, q) -> dict[str, np.ndarray]:
        """World poses (4 x 4, robot frame) of the visual nodes at tree configuration q."""
        q = self._check_q(q)
        pin.forwardKinematics(self.robot.model, self._data, q)
        pin.updateGeometryPlacements(
            self.robot.model, self._data, self._geom_model, self._geom_data
        )
        return {
            obj.name: self._geom_data.oMg[i].homogeneous @ self._corrections[i]
            for i, obj in enumerate(self._geom_model.geometryObjects)
        }

    # ---------------------------------------------------------------- display
    def display(self, q) -> None:
        """Show the robot at tree configuration q (``robot.coordinate_names`` order).

        Raises
        ------
        ValueError
            If q does not have shape ``(robot.nq,)`` or is not finite.
        """
        poses = self.visual_poses(q)
        robot_vis = self._root["robot"]
        for name, pose in poses.items():
            robot_vis[name].set_transform(pose)
        self.q = np.array(q, dtype=float)

    def display_equilibrium(self, eq: Equilibrium) -> Equilibrium:
        """Show an equilibrium of the geometrico-static model (Eq. 4); returns it."""
        if not isinstance(eq, Equilibrium):
            raise TypeError(f"eq must be an Equilibrium, got {type(eq).__name__}")
        if eq.robot != self.robot.name:
            raise ValueError(f"equilibrium of {eq.robot!r} shown on {self.robot.name!r}")
        self.display(eq.q)
        self.equilibrium = eq
        return eq

    def display_motor_angles(self, qa, guess: Equilibrium | None = None, **kwargs) -> Equilibrium:
        """Solve the forward geometrico-static model at motor angles qa and show it.

        ``guess`` defaults to the last equilibrium shown (warm start); other keyword
        arguments go to :func:`rmin_pin.statics.equilibrium.forward_geometrico_static`. On an error
        (:class:`NoEquilibriumError`, :class:`ConvergenceError`) the view is unchanged.
        """
        if guess is None:
            guess = self.equilibrium
        eq = forward_geometrico_static(self.robot, qa, guess=guess, **kwargs)
        return self.display_equilibrium(eq)

    def set_visible(self, name: str, visible: bool) -> None:
        """Show or hide ``"robot"``, one visual (e.g. ``"rod_0"``) or an overlay."""
        if name == "robot":
            self._root["robot"].set_property("visible", bool(visible))
        elif name in self.visual_names():
            self._root["robot"][name].set_property("visible", bool(visible))
        elif name in self._overlays:
            self._root["overlays"][name].set_property("visible", bool(visible))
        else:
            raise KeyError(
                f"no object {name!r}; use 'robot', a visual ({', '.join(self.visual_names())}) "
                f"or an overlay ({', '.join(sorted(self._overlays)) or 'none yet'})"
            )

    # -------------------------------------------------------------- animation
    def _frames(self, times, qs, fps: float) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(times, dtype=float)
        q = np.asarray(qs, dtype=float)
        if t.ndim != 1 or t.size < 1:
            raise ValueError(f"times must be a 1-D array, got shape {t.shape}")
        if q.shape != (t.size, self.robot.nq):
            raise ValueError(
                f"qs must have shape ({t.size}, {self.robot.nq}) (one tree configuration "
                f"per time), got {q.shape}"
            )
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q))):
            raise ValueError("times and qs must be finite")
        if np.any(np.diff(t) <= 0):
            raise ValueError("times must be strictly increasing")
        if not (math.isfinite(fps) and fps > 0):
            raise ValueError(f"fps must be positive, got {fps}")
        n = int(math.floor((t[-1] - t[0]) * fps + 1e-9)) + 1
        tf = t[0] + np.arange(n) / fps
        qf = np.column_stack([np.interp(tf, t, q[:, j]) for j in range(q.shape[1])])
        return tf, qf

    def animate(self, times, qs, fps: float = 30.0, repetitions: int = 1, play: bool = True) -> int:
        """Load a trajectory as a meshcat animation played in the browser at real time.

        The configurations are interpolated linearly at ``fps`` frames per second of
        trajectory time, so the clip lasts ``times[-1] - times[0]`` seconds. The clip is
        part of the scene: :meth:`static_html` exports it (play it from the page's
        "Animations" controls).

        Parameters
        ----------
        times : array_like, shape (N,)
            Strictly increasing times [s].
        qs : array_like, shape (N, nq)
            Tree configurations at those times.
        fps : float
            Frame rate of the clip [1/s].
        repetitions : int
            Number of times the browser plays the clip.
        play : bool
            Start playing as soon as it is loaded.

        Returns
        -------
        int
            Number of frames.
        """
        mc = _meshcat()
        _, qf = self._frames(times, qs, fps)
        anim = mc.animation.Animation(default_framerate=fps)
        for k, q in enumerate(qf):
            with anim.at_frame(self._root, k) as frame:
                for name, pose in self.visual_poses(q).items():
                    frame["robot"][name].set_transform(pose)
        self.visualizer.set_animation(anim, play=play, repetitions=int(repetitions))
        self.display(qf[0])
        return len(qf)

    def play(self, times, qs, speed: float = 1.0, fps: float = 30.0) -> int:
        """Stream a trajectory from Python at real time (``speed`` x), frame by frame.

        Sends ``fps`` configurations per wall-clock second to the live viewer and blocks
        for ``(times[-1] - times[0]) / speed`` seconds; returns the number of frames sent.
        """
        if not (math.isfinite(speed) and speed > 0):
            raise ValueError(f"speed must be positive, got {speed}")
        tf, qf = self._frames(times, qs, fps / speed)  # fps frames per wall-clock second
        start = time.perf_counter()
        for k, q in enumerate(qf):
            delay = (tf[k] - tf[0]) / speed - (time.perf_counter() - start)
            if delay > 0:
                time.sleep(delay)
            self.display(q)
        return len(qf)

    # --------------------------------------------------------------- overlays
    def _overlay(self, name: str):
        if not name or "/" in name:
            raise ValueError(f"overlay name must be a non-empty word without '/', got {name!r}")
        self._overlays.add(name)
        node = self._root["overlays"][name]
        node.delete()
        return node

    def add_polyline(
        self,
        points,
        name: str = "polyline",
        color=0x222222,
        width: float = 0.004,
        closed: bool = False,
    ) -> str:
        """Draw a polyline of the (x, z) plane, e.g. a workspace boundary.

        Parameters
        ----------
        points : array_like, shape (k, 2)
            Vertices (x, z) [m], k >= 2.
        name : str
            Overlay name (replaces an overlay of the same name).
        color : int or (r, g, b)
            Colour.
        width : float
            Width of the drawn band [m] (browsers draw WebGL lines 1 px wide, so the
            polyline is a flat band of triangles).
        closed : bool
            Join the last vertex to the first.

        Returns
        -------
        str
            The overlay name.
        """
        mc = _meshcat()
        pts = _xz_points(points, "points", 2)
        if not (math.isfinite(width) and width > 0):
            raise ValueError(f"width must be positive, got {width}")
        if closed:
            pts = np.vstack([pts, pts[:1]])
        verts, faces = _ribbon(pts, width, _OVERLAY_DEPTH)
        if len(faces) == 0:
            raise ValueError("points must contain at least two distinct vertices")
        node = self._overlay(name)
        node.set_object(
            mc.geometry.TriangularMeshGeometry(verts, faces),
            mc.geometry.MeshBasicMaterial(color=_color(color)),
        )
        return name

    def add_ellipse(
        self,
        matrix,
        center,
        name: str = "ellipse",
        scale: float | None = None,
        color=0x8E44AD,
        opacity: float = 0.3,
        segments: int = 64,
    ) -> str:
        """Draw the ellipse {center + scale K u : |u| = 1} of a symmetric 2 x 2 matrix K.

        For a stiffness matrix K (Appendix C, N/m) the semi-axes lie along the
        principal directions, of lengths ``scale`` times the principal stiffnesses: the
        larger the ellipse, the stiffer the robot in that direction (Fig. 13). Pass one
        ``scale`` to several ellipses to compare them; by default the largest semi-axis
        is 0.1 m.

        Parameters
        ----------
        matrix : array_like, shape (2, 2)
            Symmetric positive semi-definite matrix in the (x, z) basis.
        center : array_like, shape (2,)
            Centre (x, z) [m].
        scale : float, optional
            Metres per unit of the matrix (m per N/m for a stiffness).
        """
        mc = _meshcat()
        k = np.asarray(matrix, dtype=float)
        c = np.asarray(center, dtype=float)
        if k.shape != (2, 2) or not np.all(np.isfinite(k)):
            raise ValueError(f"matrix must be a finite 2 x 2 array, got shape {k.shape}")
        if c.shape != (2,) or not np.all(np.isfinite(c)):
            raise ValueError(f"center must be a finite (x, z) pair, got {center!r}")
        if not np.allclose(k, k.T, rtol=1e-6, atol=1e-12 * max(1.0, np.abs(k).max())):
            raise ValueError(f"matrix must be symmetric, got {k.tolist()}")
        k = 0.5 * (k + k.T)
        eig = np.linalg.eigvalsh(k)
        if eig[0] < -1e-9 * max(abs(eig[-1]), 1e-300) or eig[-1] <= 0:
            raise ValueError(
                f"matrix must be positive semi-definite and nonzero, eigenvalues {eig}"
            )
        if scale is None:
            scale = 0.1 / eig[-1]
        if not (math.isfinite(scale) and scale > 0):
            raise ValueError(f"scale must be positive, got {scale}")
        angle = np.linspace(0.0, 2.0 * math.pi, int(segments), endpoint=False)
        boundary = c + scale * (k @ np.vstack([np.cos(angle), np.sin(angle)])).T
        ring = np.vstack([boundary, boundary[:1]])
        fill_verts = np.array([(p[0], _OVERLAY_DEPTH, p[1]) for p in np.vstack([c, boundary])])
        m = len(boundary)
        fill_faces = np.array([(0, 1 + j, 1 + (j + 1) % m) for j in range(m)])
        node = self._overlay(name)
        fill_material = mc.geometry.MeshBasicMaterial(color=_color(color), opacity=opacity)
        node["fill"].set_object(
            mc.geometry.TriangularMeshGeometry(fill_verts, fill_faces), fill_material
        )
        verts, faces = _ribbon(ring, 0.002, _OVERLAY_DEPTH - 0.001)
        node["outline"].set_object(
            mc.geometry.TriangularMeshGeometry(verts, faces),
            mc.geometry.MeshBasicMaterial(color=_color(color)),
        )
        return name

    def add_ifmd(
        self,
        point,
        direction,
        name: str = "ifmd",
        foam_thickness: float = 0.02,
        radius: float = 0.04,
        length: float = 0.15,
    ) -> str:
        """Draw the impact force measuring device (IFMD, Sec. 5.1, Fig. 9).

        The foam face touches ``point``; the device (foam, then the translating
        impactor) extends from it along ``direction``, the IFMD axis: the direction the
        robot pushes the impactor (angle θc of Table 4).

        Parameters
        ----------
        point : array_like, shape (2,)
            Contact point (x, z) on the foam surface [m].
        direction : float or array_like, shape (2,)
            Angle θc from +x in the (x, z) plane [rad], or a vector (x, z).
        foam_thickness, radius, length : float
            Foam thickness, device radius and impactor length [m] (drawing only).
        """
        mc = _meshcat()
        p = np.asarray(point, dtype=float)
        if p.shape != (2,) or not np.all(np.isfinite(p)):
            raise ValueError(f"point must be a finite (x, z) pair, got {point!r}")
        d = np.asarray(direction, dtype=float)
        if d.shape == ():
            d = np.array([math.cos(float(d)), math.sin(float(d))])
        if d.shape != (2,) or not np.all(np.isfinite(d)) or np.linalg.norm(d) == 0:
            raise ValueError(
                f"direction must be an angle [rad] or a nonzero (x, z) vector, got {direction!r}"
            )
        d = d / np.linalg.norm(d)
        for v, label in (
            (foam_thickness, "foam_thickness"),
            (radius, "radius"),
            (length, "length"),
        ):
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{label} must be positive, got {v}")
        node = self._overlay(name)
        node["foam"].set_object(
            mc.geometry.Cylinder(foam_thickness, radius),
            mc.geometry.MeshPhongMaterial(color=0xF2D16B),
        )
        node["foam"].set_transform(_axis_frame(p, d, 0.5 * foam_thickness, 0.0))
        node["impactor"].set_object(
            mc.geometry.Cylinder(length, 0.6 * radius),
            mc.geometry.MeshPhongMaterial(color=0x9AA0A6),
        )
        node["impactor"].set_transform(_axis_frame(p, d, foam_thickness + 0.5 * length, 0.0))
        return name

    def add_marker(self, point, name: str = "marker", radius: float = 0.01, color=0x000000) -> str:
        """Draw a small sphere at a point (x, z) of the plane [m]."""
        mc = _meshcat()
        p = np.asarray(point, dtype=float)
        if p.shape != (2,) or not np.all(np.isfinite(p)):
            raise ValueError(f"point must be a finite (x, z) pair, got {point!r}")
        node = self._overlay(name)
        node.set_object(
            mc.geometry.Sphere(radius), mc.geometry.MeshPhongMaterial(color=_color(color))
        )
        node.set_transform(_translation(p[0], 0.0, p[1]))
        return name

    def remove(self, name: str) -> None:
        """Remove an overlay."""
        if name not in self._overlays:
            raise KeyError(f"no overlay {name!r}; overlays: {', '.join(sorted(self._overlays))}")
        self._root["overlays"][name].delete()
        self._overlays.discard(name)

    def overlays(self) -> list[str]:
        """Names of the overlays drawn."""
        return sorted(self._overlays)

    # ----------------------------------------------------------------- export
    def static_html(self) -> str:
        """Self-contained HTML page of the scene (and of its animation, if any)."""
        return self.visualizer.static_html()

    def save_html(self, path) -> Path:
        """Write :meth:`static_html` to ``path``; returns the path."""
        out = Path(path)
        out.write_text(self.static_html(), encoding="utf-8")
        return out

    def url(self) -> str:
        """URL of the live viewer (``http://127.0.0.1:<port>/static/``).

        Raises
        ------
        RuntimeError
            For an offline viewer (``server=False``), which has no server.
        """
        url = getattr(self.visualizer.window, "web_url", None)
        if not url:
            raise RuntimeError("this viewer has no server (server=False): use static_html()")
        return url

    def close(self) -> None:
        """Stop the server this viewer started, if any (idempotent)."""
        if self._closed:
            return
        self._closed = True
        if self._owns_visualizer:
            socket = getattr(self.visualizer.window, "zmq_socket", None)
            if socket is not None:
                socket.close(linger=0)
        if self._server is not None:
            self._server.close()

    def __enter__(self) -> RobotViewer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        where = self._server.web_url if self._server else type(self.visualizer.window).__name__
        return f"RobotViewer({self.robot.name!r}, {where})"


def motor_sliders(
    viewer: RobotViewer, qa=None, step: float = 0.005, continuous_update: bool = True
):
    """Notebook sliders of the two motor angles driving a viewer (needs ipywidgets).

    Each move solves the forward geometrico-static model (warm-started at the previous
    equilibrium) and shows it; a label gives p, the motor torques and the stability, or
    the error when no equilibrium exists in the working mode (the view then keeps the
    last equilibrium). The slider ranges are inequalities (11)-(12).

    Parameters
    ----------
    viewer : RobotViewer
        The viewer to drive.
    qa : array_like, shape (2,), optional
        Initial motor angles [rad]; default: the equilibrium shown, else the inverse
        geometrico-static model at P = (0, -0.48) m.
    step : float
        Slider step [rad].

    Returns
    -------
    ipywidgets.VBox
        The two sliders and the label; display it as the last expression of a cell.

    Raises
    ------
    ImportError
        If ipywidgets is not installed (``pip install ipywidgets``).
    """
    try:
        import ipywidgets as widgets
    except ImportError as exc:
        raise ImportError(
            "motor_sliders needs ipywidgets, which rmin_pin does not install: "
            "pip install ipywidgets"
        ) from exc
    from rmin_pin.errors import RMinError

    robot = viewer.robot
    if qa is None:
        if viewer.equilibrium is None:
            viewer.display_equilibrium(inverse_geometrico_static(robot, [0.0, -0.48]))
        qa = viewer.equilibrium.qa
    else:
        viewer.display_motor_angles(qa)
    mode = robot.params.working_mode
    label = widgets.Label()
    sliders = []
    for k, (name, bounds) in enumerate((("q11", mode.q11), ("q21", mode.q21))):
        sliders.append(
            widgets.FloatSlider(
                value=float(qa[k]),
                min=bounds[0],
                max=bounds[1],
                step=step,
                description=f"{name} [rad]",
                continuous_update=continuous_update,
                readout_format=".3f",
            )
        )

    def describe(eq: Equilibrium) -> str:
        tau = ", ".join(f"{t:.2f}" for t in eq.motor_torques)
        return (
            f"P = ({eq.p[0]:.4f}, {eq.p[1]:.4f}) m, torques = [{tau}] N m, "
            f"{'stable' if eq.stable else 'UNSTABLE'}"
        )

    def update(_change=None) -> None:
        try:
            eq = viewer.display_motor_angles([s.value for s in sliders])
        except RMinError as exc:
            label.value = f"no equilibrium shown: {exc}"
        else:
            label.value = describe(eq)

    for s in sliders:
        s.observe(update, names="value")
    label.value = describe(viewer.equilibrium)
    return widgets.VBox([*sliders, label])
