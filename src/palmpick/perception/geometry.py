"""From a detection in pixels to the fruit's centre in metres: pinhole intrinsics, the camera's pose, and
the two ways to range a fruit (a depth image, or the fruit's known size).

Camera frame: OpenCV's (x right, y down, z forward along the optical axis), so a calibration from
cv2.calibrateCamera (docs/perception.md) drops in. `CameraPose` takes it to frame {0}; a MuJoCo camera looks
along its -z with y up, and `CameraPose.from_mujoco` turns that round.

A sphere of radius R whose centre is at distance D is seen as a cone of rays of half-angle alpha around the
direction c to its centre, sin(alpha) = R / D; c and alpha come from the silhouette's edge points.
With a depth image, each fruit pixel's ray (at angle theta from the ray through the circle's centre, theta <
alpha) meets the sphere's near side at t = D (cos(theta) - sqrt(sin^2(alpha) - sin^2(theta))); the measured
t gives D pixel by pixel, and the median over the fruit's inner pixels is the estimate (an occluder's pixels
are not the fruit's: the detector leaves them out). With no depth, D = R / sin(alpha) from the known
diameter. Either way the centre is D along the central ray, and R = D sin(alpha) is the measured size.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from palmpick.errors import InputError
from palmpick.perception.detection import Detection, check_depth
from palmpick.perception.intrinsics import CameraIntrinsics


@dataclass(frozen=True)
class CameraPose:
    """The camera frame (OpenCV axes) in frame {0}: p0 = position_m + rotation @ p_camera."""

    position_m: np.ndarray
    rotation: np.ndarray

    @classmethod
    def from_mujoco(cls, cam_xpos, cam_xmat) -> CameraPose:
        r = np.asarray(cam_xmat, dtype=float).reshape(3, 3) @ np.diag([1.0, -1.0, -1.0])
        return cls(np.asarray(cam_xpos, dtype=float).copy(), r)

    @classmethod
    def identity(cls) -> CameraPose:
        return cls(np.zeros(3), np.eye(3))

    def to_world(self, p_cam: np.ndarray) -> np.ndarray:
        return self.position_m + np.asarray(p_cam, dtype=float) @ self.rotation.T


@dataclass(frozen=True)
class Fruit3D:
    detection: Detection
    position_m: np.ndarray  # the fruit's centre in frame {0} (the camera's frame with the identity pose)
    radius_m: float  # as measured (the depth method), or as given (the known-diameter method)
    distance_m: float  # from the camera's centre to the fruit's


def _half_angle(det: Detection, k: CameraIntrinsics) -> tuple[np.ndarray, float]:
    """(unit axis c, half-angle alpha) of the cone of rays that grazes the fruit.

    The silhouette's rays b_i all satisfy b_i . c = cos(alpha): least squares on b_i . m = 1 gives
    m = c / cos(alpha). Off the optical axis a sphere's image is an ellipse whose centre is not the image of
    the sphere's centre; the cone is exact there too. The rays are the detection's edge points, or 16 points
    of its circle when it has none."""
    if det.edge_px is not None and det.edge_px[0].size >= 5:
        u, v = det.edge_px
    else:
        a = np.linspace(0, 2 * np.pi, 16, endpoint=False)
        u = det.centre_px[0] + det.radius_px * np.cos(a)
        v = det.centre_px[1] + det.radius_px * np.sin(a)
    b = k.rays(u, v)
    b /= np.linalg.norm(b, axis=1, keepdims=True)
    m, *_ = np.linalg.lstsq(b, np.ones(len(b)), rcond=None)
    norm = float(np.linalg.norm(m))
    if not math.isfinite(norm) or norm <= 1.0:  # cos(alpha) >= 1: no cone (a degenerate edge)
        c = k.rays(np.array([det.centre_px[0]]), np.array([det.centre_px[1]]))[0]
        return c / np.linalg.norm(c), 0.0
    return m / norm, math.acos(1.0 / norm)


def locate_with_depth(
    det: Detection,
    depth: np.ndarray,
    k: CameraIntrinsics,
    pose: CameraPose | None = None,
    *,
    inner: float = 0.7,
    sphere: bool = True,
) -> Fruit3D | None:
    """The fruit's centre from the depth image (metres along the optical axis), or None when no fruit
    pixel lies within `inner` of its silhouette's half-angle (a fruit seen only at its rim)."""
    depth = check_depth(depth, (k.height, k.width))
    c, alpha = _half_angle(det, k)
    if det.support is not None:
        rows, cols = det.support
    else:
        u, v = det.centre_px
        rr, cc = np.mgrid[0 : k.height, 0 : k.width]
        sel = np.hypot(cc - u, rr - v) <= det.radius_px
        rows, cols = rr[sel], cc[sel]
    rays = k.rays(cols, rows)
    t = depth[rows, cols] * np.linalg.norm(rays, axis=1)  # along each ray, not the axis
    units = rays / np.linalg.norm(rays, axis=1, keepdims=True)
    theta = np.arccos(np.clip(units @ c, -1.0, 1.0))
    use = theta <= inner * alpha
    if not use.any():
        return None
    sa = math.sin(alpha)
    d_each = t[use] / (np.cos(theta[use]) - np.sqrt(np.maximum(sa * sa - np.sin(theta[use]) ** 2, 0.0)))
    dist = float(np.median(d_each))
    centre, radius = c * dist, dist * sa
    if sphere and use.sum() >= 20:
        pts = units[use] * t[use, None]
        fit = _fit_sphere(pts)
        # trust the sphere when it agrees with the silhouette's size (a cap seen edge-on is ill-posed)
        if fit is not None and abs(fit[1] - radius) < 0.25 * radius:
            centre, radius = fit
            dist = float(np.linalg.norm(centre))
    pose = pose or CameraPose.identity()
    return Fruit3D(det, pose.to_world(centre), float(radius), dist)


def _fit_sphere(p: np.ndarray) -> tuple[np.ndarray, float] | None:
    """Least squares |p - c|^2 = R^2, linear in (c, R^2 - |c|^2) (the sphere's Kasa fit)."""
    a = np.column_stack([2 * p, np.ones(len(p))])
    b = (p * p).sum(axis=1)
    sol, *_ = np.linalg.lstsq(a, b, rcond=None)
    c = sol[:3]
    r2 = sol[3] + c @ c
    if not np.isfinite(r2) or r2 <= 0:
        return None
    return c, float(np.sqrt(r2))


def locate_with_diameter(
    det: Detection, k: CameraIntrinsics, diameter_m: float, pose: CameraPose | None = None
) -> Fruit3D:
    """The fruit's centre from its known diameter (a plain camera, no depth): D = R / sin(alpha)."""
    if not (math.isfinite(diameter_m) and diameter_m > 0):
        raise InputError(f"fruit diameter must be a positive number of metres, got {diameter_m}")
    c, alpha = _half_angle(det, k)
    if alpha <= 0:
        raise InputError(f"a detection of radius {det.radius_px} px has no size to range by")
    dist = (diameter_m / 2.0) / math.sin(alpha)
    pose = pose or CameraPose.identity()
    return Fruit3D(det, pose.to_world(c * dist), diameter_m / 2.0, dist)
