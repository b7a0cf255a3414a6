"""Where a synthetic hand's fingertips are: offsets from the palm centre in the hand's own frame.

Hand frame: `lat` = direction x palmNormal (toward a right hand's thumb), `along` = direction (toward the
fingers), `down` = palmNormal (out of the palm). The offsets are the mean of the first 15 frames of the
still right hand in leapjs-plugins finger-tap-54fps and pinch-57fps, rounded (mm); a left hand mirrors lat.
"""

from __future__ import annotations

import numpy as np

# (lat, along, down) in mm, thumb .. pinky, right hand
TIP_OFFSETS_MM = np.array(
    [
        [70.0, 22.0, 20.0],  # thumb
        [30.0, 95.0, 20.0],  # index
        [-5.0, 100.0, 20.0],  # middle
        [-33.0, 99.0, 12.0],  # ring
        [-62.0, 69.0, 13.0],  # pinky
    ]
)
FINGER_LENGTH_MM = np.array([50.0, 57.0, 64.0, 61.0, 48.0])


def hand_axes(direction: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Rows: lat, along, down (unit vectors in Leap coordinates)."""
    lat = np.cross(direction, normal)
    lat /= np.linalg.norm(lat)
    return np.stack([lat, direction, normal])


def tip_positions(palm: np.ndarray, axes: np.ndarray, side: str, dips_mm: np.ndarray) -> np.ndarray:
    """(5, 3) fingertips; a dip moves a tip along `down` (toward the surface under a palm-down hand)."""
    offs = TIP_OFFSETS_MM.copy()
    if side == "left":
        offs[:, 0] *= -1.0
    offs[:, 2] += dips_mm
    offs[:, 1] -= 0.3 * dips_mm  # a flexing finger also shortens along the hand
    return palm + offs @ axes
