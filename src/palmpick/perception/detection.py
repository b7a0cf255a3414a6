"""What a fruit detector gives and takes: the `FruitDetector` protocol, `Detection`, and the input checks.

Pixel coordinates follow OpenCV's convention (the calibration docs/perception.md describes gives them so):
u is the column, v the row, the centre of the top-left pixel is (0, 0). A detector takes an H x W x 3 uint8
RGB image and, where the camera gives one, an H x W depth image in metres along the optical axis (the
simulator's, robots/sim/camera.py); it returns the fruit it found, best first.

A learned detector (an ONNX model run by onnxruntime, say) plugs in by satisfying `FruitDetector`: its
`detect` returns `Detection`s with `support` set to the pixels it segmented (or None, and the 3D locator
then reads the depth inside the circle). Nothing else in palmpick changes; docs/perception.md says how.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from palmpick.errors import InputError


@dataclass(frozen=True)
class Detection:
    centre_px: tuple[float, float]  # (u, v): column, row (sub-pixel)
    radius_px: float  # the fitted silhouette's radius
    score: float  # 0..1: the share of the circle's outline the image supports (1 = in full view)
    area_px: int = 0  # the fruit pixels found for it
    # (rows, cols) of the fruit's own pixels (occluders left out), for reading its depth; not compared
    support: tuple[np.ndarray, np.ndarray] | None = field(default=None, compare=False, repr=False)
    # (u, v) of the silhouette's points the circle was fitted to, for ranging by the cone they span
    # (geometry.py); None: the fitted circle's own points stand in
    edge_px: tuple[np.ndarray, np.ndarray] | None = field(default=None, compare=False, repr=False)


@runtime_checkable
class FruitDetector(Protocol):
    def detect(self, image: np.ndarray, depth: np.ndarray | None = None) -> list[Detection]:
        """The fruit in `image` (H x W x 3 uint8 RGB), best first; `depth` (H x W metres) when there is one."""
        ...


def check_image(image: object) -> np.ndarray:
    """An H x W x 3 uint8 array, or an InputError saying what it is instead."""
    if not isinstance(image, np.ndarray):
        raise InputError(f"image: expected an H x W x 3 uint8 numpy array, got {type(image).__name__}")
    if image.ndim != 3 or image.shape[2] != 3 or image.shape[0] < 1 or image.shape[1] < 1:
        raise InputError(f"image: expected shape H x W x 3 (RGB), got {image.shape}")
    if image.dtype != np.uint8:
        raise InputError(f"image: expected dtype uint8, got {image.dtype}")
    return image


def check_depth(depth: object, shape: tuple[int, int]) -> np.ndarray:
    """An H x W float depth image in metres of the image's size, every value finite and positive."""
    if not isinstance(depth, np.ndarray):
        raise InputError(f"depth: expected an H x W float numpy array, got {type(depth).__name__}")
    if depth.shape != tuple(shape):
        raise InputError(f"depth: expected shape {tuple(shape)} (the image's), got {depth.shape}")
    if not np.issubdtype(depth.dtype, np.floating):
        raise InputError(f"depth: expected a float array in metres, got dtype {depth.dtype}")
    bad = ~np.isfinite(depth)
    if bad.any():
        raise InputError(f"depth: {int(bad.sum())} pixels are not finite (NaN or inf)")
    if (depth <= 0).any():
        raise InputError(f"depth: {int((depth <= 0).sum())} pixels are not positive (metres in front)")
    return depth
