"""Browser test of the viewer: headless Chromium draws the robot where the model says.

The expected image positions come from the named points of the model (Pinocchio joint
kinematics, ``robot.point``) and a pinhole camera looking along +y at the viewer's
``view_center`` with a vertical extent ``view_height``; the drawing comes from three.js
rendering the URDF visuals. Colours are classified by hue (the URDF materials); every
class must cover its links and appear nowhere else, and nothing of the robot may appear
when it is hidden (negative control).
"""

from __future__ import annotations

import matplotlib.image as mpimg
import numpy as np
import pytest

import rmin_pin
from rmin_pin import inverse_geometrico_static
from rmin_pin.viz.browser import find_chromium, screenshot
from rmin_pin.viz.viewer import RobotViewer

CHROMIUM = find_chromium()
pytestmark = pytest.mark.skipif(
    CHROMIUM is None, reason="Chromium not installed (apt-get install chromium); CI installs it"
)

W, H = 1024, 768
GUI_BAR = 30  # [px] meshcat's "Open Controls" bar at the top is not part of the scene
# tolerances in metres of the plane (6 px and 14 px at the 1.2 m view of 640 px/m): the
# view frames the robot, so pixels per metre change from scene to scene
NEAR_M = 6.0 / 640.0  # [m] a link is drawn within this of its points
STRAY_M = 14.0 / 640.0  # [m] no pixel of a class farther than this from its links


def classify(png) -> dict[str, np.ndarray]:
    """Boolean masks of the URDF colour classes in a screenshot."""
    im = mpimg.imread(png)[..., :3].astype(float)
    r, g, b = im[..., 0], im[..., 1], im[..., 2]
    hi, lo = im.max(-1), im.min(-1)
    masks = {
        "proximal": (hi < 0.45) & (hi - lo < 0.08),  # dark grey (0.25, 0.25, 0.28)
        "distal_1": (b > 0.5) & (b - r > 0.3) & (b - g > 0.2),  # blue
        "distal_2": (r > 0.6) & (g > 0.25) & (g < 0.75) & (b < 0.3) & (r - g > 0.2),  # orange
        "preload": (g > 0.4) & (g - r > 0.25) & (g - b > 0.2),  # green
        "tip": (r > 0.5) & (g < 0.3) & (b < 0.3),  # red
    }
    for m in masks.values():
        m[:GUI_BAR] = False
    return masks


def project(viewer: RobotViewer, xz) -> np.ndarray:
    """Pixel (column, row) of a point of the plane y = 0 for the viewer's camera."""
    s = H / viewer.view_height  # [px/m]
    cx, cz = viewer.view_center
    xz = np.atleast_2d(xz)
    return np.column_stack([W / 2 + s * (xz[:, 0] - cx), H / 2 - s * (xz[:, 1] - cz)])


def segments_by_class(robot, q) -> dict[str, list[tuple[np.ndarray, np.ndarray]]]:
    """Segments (world x, z) of each colour class, from the model's named points."""
    pt = robot.points(q)
    k = robot.n_per_leg
    seg: dict[str, list] = {c: [] for c in ("proximal", "distal_1", "distal_2", "preload", "tip")}
    for i in (1, 2):
        chain = [pt[f"O{i}{j}"] for j in range(1, k + 1)] + [pt[f"T{i}"]]
        seg["proximal"].append((chain[0], chain[1]))
        seg["distal_1"].append((chain[1], chain[2]))
        if k == 3:
            seg["distal_2"].append((chain[2], chain[3]))
        seg["tip"].append((pt[f"T{i}"], pt[f"T{i}"]))
    if robot.layout.has_unactuated:
        e = pt["P"] / np.linalg.norm(pt["P"])
        seg["preload"].append((pt["P"], pt["P"] - robot.params.preload.rod.length * e))
    return seg


def distance_to_segments(pixels: np.ndarray, segs_px) -> np.ndarray:
    """Distance [px] from each pixel to the nearest of the segments."""
    best = np.full(len(pixels), np.inf)
    for a, b in segs_px:
        ab = b - a
        t = np.clip(((pixels - a) @ ab) / max(ab @ ab, 1e-12), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(pixels - (a + t[:, None] * ab), axis=1))
    return best


