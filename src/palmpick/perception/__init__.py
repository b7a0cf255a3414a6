"""Fruit perception from the robot's camera: detect ripe fruit, range them in 3D, track them with ids.

    from palmpick.perception import FruitPerception
    fp = FruitPerception(cfg.perception)
    tracks = fp.update(rgb, depth, intrinsics, pose)   # [Track(id=3, position_m=[x, y, z] in frame {0}), ...]

The default detector needs no weights (colour in HSV + a circle fit: colour_detector.py); any object with
`FruitDetector`'s `detect` replaces it. docs/perception.md has the method, the calibration of a USB camera
and the measured recall, precision, position error and latency (`palmpick bench perception`).
"""

from palmpick.perception.colour import ColourConfig
from palmpick.perception.colour_detector import ColourCircleDetector, DetectorConfig
from palmpick.perception.config import PerceptionConfig
from palmpick.perception.detection import Detection, FruitDetector
from palmpick.perception.geometry import (
    CameraIntrinsics,
    CameraPose,
    Fruit3D,
    locate_with_depth,
    locate_with_diameter,
)
from palmpick.perception.perceive import FruitPerception
from palmpick.perception.tracker import FruitTracker, Track, TrackerConfig

__all__ = [
    "CameraIntrinsics",
    "CameraPose",
    "ColourCircleDetector",
    "ColourConfig",
    "Detection",
    "DetectorConfig",
    "Fruit3D",
    "FruitDetector",
    "FruitPerception",
    "FruitTracker",
    "PerceptionConfig",
    "Track",
    "TrackerConfig",
    "locate_with_depth",
    "locate_with_diameter",
]
