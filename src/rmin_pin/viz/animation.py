"""Trajectories as viewer frames: resampling at a frame rate, and the meshcat clip.

A trajectory (times, tree configurations) is interpolated linearly at a fixed frame
rate, so a clip lasts as long as the trajectory (real time); the clip keys the pose of
every visual of the robot, of its labels and of its stop wedges at every frame.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable

import numpy as np
import pinocchio as pin

from rmin_pin.core.robot import Robot
from rmin_pin.core.stop import stop_geometry
from rmin_pin.errors import InputError
from rmin_pin.viz.scene import meshcat_module

__all__ = ["animation_clip", "stop_follower", "trajectory_frames"]


def trajectory_frames(times, qs, nq: int, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """Times and configurations of a trajectory resampled at ``fps`` frames per second.

    Parameters
    ----------
    times : array_like, shape (N,)
        Strictly increasing times [s].
    qs : array_like, shape (N, nq)
        Tree configurations at those times.
    nq : int
        Size of a tree configuration.
    fps : float
        Frames per second of trajectory time [1/s].

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        Frame times ``times[0] + k / fps`` up to ``times[-1]`` [s], shape (n,), and the
        configurations linearly interpolated at them, shape (n, nq).

    Raises
    ------
    ValueError
        On shapes that do not match, values that are not finite, times that do not
        increase or a frame rate that is not positive.
    """
    t = np.asarray(times, dtype=float)
    q = np.asarray(qs, dtype=float)
    if t.ndim != 1 or t.size < 1:
        raise InputError(f"times must be a 1-D array, got shape {t.shape}")
    if q.shape != (t.size, nq):
        raise InputError(
            f"qs must have shape ({t.size}, {nq}) (one tree configuration per time), got {q.shape}"
        )
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q))):
        raise InputError("times and qs must be finite")
    if np.any(np.diff(t) <= 0):
        raise InputError("times must be strictly increasing")
    if not (math.isfinite(fps) and fps > 0):
        raise InputError(f"fps must be positive, got {fps}")
    n = int(math.floor((t[-1] - t[0]) * fps + 1e-9)) + 1
    tf = t[0] + np.arange(n) / fps
    qf = np.column_stack([np.interp(tf, t, q[:, j]) for j in range(q.shape[1])])
    return tf, qf


def animation_clip(root, frame_poses: Iterable[dict[str, np.ndarray]], fps: float):
    """meshcat animation keying nodes under ``root`` frame by frame.

    Parameters
    ----------
    root : meshcat.Visualizer
        The scene root of the robot (``/meshcat/<prefix>``).
    frame_poses : iterable of dict
        For each frame, the 4 x 4 pose of each node by its path under ``root``
        (``"robot/link_11_0"``, ``"labels/P"``, ``"overlays/ifmd"``). A pose may
        scale its node (the columns of its rotation are then not unit: a stretched
        spring); the clip keys that scale too.
    fps : float
        Frame rate of the clip [1/s].

    Returns
    -------
    meshcat.animation.Animation
    """
    mc = meshcat_module()
    anim = mc.animation.Animation(default_framerate=fps)
    scaled: set[str] = set()
    for k, poses in enumerate(frame_poses):
        with anim.at_frame(root, k) as frame:
            for path, pose in poses.items():
                node = frame
                for part in path.split("/"):
                    node = node[part]
                scale = np.linalg.norm(pose[:3, :3], axis=0)
                if path in scaled or not np.allclose(scale, 1.0, atol=1e-12):
                    scaled.add(path)  # a clip keys position and rotation: scale apart
                    unit = pose.copy()
                    unit[:3, :3] /= scale
                    node.set_transform(unit)
                    node.set_property("scale", "vector3", scale.tolist())
                else:
                    node.set_transform(pose)
    return anim


def stop_follower(robot: Robot, q0: np.ndarray) -> Callable[[np.ndarray], dict[str, np.ndarray]]:
    """``q -> poses`` moving the stop wedges drawn at q0 rigidly with their link (i, 2).

    The wedges of :meth:`rmin_pin.viz.viewer.RobotViewer.add_stops` (Sec. 5.3) sit at
    O_i3 and are measured from link (i, 2), so a frame's pose of a wedge is
    ``T_i2(q) T_i2(q0)^-1`` (T_i2 the world pose of joint q_i2). A design without a
    stop has none: the poses are empty.
    """
    if stop_geometry(robot) is None:
        return lambda q: {}
    model = robot.model
    data = model.createData()
    joints = [model.getJointId(f"q{i}2") for i in (1, 2)]

    def link_poses(q) -> list[np.ndarray]:
        pin.forwardKinematics(model, data, np.asarray(q, dtype=float))
        return [data.oMi[j].homogeneous.copy() for j in joints]

    inverse0 = [np.linalg.inv(t) for t in link_poses(q0)]

    def follow(q) -> dict[str, np.ndarray]:
        out = {}
        for i, (t, t0inv) in enumerate(zip(link_poses(q), inverse0, strict=True), start=1):
            for part in ("edge", "wedge"):
                out[f"overlays/stops/leg{i}_{part}"] = t @ t0inv
        return out

    return follow
