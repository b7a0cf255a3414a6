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


def sim_camera(robot: SimRobot, lock: threading.RLock, size: tuple[int, int] = (240, 320)):
    """(render, close) of the simulator's gripper camera, rendered in a process of its own
    (robots/sim/camera_process.py): the runner and the page never wait for a software render, and this
    process never makes a second MuJoCo GL context. render() is None while that process starts."""
    holder: dict[str, Any] = {}

    def render():
        if "error" in holder:
            return None
        try:
            if "cam" not in holder:
                from palmpick.robots.sim.camera_process import CameraProcess

                holder["cam"] = CameraProcess(robot, lock, size, name="gripper_cam")
            return holder["cam"]()
        except RuntimeError as exc:
            holder["error"] = exc
            log.warning("no camera view: %s", exc)
            return None

    def close() -> None:
        cam = holder.pop("cam", None)
        if cam is not None:
            cam.close()

    return render, close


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


def view_of(opened: OpenedRobot, lock: threading.RLock, camera: SharedCamera) -> RobotView:
    """The page's view of an opened robot (palmpick.robots.spec.OpenedRobot)."""
    robot, scene = opened.robot, opened.scene
    name = robot.capabilities.name
    if scene is None:  # a real arm: its camera is a USB camera, if there is one
        return RobotView(name, str(opened.spec), **camera.fields())
    from palmpick.robots.sim.robot import SimRobot  # a scene is the simulator's: its robot is the sim

    assert isinstance(robot, SimRobot)
    if camera.spec in ("auto", "sim"):
        render, close = sim_camera(robot, lock)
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
