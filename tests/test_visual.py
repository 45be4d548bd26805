"""Pinocchio geometry models of the robots (``robot.visual_model``, ``robot.collision_model``)
against the design, and Pinocchio's own MeshcatVisualizer showing them (no server)."""

from __future__ import annotations

import io

import numpy as np
import pinocchio as pin
import pytest
import umsgpack
import yourdfpy

import rmin_pin
from rmin_pin import inverse_geometrico_static

from .test_viz import by_path, matrix


@pytest.mark.parametrize("name", ["rmin", "fivebar"])
def test_models_match_the_design(name):
    robot = rmin_pin.load(name)
    design = robot.params
    k = design.n_links_per_leg
    visual, collision = robot.visual_model, robot.collision_model
    assert isinstance(visual, pin.GeometryModel) and isinstance(collision, pin.GeometryModel)
    assert robot.visual_model is visual  # built once per robot
    urdf = yourdfpy.URDF.load(io.StringIO(robot.urdf), load_meshes=False, build_scene_graph=False)
    n_urdf = sum(len(link.visuals) for link in urdf.robot.links)
    assert visual.ngeoms == n_urdf + 2 * k  # the URDF's visuals and a sphere per leg joint
    assert collision.ngeoms == 2 * k + (1 if robot.layout.has_unactuated else 0)
    eq = inverse_geometrico_static(robot, [0.04, -0.46])
    data = robot.model.createData()
    vdata, cdata = visual.createData(), collision.createData()
    pin.forwardKinematics(robot.model, data, eq.q)
    pin.updateGeometryPlacements(robot.model, data, visual, vdata)
    pin.updateGeometryPlacements(robot.model, data, collision, cdata)
    for i in (1, 2):
        chain = [robot.point(f"O{i}{j}", eq.q) for j in range(1, k + 1)] + [
            robot.point(f"T{i}", eq.q)
        ]
        for j, link in enumerate(design.legs[i - 1], start=1):
            joint = robot.model.getJointId(f"q{i}{j}")
            # joint sphere: on joint q_ij, at O_ij, wider than the tubes meeting there
            g = visual.getGeometryId(f"joint_O{i}{j}")
            obj = visual.geometryObjects[g]
            assert obj.parentJoint == joint and type(obj.geometry).__name__ == "Sphere"
            np.testing.assert_allclose(vdata.oMg[g].translation[[0, 2]], chain[j - 1], atol=1e-12)
            # the link's cylinder (URDF) and capsule: the tube radius, from O_ij to O_ij+1
            for model, gdata, gname in ((visual, vdata, f"link_{i}{j}_0"),
                                        (collision, cdata, f"link_{i}{j}_capsule")):  # fmt: skip
                g = model.getGeometryId(gname)
                obj = model.geometryObjects[g]
                assert obj.parentJoint == joint
                assert obj.geometry.radius == link.radius
                assert 2 * obj.geometry.halfLength == pytest.approx(link.length, abs=1e-15)
                axis = gdata.oMg[g].rotation[:, 2]  # coal cylinders and capsules lie along z
                ends = [gdata.oMg[g].translation + s * obj.geometry.halfLength * axis
                        for s in (-1, 1)]  # fmt: skip
                ends = [e[[0, 2]] for e in ends]
                got = sorted(ends, key=lambda e: np.linalg.norm(e - chain[j - 1]))
                np.testing.assert_allclose(got, [chain[j - 1], chain[j]], atol=1e-12)
    if robot.layout.has_unactuated:
        g = collision.getGeometryId("rod_capsule")
        rod = design.preload.rod
        assert collision.geometryObjects[g].geometry.radius == rod.radius
        p = robot.point("P", eq.q)
        centre = p - 0.5 * rod.length * p / np.linalg.norm(p)
        np.testing.assert_allclose(cdata.oMg[g].translation[[0, 2]], centre, atol=1e-12)


def test_pinocchio_meshcat_visualizer_displays_the_models():
    """pinocchio.visualize.MeshcatVisualizer on an in-process meshcat window (no server)."""
    from pinocchio.visualize import MeshcatVisualizer

    from rmin_pin.viz.meshcat_backends import OfflineWindow
    from rmin_pin.viz.scene import meshcat_module

    robot = rmin_pin.load("rmin")
    viz = MeshcatVisualizer(robot.model, robot.collision_model, robot.visual_model)
    viz.initViewer(viewer=meshcat_module().Visualizer(window=OfflineWindow()))
    viz.loadViewerModel(rootNodeName="rmin")
    eq = inverse_geometrico_static(robot, [0.0, -0.48])
    viz.display(eq.q)
    cmds = [umsgpack.unpackb(c) for c in viz.viewer.window.commands()]
    objects, transforms = by_path(cmds, "set_object"), by_path(cmds, "set_transform")
    visuals = [p for p in objects if p.startswith("/meshcat/rmin/visuals/")]
    assert len(visuals) == robot.visual_model.ngeoms
    for i in (1, 2):
        for j in (1, 2, 3):
            t = matrix(transforms[f"/meshcat/rmin/visuals/joint_O{i}{j}"])
            np.testing.assert_allclose(t[[0, 2], 3], robot.point(f"O{i}{j}", eq.q), atol=1e-12)
