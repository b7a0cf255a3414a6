"""The meant fruit circled in the robot camera's picture, drawn into the pixels before the frame is encoded.

Drawn on the server, into the image itself, so it reaches the page by whatever transport carries the frames
(JPEG in viser's image panel, or anything else) and sits exactly on the pixels it marks: no second layer in
the page to keep in step with the picture.

The fruit's centre in frame {0} (the assist's `fruit_m`, control/payloads.py AssistState) is taken into the
camera's frame with the camera's pose (perception/geometry.py CameraPose: OpenCV axes, z along the optical
axis) and onto the image with its pinhole intrinsics, u = fx x / z + cx, v = fy y / z + cy. The circle's
radius is the projection of RING_RADIUS_M at the fruit's depth, so it sits just outside the fruit however
near it is. The simulator's gripper camera gives its pose and field of view (robots/sim/camera.py
camera_pose); a USB camera without a calibration of its mounting has no pose, and then nothing is drawn
and the camera's note says why.

`AssistOverlay.wrap(view)` hands the camera panel a RobotView whose camera returns the drawn frame: a new
array when the frame or the assist's state changed (the panel sends it), the very array of the last call
otherwise (the panel sends nothing), so a highlight appears on a still arm's picture too.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from palmpick.control.payloads import AssistState
from palmpick.hmi.robot_view import RobotView
from palmpick.perception.geometry import CameraIntrinsics, CameraPose

# The scene's fruit are 26-30 mm in radius (robots/sim/scene.py FRUIT_RADIUS_M): a ring of 40 mm clears the
# largest with a margin of a few pixels at the distances the gripper camera sees a fruit from.
RING_RADIUS_M = 0.040
MIN_RING_PX = 6.0  # a far fruit still gets a ring one can see
MEANT_RGB = (255, 215, 0)  # yellow: "this is the fruit the assist thinks you mean"
CONFIRMED_RGB = (0, 200, 255)  # cyan: confirmed, the arm is finishing the approach
RING_PX = {"intent": 3, "confirmed": 5}  # the ring's thickness: a confirmed fruit's ring is bolder
NO_POSE_NOTE = "no camera calibration: the meant fruit is not circled in this picture (see the 3D view)"

# (width, height) of the picture -> the camera's (intrinsics, pose) at this instant
Geometry = Callable[[int, int], tuple[CameraIntrinsics, CameraPose]]


def project(k: CameraIntrinsics, pose: CameraPose, point_m) -> tuple[float, float, float] | None:
    """(u, v, depth along the optical axis in m) of a point in frame {0}, or None behind the camera."""
    p = np.asarray(point_m, dtype=float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ValueError(f"a point must be 3 finite numbers, got {point_m!r}")
    x, y, z = pose.rotation.T @ (p - pose.position_m)  # p0 = position + R p_cam  =>  p_cam = R^T (p0 - pos)
    if z <= 1e-6:
        return None
    return float(k.fx * x / z + k.cx), float(k.fy * y / z + k.cy), float(z)


def draw_ring(
    image: np.ndarray,
    centre_px: tuple[float, float],
    radius_px: float,
    rgb: tuple[int, int, int],
    width_px: int,
) -> np.ndarray:
    """A copy of the H x W x 3 uint8 `image` with a ring of `width_px` drawn at `centre_px` (u right, v
    down, pixel centres at integers); the parts outside the picture are left out. The input is never
    written to (the camera may hand the same array out again)."""
    img = np.asarray(image)
    if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
        raise ValueError(f"an image must be H x W x 3 uint8, got {img.shape} {img.dtype}")
    u, v = (float(c) for c in centre_px)
    if not (math.isfinite(u) and math.isfinite(v) and math.isfinite(radius_px) and radius_px > 0):
        raise ValueError(f"a ring needs a finite centre and a positive radius, got {centre_px}, {radius_px}")
    if width_px < 1:
        raise ValueError(f"a ring's width must be at least 1 px, got {width_px}")
    out = img.copy()
    h, w = img.shape[:2]
    outer = radius_px + width_px / 2.0
    inner = max(radius_px - width_px / 2.0, 0.0)
    r0, r1 = max(int(math.floor(v - outer)), 0), min(int(math.ceil(v + outer)) + 1, h)
    c0, c1 = max(int(math.floor(u - outer)), 0), min(int(math.ceil(u + outer)) + 1, w)
    if r0 >= r1 or c0 >= c1:
        return out  # wholly outside the picture
    rows, cols = np.mgrid[r0:r1, c0:c1]
    d = np.hypot(cols - u, rows - v)
    on = (d >= inner) & (d <= outer)
    out[r0:r1, c0:c1][on] = rgb
    return out


def draw_assist(
    image: np.ndarray, state: AssistState | None, geometry: tuple[CameraIntrinsics, CameraPose] | None
) -> np.ndarray:
    """The frame with the meant fruit's ring, or the frame itself when nothing is meant, the camera's pose
    is unknown, or the fruit is behind the camera."""
    if state is None or state.phase not in RING_PX or state.fruit_m is None or geometry is None:
        return image
    k, pose = geometry
    h, w = image.shape[:2]
    if (k.width, k.height) != (w, h):
        k = k.scaled(w, h)
    at = project(k, pose, state.fruit_m)
    if at is None:
        return image
    u, v, depth = at
    radius = max(k.fy * RING_RADIUS_M / depth, MIN_RING_PX)
    rgb = CONFIRMED_RGB if state.phase == "confirmed" else MEANT_RGB
    return draw_ring(image, (u, v), radius, rgb, RING_PX[state.phase])


class AssistOverlay:
    """The assist's latest state (set by the page's refresh thread) drawn into each camera frame (in the
    camera panel's thread)."""

    def __init__(self) -> None:
        self._state: tuple[int, AssistState | None] = (0, None)  # (version, state): swapped whole
        self._lock = threading.Lock()

    def update(self, state: AssistState | None) -> None:
        """The state to draw; a new version only when what is drawn changes."""
        with self._lock:
            version, old = self._state
            if _drawn(old) != _drawn(state):
                self._state = (version + 1, state)

    def wrap(self, view: RobotView) -> RobotView:
        """`view` with a camera that returns the frames with the ring drawn in; a view without a camera
        pose keeps its frames as they are and its note says the fruit is not circled."""
        inner = view.camera
        if inner is None:
            return view
        geometry: Geometry | None = view.camera_geometry
        if geometry is None:
            if view.camera_status is not None:
                status = view.camera_status
                return replace(view, camera_status=lambda: f"{status()} · {NO_POSE_NOTE}")
            return replace(view, camera_note=f"{view.camera_note} · {NO_POSE_NOTE}".lstrip(" ·"))
        last: dict[str, object] = {}

        def camera() -> np.ndarray | None:
            version, state = self._state
            drawing = _drawn(state) is not None
            # the pose first, then the frame: the renderer copies the joints when it is called, so the
            # two are of the same instant (not of the instant after a render that may take 30 ms)
            size = last.get("size")
            pose = geometry(*size) if drawing and isinstance(size, tuple) else None
            frame = inner()
            if frame is None:
                return None
            if frame is last.get("frame") and version == last.get("version"):
                return last["out"]  # type: ignore[return-value]  # nothing changed: the same array
            h, w = frame.shape[:2]
            if drawing and size != (w, h):
                pose = geometry(w, h)  # the first frame (or one of another size): its pose now
            out = draw_assist(frame, state, pose) if drawing else frame
            last.update(frame=frame, version=version, out=out, size=(w, h))
            return out

        return replace(view, camera=camera)


def _drawn(state: AssistState | None) -> tuple | None:
    """What of a state the ring shows (None: no ring)."""
    if state is None or state.phase not in RING_PX or state.fruit_m is None:
        return None
    return (state.phase, state.fruit, state.fruit_m)
