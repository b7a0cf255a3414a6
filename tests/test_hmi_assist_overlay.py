"""The meant fruit circled in the robot camera's picture (hmi/camera_overlay.py): the ring's pixels, the
pinhole projection, and on the simulator's own gripper camera the ring centred on the fruit's pixels (the
depth image there reads the fruit's near surface); the words of the assist's phases (hmi/status_bar.py)."""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest

from palmpick.control.payloads import AssistState
from palmpick.hmi.camera_overlay import (
    CONFIRMED_RGB,
    MEANT_RGB,
    MIN_RING_PX,
    NO_POSE_NOTE,
    RING_RADIUS_M,
    AssistOverlay,
    draw_assist,
    draw_ring,
    project,
)
from palmpick.hmi.robot_view import RobotView
from palmpick.hmi.status_bar import assist_line
from palmpick.perception.geometry import CameraIntrinsics, CameraPose


def _grey(h: int = 240, w: int = 320) -> np.ndarray:
    return np.full((h, w, 3), 90, np.uint8)


def test_the_ring_is_drawn_at_its_radius_on_a_copy_and_clipped_at_the_border() -> None:
    img = _grey()
    out = draw_ring(img, (160.0, 120.0), 20.0, MEANT_RGB, 2)
    assert (img == 90).all()  # the camera's array is never written to: it may hand it out again
    ring = (out != 90).any(axis=2)
    rows, cols = np.nonzero(ring)
    d = np.hypot(cols - 160.0, rows - 120.0)
    assert d.min() >= 19.0 and d.max() <= 21.0  # every drawn pixel within width / 2 of the radius
    assert ring.sum() > 0.8 * 2 * math.pi * 20.0 * 2  # and all the way round (~251 px for 2 px width)
    assert tuple(out[120, 180]) == MEANT_RGB and tuple(out[120, 160]) == (90, 90, 90)  # on it, not inside
    # half outside the picture: the visible half only, no wrap-around to the other side
    edge = draw_ring(img, (0.0, 120.0), 20.0, CONFIRMED_RGB, 4)
    cols = np.nonzero((edge != 90).any(axis=2))[1]
    assert cols.max() <= 22 and cols.min() == 0
    assert (draw_ring(img, (-100.0, -100.0), 20.0, MEANT_RGB, 2) == img).all()  # wholly outside: nothing
    for bad in [
        lambda: draw_ring(img, (math.nan, 1.0), 20.0, MEANT_RGB, 2),
        lambda: draw_ring(img, (1.0, 1.0), 0.0, MEANT_RGB, 2),
        lambda: draw_ring(img, (1.0, 1.0), 5.0, MEANT_RGB, 0),
        lambda: draw_ring(img[:, :, 0], (1.0, 1.0), 5.0, MEANT_RGB, 2),
        lambda: draw_ring(img.astype(np.float32), (1.0, 1.0), 5.0, MEANT_RGB, 2),
    ]:
        with pytest.raises(ValueError):
            bad()


def test_a_point_projects_through_the_pinhole_and_behind_the_camera_is_none() -> None:
    k = CameraIntrinsics.from_fovy(70.0, 320, 240)
    pose = CameraPose.identity()  # camera frame = frame {0}: z forward, x right, y down
    u, v, z = project(k, pose, (0.0, 0.0, 0.5))
    assert (u, v, z) == pytest.approx((159.5, 119.5, 0.5))
    u, v, _ = project(k, pose, (0.1, -0.05, 0.5))
    assert u == pytest.approx(159.5 + k.fx * 0.2) and v == pytest.approx(119.5 - k.fy * 0.1)
    assert project(k, pose, (0.0, 0.0, -0.2)) is None
    # a camera moved and turned: a point straight ahead of it lands in the middle
    turn = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])  # optical axis along +x0
    moved = CameraPose(np.array([0.1, 0.2, 0.3]), turn)
    assert project(k, moved, (0.6, 0.2, 0.3)) == pytest.approx((159.5, 119.5, 0.5))
    with pytest.raises(ValueError, match="3 finite"):
        project(k, pose, (0.0, math.inf, 1.0))


