"""A camera's pinhole intrinsics ([perception.camera], or a MuJoCo camera's fovy) and its rays; geometry.py
ranges fruit with them. OpenCV's camera frame: x right, y down, z forward along the optical axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from palmpick.errors import ConfigError

if TYPE_CHECKING:
    import numpy as np


@dataclass(frozen=True)
class CameraIntrinsics:
    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    def __post_init__(self) -> None:
        for name in ("fx", "fy"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(
                    f"perception.camera.{name}", f"must be a positive focal length in px, got {v}"
                )
        for name in ("cx", "cy"):
            if not math.isfinite(getattr(self, name)):
                raise ConfigError(f"perception.camera.{name}", f"must be finite, got {getattr(self, name)}")
        if self.width < 1 or self.height < 1:
            raise ConfigError(
                "perception.camera", f"image size must be positive, got {self.width}x{self.height}"
            )

    @classmethod
    def from_fovy(cls, fovy_deg: float, width: int, height: int) -> CameraIntrinsics:
        """A MuJoCo camera: square pixels, the vertical field of view fovy, the principal point in the
        middle (pixel centres at integers: the image's centre is ((W - 1) / 2, (H - 1) / 2))."""
        if not 0 < fovy_deg < 180:
            raise ValueError(f"fovy must be in (0, 180) deg, got {fovy_deg}")
        f = (height / 2.0) / math.tan(math.radians(fovy_deg) / 2.0)
        return cls(f, f, (width - 1) / 2.0, (height - 1) / 2.0, int(width), int(height))

    def scaled(self, width: int, height: int) -> CameraIntrinsics:
        """The same camera read at another resolution (a calibration at 640 x 480, frames at 320 x 240)."""
        sx, sy = width / self.width, height / self.height
        return CameraIntrinsics(
            self.fx * sx, self.fy * sy, (self.cx + 0.5) * sx - 0.5, (self.cy + 0.5) * sy - 0.5, width, height
        )

    def rays(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """N x 3 rays in the camera frame with z = 1 (multiply by a depth along the axis for the point)."""
        import numpy as np  # here: reading [perception.camera] from a robot config loads no numpy

        u, v = np.asarray(u, dtype=float), np.asarray(v, dtype=float)
        return np.stack([(u - self.cx) / self.fx, (v - self.cy) / self.fy, np.ones_like(u)], axis=-1)
