"""What every meshcat viewer of the package shares: server, camera, overlays, clips, export.

:class:`SceneViewer` owns the visualizer (a meshcat server of its own bound to
127.0.0.1, :mod:`rmin_pin.viz.meshcat_backends`, or an offline window that only exports
HTML), the scene root ``/meshcat/<prefix>`` (:mod:`rmin_pin.viz.scene`), the overlays
of :mod:`rmin_pin.viz.overlays` (polylines, ellipses, the IFMD, markers), the framing
of the camera, meshcat clips (:mod:`rmin_pin.viz.animation`) and the static HTML page.
What is drawn and where it moves is a subclass's: :class:`~rmin_pin.viz.viewer.RobotViewer`
(the R-Min family) and :class:`~rmin_pin.viz.mechanism_viewer.MechanismViewer` (any
planar mechanism) give :meth:`SceneViewer.scene_poses`, :meth:`SceneViewer.frame_points`
and the size of a tree configuration.
"""

from __future__ import annotations

import contextlib
import io
import math
import time
import webbrowser
from collections.abc import Callable
from pathlib import Path

import numpy as np

from rmin_pin.errors import InputError
from rmin_pin.viz.animation import animation_clip, trajectory_frames
from rmin_pin.viz.meshcat_backends import LocalServer, OfflineWindow, start_local_server
from rmin_pin.viz.overlays import (
    OverlayPart,
    ellipse_parts,
    ifmd_parts,
    marker_parts,
    polyline_parts,
)
from rmin_pin.viz.scene import frame_view, meshcat_module, set_view, setup_scene

__all__ = ["DEFAULT_VIEW", "SceneViewer"]

DEFAULT_VIEW = ((0.0, -0.2), 1.2)  #: view (centre (x, z), height) [m] before any framing


