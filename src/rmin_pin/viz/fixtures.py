"""The fixed parts of the scene and the labels: base, motors, ground grid, point names.

* the **base**: the fixed bar O11 O21 (:func:`base_parts`);
* the two **motors** (direct drives, Sec. 2), cylinders about the joint axes y at O11
  and O21 (:func:`motor_parts`);
* a **ground grid** in the plane of motion (x, z), 0.1 m squares, the lines x = 0 and
  z = 0 (the base line) darker (:func:`grid_parts`);
* **labels** ``O_ij``, ``P``, ``A``: text on transparent quads facing the camera, each
  offset from its point by :func:`label_offset` so that it does not cover the joint
  (:func:`label_part`).

Everything is drawn with unlit materials of colours that none of the robot's parts use
(a browser test tells the robot's colours apart). The base and the motors lie behind
the links (the camera looks along +y), the grid behind everything, the labels in front.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from rmin_pin.core.robot import Robot
from rmin_pin.errors import InputError
from rmin_pin.robots.parameters import RobotParameters
from rmin_pin.viz.overlays import OverlayPart
from rmin_pin.viz.scene import hex_color, meshcat_module, translation

__all__ = [
    "BASE_COLOR",
    "GRID_COLOR",
    "GRID_DEPTH",
    "GRID_SPACING",
    "LABEL_COLOR",
    "LABEL_DEPTH",
    "LABEL_SIZE",
    "MOTOR_COLOR",
    "MOTOR_RADIUS",
    "base_parts",
    "extent_points",
    "grid_parts",
    "label_offset",
    "label_part",
    "label_pose",
    "label_points",
    "motor_parts",
    "textured_quad",
]

BASE_COLOR = 0xB4B9BE  #: the fixed bar O11 O21 (light steel)
MOTOR_COLOR = 0x7A8A99  #: the motor housings (slate)
GRID_COLOR = 0xE4E4E4  #: grid lines
GRID_AXIS_COLOR = 0xC4C4C4  #: the lines x = 0 and z = 0
LABEL_COLOR = 0x6A1B9A  #: label text (purple)
MOTOR_RADIUS = 0.045  # [m] drawing only (a SIMOTICS S-1FL6 flange is ~0.09 m wide)
MOTOR_LENGTH = 0.05  # [m] along y, behind the plane
BASE_HEIGHT = 0.024  # [m] of the bar, along z
GRID_SPACING = 0.1  # [m]
GRID_HALF_EXTENT = 1.5  # [m] the grid covers [-1.5, 1.5] m in x and z
GRID_DEPTH = 0.09  # [m] y of the grid, behind the motors
FIXTURE_DEPTH = 0.02  # [m] y of the front of the base and motors (links: |y| <= 0.015)
LABEL_DEPTH = -0.03  # [m] y of the labels, in front of the links
LABEL_SIZE = 0.08  # [m] side of a label's quad (the text fills ~1/3 of its height)
_LABEL_FONT_PX = 80  # font size on the 256 px texture of a label


def base_parts(params: RobotParameters) -> tuple[OverlayPart, ...]:
    """The fixed bar between O11 = (-b, 0) and O21 = (b, 0), behind the links."""
    mc = meshcat_module()
    b = params.base_half_width
    depth = MOTOR_LENGTH
    return (
        OverlayPart(
            "base",
            mc.geometry.Box([2.0 * b, depth, BASE_HEIGHT]),
            mc.geometry.MeshBasicMaterial(color=BASE_COLOR),
            translation(0.0, FIXTURE_DEPTH + 0.5 * depth + 0.002, 0.0),
        ),
    )


def motor_parts(params: RobotParameters) -> tuple[OverlayPart, ...]:
    """The two motors: cylinders of axis y centred on O11 and O21, behind the links."""
    mc = meshcat_module()
    b = params.base_half_width
    # meshcat cylinders lie along their local y: the joint axis, no rotation needed
    return tuple(
        OverlayPart(
            f"motor_{i}",
            mc.geometry.Cylinder(MOTOR_LENGTH, MOTOR_RADIUS),
            mc.geometry.MeshBasicMaterial(color=MOTOR_COLOR),
            translation(x, FIXTURE_DEPTH + 0.5 * MOTOR_LENGTH, 0.0),
        )
        for i, x in ((1, -b), (2, b))
    )


def grid_parts() -> tuple[OverlayPart, ...]:
    """Grid of :data:`GRID_SPACING` squares in the plane (x, z), behind everything."""
    mc = meshcat_module()
    n = int(round(GRID_HALF_EXTENT / GRID_SPACING))
    ticks = GRID_SPACING * np.arange(-n, n + 1)
    h = GRID_HALF_EXTENT
    fine: list[tuple] = []
    axes: list[tuple] = []
    for c in ticks:
        target = axes if abs(c) < 1e-12 else fine
        target += [(c, GRID_DEPTH, -h), (c, GRID_DEPTH, h), (-h, GRID_DEPTH, c), (h, GRID_DEPTH, c)]
    parts = []
    for child, points, color in (("grid", fine, GRID_COLOR), ("grid_axes", axes, GRID_AXIS_COLOR)):
        position = np.array(points, dtype=np.float32).T  # (3, 2 k): segment end pairs
        lines = mc.geometry.LineSegments(
            mc.geometry.PointsGeometry(position),
            mc.geometry.LineBasicMaterial(color=hex_color(color)),
        )
        parts.append(OverlayPart(child, lines, None))
    return tuple(parts)


def label_points(params: RobotParameters) -> tuple[str, ...]:
    """Names of the labelled points: the joints O_ij of the legs, P and (R-Min) A."""
    joints = [f"O{i}{j}" for i in (1, 2) for j in range(1, params.n_links_per_leg + 1)]
    return (*joints, "P", *(("A",) if params.preload is not None else ()))


def label_offset(name: str) -> np.ndarray:
    """Offset (x, z) of a label from its point [m]: leg 1 to the left, leg 2 to the
    right, O11 and O21 beyond their motor, P below, A above."""
    if name == "P":
        return np.array([0.0, -0.045])
    if name == "A":
        return np.array([0.035, 0.035])
    side = -1.0 if name[1] == "1" else 1.0
    if name[2] == "1":
        return np.array([side * (MOTOR_RADIUS + 0.035), 0.035])
    return np.array([side * 0.045, 0.0])


@functools.cache
def _quad_class() -> type:
    """meshcat geometry class of :func:`textured_quad` (made once, meshcat imported lazily)."""
    mc = meshcat_module()

    class TexturedQuad(mc.geometry.Geometry):  # type: ignore[name-defined]  # lazy module
        """A square of side ``size`` in the plane (x, z) with texture coordinates (u
        along +x, v along +z); TriangularMeshGeometry has none."""

        def __init__(self, size: float) -> None:
            super().__init__()
            self.size = float(size)

        def lower(self, object_data):
            h = 0.5 * self.size
            pos = np.array([[-h, 0.0, -h], [h, 0.0, -h], [h, 0.0, h], [-h, 0.0, h]])
            uv = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
            faces = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32)
            pack = mc.geometry.pack_numpy_array
            return {
                "uuid": self.uuid,
                "type": "BufferGeometry",
                "data": {
                    "attributes": {"position": pack(pos.T), "uv": pack(uv.T)},
                    "index": pack(faces.T),
                },
            }

    return TexturedQuad


def textured_quad(size: float):
    """A meshcat square of side ``size`` [m] in the plane (x, z), textured face-on."""
    return _quad_class()(size)


def label_part(name: str, point, offset=None) -> OverlayPart:
    """The label ``name`` near ``point`` (x, z) [m], ``offset`` from it (default
    :func:`label_offset`, the family's joint names).

    The text is drawn by the viewer's JavaScript on a 256 px canvas (meshcat's
    ``_text`` texture, black); the material's emissive colour :data:`LABEL_COLOR` tints
    it, the transparent canvas lets the scene show around it.
    """
    mc = meshcat_module()
    shift = label_offset(name) if offset is None else np.asarray(offset, dtype=float)
    p = np.asarray(point, dtype=float) + shift
    if p.shape != (2,) or not all(map(math.isfinite, p)):
        raise InputError(f"label point must be a finite (x, z) pair, got {point!r}")
    text = mc.geometry.GenericTexture(
        {"type": "_text", "text": name, "font_size": _LABEL_FONT_PX, "font_face": "sans-serif"}
    )
    material = mc.geometry.MeshPhongMaterial(
        color=0x000000, emissive=LABEL_COLOR, map=text, transparent=True, shininess=0
    )
    return OverlayPart(name, textured_quad(LABEL_SIZE), material, label_pose(name, point, offset))


def label_pose(name: str, point, offset=None) -> np.ndarray:
    """Pose (4 x 4) of the label ``name`` of the point (x, z) [m] (``offset`` as in
    :func:`label_part`)."""
    shift = label_offset(name) if offset is None else np.asarray(offset, dtype=float)
    p = np.asarray(point, dtype=float) + shift
    return translation(p[0], LABEL_DEPTH, p[1])


def extent_points(robot: Robot, q: np.ndarray, labels=()) -> np.ndarray:
    """Points (x, z) a view must hold to show ``robot`` at tree configuration q [m]:
    its named points, the far end of the preload rod, the motors and the ``labels``."""
    points = robot.points(q)
    out = list(points.values())
    if robot.params.preload is not None:
        p = points["P"]
        out.append(p - robot.params.preload.rod.length * p / np.linalg.norm(p))
    corners = MOTOR_RADIUS * np.array([(1, 1), (-1, -1), (1, -1), (-1, 1)])
    out += [o + c for o in (points["O11"], points["O21"]) for c in corners]
    out += [points[name] + label_offset(name) for name in labels]
    return np.array(out)
