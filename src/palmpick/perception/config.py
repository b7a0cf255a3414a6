"""The [perception] section of a robot config: the fruit's size, the colour and detector thresholds, the
tracker, and the robot camera's calibration (for ranging by size on a camera with no depth).

    [perception]
    fruit_diameter_m = 0.056          # a mandarin (the simulated ones are 52-60 mm)
    [perception.camera]               # cv2.calibrateCamera's camera matrix, at that image size
    fx = 268.4
    fy = 268.9
    cx = 161.2
    cy = 118.7
    width = 320
    height = 240

docs/perception.md says how to calibrate. Without [perception.camera] a USB camera's fruit have pixel
positions but no 3D position; the simulator's camera needs none (its intrinsics come from the model).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from palmpick.fields import integer, number, reject_unknown, required, table
from palmpick.perception.colour import ColourConfig
from palmpick.perception.colour_detector import DetectorConfig
from palmpick.perception.geometry import CameraIntrinsics
from palmpick.perception.tracker import TrackerConfig

FRUIT_DIAMETER_M = 0.056  # mid of the simulated mandarins' 52-60 mm (robots/sim/scene.py FRUIT_RADIUS_M)


@dataclass(frozen=True)
class PerceptionConfig:
    fruit_diameter_m: float = FRUIT_DIAMETER_M
    # with depth, a fruit whose measured diameter is off fruit_diameter_m by more than this share is
    # dropped: a circle fitted to the sliver of a fruit mostly hidden, or to two fruit at once
    size_tolerance: float = 0.3
    colour: ColourConfig = field(default_factory=ColourConfig)
    detector: DetectorConfig = field(default_factory=DetectorConfig)
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    camera: CameraIntrinsics | None = None

    @classmethod
    def from_dict(cls, raw: Any, field_name: str = "perception") -> PerceptionConfig:
        sec = table(raw, field_name)
        reject_unknown(sec, set(cls.__dataclass_fields__), field_name)
        kw: dict[str, Any] = {}
        if "fruit_diameter_m" in sec:
            kw["fruit_diameter_m"] = number(
                sec["fruit_diameter_m"], f"{field_name}.fruit_diameter_m", lo=0.005, hi=0.5, unit="m"
            )
        if "size_tolerance" in sec:
            kw["size_tolerance"] = number(
                sec["size_tolerance"], f"{field_name}.size_tolerance", lo=0.0, hi=10.0
            )
        kw["colour"] = ColourConfig.from_dict(sec.get("colour"), f"{field_name}.colour")
        kw["detector"] = DetectorConfig.from_dict(sec.get("detector"), f"{field_name}.detector")
        kw["tracker"] = TrackerConfig.from_dict(sec.get("tracker"), f"{field_name}.tracker")
        if "camera" in sec:
            cam = table(sec["camera"], f"{field_name}.camera")
            f = f"{field_name}.camera"
            reject_unknown(cam, {"fx", "fy", "cx", "cy", "width", "height"}, f)
            kw["camera"] = CameraIntrinsics(
                fx=number(required(cam, "fx", f), f"{f}.fx", lo=0.0, lo_open=True, unit="px"),
                fy=number(required(cam, "fy", f), f"{f}.fy", lo=0.0, lo_open=True, unit="px"),
                cx=number(required(cam, "cx", f), f"{f}.cx", unit="px"),
                cy=number(required(cam, "cy", f), f"{f}.cy", unit="px"),
                width=integer(required(cam, "width", f), f"{f}.width", lo=1, hi=16384),
                height=integer(required(cam, "height", f), f"{f}.height", lo=1, hi=16384),
            )
        return cls(**kw)