class SceneViewer:
    """Base of the viewers: the visualizer, its scene root, overlays and export.

    Parameters
    ----------
    name : str
        Name of what is shown (the page title, the default prefix).
    nq : int
        Size of a tree configuration.
    viewer, open, server, view_center, view_height, prefix
        As in :class:`~rmin_pin.viz.viewer.RobotViewer`.
    """

    def __init__(
        self,
        name: str,
        nq: int,
        viewer=None,
        open: bool = False,
        *,
        server: bool = True,
        view_center: tuple[float, float] | None = None,
        view_height: float | None = None,
        prefix: str | None = None,
    ) -> None:
        self._auto_view = view_center is None and view_height is None
        view_center = DEFAULT_VIEW[0] if view_center is None else view_center
        view_height = DEFAULT_VIEW[1] if view_height is None else view_height
        if not (math.isfinite(view_height) and view_height > 0):
            raise InputError(f"view_height must be positive, got {view_height}")
        mc = meshcat_module()
        self.nq = int(nq)
        self.view_center = (float(view_center[0]), float(view_center[1]))
        self.view_height = float(view_height)
        self._server: LocalServer | None = None
        self._owns_visualizer = viewer is None
        if viewer is None:
            if server:
                self._server = start_local_server()
                with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL
                    viewer = mc.Visualizer(zmq_url=self._server.zmq_url)
            else:
                viewer = mc.Visualizer(window=OfflineWindow(title=f"rmin_pin: {name}"))
        self.visualizer = viewer
        self.prefix = prefix or name
        self._root = viewer[self.prefix]
        self._overlays: set[str] = set()
        self.q: np.ndarray | None = None  #: last tree configuration shown
        self._closed = False
        self._open = open
        setup_scene(viewer, self._root, self.view_center, self.view_height)

    def _open_browser(self) -> None:
        """Open the URL once the subclass has drawn its scene (``open=True``)."""
        if self._open:
            webbrowser.open(self.url(), new=2)

    # ------------------------------------------------------- what a subclass gives
    def scene_poses(self, q) -> dict[str, np.ndarray]:
        """Poses (4 x 4) of the moving nodes at q, by path under the scene root."""
        raise NotImplementedError

    def frame_points(self, q) -> np.ndarray:
        """Points (x, z) a view must hold to show the scene at q [m]."""
        raise NotImplementedError

    def _frame_followers(self, q0: np.ndarray) -> Callable[[np.ndarray], dict[str, np.ndarray]]:
        """``q -> poses`` of nodes drawn at ``q0`` that a clip moves too (none here)."""
        return lambda q: {}

    def _check_q(self, q) -> np.ndarray:
        arr = np.asarray(q, dtype=float)
        if arr.shape != (self.nq,):
            raise InputError(
                f"q must be a tree configuration of shape ({self.nq},), got shape {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            raise InputError(f"q must be finite, got {arr}")
        return arr

    # ------------------------------------------------------------------ camera
    def frame(self, qs, extra_points=None) -> tuple[tuple[float, float], float]:
        """Point the camera at the scene: the smallest view holding it at every
        configuration of ``qs`` (one (nq,) or (N, nq)) and ``extra_points`` ((k, 2) [m]).

        Returns the new ``(view_center, view_height)``; later displays keep this view.
        """
        qs = np.atleast_2d(np.asarray(qs, dtype=float))
        step = max(1, len(qs) // 100)  # a hundred configurations bound the motion well
        pts = [self.frame_points(q) for q in qs[::step]] + [self.frame_points(qs[-1])]
        if extra_points is not None:
            pts.append(np.atleast_2d(np.asarray(extra_points, dtype=float)))
        self.view_center, self.view_height = frame_view(np.vstack(pts))
        set_view(self.visualizer, self._root, self.view_center, self.view_height)
        self._auto_view = False
        return self.view_center, self.view_height

    def _place(self, q: np.ndarray) -> None:
        """Set the transform of every moving node at q (checked)."""
        for path, pose in self.scene_poses(q).items():
            node = self._root
            for part in path.split("/"):
                node = node[part]
            node.set_transform(pose)

    # -------------------------------------------------------------- animation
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
        _, qf = trajectory_frames(times, qs, self.nq, fps)
        return self.animate_frames(qf, fps, repetitions=repetitions, play=play)

    def animate_frames(
        self,
        qs,
        fps: float,
        repetitions: int = 1,
        play: bool = True,
        overlay_poses=None,
        extra_points=None,
    ) -> int:
        """Load configurations already sampled at ``fps`` frames per second as a clip.

        Each frame keys every moving node (:meth:`scene_poses`) and what the subclass
        moves with them. The view frames every configuration unless a view was given
        or framed before.

        Parameters
        ----------
        qs : array_like, shape (n, nq)
            Tree configuration of each frame.
        fps : float
            Frames per second of the clip's playback [1/s].
        repetitions, play
            As in :meth:`animate`.
        overlay_poses : sequence of dict, optional
            For each frame, poses (4 x 4) of overlay nodes by path under the scene root
            (e.g. ``"overlays/ifmd"``), drawn beforehand.
        extra_points : array_like, shape (k, 2), optional
            Points (x, z) [m] the framed view must hold besides the scene.

        Returns
        -------
        int
            Number of frames.
        """
        qf = np.atleast_2d(np.asarray(qs, dtype=float))
        for q in (qf[0], qf[-1]):
            self._check_q(q)
        if not (math.isfinite(fps) and fps > 0):
            raise InputError(f"fps must be positive, got {fps}")
        if overlay_poses is not None and len(overlay_poses) != len(qf):
            raise InputError(f"overlay_poses: {len(overlay_poses)} frames, qs: {len(qf)}")
        if self._auto_view:
            self.frame(qf, extra_points)
        self.display(qf[0])
        follow = self._frame_followers(qf[0])

        def frames():
            for k, q in enumerate(qf):
                poses = self.scene_poses(q)
                poses.update(follow(q))
                if overlay_poses is not None:
                    poses.update(overlay_poses[k])
                yield poses

        anim = animation_clip(self._root, frames(), fps)
        self.visualizer.set_animation(anim, play=play, repetitions=int(repetitions))
        return len(qf)

    def display(self, q) -> None:
        """Show the scene at tree configuration q (a subclass adds what it draws)."""
        raise NotImplementedError

    def play(self, times, qs, speed: float = 1.0, fps: float = 30.0) -> int:
        """Stream a trajectory from Python at real time (``speed`` x), frame by frame.

        Sends ``fps`` configurations per wall-clock second to the live viewer and blocks
        for ``(times[-1] - times[0]) / speed`` seconds; returns the number of frames sent.
        """
        if not (math.isfinite(speed) and speed > 0):
            raise InputError(f"speed must be positive, got {speed}")
        # fps frames per wall-clock second
        tf, qf = trajectory_frames(times, qs, self.nq, fps / speed)
        start = time.perf_counter()
        for k, q in enumerate(qf):
            delay = (tf[k] - tf[0]) / speed - (time.perf_counter() - start)
            if delay > 0:
                time.sleep(delay)
            self.display(q)
        return len(qf)

    # --------------------------------------------------------------- overlays
    def _draw(self, name: str, parts: tuple[OverlayPart, ...]) -> None:
        """Replace the overlay ``name`` by ``parts`` (built, hence checked, beforehand)."""
        if not name or "/" in name:
            raise InputError(f"overlay name must be a non-empty word without '/', got {name!r}")
        self._overlays.add(name)
        node = self._root["overlays"][name]
        node.delete()
        for part in parts:
            target = node if part.child is None else node[part.child]
            target.set_object(part.geometry, part.material)
            if part.pose is not None:
                target.set_transform(part.pose)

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
        self._draw(name, polyline_parts(points, color, width, closed))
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
        self._draw(name, ellipse_parts(matrix, center, scale, color, opacity, segments))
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
        self._draw(name, ifmd_parts(point, direction, foam_thickness, radius, length))
        return name

    def add_marker(self, point, name: str = "marker", radius: float = 0.01, color=0x000000) -> str:
        """Draw a small sphere at a point (x, z) of the plane [m]."""
        self._draw(name, marker_parts(point, radius, color))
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

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _where(self) -> str:
        return self._server.web_url if self._server else type(self.visualizer.window).__name__
