"""Dragging the 3D hand gizmo with the mouse, in Debian's chromium on the real loop and the
MuJoCo arm: press on one of the gizmo's arrows, drag, release; the dragged hand's palm, the page's hand
readout and the loop's target follow.

No pixel is hard-coded. The browser reports its camera to the server (viser's ViewerCameraMessage: the
pose in the OpenCV convention, the vertical field of view, the canvas size), so the test projects the
gizmo's arrows into the canvas as three.js draws them, checks that the arrow's colour is there, and that
it turns to the hover colour when the mouse is on it (drei saw the pointer) before pressing. drei's
PivotControls moves an arrow's gizmo to where the pointer's ray passes closest to the arrow's axis, so
the drag's length in metres follows from the same camera. Screenshots go to test-artifacts/.
"""

from __future__ import annotations

import colorsys
import io
import re
import time
from dataclasses import dataclass

import numpy as np
import pytest
from PIL import Image

from palmpick.hmi import scene3d
from tests._browser import ARTIFACTS, in_browser, open_tab, text, until

pytestmark = pytest.mark.browser

VIEWPORT = {"width": 1200, "height": 860}
# drei's PivotControls defaults, which viser keeps (viser/client/src/SceneTree.tsx): the axis colours
# #ff2060, #20df80, #2080ff and the hover colour #ffff40; each arrow's hit region is a cylinder along
# [0, scale] of its axis. Drawn, they come out blended (swiftshader drew the red as (249, 45, 104), the
# green as (120, 216, 155), the hover yellow as (229, 226, 127)), so a pixel is told by its hue, within
# HUE_TOL degrees, and a saturation that rules out the white background and the grey grid. 12 degrees
# tells the red arrow (hue 340) from the keep-out boxes' red (0), the green (149) from the sector ring (120)
# and the hover yellow (59) from the orange fruit (32).
AXIS_RGB = ((255, 32, 96), (32, 223, 128), (32, 128, 255))
HOVER_RGB = (255, 255, 64)
HUE_TOL = 12.0
PALM = re.compile(r"Palm centre \(mm\): \((-?[\d.]+), (-?[\d.]+), (-?[\d.]+)\)")
TARGET = re.compile(r"Target \(m\): \((-?[\d.]+), (-?[\d.]+), (-?[\d.]+)\)")


@pytest.fixture(scope="module")
def live(live_sim_dragged):
    """One session for the module (conftest.py): the second test starts where the first left the hand."""
    return live_sim_dragged


@dataclass(frozen=True)
class Camera:
    """One reading of a browser's camera: world (frame {0}) pose, OpenCV axes (x right, y down, +z ahead)."""

    position: np.ndarray
    R: np.ndarray  # camera -> world rotation
    fov: float  # vertical, radians
    width: int  # the canvas in device pixels
    height: int

    @classmethod
    def of(cls, client) -> Camera:
        import viser.transforms as tf

        c = client.camera
        R = tf.SO3(np.asarray(c.wxyz, dtype=float)).as_matrix()
        return cls(
            np.array(c.position, dtype=float), R, float(c.fov), int(c.image_width), int(c.image_height)
        )

    def same(self, other: Camera) -> bool:
        return bool(
            np.allclose(self.position, other.position, atol=1e-6) and np.allclose(self.R, other.R, atol=1e-6)
        )

    @property
    def focal(self) -> float:
        return (self.height / 2) / np.tan(self.fov / 2)

    def project(self, p_world, canvas: dict) -> np.ndarray:
        """Page pixels (CSS) of a world point; `canvas` is the canvas's bounding box."""
        pc = self.R.T @ (np.asarray(p_world, dtype=float) - self.position)
        assert pc[2] > 0, "the point is behind the camera"
        uv = np.array([self.width / 2, self.height / 2]) + self.focal * pc[:2] / pc[2]
        return np.array([canvas["x"], canvas["y"]]) + uv * [
            canvas["width"] / self.width,
            canvas["height"] / self.height,
        ]

    def ray(self, px, canvas: dict) -> tuple[np.ndarray, np.ndarray]:
        """The world ray (origin, unit direction) under a page pixel."""
        uv = (np.asarray(px, dtype=float) - [canvas["x"], canvas["y"]]) * [
            self.width / canvas["width"],
            self.height / canvas["height"],
        ]
        d = self.R @ np.array(
            [(uv[0] - self.width / 2) / self.focal, (uv[1] - self.height / 2) / self.focal, 1.0]
        )
        return self.position, d / np.linalg.norm(d)

    def along(self, px, canvas: dict, origin, axis) -> float:
        """Where on the line origin + s * axis the ray under px passes closest: drei's calculateOffset."""
        o, d = self.ray(px, canvas)
        a = np.asarray(axis, dtype=float)
        w0 = np.asarray(origin, dtype=float) - o
        b = a @ d
        return float((b * (d @ w0) - (a @ w0)) / (1.0 - b * b))


