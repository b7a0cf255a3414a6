"""What the connected robot adds to the page: its name, the simulated tree and basket, its camera.

The page shows one RobotView at a time; the Communication panel's Connect swaps it (hmi/live.py). The
camera is the simulator's gripper camera on the simulated arm, and the robot's USB camera (palmpick.camera)
on a real one when one is present (`--camera auto`, the default), or the one `--camera SPEC` names.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from palmpick.config import RobotConfig
from palmpick.fields import vec3
from palmpick.hmi.tree3d import TreeShape, tree_of

if TYPE_CHECKING:
    from palmpick.camera.usb import UsbCamera
    from palmpick.robots.sim.robot import SimRobot
    from palmpick.robots.spec import OpenedRobot

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RobotView:
    name: str = "not connected"
    spec: str = ""  # as the port field shows it: "sim", "serial:/dev/ttyACM0@1000000", ...
    fruits: tuple[tuple[str, tuple[float, float, float], float], ...] = ()  # name, centre (m), radius (m)
    basket: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None  # centre, size (m)
    camera: Callable[[], np.ndarray | None] | None = None
    # called in the thread that called camera(), when the view goes: a GL context is bound to its thread
    camera_close: Callable[[], None] | None = None
    camera_note: str = ""  # why there is no camera, when there is none
    camera_status: Callable[[], str] | None = None  # a USB camera's state line ("streaming (...)")
    fruit_positions: Callable[[], np.ndarray] | None = None  # (N, 3) m, live: a picked fruit moves
    tree: TreeShape | None = None  # the simulated tree's trunk, branches, stalks and leaves
    # (width, height) -> the camera's intrinsics and pose now (hmi/camera_overlay.py circles the meant
    # fruit with them); None: not known (a USB camera without a calibration of its mounting)
    camera_geometry: Callable[[int, int], Any] | None = None
    # why the picking assist has no fruit on this robot ("": it has, live_fruit.py LiveFruit on
    # assist_cameras()); the Assist panel and the status bar say it while a mode other than off is set
    no_fruit_source: str = ""

    @property
    def connected(self) -> bool:
        return not self.name.startswith("not connected")


def scene_fields(scene: Any) -> dict[str, Any]:
    """The RobotView fields of a simulated scene (robots/sim/scene.py): fruit, basket, tree."""
    b = scene.basket
    return {
        "fruits": tuple((f.name, vec3(f.position_m), f.radius_m) for f in scene.fruits),
        "basket": (
            (b.centre_m[0], b.centre_m[1], b.floor_z_m + b.height_m / 2),
            (b.inner_m, b.inner_m, b.height_m),
        ),
        "tree": tree_of(scene),
    }


def locked(fn: Callable[[], Any], lock: threading.RLock) -> Callable[[], Any]:
    def call():
        with lock:
            return fn()

    return call


def keepout_of(cfg: RobotConfig) -> tuple:
    safety = getattr(cfg, "safety", None)
    return tuple((b.name, tuple(b.min_m), tuple(b.max_m)) for b in getattr(safety, "keepout", ()))


class SimFeed:
    """The simulator's cameras for one connected simulated arm, all rendered by one process of its own
    (robots/sim/camera_process.py), started on the first frame anyone asks for: the page's gripper camera
    (`page`) and the RGB-D frames of the picking assist's perception (`rgbd`, any camera of the model, in
    frame {0}). The runner and the page never wait for a software render, and this process never makes
    a MuJoCo GL context of its own. Both are None while that process starts, and after `close`."""

    def __init__(self, robot: SimRobot, lock: threading.RLock, size: tuple[int, int] = (240, 320)) -> None:
        self.robot, self.lock, self.size = robot, lock, size
        self._cam: Any = None
        self._error: RuntimeError | None = None
        self._closed = False
        self._guard = threading.Lock()  # the page's camera thread and the assist's thread may both start it

    def _process(self) -> Any:
        with self._guard:
            if self._closed or self._error is not None:
                return None
            if self._cam is None:
                from palmpick.robots.sim.camera_process import CameraProcess

                try:
                    self._cam = CameraProcess(self.robot, self.lock, self.size, name="gripper_cam")
                except (RuntimeError, OSError) as exc:  # (a process that cannot start: no camera, said once)
                    self._failed(RuntimeError(f"the camera renderer did not start: {exc}"))
                    return None
            return self._cam

    def _failed(self, exc: RuntimeError) -> None:
        self._error = exc
        log.warning("no camera view: %s", exc)

    def page(self) -> np.ndarray | None:
        cam = self._process()
        if cam is None:
            return None
        try:
            return cam()
        except RuntimeError as exc:
            self._failed(exc)
            return None

    def rgbd(self, camera: str) -> Any:
        """(rgb, depth m, CameraIntrinsics, CameraPose in frame {0}) of `camera` now, as the assist's
        perception takes it (assist/fruit.py RGBD), or None (starting, closed, failed)."""
        cam = self._process()
        if cam is None:
            return None
        try:
            got = cam.rgbd(camera)
        except RuntimeError as exc:
            self._failed(exc)
            return None
        if got is None:
            return None
        from palmpick.perception.geometry import CameraIntrinsics, CameraPose

        rgb, depth, pos, mat, fovy = got
        h, w = rgb.shape[:2]
        return rgb, depth, CameraIntrinsics.from_fovy(fovy, w, h), CameraPose.from_mujoco(pos, mat)

    def camera(self, name: str) -> Callable[[], Any]:
        return lambda: self.rgbd(name)

    @property
    def renders(self) -> int:
        """Frames rendered so far, the page's and the assist's."""
        cam = self._cam
        return 0 if cam is None else cam.renders + cam.rgbd_renders

    def close(self) -> None:
        with self._guard:
            self._closed = True
            cam, self._cam = self._cam, None
        if cam is not None:
            cam.close()


def sim_camera(robot: SimRobot, lock: threading.RLock, size: tuple[int, int] = (240, 320), feed=None):
    """(render, close) of the simulator's gripper camera for the page (SimFeed.page): rendered in a process
    of its own, shared with the assist's perception when `feed` is the session's. render() is None while
    that process starts."""
    feed = feed if feed is not None else SimFeed(robot, lock, size)
    return feed.page, feed.close


# the assist's cameras on a simulated arm: the fixed "operator" camera sees the tree (it stands for an
# RGB-D camera on the platform), the gripper's gives the close-ups (assist/fruit.py, mission/fruit_cameras.py)
SIM_ASSIST_NOTE = "perception on the simulator's tree and gripper cameras"
NO_FRUIT_SOURCE = (
    "no fruit source: this robot gives the assist no RGB-D camera placed in frame {0} "
    "(a real arm's USB camera has neither depth nor a calibrated pose); snap and auto change nothing"
)


def assist_cameras(feed: SimFeed | None) -> tuple[Any, Any, str]:
    """(tree camera, gripper camera, note) for the picking assist: the simulator's two, or none and why."""
    if feed is None:
        return None, None, NO_FRUIT_SOURCE
    return feed.camera("operator"), feed.camera("gripper_cam"), SIM_ASSIST_NOTE