def test_only_an_intent_or_a_confirmed_fruit_is_circled_sized_by_its_depth() -> None:
    k = CameraIntrinsics.from_fovy(70.0, 320, 240)
    geo = (k, CameraPose.identity())
    img = _grey()
    for phase in ("idle", "cancelled"):
        assert draw_assist(img, AssistState("snap", 0.5, phase, 3, (0.0, 0.0, 0.3), 0.8), geo) is img
    assert draw_assist(img, AssistState("snap", 0.5, "intent", 3, (0.0, 0.0, 0.3), 0.8), None) is img
    near = draw_assist(img, AssistState("snap", 0.5, "intent", 3, (0.0, 0.0, 0.3), 0.8), geo)
    far = draw_assist(img, AssistState("auto", 0.5, "confirmed", 3, (0.0, 0.0, 0.9), 1.0), geo)

    def radius(out, rgb):
        rows, cols = np.nonzero((out == rgb).all(axis=2))
        h, w = out.shape[:2]
        return float(np.median(np.hypot(cols - (w - 1) / 2, rows - (h - 1) / 2)))

    assert radius(near, MEANT_RGB) == pytest.approx(k.fy * RING_RADIUS_M / 0.3, abs=1.0)
    assert radius(far, CONFIRMED_RGB) == pytest.approx(max(k.fy * RING_RADIUS_M / 0.9, MIN_RING_PX), abs=1.5)
    assert not (far == MEANT_RGB).all(axis=2).any()  # confirmed is drawn in its own colour
    # a picture at another size than the intrinsics were made for: the ring scales with it
    small = draw_assist(_grey(120, 160), AssistState("snap", 0.5, "intent", 3, (0.0, 0.0, 0.3), 0.8), geo)
    assert radius(small, MEANT_RGB) == pytest.approx(k.fy * RING_RADIUS_M / 0.3 / 2, abs=1.0)


def test_the_wrapped_camera_redraws_when_the_state_changes_and_sends_nothing_new_otherwise() -> None:
    still = _grey()
    calls = []

    def camera():
        return still

    def geometry(w, h):
        calls.append((w, h))
        return CameraIntrinsics.from_fovy(70.0, w, h), CameraPose.identity()

    overlay = AssistOverlay()
    cam = overlay.wrap(RobotView("sim", camera=camera, camera_geometry=geometry)).camera
    assert cam() is still and cam() is still  # nothing meant: the camera's own frame, as it is
    meant = AssistState("snap", 0.5, "intent", 2, (0.0, 0.0, 0.4), 0.7)
    overlay.update(meant)
    first = cam()
    assert first is not still and (first == MEANT_RGB).all(axis=2).any()
    assert cam() is first  # the same frame and state: the very array again (the panel sends nothing)
    overlay.update(AssistState("snap", 0.5, "intent", 2, (0.0, 0.0, 0.4), 0.75))  # only the confidence
    assert cam() is first  # the ring is the same: nothing new to send
    overlay.update(AssistState("snap", 0.5, "cancelled", reason="hand moved away"))
    cleared = cam()
    assert cleared is still  # the ring is gone from the picture
    assert calls and all(c == (320, 240) for c in calls)

    # a camera with no pose (a USB camera without a calibration): frames untouched, the note says why
    usb = overlay.wrap(RobotView("arm", camera=camera, camera_status=lambda: "streaming (30 fps)"))
    overlay.update(meant)
    assert usb.camera() is still
    assert usb.camera_status() == f"streaming (30 fps) · {NO_POSE_NOTE}"
    assert overlay.wrap(RobotView("none")).camera is None


def test_the_phase_in_words() -> None:
    assert assist_line(AssistState("off", 0.5, "idle")) == "**Assist**: off"
    assert assist_line(AssistState("snap", 0.3, "idle")) == "**Assist**: snap, level 0.30: no fruit meant"
    assert assist_line(AssistState("auto", 0.3, "idle")) == "**Assist**: auto: no fruit meant"
    intent = AssistState("snap", 0.5, "intent", 3, (0.1, 0.3, 0.1), 0.82)
    assert assist_line(intent) == "**Assist**: fruit 3 meant (82 %)"
    confirmed = AssistState("auto", 0.5, "confirmed", 3, (0.1, 0.3, 0.1), 1.0)
    assert assist_line(confirmed) == "**Assist**: approaching fruit 3"
    gone = AssistState("auto", 0.5, "cancelled", reason="hand_moved_away")
    assert assist_line(gone) == "**Assist cancelled**: hand moved away"


