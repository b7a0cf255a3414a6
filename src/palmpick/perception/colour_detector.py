"""The default fruit detector, with no learned weights: ripe colour in HSV, connected components, and a
circle fitted to each blob's own outline.

Each blob of fruit-coloured pixels (colour.py; holes from highlights filled) gives its boundary as crack
points, the midpoints between a fruit pixel and its 4-neighbour outside. A crack point is the fruit's
real silhouette unless what is beyond it hides the fruit: a leaf (foliage colour), anything nearer the
camera (with a depth image: the occluder is in front of the fruit), or the image's edge. The circle is fitted
to the rest (circle.fit_robust, which also drops the cut edges the first two tests miss, e.g. the grey
knife without depth); the share of its outline that edge points support is the score. Crack points sit on
the pixel grid's edges, so a clean disc's radius comes out unbiased (tests/test_perception.py checks it
under a pixel).
"""

from __future__ import annotations

import math

import numpy as np

from palmpick.perception.circle import arc_coverage, fit_robust
from palmpick.perception.colour import masks
from palmpick.perception.components import fill_holes, label
from palmpick.perception.config import ColourConfig, DetectorConfig
from palmpick.perception.detection import Detection, check_depth, check_image

# the four neighbours (drow, dcol)
_NEIGHBOURS = ((-1, 0), (1, 0), (0, -1), (0, 1))
_DIAGONALS = ((-1, -1), (-1, 1), (1, -1), (1, 1))


class ColourCircleDetector:
    """`FruitDetector` by colour and shape (no weights). See the module docstring for the method."""

    def __init__(self, colour: ColourConfig | None = None, config: DetectorConfig | None = None) -> None:
        self.colour = colour or ColourConfig()
        self.config = config or DetectorConfig()

    def detect(self, image: np.ndarray, depth: np.ndarray | None = None) -> list[Detection]:
        image = check_image(image)
        h, w = image.shape[:2]
        if depth is not None:
            depth = check_depth(depth, (h, w))
        fruit, leaf = masks(image, self.colour)
        cut = None
        if depth is not None:
            # two fruit that touch in the image, one behind the other, are one blob by colour; depth tells
            # them apart: a fruit pixel next to a fruit pixel much nearer is the far one's, at an occlusion
            cut = np.zeros_like(fruit)
            for dr, dc in _NEIGHBOURS + _DIAGONALS:  # the labelling is 8-connected: so is the cut
                near = _shifted(fruit, dr, dc) & (_shifted(depth, dr, dc) < depth - self.config.split_depth_m)
                cut |= fruit & near
            fruit = fruit & ~cut
        labels, n = label(fruit, self.config.backend)
        if n == 0:
            return []
        flat = labels.ravel()
        idx = np.flatnonzero(flat)
        lab = flat[idx]
        order = np.argsort(lab, kind="stable")
        idx, lab = idx[order], lab[order]
        bounds = np.searchsorted(lab, np.arange(1, n + 2))
        found: list[Detection] = []
        for k in range(n):
            pix = idx[bounds[k] : bounds[k + 1]]
            if pix.size < self.config.min_area_px:
                continue
            det = self._blob(pix // w, pix % w, leaf, depth, cut, (h, w))
            if det is not None:
                found.append(det)
        found.sort(key=lambda d: (-d.score, -d.radius_px))
        return self._one_per_fruit(found, depth)

    def _one_per_fruit(self, found: list[Detection], depth: np.ndarray | None) -> list[Detection]:
        """A leaf across a fruit leaves two blobs whose circles are the same fruit's: keep the better one.
        Two circles are one fruit when each centre lies within half the other's radius (and, with depth,
        their pixels lie at one depth: a fruit just behind another is a fruit of its own)."""
        kept: list[Detection] = []
        for d in found:
            dup = False
            for k in kept:
                dist = math.hypot(d.centre_px[0] - k.centre_px[0], d.centre_px[1] - k.centre_px[1])
                if dist >= 0.5 * min(d.radius_px, k.radius_px):
                    continue
                if depth is not None and d.support is not None and k.support is not None:
                    dz = abs(float(np.median(depth[d.support])) - float(np.median(depth[k.support])))
                    if dz > self.config.split_depth_m:
                        continue
                dup = True
                break
            if not dup:
                kept.append(d)
        return kept

    def _blob(
        self,
        rows: np.ndarray,
        cols: np.ndarray,
        leaf: np.ndarray,
        depth: np.ndarray | None,
        cut: np.ndarray | None,
        shape: tuple[int, int],
    ) -> Detection | None:
        cfg = self.config
        h, w = shape
        r0, c0 = int(rows.min()) - 1, int(cols.min()) - 1
        crop = np.zeros((int(rows.max()) - r0 + 2, int(cols.max()) - c0 + 2), dtype=bool)
        crop[rows - r0, cols - c0] = True
        solid = fill_holes(crop, cfg.backend)
        xs, ys = [], []
        for dr, dc in _NEIGHBOURS:
            # fruit pixels whose neighbour (dr, dc) is not fruit: a crack between them
            beyond = _shifted(solid, dr, dc)
            er, ec = np.nonzero(solid & ~beyond)
            ir, ic = er + r0, ec + c0  # the fruit pixel, in the image
            orow, ocol = ir + dr, ic + dc  # its neighbour beyond the crack
            ok = (orow >= 0) & (orow < h) & (ocol >= 0) & (ocol < w)  # the image's edge hides the rest
            ir, ic, orow, ocol = ir[ok], ic[ok], orow[ok], ocol[ok]
            real = ~leaf[orow, ocol]
            if depth is not None and cut is not None:
                d_in, d_out = depth[ir, ic], depth[orow, ocol]
                real &= d_out >= d_in - cfg.occluder_depth_m
                # beyond is a pixel cut from this fruit for a nearer one next to it: hidden (unless the cut
                # pixel is far behind: then this is the near fruit's own edge)
                real &= ~(cut[orow, ocol] & (d_out < d_in + cfg.split_depth_m))
            xs.append(ic[real] + dc / 2.0)
            ys.append(ir[real] + dr / 2.0)
        x, y = np.concatenate(xs).astype(float), np.concatenate(ys).astype(float)
        if x.size < 8:
            return None
        try:
            circle, inl = fit_robust(x, y)
        except (ValueError, np.linalg.LinAlgError):
            return None
        if not cfg.min_radius_px <= circle.r <= math.hypot(h, w):
            return None
        # bins of ~2 px of arc: crack points lie under a pixel apart along an outline, so a full one fills all
        bins = int(np.clip(round(2 * math.pi * circle.r / 2), 8, 72))
        score = arc_coverage(x[inl], y[inl], circle, bins)
        if score < cfg.min_score:
            return None
        sr, sc = np.nonzero(solid)
        inside = np.hypot(sc + c0 - circle.cx, sr + r0 - circle.cy) <= circle.r + 1.5
        if inside.mean() < cfg.min_explained:
            return None
        return Detection(
            centre_px=(circle.cx, circle.cy),
            radius_px=circle.r,
            score=score,
            area_px=int(rows.size),
            support=(rows, cols),
            edge_px=(x[inl], y[inl]),
        )


def _shifted(a: np.ndarray, dr: int, dc: int) -> np.ndarray:
    """out[i, j] = a[i + dr, j + dc], False beyond the array."""
    out = np.zeros_like(a)
    h, w = a.shape
    out[max(-dr, 0) : h - max(dr, 0), max(-dc, 0) : w - max(dc, 0)] = a[
        max(dr, 0) : h - max(-dr, 0), max(dc, 0) : w - max(-dc, 0)
    ]
    return out
