"""Tests of the meshcat viewer without a browser: exported scene, geometry, input checks,
loopback server."""

from __future__ import annotations

import base64
import io
import json
import os
import re
import socket
import subprocess
import sys
import time
from urllib.parse import urlparse

import numpy as np
import pytest
import umsgpack
import yourdfpy

import rmin_pin
from rmin_pin import inverse_geometrico_static
from rmin_pin.cli import main as cli_main
from rmin_pin.viz.sliders import motor_sliders
from rmin_pin.viz.viewer import RobotViewer


@pytest.fixture(scope="module")
def rmin():
    return rmin_pin.load("rmin")


@pytest.fixture(scope="module")
def fivebar():
    return rmin_pin.load("fivebar")


def page_commands(html: str) -> list[dict]:
    """Decode the meshcat commands embedded in an exported page (either format)."""
    m = re.search(r"var commands = (\[.*?\]);", html, re.S)
    blobs = json.loads(m.group(1)) if m else re.findall(r"base64,([A-Za-z0-9+/=]+)\"", html)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def by_path(commands: list[dict], kind: str) -> dict[str, dict]:
    return {c["path"]: c for c in commands if c["type"] == kind}


def matrix(cmd: dict) -> np.ndarray:
    return np.array(cmd["matrix"], dtype=float).reshape(4, 4).T  # meshcat sends column-major


def buffer(attribute: dict) -> np.ndarray:
    """Vertices (k, 3) of a packed meshcat buffer attribute."""
    assert attribute["type"] == "Float32Array" and attribute["itemSize"] == 3
    return np.frombuffer(attribute["array"].data, dtype=np.float32).reshape(-1, 3).astype(float)


def xz(p4: np.ndarray) -> np.ndarray:
    return p4[[0, 2]]


