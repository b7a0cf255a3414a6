"""Connected components of a binary mask (8-connected), in numpy, or through OpenCV (the `camera` extra).

The numpy labeller works on runs: each row's runs of set pixels are found at once with np.diff, runs of
neighbouring rows that touch (8-connectivity: they overlap or meet at a corner) are joined in a union-find,
and the labels are painted back run by run. A fruit mask has a few hundred runs, so the Python part is
small. Both labellers number the components 1, 2, ... in the raster order of their first pixel, so the label
image is the same whichever ran (tests/test_perception.py compares them).
"""

from __future__ import annotations

import numpy as np

_cv2_checked = False
_cv2 = None


def _opencv():
    """OpenCV's module when it can be imported, else None (it is the optional `camera` extra)."""
    global _cv2_checked, _cv2
    if not _cv2_checked:
        _cv2_checked = True
        try:
            import cv2

            _cv2 = cv2
        except ImportError:
            _cv2 = None
    return _cv2


def _runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(row, start, end) of every run of True, end exclusive, in raster order."""
    h, w = mask.shape
    padded = np.zeros((h, w + 2), dtype=np.int8)
    padded[:, 1:-1] = mask
    d = np.diff(padded, axis=1)
    rs, cs = np.nonzero(d == 1)
    re, ce = np.nonzero(d == -1)
    # nonzero is in raster order, and each row has as many starts as ends, paired in order
    assert np.array_equal(rs, re)
    return rs, cs, ce


def label_numpy(mask: np.ndarray) -> tuple[np.ndarray, int]:
    rows, starts, ends = _runs(mask)
    n = len(rows)
    labels = np.zeros(mask.shape, dtype=np.int32)
    if n == 0:
        return labels, 0
    parent = list(range(n))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    # first run index of each row (rows without runs get the next row's index)
    h = mask.shape[0]
    first = np.searchsorted(rows, np.arange(h + 1))
    sl, el = starts.tolist(), ends.tolist()
    for r in range(1, h):
        a0, a1 = int(first[r - 1]), int(first[r])  # runs of the row above
        b0, b1 = a1, int(first[r + 1])
        if a0 == a1 or b0 == b1:
            continue
        i = a0
        for j in range(b0, b1):
            # 8-connected: run j (s, e) touches run i above when s <= e_i and s_i <= e (end exclusive)
            while i < a1 and el[i] < sl[j]:
                i += 1
            k = i
            while k < a1 and sl[k] <= el[j]:
                ri, rj = find(k), find(j)
                if ri != rj:
                    if ri < rj:
                        parent[rj] = ri
                    else:
                        parent[ri] = rj
                k += 1
    roots = np.array([find(i) for i in range(n)])
    # roots are the lowest run index of each component, so their order is the raster order
    uniq, inverse = np.unique(roots, return_inverse=True)
    comp = inverse.astype(np.int32) + 1
    lengths = ends - starts
    flat_start = rows * mask.shape[1] + starts
    idx = np.repeat(flat_start - np.cumsum(np.r_[0, lengths[:-1]]), lengths) + np.arange(lengths.sum())
    labels.ravel()[idx] = np.repeat(comp, lengths)
    return labels, len(uniq)


def label_opencv(mask: np.ndarray) -> tuple[np.ndarray, int]:
    cv2 = _opencv()
    if cv2 is None:
        raise RuntimeError("OpenCV is not installed")
    n, raw = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8, ltype=cv2.CV_32S)
    if n <= 1:
        return np.zeros(mask.shape, dtype=np.int32), 0
    # renumber in the raster order of each component's first pixel, as label_numpy does
    flat = raw.ravel()
    ids, first = np.unique(flat, return_index=True)
    keep = ids != 0
    order = np.argsort(first[keep])
    remap = np.zeros(n, dtype=np.int32)
    remap[ids[keep][order]] = np.arange(1, order.size + 1, dtype=np.int32)
    return remap[raw], int(order.size)


def label(mask: np.ndarray, backend: str = "numpy") -> tuple[np.ndarray, int]:
    """(labels H x W int32 with 0 for background, number of components); backend numpy | opencv.

    numpy is the default: OpenCV's labeller, renumbered to the same labels, is no faster on a fruit mask
    (1.8 against 1.4 ms of CPU for a 320 x 240 frame of the simulated tree, best of 5, docs/perception.md)."""
    if backend == "opencv":
        return label_opencv(mask)
    if backend != "numpy":
        raise ValueError(f"backend must be numpy or opencv, got {backend!r}")
    return label_numpy(mask)


def fill_holes(mask: np.ndarray, backend: str = "numpy") -> np.ndarray:
    """The mask with every background region that does not reach the image border set (a highlight)."""
    bg, n = label(~mask, backend)
    if n == 0:
        return mask.copy()
    border = np.unique(np.concatenate([bg[0], bg[-1], bg[:, 0], bg[:, -1]]))
    outside = np.isin(bg, border[border > 0])
    return mask | ((bg > 0) & ~outside)
