"""Meshcat viewer of the robots: configurations, equilibria, trajectories and overlays.

The robot is drawn from its Pinocchio visual model (``robot.visual_model``: the URDF's
cylinders and spheres with the URDF colours, proximal links dark grey, distal links
(i, 2) blue and (i, 3) orange, the preload bar green, the leg tips red, and gold joint
spheres), placed by Pinocchio's forward kinematics (``updateGeometryPlacements``), in
the scene of :mod:`rmin_pin.viz.scene` (plane (x, z) seen face-on, z up) with the base,
motors, ground grid and labels of :mod:`rmin_pin.viz.fixtures` and the overlays of
:mod:`rmin_pin.viz.overlays`. Unless a view is given, the camera frames the whole robot
(the preload rod included) at the first configuration shown. By default the
viewer starts its own meshcat server bound to 127.0.0.1
(:mod:`rmin_pin.viz.meshcat_backends`); ``server=False`` keeps the scene in the process
and only exports HTML. :func:`motor_sliders` (:mod:`rmin_pin.viz.sliders`) drives a
viewer from a notebook.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from rmin_pin.core.checks import require_design
from rmin_pin.core.robot import Robot
from rmin_pin.core.stop import STOP_SIGNS, stop_geometry
from rmin_pin.errors import InputError
from rmin_pin.statics.equilibrium import Equilibrium, forward_geometrico_static
from rmin_pin.viz.animation import stop_follower
from rmin_pin.viz.fixtures import (
    base_parts,
    extent_points,
    grid_parts,
    label_part,
    label_points,
    label_pose,
    motor_parts,
)
from rmin_pin.viz.overlays import OverlayPart, stop_parts
from rmin_pin.viz.scene import meshcat_visual
from rmin_pin.viz.scene_viewer import DEFAULT_VIEW, SceneViewer

__all__ = ["DEFAULT_VIEW", "STOP_ACTIVE_GAP", "RobotViewer"]

STOP_ACTIVE_GAP = 1e-9  #: [rad] a joint this close to its stop (or past it) is drawn active
#: groups of the scene :meth:`RobotViewer.set_visible` shows or hides besides the robot
SCENE_GROUPS = ("fixtures", "labels")


class RobotViewer(SceneViewer):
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
    view_center : (float, float), optional
        Point (x, z) of the plane shown at the centre of the view [m].
    view_height : float, optional
        Height of the plane shown in the view [m]. When neither is given, the view
        frames the robot at the first configuration shown (:meth:`frame`); until then
        it is :data:`DEFAULT_VIEW`.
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
        view_center: tuple[float, float] | None = None,
        view_height: float | None = None,
        prefix: str | None = None,
    ) -> None:
        if not isinstance(robot, Robot):
            raise TypeError(f"robot must be a rmin_pin Robot, got {type(robot).__name__}")
        self.robot = robot
        super().__init__(
            robot.name,
            robot.nq,
            viewer,
            open,
            server=server,
            view_center=view_center,
            view_height=view_height,
            prefix=prefix,
        )
        self._geom_model = robot.visual_model
        self._data = robot.model.createData()
        self._geom_data = self._geom_model.createData()
        self._corrections: list[np.ndarray] = []
        self.equilibrium: Equilibrium | None = None  #: last equilibrium shown
        self._load_robot()
        self._load_fixtures()
        self._open_browser()

    # ------------------------------------------------------------------ scene
    def _load_robot(self) -> None:
        robot_vis = self._root["robot"]
        for obj in self._geom_model.geometryObjects:
            geometry, material, correction = meshcat_visual(obj, self.robot.name)
            robot_vis[obj.name].set_object(geometry, material)
            self._corrections.append(correction)

    def _load_fixtures(self) -> None:
        """Base, motors and grid (fixed), and the labels (placed by :meth:`display`)."""
        fixtures = self._root["fixtures"]
        for part in (*base_parts(self.robot.params), *motor_parts(self.robot.params),
                     *grid_parts()):  # fmt: skip
            fixtures[part.child].set_object(part.geometry, part.material)
            if part.pose is not None:
                fixtures[part.child].set_transform(part.pose)
        self._labels = label_points(self.robot.params)
        self._show_labels = True
        self._root["labels"].set_property("visible", False)  # until a configuration is shown
        for name in self._labels:
            part = label_part(name, (0.0, 0.0))
            self._root["labels"][name].set_object(part.geometry, part.material)

    def visual_names(self) -> list[str]:
        """Names of the robot's visual nodes (``robot.visual_model``: ``<link>_<k>`` from
        the URDF, ``joint_O<i><j>``)."""
        return [obj.name for obj in self._geom_model.geometryObjects]

    def label_names(self) -> list[str]:
        """Names of the labelled points (``O_ij``, ``P``, and ``A`` for R-Min)."""
        return list(self._labels)

    def _check_q(self, q) -> np.ndarray:
        arr = np.asarray(q, dtype=float)
        if arr.shape != (self.robot.nq,):
            raise InputError(
                f"q must be a tree configuration of shape ({self.robot.nq},) "
                f"{list(self.robot.coordinate_names)}, got shape {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            raise InputError(f"q must be finite, got {arr}")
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

    def scene_poses(self, q) -> dict[str, np.ndarray]:
        """Poses (4 x 4) of the moving nodes at tree configuration q, by path under the
        scene root: ``robot/<visual>`` and ``labels/<point>``."""
        poses = {f"robot/{name}": pose for name, pose in self.visual_poses(q).items()}
        points = self.robot.points(np.asarray(q, dtype=float))
        for name in self._labels:
            poses[f"labels/{name}"] = label_pose(name, points[name])
        return poses

    def frame_points(self, q) -> np.ndarray:
        """Points (x, z) a view must hold to show the robot at q [m]: its named points,
        the far end of the preload rod, the motors and the labels."""
        return extent_points(self.robot, self._check_q(q), self._labels)

    # ---------------------------------------------------------------- display
    def display(self, q) -> None:
        """Show the robot at tree configuration q (``robot.coordinate_names`` order).

        The first configuration shown frames the view unless one was given.

        Raises
        ------
        ValueError
            If q does not have shape ``(robot.nq,)`` or is not finite.
        """
        q = self._check_q(q)
        if self._auto_view:
            self.frame(q)
        self._place(q)
        if self.q is None and self._show_labels:
            self._root["labels"].set_property("visible", True)
        self.q = np.array(q, dtype=float)
        if stop_geometry(self.robot) is not None:
            self.add_stops(self.q)

    def display_equilibrium(self, eq: Equilibrium) -> Equilibrium:
        """Show an equilibrium of the geometrico-static model (Eq. 4); returns it."""
        if not isinstance(eq, Equilibrium):
            raise TypeError(f"eq must be an Equilibrium, got {type(eq).__name__}")
        require_design(self.robot, eq.design_hash, eq.robot, "an equilibrium")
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
        """Show or hide ``"robot"``, ``"fixtures"`` (base, motors, grid), ``"labels"``,
        one visual (e.g. ``"rod_0"``) or an overlay."""
        if name in ("robot", *SCENE_GROUPS):
            if name == "labels":
                self._show_labels = bool(visible)
                if self.q is None:  # no configuration shown yet: they appear with it
                    return
            self._root[name].set_property("visible", bool(visible))
        elif name in self.visual_names():
            self._root["robot"][name].set_property("visible", bool(visible))
        elif name in self._overlays:
            self._root["overlays"][name].set_property("visible", bool(visible))
        else:
            raise KeyError(
                f"no object {name!r}; use 'robot', 'fixtures', 'labels', a visual "
                f"({', '.join(self.visual_names())}) "
                f"or an overlay ({', '.join(sorted(self._overlays)) or 'none yet'})"
            )

    def _frame_followers(self, q0: np.ndarray):
        """The stop wedges drawn at ``q0`` follow their link (i, 2) in a clip."""
        return stop_follower(self.robot, q0)

    # --------------------------------------------------------------- overlays
    def add_stops(self, q=None, name: str = "stops", radius: float = 0.04) -> str:
        """Draw the mechanical stops (Sec. 5.3) at O13 and O23 for tree configuration q.

        A wedge at each joint O_i3 from the straight continuation of link (i, 2) to the
        stop angle ``s_i theta_s``, red where the joint rests on (or presses into) its
        stop, grey otherwise (:func:`rmin_pin.viz.overlays.stop_parts`). :meth:`display`
        redraws it for a design with a stop. ``q`` defaults to the last configuration
        shown.

        Raises
        ------
        ValueError
            If the robot has no stop, or no configuration is given or shown yet.
        """
        geometry = stop_geometry(self.robot)
        if geometry is None:
            raise InputError(f"{self.robot.name} has no mechanical stop (design.stop)")
        if q is None:
            if self.q is None:
                raise InputError("no configuration shown yet: pass q")
            q = self.q
        q = self._check_q(q)
        points = self.robot.points(q)
        gaps = geometry.gaps(q[geometry.tree_index[0]], q[geometry.tree_index[1]])
        parts: list[OverlayPart] = []
        for i in (0, 1):
            o2, o3 = points[f"O{i + 1}2"], points[f"O{i + 1}3"]
            along = math.atan2(o3[1] - o2[1], o3[0] - o2[0])
            stop = along + STOP_SIGNS[i] * geometry.angle
            parts += stop_parts(o3, along, stop, radius, gaps[i] <= STOP_ACTIVE_GAP, f"leg{i + 1}")
        self._draw(name, tuple(parts))
        return name

    def __repr__(self) -> str:
        return f"RobotViewer({self.robot.name!r}, {self._where()})"