@pytest.fixture(scope="module")
def posed_sim():
    """The simulated arm with frame {4} 8 cm short of a fruit, along the ray from the base (the camera sits
    6 cm behind frame {4}): the fruit fills a good part of the gripper camera's picture."""
    import mujoco

    from palmpick.arm.selection import solve
    from palmpick.config import load_config
    from palmpick.robots.sim.robot import SimRobot
    from palmpick.robots.sim.scene import make_scene

    cfg = load_config()
    scene = make_scene(cfg, 6, 21)
    sim = SimRobot(cfg, scene)
    for i, fruit in enumerate(scene.fruits):  # noqa: B007 - the first reachable one
        p = np.asarray(fruit.position_m, dtype=float)
        q = solve(cfg.arm, p - 0.08 * p / np.linalg.norm(p)).joints_deg
        if q is not None:
            break
    assert q is not None, "no fruit of the scene is reachable 8 cm short"
    sim.data.qpos[sim._jq] = np.radians(q)  # noqa: SLF001 - a pose set directly, as tests/test_hmi_camera.py does
    mujoco.mj_forward(sim.model, sim.data)
    return sim, i


def test_on_the_simulators_camera_the_ring_is_centred_on_the_fruit(posed_sim) -> None:
    """The pose and intrinsics the page uses (hmi/robot_view.py sim_camera_geometry) put the fruit's centre
    where the renderer drew the fruit: the depth image at that pixel reads the fruit's near surface (within
    2 mm: a pixel's footprint at this range is under 1 mm) and the pixel is the fruit's orange."""
    from palmpick.hmi.robot_view import sim_camera_geometry
    from palmpick.robots.sim.camera_process import DepthCameraProcess

    sim, i = posed_sim
    lock = threading.RLock()
    cam = DepthCameraProcess(sim, lock, (240, 320))
    try:
        end = time.monotonic() + 90  # a guard: the render process imports mujoco first
        while (shot := cam()) is None and time.monotonic() < end:
            time.sleep(0.1)
    finally:
        cam.close()
    assert shot is not None, "the renderer did not start"
    rgb, depth = shot[0], shot[1]
    fruit = sim.scene.fruits[i]
    k, pose = sim_camera_geometry(sim, lock)(320, 240)
    u, v, z = project(k, pose, fruit.position_m)
    print(f"fruit {fruit.name} at ({u:.1f}, {v:.1f}) px, {z * 1000:.0f} mm deep")
    assert 0 <= u < 320 and 0 <= v < 240
    # each pixel's ray (z = 1 in the camera's frame) against the fruit's sphere, with the same pose and
    # intrinsics: where it hits, the depth image must read the hit's depth (the gripper's band and jaws
    # cross the picture in front of the fruit: those pixels read nearer, the rest is the fruit)
    rows, cols = np.mgrid[0:240, 0:320]
    rays = k.rays(cols.ravel(), rows.ravel())
    c = pose.rotation.T @ (np.asarray(fruit.position_m) - pose.position_m)
    a2, b1 = (rays * rays).sum(axis=1), rays @ c
    disc = b1 * b1 - a2 * (c @ c - fruit.radius_m**2)
    hit = disc > 0
    t = (b1[hit] - np.sqrt(disc[hit])) / a2[hit]  # the near intersection's depth along the axis
    seen = depth.ravel()[hit]
    match = np.abs(seen - t) < 0.002  # a pixel's footprint here is under 1 mm
    nearer = seen < t - 0.002
    print(f"{hit.sum()} pixels see the sphere: {match.mean():.0%} read its depth, {nearer.mean():.0%} nearer")
    # a pose or intrinsics off by a few pixels would put rays meant for the fruit on the background behind
    assert match.sum() > 1500 and (match | nearer).mean() > 0.99
    r, g, b = np.median(rgb.reshape(-1, 3)[hit][match], axis=0)
    assert r > g > b and r - b > 80, (r, g, b)  # and it is the fruit's orange
    state = AssistState("snap", 0.5, "intent", 0, tuple(fruit.position_m), 0.9)
    drawn = draw_assist(rgb, state, (k, pose))
    rows, cols = np.nonzero((drawn == MEANT_RGB).all(axis=2) & ~(rgb == MEANT_RGB).all(axis=2))
    d = np.hypot(cols - u, rows - v)
    want = k.fy * RING_RADIUS_M / z
    assert abs(float(np.median(d)) - want) < 1.5  # the ring round the fruit's centre, at 40 mm