def _settled_camera(live) -> tuple[object, Camera]:
    """The only browser's camera once it has stopped moving (the page animates to its initial view)."""
    server = live.interface.server

    def reading():
        clients = list(server.get_clients().values())
        if len(clients) != 1 or clients[0].camera.update_timestamp == 0.0:
            return None
        return clients[0], Camera.of(clients[0])

    last = until(reading, 30)
    assert last, "the page never reported its camera to the server"

    since = time.monotonic()

    def steady() -> bool:  # the same reading for 0.5 s
        nonlocal last, since
        now = reading()
        if now is None or not now[1].same(last[1]) or now[1].width == 0:
            last, since = now or last, time.monotonic()
            return False
        return time.monotonic() - since >= 0.5

    assert until(steady, 20), "the browser's camera never settled"
    return last


def _view_canvas(page, cam: Camera) -> tuple[Camera, dict]:
    """The 3D view's canvas and the camera at that canvas's size. The console docks panels beside the
    view after the page reported its camera, and a resize moves no camera, so the size reported may be the
    window's; three.js keeps the vertical field of view on a resize (PerspectiveCamera.fov), so the same
    pose and fov at the drawing buffer's size is the camera that draws the view."""
    rects = page.evaluate(
        """() => [...document.querySelectorAll("canvas")].map((c) => {
            const r = c.getBoundingClientRect();
            return {x: r.x, y: r.y, width: r.width, height: r.height, w: c.width, h: c.height};
        })"""
    )
    drawn = [r for r in rects if r["w"] > 0 and r["width"] > 0]
    assert drawn, f"no 3D view on the page: {rects}"
    view = max(drawn, key=lambda r: r["width"] * r["height"])
    return Camera(cam.position, cam.R, cam.fov, int(view["w"]), int(view["h"])), view


def _pixels_like(page, px, rgb, radius: int = 10) -> int:
    """How many page pixels within `radius` of px have the hue of rgb (and are clearly coloured)."""
    clip = {"x": float(px[0]) - radius, "y": float(px[1]) - radius, "width": 2 * radius, "height": 2 * radius}
    hsv = np.asarray(
        Image.open(io.BytesIO(page.screenshot(clip=clip))).convert("RGB").convert("HSV"), dtype=float
    )
    hue = hsv[..., 0] * 360.0 / 256.0
    want = colorsys.rgb_to_hsv(*(c / 255.0 for c in rgb))[0] * 360.0
    off = np.abs((hue - want + 180.0) % 360.0 - 180.0)
    return int(np.sum((off <= HUE_TOL) & (hsv[..., 1] >= 0.3 * 255) & (hsv[..., 2] >= 0.5 * 255)))


def _palm_on_page(page) -> tuple[float, ...] | None:
    m = PALM.search(text(page))
    return tuple(float(v) for v in m.groups()) if m else None


def _target_on_page(page) -> tuple[float, ...] | None:
    m = TARGET.search(text(page))
    return tuple(float(v) for v in m.groups()) if m else None