def check_drawn_where_expected(png, viewer: RobotViewer, q) -> dict[str, int]:
    masks = classify(png)
    segs = segments_by_class(viewer.robot, q)
    px_per_m = H / viewer.view_height
    near_px, stray_px = max(6.0, NEAR_M * px_per_m), max(14.0, STRAY_M * px_per_m)
    counts = {}
    for cls, seg in segs.items():
        if not seg:
            continue
        ys, xs = np.nonzero(masks[cls])
        pixels = np.column_stack([xs, ys]).astype(float)
        counts[cls] = len(pixels)
        segs_px = [tuple(project(viewer, np.vstack([a, b]))) for a, b in seg]
        assert len(pixels) > 30, f"no {cls} pixels drawn"
        # coverage: every link of the class is drawn along its whole length
        for a, b in segs_px:
            for frac in np.linspace(0.2, 0.8, 4):
                target = a + frac * (b - a)
                if not (0 <= target[0] < W and GUI_BAR <= target[1] < H):
                    continue  # outside the view (the rod's far end)
                near = np.linalg.norm(pixels - target, axis=1).min()
                assert near < near_px, f"{cls}: nothing drawn near {target.round()}"
        # precision: the class appears nowhere else
        d = distance_to_segments(pixels, segs_px)
        stray = np.mean(d > stray_px)
        assert stray < 0.01, f"{cls}: {stray:.1%} of its pixels are away from its links"
    return counts


@pytest.fixture(scope="module")
def rmin():
    return rmin_pin.load("rmin")


def test_static_html_screenshot_shows_rmin(tmp_path, rmin):
    eq = inverse_geometrico_static(rmin, [0.0, -0.48])
    viewer = RobotViewer(rmin, server=False)
    viewer.display_equilibrium(eq)
    html = viewer.save_html(tmp_path / "scene.html")
    png = screenshot(html, tmp_path / "scene.png", size=(W, H))
    counts = check_drawn_where_expected(png, viewer, eq.q)
    assert set(counts) == {"proximal", "distal_1", "distal_2", "preload", "tip"}
    # negative control: the same scene with the robot hidden shows none of its colours
    viewer.set_visible("robot", False)
    html = viewer.save_html(tmp_path / "hidden.html")
    masks = classify(screenshot(html, tmp_path / "hidden.png", size=(W, H)))
    assert {c: int(m.sum()) for c, m in masks.items()} == dict.fromkeys(masks, 0)


def test_live_server_screenshot_shows_fivebar(tmp_path):
    robot = rmin_pin.load("fivebar")
    eq = inverse_geometrico_static(robot, [0.1, -0.45])  # off-centre: x is not mirrored
    with RobotViewer(robot) as viewer:
        viewer.display_equilibrium(eq)
        png = screenshot(viewer.url(), tmp_path / "live.png", size=(W, H))
        counts = check_drawn_where_expected(png, viewer, eq.q)
        assert set(counts) == {"proximal", "distal_1", "tip"}
        # the end-effector (red tips) is right of A's image column, as P is at x = 0.1 > 0
        ys, xs = np.nonzero(classify(png)["tip"])
        assert xs.mean() > project(viewer, [0.0, 0.0])[0, 0] + 0.05 * H / viewer.view_height
        viewer.set_visible("robot", False)
        masks = classify(screenshot(viewer.url(), tmp_path / "live_hidden.png", size=(W, H)))
        assert sum(int(m.sum()) for m in masks.values()) == 0


def tip_centroid(png) -> np.ndarray:
    """Image position (column, row) of the red leg tips."""
    ys, xs = np.nonzero(classify(png)["tip"])
    assert len(xs) > 20, "no tip drawn"
    return np.array([xs.mean(), ys.mean()])


def test_impact_replay_frames_show_the_motion(tmp_path):
    """The exported page of an impact replay, shown at two times of its animation (the
    JavaScript API the time slider drives): the tips are where P is at those frames."""
    from rmin_pin.impact.scenario.run import ImpactScenario, simulate_impact
    from rmin_pin.viz.replay import load_replay, show_replay

    res = simulate_impact(ImpactScenario("fivebar", "Sp", "head", 1.0))
    res.save(tmp_path / "impact")
    robot = rmin_pin.load("fivebar")
    viewer = RobotViewer(robot, server=False)
    frames = show_replay(viewer, load_replay(tmp_path / "impact.npz"))
    html = viewer.save_html(tmp_path / "replay.html")
    p = np.array([robot.point("P", q) for q in frames.q])
    k = int(np.argmax(np.linalg.norm(p - p[0], axis=1)))  # the frame farthest from the first
    assert np.linalg.norm(p[k] - p[0]) > 0.02
    shots = [
        screenshot(html, tmp_path / f"frame{j}.png", size=(W, H), animation_time=j / frames.fps)
        for j in (0, k)
    ]
    for png, j in zip(shots, (0, k), strict=True):
        np.testing.assert_allclose(tip_centroid(png), project(viewer, p[j])[0], atol=4.0)
    a, b = (mpimg.imread(s)[..., :3] for s in shots)
    assert np.mean(np.abs(a - b).max(-1) > 0.2) > 0.001  # the two frames differ


