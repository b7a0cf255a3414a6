"""A simulated arm's camera rendered in a process of its own: the page's gripper camera (hmi/robot_view.py),
the remote operator's view (commands/robot_station.py), and, between the page's frames, the RGB-D frames
the live session's picking assist perceives the fruit in (`CameraProcess.rgbd`: any camera of the model,
with its depth and pose; docs/assist.md "In the console").

A real arm gives a USB camera instead (palmpick.camera). MuJoCo needs an OpenGL context: headless hosts use
EGL (MUJOCO_GL=egl). Software rendering takes 60-100 ms a frame on a laptop without a GPU and holds the
interpreter meanwhile, which would delay the hand stream (and trip the remote hold-on-silence watchdog);
and a second mujoco.Renderer in one process can hang in mjr_makeContext's static-init guard once another
extension's C++ runtime is loaded (seen with zenoh and OpenCV imported: libmujoco's own libc++abi guard
never released). So the render runs in its own process, one renderer for its life, at a lower priority,
on a copy of the arm's joint positions taken under the caller's lock.
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import os
import threading

import numpy as np

log = logging.getLogger(__name__)

# (rgb H x W x 3 uint8, depth H x W float32 m, cam_xpos, cam_xmat 3 x 3, fovy degrees)
RGBDFrame = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]

# Joint positions (rad, m) within this of the last rendered ones give the same picture: 1e-5 rad turns the
# gripper camera's view (fovy 70 degrees over 240 px, robots/sim/mjcf.py) by 0.002 px, and 1e-5 m moves a
# fruit 0.1 m away by 0.02 px. A still arm is not rendered again.
STILL = 1e-5


def _render_worker(xml: str, size: tuple[int, int], camera: str, conn) -> None:
    os.environ.setdefault("MUJOCO_GL", "egl")
    try:  # the arm's control comes first: never inherit the station's real-time or raised priority
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        os.setpriority(os.PRIO_PROCESS, 0, 10)
    except OSError:
        pass
    import mujoco

    # Software GL (no GPU) renders the shadow maps and the floor's reflection at 320x240 in 24 of the 33 ms
    # CPU a frame costs (measured here: 32.7 ms with, 8.9 ms without); the gripper camera's picture is the
    # same but for the soft shadows on the basket, and at 30 frames/s the difference is most of a core.
    off = (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION)
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    renderer = mujoco.Renderer(model, size[0], size[1])

    def picture(name: str) -> np.ndarray:  # RGB uint8, or depth float32 m with depth rendering on
        renderer.update_scene(data, name)
        for flag in off:  # (update_scene resets the flags to the model's)
            renderer.scene.flags[flag] = False
        return renderer.render()

    conn.send_bytes(b"ready")
    while True:
        q = conn.recv()
        if q is None:
            break
        if isinstance(q, tuple):  # (qpos, camera name): RGB-D and the camera's pose (CameraProcess.rgbd)
            q, name = q
            data.qpos[:] = q
            mujoco.mj_forward(model, data)
            rgb = np.ascontiguousarray(picture(name), dtype=np.uint8)
            renderer.enable_depth_rendering()
            try:
                depth = np.ascontiguousarray(picture(name), dtype=np.float32)
            finally:
                renderer.disable_depth_rendering()
            cid = model.camera(name).id
            tail = np.concatenate(
                [data.cam_xpos[cid], data.cam_xmat[cid], [float(model.cam_fovy[cid])]]
            ).astype(np.float64)
            conn.send_bytes(rgb.tobytes() + depth.tobytes() + tail.tobytes())
            continue
        data.qpos[:] = q
        mujoco.mj_forward(model, data)
        conn.send_bytes(np.ascontiguousarray(picture(camera), dtype=np.uint8).tobytes())
    renderer.close()


class CameraProcess:
    _worker = staticmethod(_render_worker)  # what the process runs (DepthCameraProcess: depth and pose too)
    _process_name = "palmpick-camera"

    def __init__(
        self,
        robot,
        lock: threading.RLock,
        size: tuple[int, int] = (120, 160),
        name: str = "operator",
        timeout_s: float = 5.0,
    ):
        self.robot = robot
        self.lock = lock
        self.size = (int(size[0]), int(size[1]))
        self.timeout_s = timeout_s
        ctx = mp.get_context("spawn")  # never fork a process that runs Zenoh's threads
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(
            target=self._worker,
            args=(robot.xml, self.size, name, child),
            daemon=True,
            name=self._process_name,
        )
        self._proc.start()
        self._ready = False
        self.name = name
        self._last: tuple[np.ndarray, np.ndarray] | None = None  # (joint positions, the frame of them)
        # the page's camera thread and the assist's perception thread share the one renderer: a request
        # and its answer go through the pipe together
        self._pipe = threading.Lock()
        self._last_rgbd: dict[str, tuple[np.ndarray, RGBDFrame]] = {}
        self.renders = 0
        self.rgbd_renders = 0

    def _started(self) -> bool:
        """Whether the renderer process has said it is ready (it takes seconds to import); its death is an error."""
        if not self._ready:
            if not self._conn.poll(0):
                if not self._proc.is_alive():
                    raise RuntimeError(f"the camera renderer exited (code {self._proc.exitcode})")
                return False
            if self._conn.recv_bytes() != b"ready":
                raise RuntimeError("the camera renderer did not start")
            self._ready = True
        return True

    def __call__(self) -> np.ndarray | None:
        """A frame, or None while the renderer process is still starting (imports take seconds). While the
        state has not changed it is the very array it returned last (the caller sends nothing new)."""
        with self._pipe:
            if not self._started():
                return None
            with self.lock:  # the physics steps in another thread
                q = self.robot.data.qpos.copy()
            last = self._last
            if last is not None and np.allclose(q, last[0], rtol=0.0, atol=STILL):
                return last[1]  # the same state: the same picture (the page sends nothing for it)
            self._conn.send(q)
            self.renders += 1
            raw = self._answer()
            h, w = self.size
            img = np.frombuffer(raw, dtype=np.uint8).reshape(h, w, 3)
            self._last = (q, img)
            return img

    def _answer(self) -> bytes:
        if not self._conn.poll(self.timeout_s):
            raise RuntimeError(f"the camera renderer did not answer within {self.timeout_s} s")
        return self._conn.recv_bytes()

    def rgbd(self, camera: str) -> RGBDFrame | None:
        """(rgb H x W x 3, depth H x W metres, cam_xpos, cam_xmat 3 x 3, fovy_deg) of `camera` in the
        state now, rendered by this process's renderer between the page's frames (the assist's perception:
        palmpick.perception); None while the process starts. A state within STILL of the last one `camera`
        was rendered in gives the same frame again (a still arm and still fruit: the same picture); a frame
        of the page's own camera is the page's next frame too, so that camera is not rendered twice."""
        with self._pipe:
            if not self._started():
                return None
            with self.lock:
                q = self.robot.data.qpos.copy()
            last = self._last_rgbd.get(camera)
            if last is not None and np.allclose(q, last[0], rtol=0.0, atol=STILL):
                return last[1]
            self._conn.send((q, camera))
            self.rgbd_renders += 1
            raw = self._answer()
        h, w = self.size
        n_rgb, n_depth = h * w * 3, h * w * 4
        rgb = np.frombuffer(raw, dtype=np.uint8, count=n_rgb).reshape(h, w, 3)
        depth = np.frombuffer(raw, dtype=np.float32, count=h * w, offset=n_rgb).reshape(h, w)
        tail = np.frombuffer(raw, dtype=np.float64, offset=n_rgb + n_depth)
        frame = (rgb, depth, tail[:3].copy(), tail[3:12].reshape(3, 3).copy(), float(tail[12]))
        self._last_rgbd[camera] = (q, frame)
        if camera == self.name:
            self._last = (q, rgb)  # the page's camera in this very state: its next frame is this one
        return frame

    def close(self) -> None:
        if self._proc.is_alive():
            try:
                self._conn.send(None)
            except (BrokenPipeError, OSError):
                pass
            self._proc.join(timeout=2.0)
            if self._proc.is_alive():
                self._proc.terminate()


def _render_depth_worker(xml: str, size: tuple[int, int], camera: str, conn) -> None:
    """_render_worker's loop, answering each pose with RGB, depth (robots/sim/camera.py render_depth) and
    the camera's pose and fovy at that pose, in one message."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    try:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        os.setpriority(os.PRIO_PROCESS, 0, 10)
    except OSError:
        pass
    import mujoco

    from palmpick.robots.sim.camera import SimCamera, camera_pose

    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    cam = SimCamera(model, width=size[1], height=size[0])
    conn.send_bytes(b"ready")
    while True:
        q = conn.recv()
        if q is None:
            break
        data.qpos[:] = q
        mujoco.mj_forward(model, data)
        rgb = np.ascontiguousarray(cam.render(data, camera), dtype=np.uint8)
        depth = np.ascontiguousarray(cam.render_depth(data, camera), dtype=np.float32)
        pos, mat, fovy = camera_pose(model, data, camera)
        tail = np.concatenate([pos, mat.ravel(), [fovy]]).astype(np.float64)
        conn.send_bytes(rgb.tobytes() + depth.tobytes() + tail.tobytes())
    cam.close()