def link_ends(robot, q) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Expected ends (x, z) of each cylinder visual, from the joint-level named points."""
    pt = robot.points(q)
    k = robot.n_per_leg
    ends = {}
    for i in (1, 2):
        chain = [pt[f"O{i}{j}"] for j in range(1, k + 1)] + [pt[f"T{i}"]]
        for j in range(1, k + 1):
            ends[f"link_{i}{j}_0"] = (chain[j - 1], chain[j])
    if robot.layout.has_unactuated:
        e = pt["P"] / np.linalg.norm(pt["P"])
        bar = robot.params.preload
        ends["rod_0"] = (pt["P"], pt["P"] - bar.rod.length * e)
        ends["sleeve_0"] = (-0.05 * e, 0.05 * e)  # URDF sleeve: 0.1 m centred on A
    return ends


@pytest.mark.parametrize("name", ["rmin", "fivebar"])
def test_html_export_contains_every_urdf_visual_at_its_link(name, request):
    robot = request.getfixturevalue(name)
    eq = inverse_geometrico_static(robot, [0.05, -0.45])
    viewer = RobotViewer(robot, server=False)
    viewer.display_equilibrium(eq)
    html = viewer.static_html()
    assert "MeshCat.Viewer" in html and "<script src" not in html  # self-contained
    cmds = page_commands(html)
    objects, transforms = by_path(cmds, "set_object"), by_path(cmds, "set_transform")
    # every visual of the URDF (read independently with yourdfpy), with its colour
    urdf = yourdfpy.URDF.load(io.StringIO(robot.urdf), load_meshes=False, build_scene_graph=False)
    colours = {m.name: m.color.rgba for m in urdf.robot.materials}
    root = f"/meshcat/{robot.name}/robot"
    expected = set()
    for link in urdf.robot.links:
        for k, visual in enumerate(link.visuals):
            path = f"{root}/{link.name}_{k}"
            expected.add(path)
            obj = objects[path]["object"]
            kind = obj["geometries"][0]["type"]
            if visual.geometry.cylinder is not None:
                assert kind == "CylinderGeometry"
                assert obj["geometries"][0]["height"] == pytest.approx(
                    visual.geometry.cylinder.length
                )
            else:
                assert kind == "SphereGeometry"
            rgb = np.round(255 * np.asarray(colours[visual.material.name][:3])).astype(int)
            colour = obj["materials"][0]["color"]
            assert [(colour >> 16) & 255, (colour >> 8) & 255, colour & 255] == rgb.tolist()
    # a sphere at each joint O_ij of the legs, wider than the tubes that meet there
    for i in (1, 2):
        leg = robot.params.legs[i - 1]
        for j in range(1, robot.n_per_leg + 1):
            path = f"{root}/joint_O{i}{j}"
            expected.add(path)
            sphere = objects[path]["object"]["geometries"][0]
            assert sphere["type"] == "SphereGeometry"
            tubes = [leg[j - 1].radius] + ([leg[j - 2].radius] if j > 1 else [])
            assert max(tubes) < sphere["radius"] < 2 * max(tubes)
            t = matrix(transforms[path])
            np.testing.assert_allclose(xz(t[:, 3]), robot.point(f"O{i}{j}", eq.q), atol=1e-12)
    assert {p for p in objects if p.startswith(root)} == expected
    # cylinder ends (meshcat cylinders lie along their local y) = the model's joint points
    for visual, (a, b) in link_ends(robot, eq.q).items():
        t = matrix(transforms[f"{root}/{visual}"])
        h = objects[f"{root}/{visual}"]["object"]["geometries"][0]["height"]
        ends = [xz(t @ np.array([0.0, s * h / 2, 0.0, 1.0])) for s in (-1, 1)]
        got = sorted(ends, key=lambda e: np.linalg.norm(e - a))
        np.testing.assert_allclose(got, [a, b], atol=1e-9, err_msg=visual)
    for i in (1, 2):  # the tips
        t = matrix(transforms[f"{root}/leg{i}_tip_0"])
        np.testing.assert_allclose(xz(t[:, 3]), robot.point(f"T{i}", eq.q), atol=1e-12)


def scene(viewer, robot):
    eq = inverse_geometrico_static(robot, [0.0, -0.48])
    viewer.display_equilibrium(eq)
    viewer.add_polyline([[-0.3, -0.6], [0.3, -0.6], [0.3, -0.2]], name="boundary", closed=True)
    viewer.add_ellipse([[3000.0, 500.0], [500.0, 1000.0]], eq.p)
    viewer.add_ifmd(robot.point("O23", eq.q), np.radians(-45.0))


def normalised(cmds: list[dict]) -> list[str]:
    text = json.dumps(cmds, default=lambda e: base64.b64encode(e.data).decode(), sort_keys=True)
    return re.sub(r'"[0-9a-f]{8}-[0-9a-f-]{27}"', '"uuid"', text)


def test_live_server_and_offline_export_the_same_scene(rmin):
    offline = RobotViewer(rmin, server=False)
    scene(offline, rmin)
    with RobotViewer(rmin) as live:
        scene(live, rmin)
        live_cmds = page_commands(live.static_html())
    offline_cmds = page_commands(offline.static_html())
    assert len(offline_cmds) > 20
    assert normalised(live_cmds) == normalised(offline_cmds)


def listening_addresses(pid: int) -> set[tuple[str, int]]:
    """(address, port) of the TCP sockets a process listens on (Linux /proc)."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            link = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if link.startswith("socket:["):
            inodes.add(link[8:-1])
    out = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if not os.path.exists(table):
            continue
        for line in open(table).read().splitlines()[1:]:
            f = line.split()
            if f[9] in inodes and f[3] == "0A":  # LISTEN
                addr, port = f[1].split(":")
                raw = bytes.fromhex(addr)
                if len(raw) == 4:
                    host = socket.inet_ntop(socket.AF_INET, raw[::-1])
                else:
                    words = [raw[i : i + 4][::-1] for i in range(0, 16, 4)]
                    host = socket.inet_ntop(socket.AF_INET6, b"".join(words))
                out.add((host, int(port, 16)))
    return out


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/net/tcp")
def test_server_listens_on_localhost_only(fivebar):
    viewer = RobotViewer(fivebar)
    server = viewer._server
    url = urlparse(viewer.url())
    assert url.hostname == "127.0.0.1"
    assert urlparse(server.zmq_url).hostname == "127.0.0.1"
    addresses = listening_addresses(server.pid)
    ports = {port for _, port in addresses}
    assert url.port in ports and urlparse(server.zmq_url).port in ports
    assert {host for host, _ in addresses} == {"127.0.0.1"}
    viewer.close()
    assert not server.running
    with pytest.raises(OSError):
        socket.create_connection(("127.0.0.1", url.port), timeout=1).close()


def test_server_stops_when_its_parent_is_killed(tmp_path):
    code = (
        "import sys, time\n"
        "from rmin_pin.viz.meshcat_backends import start_local_server\n"
        "s = start_local_server()\n"
        "print(s.pid, flush=True)\n"
        "time.sleep(60)\n"
    )
    parent = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    server_pid = int(parent.stdout.readline())
    parent.kill()  # no atexit, no finaliser: only the stdin lifeline can stop the server
    parent.wait()
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        try:
            os.kill(server_pid, 0)
        except ProcessLookupError:
            break
        try:  # reap it if it is our zombie grandchild (it is re-parented, normally)
            os.waitpid(server_pid, os.WNOHANG)
        except ChildProcessError:
            pass
        time.sleep(0.1)
    else:
        os.kill(server_pid, 9)
        pytest.fail("the meshcat server outlived its parent")


def test_bad_input_raises_clear_errors(rmin, fivebar):
    viewer = RobotViewer(rmin, server=False)
    with pytest.raises(ValueError, match=r"shape \(8,\)"):
        viewer.display(np.zeros(7))
    with pytest.raises(ValueError, match="shape"):
        viewer.display(np.zeros((8, 1)))
    with pytest.raises(ValueError, match="finite"):
        viewer.display(np.full(8, np.nan))
    with pytest.raises(ValueError, match="fivebar"):
        viewer.display_equilibrium(inverse_geometrico_static(fivebar, [0.0, -0.48]))
    with pytest.raises(ValueError, match="qs must have shape"):
        viewer.animate([0.0, 1.0], np.zeros((3, 8)))
    with pytest.raises(ValueError, match="increasing"):
        viewer.animate([0.0, 0.0], np.zeros((2, 8)))
    with pytest.raises(ValueError, match=r"\(k, 2\)"):
        viewer.add_polyline([0.0, 1.0])
    with pytest.raises(ValueError, match="symmetric"):
        viewer.add_ellipse([[1.0, 2.0], [0.0, 1.0]], [0.0, -0.4])
    with pytest.raises(ValueError, match="positive semi-definite"):
        viewer.add_ellipse([[1.0, 0.0], [0.0, -1.0]], [0.0, -0.4])
    with pytest.raises(ValueError, match="direction"):
        viewer.add_ifmd([0.0, -0.4], [0.0, 0.0])
    with pytest.raises(KeyError, match="rod_0"):
        viewer.set_visible("no_such_thing", False)
    with pytest.raises(RuntimeError, match="no server"):
        viewer.url()


def test_bad_overlay_input_leaves_the_previous_overlay(rmin):
    viewer = RobotViewer(rmin, server=False)
    viewer.add_polyline([[-0.3, -0.6], [0.3, -0.6]], name="boundary")
    before = normalised(page_commands(viewer.static_html()))
    with pytest.raises(ValueError, match="colour"):
        viewer.add_polyline([[-0.3, -0.5], [0.3, -0.5]], name="boundary", color=(2.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="colour"):
        viewer.add_ellipse(np.eye(2), [0.0, -0.4], name="boundary", color=-1)
    with pytest.raises(ValueError, match="overlay name"):
        viewer.add_marker([0.0, -0.4], name="a/b")
    assert viewer.overlays() == ["boundary"]
    assert normalised(page_commands(viewer.static_html())) == before


def test_import_viz_imports_meshcat_only_for_a_viewer():
    code = (
        "import sys\n"
        "def heavy():\n"
        "    top = {m.split('.')[0] for m in sys.modules}\n"
        "    return sorted(top & {'meshcat', 'matplotlib'})\n"
        "import rmin_pin.viz\n"
        "from rmin_pin.viz import RobotViewer, motor_sliders\n"
        "from rmin_pin.viz.viewer import RobotViewer as V\n"
        "from rmin_pin.viz.sliders import motor_sliders as s\n"
        "assert V is RobotViewer and s is motor_sliders\n"
        "print(heavy())\n"
        "RobotViewer(__import__('rmin_pin').load('fivebar'), server=False)\n"
        "print(heavy())\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.split("\n")
    assert out[:2] == ["[]", "['meshcat']"]


def test_viz_exports_are_sorted_and_resolve_to_their_modules():
    import importlib

    import rmin_pin.viz as viz

    assert viz.__all__ == sorted(viz.__all__)
    for name in viz.__all__:
        obj = getattr(viz, name)
        assert getattr(importlib.import_module(obj.__module__), name) is obj
        assert name in dir(viz)
    with pytest.raises(AttributeError, match="no_such_name"):
        viz.no_such_name  # noqa: B018


def test_ifmd_axis_along_direction_with_foam_on_the_contact_point(rmin):
    viewer = RobotViewer(rmin, server=False)
    point, angle = np.array([0.155, -0.354]), np.radians(-45.0)
    viewer.add_ifmd(point, angle, foam_thickness=0.02, length=0.15)
    viewer.add_ifmd(point, [1.0, -1.0], name="by_vector", foam_thickness=0.02, length=0.15)
    tf = by_path(page_commands(viewer.static_html()), "set_transform")
    d = np.array([np.cos(angle), 0.0, np.sin(angle)])
    for name in ("ifmd", "by_vector"):
        foam = matrix(tf[f"/meshcat/rmin/overlays/{name}/foam"])
        imp = matrix(tf[f"/meshcat/rmin/overlays/{name}/impactor"])
        for t in (foam, imp):
            np.testing.assert_allclose(t[:3, :3] @ t[:3, :3].T, np.eye(3), atol=1e-12)
            assert np.linalg.det(t[:3, :3]) == pytest.approx(1.0)
            np.testing.assert_allclose(t[:3, 1], d, atol=1e-12)  # cylinder axis
        # foam face at the point, impactor behind it along the direction
        face = foam @ np.array([0.0, -0.01, 0.0, 1.0])
        np.testing.assert_allclose(xz(face), point, atol=1e-12)
        np.testing.assert_allclose(xz(imp[:, 3]), point + (0.02 + 0.075) * d[[0, 2]], atol=1e-12)


def test_ellipse_is_the_image_of_the_unit_circle(rmin):
    viewer = RobotViewer(rmin, server=False)
    k = np.array([[3000.0, 800.0], [800.0, 1200.0]])
    c = np.array([0.05, -0.45])
    viewer.add_ellipse(k, c, segments=48)
    objs = by_path(page_commands(viewer.static_html()), "set_object")
    geometry = objs["/meshcat/rmin/overlays/ellipse/fill"]["object"]["geometries"][0]
    verts = buffer(geometry["data"]["attributes"]["position"])
    rim = verts[1:][:, [0, 2]] - c
    scale = 0.1 / np.linalg.eigvalsh(k).max()  # default: largest semi-axis 0.1 m
    a = np.linalg.inv(scale * k)
    np.testing.assert_allclose(np.einsum("ij,jk,ik->i", rim, a @ a, rim), 1.0, rtol=1e-5)
    assert np.abs(rim).max() <= 0.1 + 1e-6
    assert np.linalg.norm(rim, axis=1).max() == pytest.approx(0.1, rel=0.01)


def test_polyline_band_follows_the_points(rmin):
    viewer = RobotViewer(rmin, server=False)
    pts = np.array([[-0.3, -0.6], [0.3, -0.6], [0.3, -0.2]])
    viewer.add_polyline(pts, width=0.01, closed=True)
    objs = by_path(page_commands(viewer.static_html()), "set_object")
    geometry = objs["/meshcat/rmin/overlays/polyline"]["object"]["geometries"][0]
    verts = buffer(geometry["data"]["attributes"]["position"])[:, [0, 2]]
    assert len(verts) == 4 * 3  # one quad per segment, closed: 3 segments
    loop = np.vstack([pts, pts[:1]])
    for s in range(3):  # each quad is its segment thickened by width / 2 on both sides
        a, b = loop[s], loop[s + 1]
        quad = verts[4 * s : 4 * s + 4]
        n = np.array([-(b - a)[1], (b - a)[0]]) / np.linalg.norm(b - a)
        np.testing.assert_allclose(np.abs((quad - a) @ n), 0.005, atol=1e-7)
        np.testing.assert_allclose(quad.mean(0), 0.5 * (a + b), atol=1e-7)


def test_animation_clip_is_the_trajectory_at_real_time(rmin):
    viewer = RobotViewer(rmin, server=False)
    q0 = inverse_geometrico_static(rmin, [-0.1, -0.45]).q
    q1 = inverse_geometrico_static(rmin, [0.1, -0.5]).q
    times = np.array([0.0, 0.3, 0.35, 1.0])  # uneven samples of a straight joint path
    qs = q0 + np.outer(times, q1 - q0)
    frames = viewer.animate(times, qs, fps=20.0, play=False)
    assert frames == 21
    cmd = [c for c in page_commands(viewer.static_html()) if c["type"] == "set_animation"][0]
    clips = {a["path"]: a["clip"] for a in cmd["animations"]}
    clip = clips["/meshcat/rmin/robot/link_12_0"]
    assert clip["fps"] == 20.0
    track = {t["name"]: t["keys"] for t in clip["tracks"]}[".position"]
    assert [k["time"] for k in track] == list(range(21))  # duration 20 / 20 fps = 1 s
    for frame, t in ((0, 0.0), (10, 0.5), (20, 1.0)):
        # the link centre at time t, from the model's points (q is linear in t here)
        q = q0 + t * (q1 - q0)
        centre = 0.5 * (rmin.point("O12", q) + rmin.point("O13", q))
        np.testing.assert_allclose(np.array(track[frame]["value"])[[0, 2]], centre, atol=1e-9)
    assert cmd["options"] == {"play": False, "repetitions": 1}


def test_play_streams_at_real_time(rmin):
    viewer = RobotViewer(rmin, server=False)
    q0 = inverse_geometrico_static(rmin, [-0.1, -0.45]).q
    q1 = inverse_geometrico_static(rmin, [0.1, -0.5]).q
    start = time.perf_counter()
    n = viewer.play([0.0, 0.6], [q0, q1], speed=2.0, fps=20.0)
    elapsed = time.perf_counter() - start
    assert n == 7  # 20 frames per wall-clock second for 0.3 s
    assert 0.3 <= elapsed < 0.3 + 0.5
    np.testing.assert_allclose(viewer.q, q1)


def test_display_motor_angles_solves_the_forward_model(rmin):
    viewer = RobotViewer(rmin, server=False)
    ref = inverse_geometrico_static(rmin, [0.03, -0.47])
    eq = viewer.display_motor_angles(ref.qa)
    np.testing.assert_allclose(eq.p, [0.03, -0.47], atol=1e-9)
    np.testing.assert_allclose(viewer.q, eq.q)
    with pytest.raises(rmin_pin.RMinError):
        viewer.display_motor_angles([-0.6, -0.6])  # q11 outside the working mode
    np.testing.assert_allclose(viewer.q, eq.q)  # view unchanged after the failure


def test_motor_sliders_names_ipywidgets_when_missing(rmin, monkeypatch):
    monkeypatch.setitem(sys.modules, "ipywidgets", None)  # import fails
    with pytest.raises(ImportError, match="pip install ipywidgets"):
        motor_sliders(RobotViewer(rmin, server=False))


def test_motor_sliders_drive_the_viewer(rmin):
    pytest.importorskip("ipywidgets")
    viewer = RobotViewer(rmin, server=False)
    box = motor_sliders(viewer)
    s11, s21, label = box.children
    np.testing.assert_allclose([s11.value, s21.value], viewer.equilibrium.qa, atol=1e-3)
    s11.value = s11.value + 0.05
    np.testing.assert_allclose(viewer.equilibrium.qa, [s11.value, s21.value])
    assert "P = (" in label.value


def test_cli_view_html_and_no_wait(tmp_path, capsys):
    out = tmp_path / "view.html"
    assert cli_main(["view", "--robot", "fivebar", "--p", "0.05", "-0.45", "--html", str(out)]) == 0
    assert capsys.readouterr().out.strip() == str(out)
    cmds = page_commands(out.read_text())
    assert "/meshcat/fivebar/robot/link_12_0" in by_path(cmds, "set_transform")
    assert cli_main(["view", "--robot", "rmin", "--qa", "-2.2532", "-0.8884", "--no-wait"]) == 0
    url = urlparse(capsys.readouterr().out.strip())
    assert url.hostname == "127.0.0.1" and url.path == "/static/"
    with pytest.raises(OSError):  # --no-wait leaves no server running
        socket.create_connection(("127.0.0.1", url.port), timeout=1).close()


def test_base_motors_labels_and_framing(rmin):
    """The fixed parts at the motor axes, the labels beside their points, and a framed
    view holding the whole robot (the preload rod's far end too)."""
    viewer = RobotViewer(rmin, server=False)
    eq = inverse_geometrico_static(rmin, [0.1, -0.42])
    viewer.display_equilibrium(eq)
    cmds = page_commands(viewer.static_html())
    objects, transforms = by_path(cmds, "set_object"), by_path(cmds, "set_transform")
    root = "/meshcat/rmin"
    o11, o21 = rmin.point("O11", eq.q), rmin.point("O21", eq.q)
    base = matrix(transforms[f"{root}/fixtures/base"])
    np.testing.assert_allclose(base[[0, 2], 3], 0.5 * (o11 + o21), atol=1e-12)
    box = objects[f"{root}/fixtures/base"]["object"]["geometries"][0]
    assert box["width"] == pytest.approx(np.linalg.norm(o21 - o11))  # the bar O11 O21
    for i, o in ((1, o11), (2, o21)):
        t = matrix(transforms[f"{root}/fixtures/motor_{i}"])
        np.testing.assert_allclose(t[[0, 2], 3], o, atol=1e-12)
        assert t[1, 3] > 0.015  # behind the links (camera at -y)
    assert f"{root}/fixtures/grid" in objects
    assert viewer.label_names() == ["O11", "O12", "O13", "O21", "O22", "O23", "P", "A"]
    for name in viewer.label_names():
        t = matrix(transforms[f"{root}/labels/{name}"])
        gap = np.linalg.norm(t[[0, 2], 3] - rmin.point(name, eq.q))
        assert 0.03 < gap < 0.09, name  # beside its point, not on it
    # framed: the rod from P back over its length, and every joint, inside the view
    p = eq.p
    rod_end = p - rmin.params.preload.rod.length * p / np.linalg.norm(p)
    pts = np.vstack([list(rmin.points(eq.q).values()), rod_end])
    half_h, half_w = 0.5 * viewer.view_height, 0.5 * viewer.view_height * 4 / 3
    c = np.array(viewer.view_center)
    assert np.all(np.abs(pts[:, 1] - c[1]) < half_h) and np.all(np.abs(pts[:, 0] - c[0]) < half_w)
    assert viewer.view_height < 1.5  # and not much more
    fixed = RobotViewer(rmin, server=False, view_center=(0.0, -0.2), view_height=1.2)
    fixed.display(eq.q)
    assert (fixed.view_center, fixed.view_height) == ((0.0, -0.2), 1.2)
