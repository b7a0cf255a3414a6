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

from palmpick.errors import ConfigError
from palmpick.fields import integer, number, reject_unknown, required, table, vector
from palmpick.perception.intrinsics import CameraIntrinsics

FRUIT_DIAMETER_M = 0.056  # mid of the simulated mandarins' 52-60 mm (robots/sim/scene.py FRUIT_RADIUS_M)


@dataclass(frozen=True)
class ColourConfig:
    hue_deg: tuple[float, float] = (8.0, 45.0)  # ripe citrus: orange to yellow-orange
    saturation_min: float = 0.8
    value_min: float = 0.08  # 0..1; darker pixels carry no reliable hue (a lit fruit's shaded rim is ~0.1)
    foliage_hue_deg: tuple[float, float] = (60.0, 170.0)  # green leaves and stalks
    foliage_saturation_min: float = 0.3

    def __post_init__(self) -> None:
        for name in ("hue_deg", "foliage_hue_deg"):
            lo, hi = getattr(self, name)
            if not 0.0 <= lo < hi <= 360.0:
                raise ConfigError(
                    f"perception.colour.{name}", f"must be [lo, hi] in 0..360, lo < hi, got {lo, hi}"
                )
        for name in ("saturation_min", "value_min", "foliage_saturation_min"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ConfigError(
                    f"perception.colour.{name}", f"must be in [0, 1], got {getattr(self, name)}"
                )

    @classmethod
    def from_dict(cls, raw: Any, field_name: str = "perception.colour") -> ColourConfig:
        sec = table(raw, field_name)
        reject_unknown(sec, set(cls.__dataclass_fields__), field_name)
        kw: dict[str, Any] = {}
        for key in ("hue_deg", "foliage_hue_deg"):
            if key in sec:
                kw[key] = vector(sec[key], f"{field_name}.{key}", 2)
        for key in ("saturation_min", "value_min", "foliage_saturation_min"):
            if key in sec:
                kw[key] = number(sec[key], f"{field_name}.{key}", lo=0.0, hi=1.0)
        return cls(**kw)


@dataclass(frozen=True)
class DetectorConfig:
    min_area_px: int = 20  # smaller blobs are noise, or fruit too far to fit
    min_radius_px: float = 3.0
    min_score: float = 0.25  # at least a quarter of the outline seen
    min_explained: float = 0.85  # share of a blob's pixels inside its circle: a blob must be round
    occluder_depth_m: float = 0.005  # a neighbour this much nearer than the fruit's edge hides it
    # fruit pixels this much farther than a fruit neighbour are another fruit, behind (a sphere's own depth
    # steps by ~0.25 R between its last two pixels at the rim; robots/sim/scene.py keeps fruit 0.11 m apart)
    split_depth_m: float = 0.02
    backend: str = "numpy"  # connected components: numpy | opencv (the same labels; components.py)

    def __post_init__(self) -> None:
        f = "perception.detector"
        if not 1 <= self.min_area_px <= 100_000:
            raise ConfigError(f"{f}.min_area_px", f"must be 1..100000, got {self.min_area_px}")
        for name in ("min_score", "min_explained"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ConfigError(f"{f}.{name}", f"must be in [0, 1], got {getattr(self, name)}")
        if not 1.0 <= self.min_radius_px <= 1000.0:
            raise ConfigError(f"{f}.min_radius_px", f"must be 1..1000 px, got {self.min_radius_px}")
        if not 0.0 < self.occluder_depth_m <= 0.5:
            raise ConfigError(f"{f}.occluder_depth_m", f"must be in (0, 0.5] m, got {self.occluder_depth_m}")
        if not 0.0 < self.split_depth_m <= 1.0:
            raise ConfigError(f"{f}.split_depth_m", f"must be in (0, 1] m, got {self.split_depth_m}")
        if self.backend not in ("numpy", "opencv"):
            raise ConfigError(f"{f}.backend", f"must be numpy or opencv, got {self.backend!r}")
        if self.backend == "opencv":
            from palmpick.perception.components import _opencv

            if _opencv() is None:
                raise ConfigError(f"{f}.backend", "opencv needs OpenCV: pip install 'palmpick[camera]'")

    @classmethod
    def from_dict(cls, raw: Any, field_name: str = "perception.detector") -> DetectorConfig:
        sec = dict(table(raw, field_name))
        reject_unknown(sec, set(cls.__dataclass_fields__), field_name)
        kw: dict[str, Any] = {}
        if "min_area_px" in sec:
            kw["min_area_px"] = integer(sec["min_area_px"], f"{field_name}.min_area_px", lo=1)
        for key in ("min_radius_px", "min_score", "min_explained", "occluder_depth_m", "split_depth_m"):
            if key in sec:
                kw[key] = number(sec[key], f"{field_name}.{key}")
        if "backend" in sec:
            kw["backend"] = sec["backend"]
        return cls(**kw)


@dataclass(frozen=True)
class TrackerConfig:
    gate_m: float = 0.04  # a detection farther than this from a track starts a new one
    confirm_frames: int = 3  # hits before a track is confirmed and gets its id
    max_misses: int = 5  # frames in a row without a hit before a track is dropped
    smoothing: float = 0.5  # weight of a new position against the track's (1 = take the newest)

    def __post_init__(self) -> None:
        f = "perception.tracker"
        if not 0.001 <= self.gate_m <= 1.0:
            raise ConfigError(f"{f}.gate_m", f"must be 0.001..1 m, got {self.gate_m}")
        if not 1 <= self.confirm_frames <= 1000:
            raise ConfigError(f"{f}.confirm_frames", f"must be 1..1000, got {self.confirm_frames}")
        if not 0 <= self.max_misses <= 1000:
            raise ConfigError(f"{f}.max_misses", f"must be 0..1000, got {self.max_misses}")
        if not 0.0 < self.smoothing <= 1.0:
            raise ConfigError(f"{f}.smoothing", f"must be in (0, 1], got {self.smoothing}")

    @classmethod
    def from_dict(cls, raw: Any, field_name: str = "perception.tracker") -> TrackerConfig:
        sec = table(raw, field_name)
        reject_unknown(sec, set(cls.__dataclass_fields__), field_name)
        kw: dict[str, Any] = {}
        if "gate_m" in sec:
            kw["gate_m"] = number(sec["gate_m"], f"{field_name}.gate_m")
        if "smoothing" in sec:
            kw["smoothing"] = number(sec["smoothing"], f"{field_name}.smoothing")
        for key in ("confirm_frames", "max_misses"):
            if key in sec:
                kw[key] = integer(sec[key], f"{field_name}.{key}")
        return cls(**kw)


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