@dataclass(frozen=True)
class Drag:
    expected_m: float  # how far drei should have moved the gizmo along the axis
    expected_mm: np.ndarray  # that move in Leap mm (scene3d.scene_to_leap: x0 = x, y0 = -z, z0 = y)
    palm_before: tuple[float, float, float]
    palm_after: tuple[float, float, float]

    def assert_along_the_axis(self) -> None:
        """The palm moved as far as the drag along the dragged axis, and not along the other two."""
        moved = np.subtract(self.palm_after, self.palm_before)
        on = int(np.argmax(np.abs(self.expected_mm)))
        assert moved[on] == pytest.approx(self.expected_mm[on], rel=0.15, abs=3.0), (moved, self.expected_mm)
        off = np.delete(moved, on)
        assert np.all(np.abs(off) < 1.0), f"the palm moved off the dragged axis: {moved}"


def _drag_arrow(page, live, axis_index: int, metres: float, shot: str) -> Drag:
    """Press on the arrow of scene axis axis_index, drag it `metres` along the axis in steps, release;
    wait for the dragged hand to settle. Screenshots `shot`-before/after.png."""
    gizmo, hand = live.interface.gizmo, live.interface.extras.dragged_hand
    assert not gizmo.fixed, "the arrows' geometry below is in scene metres, not pixels"
    client, cam = _settled_camera(live)
    cam, canvas = _view_canvas(page, cam)
    axis = np.eye(3)[axis_index]
    origin = np.asarray(gizmo.position, dtype=float)
    palm_before = hand.palm
    assert np.allclose(origin, scene3d.leap_to_scene(palm_before), atol=1e-6), "the gizmo is not on the hand"

    # press 60 % along the arrow: on its hit cylinder, clear of the palm's sphere and the plane sliders
    grab = origin + 0.6 * gizmo.scale * axis
    at = cam.project(grab, canvas)
    to = cam.project(grab + metres * axis, canvas)
    assert np.linalg.norm(to - at) > 10, f"the axis is too foreshortened on screen to drag: {at} -> {to}"
    assert until(lambda: _pixels_like(page, at, AXIS_RGB[axis_index]) >= 6, 20), (
        f"arrow {axis_index} is not drawn at {at}: the projection or the page is off"
    )
    page.screenshot(path=str(ARTIFACTS / f"{shot}-before.png"))
    page.mouse.move(*at)
    # drei colours the arrow under the pointer: it received the pointer move, so the press will land on it
    assert until(lambda: _pixels_like(page, at, HOVER_RGB) >= 6, 20), (
        "the arrow never showed the hover colour"
    )
    page.mouse.down()
    page.mouse.move(*to, steps=8)  # drei places the gizmo from each ray anew: 8 are plenty
    page.mouse.up()
    expected = cam.along(to, canvas, origin, axis) - cam.along(at, canvas, origin, axis)

    # the last update is flushed at the drag's end: wait until the palm moved and holds still
    seen = [palm_before]

    def settled() -> bool:
        now = hand.palm
        ok = now != palm_before and now == seen[-1]
        seen.append(now)
        return ok

    assert until(settled, 15), f"the dragged hand never moved from {palm_before}"
    # the press went to the gizmo, not to the camera's orbit controls (drei disables them while dragging)
    assert Camera.of(client).same(cam), "the camera moved: the press missed the gizmo"
    page.screenshot(path=str(ARTIFACTS / f"{shot}-after.png"))
    leap = np.subtract(scene3d.scene_to_leap(origin + expected * axis), scene3d.scene_to_leap(origin))
    return Drag(expected, leap, palm_before, hand.palm)


def _open(browser, live):
    ARTIFACTS.mkdir(exist_ok=True)
    page = browser.new_page(viewport=VIEWPORT)
    page.goto(live.interface.url)
    page.get_by_role("button", name="EMERGENCY STOP").wait_for(timeout=30_000)
    return page


def test_dragging_the_x_arrow_moves_the_hand_and_the_target(live) -> None:
    in_browser(_drag_x, live)


