"""Images from the simulated robot's cameras (the gripper camera the HMI shows, and an operator's view).

Rendering needs an OpenGL context; headless hosts use EGL (MUJOCO_GL=egl, set before mujoco is first
imported; palmpick.robots.sim sets it as the default when nothing else is set). A host without one gets a
clear RuntimeError, never a blank picture.
"""

from __future__ import annotations

import io

import mujoco
import numpy as np

CAMERAS = ("gripper_cam", "operator")


class SimCamera:
    def __init__(self, model: mujoco.MjModel, width: int = 320, height: int = 240) -> None:
        try:
            self._renderer = mujoco.Renderer(model, height, width)
        except Exception as exc:  # noqa: BLE001 - GL back-ends raise many types
            raise RuntimeError(f"no OpenGL context for the simulator's camera (MUJOCO_GL?): {exc}") from exc

    def render(self, data: mujoco.MjData, camera: str = "gripper_cam") -> np.ndarray:
        if camera not in CAMERAS:
            raise ValueError(f"unknown camera {camera!r} (known: {', '.join(CAMERAS)})")
        self._renderer.update_scene(data, camera=camera)
        return self._renderer.render().copy()

    def render_depth(self, data: mujoco.MjData, camera: str = "gripper_cam") -> np.ndarray:
        """H x W float32 depth in metres along the camera's optical axis, beside render()'s RGB.

        MuJoCo's Renderer reads the z-buffer and undoes the projection itself, with the model's clipping
        planes near = vis.map.znear * stat.extent and far = vis.map.zfar * stat.extent (mujoco's
        rendering/classic/renderer.py); a pixel that sees nothing reads `far`."""
        if camera not in CAMERAS:
            raise ValueError(f"unknown camera {camera!r} (known: {', '.join(CAMERAS)})")
        self._renderer.enable_depth_rendering()
        try:
            self._renderer.update_scene(data, camera=camera)
            return self._renderer.render().copy()
        finally:
            self._renderer.disable_depth_rendering()

    def close(self) -> None:
        self._renderer.close()


def camera_pose(
    model: mujoco.MjModel, data: mujoco.MjData, camera: str
) -> tuple[np.ndarray, np.ndarray, float]:
    """(position in frame {0}, 3 x 3 rotation of MuJoCo's camera axes: looking along -z, y up, fovy in
    degrees) of a camera, as of the last mj_forward / mj_step."""
    cid = model.camera(camera).id
    return data.cam_xpos[cid].copy(), data.cam_xmat[cid].reshape(3, 3).copy(), float(model.cam_fovy[cid])


def png_bytes(image: np.ndarray) -> bytes:
    """Encode an RGB image as PNG (matplotlib's writer: no extra dependency)."""
    import matplotlib.image

    buf = io.BytesIO()
    matplotlib.image.imsave(buf, image, format="png")
    return buf.getvalue()
