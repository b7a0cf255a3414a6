"""The simulated robot's RGB-D cameras for the assist's perception (assist/fruit.py CameraFruit).

Two MuJoCo cameras of the demo's model (robots/sim/mjcf.py): "operator", fixed and looking at the tree
(stands for an RGB-D camera on the platform), and "gripper_cam" on the gripper. Each frame is rendered
here, in the mission's own process, from the physics' current state: the mission steps the physics itself,
so a frame is exactly of the state the loop runs on and the bench is repeatable (the live interface's
DepthCameraProcess renders in a process of its own instead, robots/sim/camera_process.py, because there the
physics runs in another thread). Shadows and the floor's reflection are off, as there: the fruit look the
same and a software-GL frame costs a quarter (camera_process.py measured 8.9 against 32.7 ms).
"""

from __future__ import annotations

import os

import numpy as np

from palmpick.assist.fruit import RGBD, Camera
from palmpick.perception import CameraIntrinsics, CameraPose

SIZE = (240, 320)  # H, W: the page's gripper camera (hmi/robot_view.py), and ~7 px a fruit's radius at 0.8 m


class SimCameras:
    def __init__(self, sim, size: tuple[int, int] = SIZE) -> None:
        os.environ.setdefault("MUJOCO_GL", "egl")
        import mujoco

        self._mj = mujoco
        self.sim = sim
        self.size = size
        self._renderer = mujoco.Renderer(sim.model, size[0], size[1])
        self._off = (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION)
        self.renders = 0

    def _scene(self, name: str) -> None:
        self._renderer.update_scene(self.sim.data, name)
        for flag in self._off:  # (update_scene resets the flags to the model's)
            self._renderer.scene.flags[flag] = False

    def grab(self, name: str) -> RGBD:
        r = self._renderer
        self._scene(name)
        rgb = r.render().copy()
        r.enable_depth_rendering()
        try:
            self._scene(name)
            depth = r.render().copy()
        finally:
            r.disable_depth_rendering()
        self.renders += 1
        cid = self.sim.model.camera(name).id
        pos = self.sim.data.cam_xpos[cid].copy()
        mat = self.sim.data.cam_xmat[cid].reshape(3, 3).copy()
        fovy = float(self.sim.model.cam_fovy[cid])
        h, w = self.size
        return (
            rgb,
            np.asarray(depth, dtype=np.float32),
            CameraIntrinsics.from_fovy(fovy, w, h),
            (CameraPose.from_mujoco(pos, mat)),
        )

    def camera(self, name: str) -> Camera:
        return lambda: self.grab(name)

    def close(self) -> None:
        self._renderer.close()
