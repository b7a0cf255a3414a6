"""One frame through perception: detect, range, track. The assist modes call this; so does the bench.

    fp = FruitPerception(cfg.perception)                      # the default detector, or detector=...
    tracks = fp.update(image, depth, intrinsics, pose)        # depth None: ranged by the fruit's size
    for t in tracks: t.id, t.position_m, t.last.detection.centre_px

`detector` is any `FruitDetector` (detection.py): a learned one replaces the colour detector here and
nothing downstream changes.
"""

from __future__ import annotations

import numpy as np

from palmpick.perception.colour_detector import ColourCircleDetector
from palmpick.perception.config import PerceptionConfig
from palmpick.perception.detection import Detection, FruitDetector
from palmpick.perception.geometry import (
    CameraIntrinsics,
    CameraPose,
    Fruit3D,
    locate_with_depth,
    locate_with_diameter,
)
from palmpick.perception.tracker import FruitTracker, Track


class FruitPerception:
    def __init__(self, config: PerceptionConfig | None = None, detector: FruitDetector | None = None) -> None:
        self.config = config or PerceptionConfig()
        self.detector: FruitDetector = detector or ColourCircleDetector(
            self.config.colour, self.config.detector
        )
        self.tracker = FruitTracker(self.config.tracker)

    def locate(
        self,
        detections: list[Detection],
        depth: np.ndarray | None,
        intrinsics: CameraIntrinsics,
        pose: CameraPose | None = None,
    ) -> list[Fruit3D]:
        """Each detection in 3D, in their order; those that cannot be placed (or, with depth, whose size is
        no fruit's) left out."""
        out = []
        r_want = self.config.fruit_diameter_m / 2
        for det in detections:
            if depth is not None:
                f = locate_with_depth(det, depth, intrinsics, pose)
                if f is not None and abs(f.radius_m - r_want) > self.config.size_tolerance * r_want:
                    f = None
            else:
                f = locate_with_diameter(det, intrinsics, self.config.fruit_diameter_m, pose)
            if f is not None:
                out.append(f)
        return out

    def update(
        self,
        image: np.ndarray,
        depth: np.ndarray | None,
        intrinsics: CameraIntrinsics | None = None,
        pose: CameraPose | None = None,
    ) -> list[Track]:
        """The confirmed fruit seen in this frame. `intrinsics` defaults to [perception.camera], scaled to
        the image's size; with neither there is no 3D position to track by, and a ValueError says so."""
        k = intrinsics or self.config.camera
        if k is None:
            raise ValueError(
                "no camera intrinsics: set [perception.camera] (docs/perception.md) or pass them"
            )
        h, w = image.shape[:2]
        if (k.width, k.height) != (w, h):
            k = k.scaled(w, h)
        fruit = self.locate(self.detector.detect(image, depth), depth, k, pose)
        return self.tracker.update([f.position_m for f in fruit], fruit)