def _drag_x(browser, live) -> None:
    from palmpick.config import load_config
    from palmpick.hmi.drag_hand import BOX
    from palmpick.mapping import Mapper

    mapper = Mapper(load_config().mapping)  # eq. 28 as the robot's config sets it, computed here
    # picking ready (which turns collaborative control on) before the page opens: the arm travels to the
    # ready pose while chromium loads, and the page's mode buttons have their own test (test_hmi_browser)
    live.interface.control.set_mode("ready")
    page = _open(browser, live)
    assert until(lambda: "Mode: ready · collaborative on" in text(page))
    assert until(lambda: live.loop.tracking, 30), "the loop never started tracking the hand"
    centre = mapper.map(BOX.center, BOX).target_m
    assert until(lambda: _target_on_page(page) == pytest.approx(centre, abs=0.002)), _target_on_page(page)
    target_before = np.array(live.loop.latest["target"].target_m)

    # 50 mm to the operator's right along the red (x) arrow: scene x0 is Leap x
    d = _drag_arrow(page, live, 0, 0.05, "hmi-gizmo")
    assert d.expected_m == pytest.approx(0.05, abs=0.005)  # the ray maths agrees with the projection
    assert d.expected_mm[0] > 40  # scene +x0 is the operator's right, Leap +x
    d.assert_along_the_axis()

    # the page's hand readout (its tab) shows the new palm (1 decimal)
    open_tab(page, "Hand")
    assert until(lambda: (p := _palm_on_page(page)) and p == pytest.approx(d.palm_after, abs=0.06)), (
        _palm_on_page(page),
        d.palm_after,
    )
    open_tab(page, "Operate")  # the target readout
    # the loop's target follows: eq. 28 of the new palm (hand right -> waist toward 30 deg -> +x0). Within
    # 7 mm: the loop's filter ends in the paper's dead zone (2 mm wide in x), which may hold the filtered
    # palm up to that much short of the hand, and 2 mm of palm is 6 mm of target at this radius.
    want = np.array(mapper.map(d.palm_after, BOX).target_m)
    assert until(lambda: np.allclose(live.loop.latest["target"].target_m, want, atol=0.007), 15), (
        live.loop.latest["target"],
        want,
    )
    # the page shows the loop's target (3 decimals), once the filter has come to rest
    assert until(
        lambda: (
            (t := _target_on_page(page))
            and t == pytest.approx(live.loop.latest["target"].target_m, abs=0.0015)
        )
    ), (_target_on_page(page), live.loop.latest["target"])
    after = np.array(live.loop.latest["target"].target_m)
    assert after[0] - target_before[0] > 0.05, (target_before, after)
    assert np.hypot(*after[:2]) == pytest.approx(np.hypot(*target_before[:2]), abs=0.003)
    assert after[2] == pytest.approx(target_before[2], abs=0.003)
    page.close()


class JumpedToTheBoxFace(AssertionError):  # noqa: N818 - reads as what happened
    """The bug this test found: translation_limits given as box corners made a depth drag jump to a face."""


def test_dragging_the_depth_arrow_moves_the_hand_by_the_drag(live) -> None:
    in_browser(_drag_y, live)


def _drag_y(browser, live) -> None:
    from palmpick.hmi.drag_hand import BOX

    page = _open(browser, live)
    # 50 mm away from the operator along the green (y0) arrow (foreshortened: ~20 px): Leap z -50 mm
    d = _drag_arrow(page, live, 1, 0.05, "hmi-gizmo-depth")
    assert d.expected_mm[2] < -40  # scene +y0 is away from the operator, Leap -z
    moved_z = d.palm_after[2] - d.palm_before[2]
    front, back = BOX.center[2] + BOX.size[2] / 2, BOX.center[2] - BOX.size[2] / 2
    on_a_face = min(abs(d.palm_after[2] - front), abs(d.palm_after[2] - back)) < 0.01
    if abs(moved_z - d.expected_mm[2]) > 10 and on_a_face:
        raise JumpedToTheBoxFace(f"a {d.expected_m * 1000:.0f} mm drag put the palm at {d.palm_after}")
    d.assert_along_the_axis()
    page.close()