def test_mechanism_scene_screenshot_shows_the_3rrr(tmp_path):
    """The 3-RRR at home in headless Chromium: a gold joint at each A_i, C_i (tree
    joints) and B_i (closures), the orange platform plate around the centroid of the
    B_i, the red output point at the platform's centre (the mechanism's named points,
    projected by the camera model above); hidden, the platform and joints are gone."""
    from rmin_pin.mechanism.loading import load_mechanism
    from rmin_pin.viz.mechanism_viewer import MechanismViewer
    from rmin_pin.viz.scene import FOV

    mm = load_mechanism("3rrr")
    viewer = MechanismViewer(mm, server=False)
    viewer.display_equilibrium(mm.home_equilibrium)
    html = viewer.save_html(tmp_path / "3rrr.html")
    im = mpimg.imread(screenshot(html, tmp_path / "3rrr.png", size=(W, H)))[..., :3]
    r, g, b = im[..., 0], im[..., 1], im[..., 2]
    gold = (r > 0.75) & (g > 0.55) & (g < 0.72) & (b < 0.16)
    plate = (r > 0.9) & (g > 0.55) & (g < 0.7) & (b > 0.22) & (b < 0.36)
    red = (r > 0.45) & (g < 0.3) & (b < 0.3) & (r - g > 0.25)  # its lit and shaded sides
    for m in (gold, plate, red):
        m[:GUI_BAR] = False
    mm.kinematics(mm.home_equilibrium.q)
    ys, xs = np.nonzero(gold)
    pixels = np.column_stack([xs, ys]).astype(float)
    for i in (1, 2, 3):
        for name in (f"A{i}", f"C{i}", f"B{i}"):
            at = project(viewer, mm.named_point(name))[0]
            assert np.linalg.norm(pixels - at, axis=1).min() < 4.0, name
    b_points = np.array([mm.named_point(f"B{i}") for i in (1, 2, 3)])
    ys, xs = np.nonzero(plate)
    assert len(xs) > 200
    centre = project(viewer, b_points.mean(axis=0))[0]
    np.testing.assert_allclose([xs.mean(), ys.mean()], centre, atol=6.0)
    ys, xs = np.nonzero(red)
    assert len(xs) > 30
    # the sphere lies in front of the plane, at depth y < 0: nearer the camera, farther
    # from the image centre by D / (D + y) (D the camera's distance to the plane)
    y = viewer.scene_poses(mm.home_equilibrium.q)["output/point"][1, 3]
    D = 0.5 * viewer.view_height / np.tan(np.radians(FOV) / 2)
    flat = project(viewer, mm.home_equilibrium.output[:2])[0]
    output = np.array([W / 2, H / 2]) + (flat - [W / 2, H / 2]) * D / (D + y)
    np.testing.assert_allclose([xs.mean(), ys.mean()], output, atol=2.0)
    viewer.set_visible("platform", False)
    viewer.set_visible("joints", False)
    html = viewer.save_html(tmp_path / "hidden.html")
    im = mpimg.imread(screenshot(html, tmp_path / "hidden.png", size=(W, H)))[..., :3]
    r, g, b = im[..., 0], im[..., 1], im[..., 2]
    assert not ((r > 0.9) & (g > 0.55) & (g < 0.7) & (b > 0.22) & (b < 0.36))[GUI_BAR:].any()
    assert ((r > 0.75) & (g > 0.55) & (g < 0.72) & (b < 0.16))[GUI_BAR:].sum() < 20


def test_mechanism_clip_stretches_the_linear_spring_in_the_browser(tmp_path):
    """R-Min as a mechanism, a clip from P = (0, -0.40) to (0, -0.60) m: shown at both
    ends of its animation, the teal zigzag of the preload spring is as tall as the
    spring's length l = L - rho of its energy (the clip keys the node's scale)."""
    from rmin_pin.mechanism.gsm import inverse_gsm
    from rmin_pin.mechanism.loading import load_mechanism
    from rmin_pin.viz.mechanism_viewer import MechanismViewer

    mm = load_mechanism("rmin")
    viewer = MechanismViewer(mm, server=False)
    qs = [inverse_gsm(mm, p, guess=mm.home_equilibrium).q for p in ([0.0, -0.40], [0.0, -0.60])]
    viewer.animate_frames(np.array(qs), fps=1.0, play=False)
    html = viewer.save_html(tmp_path / "clip.html")
    (spring,) = mm.mechanism.linear_springs
    rho = mm.joint_names.index("rho")
    px_per_m = H / viewer.view_height
    for k, q in enumerate(qs):
        png = screenshot(html, tmp_path / f"clip{k}.png", size=(W, H), animation_time=float(k))
        im = mpimg.imread(png)[..., :3]
        r, g, b = im[..., 0], im[..., 1], im[..., 2]
        teal = (g > 0.5) & (b > 0.5) & (r < 0.25)
        teal[:GUI_BAR] = False
        ys, _ = np.nonzero(teal)
        length = spring.length_at_zero - q[rho]  # the spring's l(q), vertical here
        assert (ys.max() - ys.min()) / px_per_m == pytest.approx(length, abs=0.01)
