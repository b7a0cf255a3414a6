"""Fruit perception from the robot's camera: detect ripe fruit, range them in 3D, track them with ids.

    from palmpick.perception import FruitPerception
    fp = FruitPerception(cfg.perception)
    tracks = fp.update(rgb, depth, intrinsics, pose)   # [Track(id=3, position_m=[x, y, z] in frame {0}), ...]

The default detector needs no weights (colour in HSV + a circle fit: colour_detector.py); any object with
`FruitDetector`'s `detect` replaces it. docs/perception.md has the method, the calibration of a USB camera
and the measured recall, precision, position error and latency (`palmpick bench perception`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from palmpick.lazy import lazy_names

if TYPE_CHECKING:  # the names for a type checker; at run time __getattr__ imports them on first use
    from palmpick.perception.colour_detector import ColourCircleDetector
    from palmpick.perception.config import (
        ColourConfig,
        DetectorConfig,
        PerceptionConfig,
        TrackerConfig,
    )
    from palmpick.perception.detection import Detection, FruitDetector
    from palmpick.perception.geometry import (
        CameraPose,
        Fruit3D,
        locate_with_depth,
        locate_with_diameter,
    )
    from palmpick.perception.intrinsics import CameraIntrinsics
    from palmpick.perception.perceive import FruitPerception
    from palmpick.perception.tracker import FruitTracker, Track

# name -> the module that defines it; imported on first use (PEP 562), so a command that only reads the
# robot config's [perception] section (`palmpick ik`) does not load the detector, the geometry and the tracker
_WHERE = {
    "CameraIntrinsics": "intrinsics",
    "CameraPose": "geometry",
    "ColourCircleDetector": "colour_detector",
    "ColourConfig": "config",
    "Detection": "detection",
    "DetectorConfig": "config",
    "Fruit3D": "geometry",
    "FruitDetector": "detection",
    "FruitPerception": "perceive",
    "FruitTracker": "tracker",
    "PerceptionConfig": "config",
    "Track": "tracker",
    "TrackerConfig": "config",
    "locate_with_depth": "geometry",
    "locate_with_diameter": "geometry",
}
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

__getattr__, __dir__ = lazy_names(__name__, globals(), _WHERE)