class DepthCameraProcess(CameraProcess):
    """CameraProcess that answers with (rgb, depth_m, cam_xpos, cam_xmat, fovy_deg) of one pose: what
    perception needs (palmpick.perception: CameraPose.from_mujoco, CameraIntrinsics.from_fovy)."""

    _worker = staticmethod(_render_depth_worker)
    _process_name = "palmpick-camera-depth"

    def __init__(
        self,
        robot,
        lock: threading.RLock,
        size: tuple[int, int] = (240, 320),
        name: str = "gripper_cam",
        timeout_s: float = 5.0,
    ):
        super().__init__(robot, lock, size, name, timeout_s)

    def __call__(self):  # a tuple of five (rgb, depth, pose), not one frame
        """(rgb H x W x 3, depth H x W metres, cam_xpos, cam_xmat 3 x 3, fovy_deg), or None while starting."""
        if not self._started():
            return None
        with self.lock:
            q = self.robot.data.qpos.copy()
        self._conn.send(q)
        if not self._conn.poll(self.timeout_s):
            raise RuntimeError(f"the camera renderer did not answer within {self.timeout_s} s")
        raw = self._conn.recv_bytes()
        h, w = self.size
        n_rgb, n_depth = h * w * 3, h * w * 4
        rgb = np.frombuffer(raw, dtype=np.uint8, count=n_rgb).reshape(h, w, 3)
        depth = np.frombuffer(raw, dtype=np.float32, count=h * w, offset=n_rgb).reshape(h, w)
        tail = np.frombuffer(raw, dtype=np.float64, offset=n_rgb + n_depth)
        return rgb, depth, tail[:3].copy(), tail[3:12].reshape(3, 3).copy(), float(tail[12])
