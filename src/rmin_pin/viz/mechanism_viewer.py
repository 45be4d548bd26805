"""Meshcat viewer of any planar mechanism: configurations, equilibria, replays, overlays.

The scene is :class:`~rmin_pin.viz.mechanism_scene.MechanismScene` (links from the
URDF's visuals or joint-to-joint tubes, the platform, the output point, joints, torsion
and linear springs, motors, the base, the named points' labels) over the ground grid of
:mod:`rmin_pin.viz.fixtures`, placed by Pinocchio's forward kinematics of the
mechanism's tree. Everything of :class:`~rmin_pin.viz.scene_viewer.SceneViewer` works
(overlays, the IFMD, clips, static HTML, a server bound to 127.0.0.1).

Examples
--------
>>> mm = rmin_pin.load("3rrr")
>>> v = MechanismViewer(mm, server=False)
>>> v.display_equilibrium(mm.home_equilibrium)
>>> v.save_html("3rrr.html")
"""

from __future__ import annotations

import numpy as np

from rmin_pin.errors import InputError
from rmin_pin.mechanism.equilibrium import MechanismEquilibrium
from rmin_pin.mechanism.model import MechanismModel
from rmin_pin.viz.fixtures import grid_parts
from rmin_pin.viz.mechanism_scene import MechanismScene
from rmin_pin.viz.scene_viewer import SceneViewer

__all__ = ["SCENE_GROUPS", "MechanismViewer"]

#: groups of nodes under the scene root (:meth:`MechanismViewer.set_visible`)
SCENE_GROUPS = (
    "links", "platform", "output", "joints", "springs", "stops", "motors", "base", "labels",
    "fixtures",
)  # fmt: skip


class MechanismViewer(SceneViewer):
    """A meshcat viewer of one mechanism (:class:`MechanismModel`).

    Parameters
    ----------
    mm : MechanismModel
        The mechanism (:func:`rmin_pin.load` of ``"3rrr"``, ``"rmin_torsion"``, a folder).
    viewer, open, server, view_center, view_height, prefix
        As in :class:`~rmin_pin.viz.viewer.RobotViewer`.
    """

    def __init__(
        self,
        mm: MechanismModel,
        viewer=None,
        open: bool = False,
        *,
        server: bool = True,
        view_center: tuple[float, float] | None = None,
        view_height: float | None = None,
        prefix: str | None = None,
    ) -> None:
        if not isinstance(mm, MechanismModel):
            raise TypeError(f"mm must be a MechanismModel, got {type(mm).__name__}")
        self.mm = mm
        self.scene = MechanismScene(mm)
        super().__init__(
            mm.name,
            mm.n,
            viewer,
            open,
            server=server,
            view_center=view_center,
            view_height=view_height,
            prefix=prefix,
        )
        self.equilibrium: MechanismEquilibrium | None = None  #: last equilibrium shown
        self._load()
        self._open_browser()

    def _load(self) -> None:
        root = self._root
        for node in self.scene.nodes:
            for part in node.parts:
                target = root[node.path][part.child]
                target.set_object(part.geometry, part.material)
                if part.pose is not None:
                    target.set_transform(part.pose)
        for path, part in self.scene.spring_parts().items():
            root[path][part.child].set_object(part.geometry, part.material)
        for part in self.scene.fixed_parts:
            root["base"][part.child].set_object(part.geometry, part.material)
        for part in grid_parts():
            root["fixtures"][part.child].set_object(part.geometry, part.material)
        for name in self.scene.labels:
            part = self.scene.label_part(name)
            root["labels"][name].set_object(part.geometry, part.material)
        self._show_labels = True
        root["labels"].set_property("visible", False)  # until a configuration is shown

    def node_paths(self) -> list[str]:
        """Paths of the mechanism's nodes under the scene root (``links/distal_1``,
        ``joints/theta1``, ``springs/q13``, ``motors/theta1``, ``base/anchor_0``...)."""
        paths = [n.path for n in self.scene.nodes] + list(self.scene.springs)
        return paths + [f"base/{p.child}" for p in self.scene.fixed_parts]

    def _check_q(self, q) -> np.ndarray:
        arr = np.asarray(q, dtype=float)
        if arr.shape != (self.nq,):
            raise InputError(
                f"q must be a tree configuration of {self.mm.name} of shape ({self.nq},) "
                f"{list(self.mm.joint_names)}, got shape {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            raise InputError(f"q must be finite, got {arr}")
        return arr

    def scene_poses(self, q) -> dict[str, np.ndarray]:
        """Poses (4 x 4) of the moving nodes at tree configuration q, by path under the
        scene root (a linear spring's pose scales its unit zigzag along x to its length)."""
        return self.scene.poses(self._check_q(q))

    def frame_points(self, q) -> np.ndarray:
        """Points (x, z) a view must hold to show the mechanism at q [m]."""
        return self.scene.points(self._check_q(q))

    def display(self, q) -> None:
        """Show the mechanism at tree configuration q (``mm.joint_names`` order); the
        first configuration shown frames the view unless one was given."""
        q = self._check_q(q)
        if self._auto_view:
            self.frame(q)
        self._place(q)
        if self.q is None and self._show_labels:
            self._root["labels"].set_property("visible", True)
        self.q = np.array(q, dtype=float)

    def display_equilibrium(self, eq: MechanismEquilibrium) -> MechanismEquilibrium:
        """Show an equilibrium of the mechanism (:mod:`rmin_pin.mechanism.gsm`)."""
        if not isinstance(eq, MechanismEquilibrium):
            raise TypeError(f"eq must be a MechanismEquilibrium, got {type(eq).__name__}")
        self.display(eq.q)
        self.equilibrium = eq
        return eq

    def set_visible(self, name: str, visible: bool) -> None:
        """Show or hide a group (:data:`SCENE_GROUPS`), a node (``"joints/theta1"``) or
        an overlay."""
        if name in SCENE_GROUPS or name in self.node_paths():
            if name == "labels":
                self._show_labels = bool(visible)
                if self.q is None:
                    return
            node = self._root
            for part in name.split("/"):
                node = node[part]
            node.set_property("visible", bool(visible))
        elif name in self._overlays:
            self._root["overlays"][name].set_property("visible", bool(visible))
        else:
            raise KeyError(
                f"no object {name!r}; use a group ({', '.join(SCENE_GROUPS)}), a node "
                f"or an overlay ({', '.join(sorted(self._overlays)) or 'none yet'})"
            )

    def __repr__(self) -> str:
        return f"MechanismViewer({self.mm.name!r}, {self._where()})"
