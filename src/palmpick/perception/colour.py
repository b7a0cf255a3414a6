"""Ripe-fruit colour in HSV: which pixels are fruit, and which are foliage (a leaf in front of a fruit).

Hue separates orange fruit from leaves; saturation separates it from bark, soil and a basket, whose hue is
close but whose colour is duller (the simulated scene: fruit rgba (1, .55, .05) has S 0.95, the wood
(.45, .3, .15) 0.67, the ground 0.38; robots/sim/mjcf.py). Lighting scales R, G, B together, which leaves
hue and saturation as they are, so one threshold holds in sun and shade; a specular highlight washes
saturation out, and the detector fills such holes inside a blob.
"""

from __future__ import annotations

import numpy as np

from palmpick.perception.config import ColourConfig


def _hue_deg(r: np.ndarray, g: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The hexcone hue in degrees 0..360 of float32 channels (0 where the pixel is grey)."""
    v = np.maximum(np.maximum(r, g), b)
    c = v - np.minimum(np.minimum(r, g), b)
    safe = np.where(c > 0, c, np.float32(1.0))
    h = np.where(
        v == r,
        ((g - b) / safe) % 6.0,
        np.where(v == g, (b - r) / safe + 2.0, (r - g) / safe + 4.0),
    )
    return np.where(c > 0, h * np.float32(60.0), np.float32(0.0)).astype(np.float32)


def rgb_to_hsv(image: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hue in degrees 0..360, saturation and value 0..1 (the hexcone model), float32 arrays H x W."""
    rgb = image.astype(np.float32) * np.float32(1.0 / 255.0)
    v = rgb.max(axis=2)
    c = v - rgb.min(axis=2)
    s = np.divide(c, v, out=np.zeros_like(v), where=v > 0)
    return _hue_deg(rgb[..., 0], rgb[..., 1], rgb[..., 2]), s, v


def masks(image: np.ndarray, cfg: ColourConfig) -> tuple[np.ndarray, np.ndarray]:
    """(fruit, foliage) boolean masks of an RGB image: the thresholds of rgb_to_hsv, with the hue computed
    only where value and saturation already pass (a few per cent of a frame; the whole frame in HSV costs
    more than the rest of the detector)."""
    mx = image.max(axis=2)
    c = (mx - image.min(axis=2)).astype(np.float32)
    lit = mx.astype(np.float32) >= np.float32(cfg.value_min * 255.0)
    m = mx.astype(np.float32)
    sat_fruit = lit & (c >= np.float32(cfg.saturation_min) * m)
    sat_leaf = lit & (c >= np.float32(cfg.foliage_saturation_min) * m)
    fruit = np.zeros(mx.shape, dtype=bool)
    leaf = np.zeros(mx.shape, dtype=bool)
    cand = np.flatnonzero(sat_fruit | sat_leaf)
    if cand.size:
        px = image.reshape(-1, 3)[cand].astype(np.float32) * np.float32(1.0 / 255.0)
        h = _hue_deg(px[:, 0], px[:, 1], px[:, 2])
        f = sat_fruit.ravel()[cand] & (h >= cfg.hue_deg[0]) & (h <= cfg.hue_deg[1])
        lf = sat_leaf.ravel()[cand] & (h >= cfg.foliage_hue_deg[0]) & (h <= cfg.foliage_hue_deg[1])
        fruit.ravel()[cand[f]] = True
        leaf.ravel()[cand[lf]] = True
    return fruit, leaf