def sim_camera_geometry(robot: SimRobot, lock: threading.RLock) -> Callable[[int, int], Any]:
    """The gripper camera's intrinsics and pose in the simulator's state now (robots/sim/camera.py
    camera_pose: MuJoCo's camera axes and fovy; square pixels, the principal point in the middle)."""
    from palmpick.perception.geometry import CameraIntrinsics, CameraPose
    from palmpick.robots.sim.camera import camera_pose

    def geometry(width: int, height: int) -> tuple[CameraIntrinsics, CameraPose]:
        with lock:  # the physics steps in another thread
            pos, mat, fovy = camera_pose(robot.model, robot.data, "gripper_cam")
        return CameraIntrinsics.from_fovy(fovy, width, height), CameraPose.from_mujoco(pos, mat)

    return geometry


class SharedCamera:
    """The robot's USB / IP camera (palmpick.camera), opened once for the session and shown by every robot
    view: a V4L2 device opens once, and switching robots must neither lose it nor open it twice.

    `auto` looks again at each robot that connects while none was found (a camera plugged in later)."""

    def __init__(self, spec: str = "auto") -> None:
        self.spec = spec
        self._cam: UsbCamera | None = None
        self._render: Callable | None = None
        self._lock = threading.Lock()

    def fields(self) -> dict[str, Any]:
        """The RobotView camera fields; a named camera that is missing raises DeviceNotFound."""
        if self.spec in ("none", "off"):
            return {"camera_note": "no camera (--camera none)"}
        with self._lock:
            if self._cam is None:
                from palmpick.camera import auto_camera, camera_feed, open_camera

                if self.spec == "auto":
                    cam, reason = auto_camera()
                    if cam is None:
                        return {"camera_note": f"no camera: {reason}"}
                else:
                    cam = open_camera(self.spec)  # a named one that is missing: DeviceNotFound, never a swap
                    if cam is None:  # the spec said none
                        return {"camera_note": "no camera: none asked for"}
                self._cam = cam
                self._render, _close = camera_feed(cam)  # closed with the session, not with a view
            cam = self._cam
        return {"camera": self._render, "camera_status": lambda: f"{cam.name}: {cam.status()}"}

    def close(self) -> None:
        with self._lock:
            cam, self._cam = self._cam, None
        if cam is not None:
            cam.close()


def view_of(
    opened: OpenedRobot, lock: threading.RLock, camera: SharedCamera, feed: SimFeed | None = None
) -> RobotView:
    """The page's view of an opened robot (palmpick.robots.spec.OpenedRobot); `feed`: the simulator's
    cameras when the session shares them with the assist (else the view makes its own)."""
    robot, scene = opened.robot, opened.scene
    name = robot.capabilities.name
    if scene is None:  # a real arm: its camera is a USB camera, if there is one
        return RobotView(name, str(opened.spec), **camera.fields(), no_fruit_source=NO_FRUIT_SOURCE)
    from palmpick.robots.sim.robot import SimRobot  # a scene is the simulator's: its robot is the sim

    assert isinstance(robot, SimRobot)
    if camera.spec in ("auto", "sim"):
        render, close = sim_camera(robot, lock, feed=feed)
        cam = {
            "camera": render,
            "camera_close": close,
            "camera_note": "the simulator's gripper camera",
            "camera_geometry": sim_camera_geometry(robot, lock),
        }
    else:
        cam = camera.fields()
    return RobotView(
        name,
        str(opened.spec),
        **scene_fields(scene),
        **cam,
        fruit_positions=locked(robot.fruit_positions, lock),
    )
