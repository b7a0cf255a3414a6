"""Circle fits to edge points: Kasa's and Taubin's algebraic least squares, and a fit robust to occlusion.

Kasa (1976) minimises sum (x^2 + y^2 + D x + E y + F)^2, a linear problem, but pulls the radius in on a
short arc; Taubin (1991) normalises the same algebraic distance by its gradient, which removes most of that
bias (Chernov, "Circular and Linear Regression", 2010, ch. 5: the SVD form used here). A leaf or the
gripper's knife in front of a fruit cuts its silhouette: the cut's edge points lie inside the fruit's
true circle, never outside it, so the robust fit drops points well inside the current circle (and strays
far outside it) and fits again, until the set stops changing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Circle:
    cx: float
    cy: float
    r: float


def fit_kasa(x: np.ndarray, y: np.ndarray) -> Circle:
    if x.size < 3:
        raise ValueError("a circle needs 3 points or more")
    a = np.column_stack([x, y, np.ones_like(x)])
    b = -(x * x + y * y)
    (d, e, f), *_ = np.linalg.lstsq(a, b, rcond=None)
    cx, cy = -d / 2, -e / 2
    return Circle(float(cx), float(cy), float(np.sqrt(max(cx * cx + cy * cy - f, 0.0))))


def fit_taubin(x: np.ndarray, y: np.ndarray) -> Circle:
    if x.size < 3:
        raise ValueError("a circle needs 3 points or more")
    xm, ym = float(x.mean()), float(y.mean())
    u, v = x - xm, y - ym
    z = u * u + v * v
    zm = float(z.mean())
    if zm <= 0:
        raise ValueError("the points coincide")
    z0 = (z - zm) / (2 * np.sqrt(zm))
    _, _, vt = np.linalg.svd(np.column_stack([z0, u, v]), full_matrices=False)
    a = vt[2].copy()
    a0 = a[0] / (2 * np.sqrt(zm))
    a3 = -zm * a0
    if abs(a0) < 1e-12:  # collinear points: a line, no circle
        raise ValueError("the points lie on a line")
    cx = -a[1] / a0 / 2 + xm
    cy = -a[2] / a0 / 2 + ym
    r = np.sqrt(a[1] ** 2 + a[2] ** 2 - 4 * a0 * a3) / abs(a0) / 2
    return Circle(float(cx), float(cy), float(r))


def arc_coverage(x: np.ndarray, y: np.ndarray, c: Circle, bins: int = 72) -> float:
    """The share of the circle's outline (in `bins` equal angles) that has at least one point."""
    if x.size == 0:
        return 0.0
    ang = np.arctan2(y - c.cy, x - c.cx)
    idx = np.floor((ang + np.pi) / (2 * np.pi) * bins).astype(int) % bins
    return float(np.unique(idx).size / bins)


def fit_robust(
    x: np.ndarray, y: np.ndarray, *, inside_tol: float = 0.08, floor_px: float = 1.0, iterations: int = 10
) -> tuple[Circle, np.ndarray]:
    """(circle, inlier mask): Taubin on the points, then again on those not well inside it, until the set
    stops changing; last, strays far outside the circle go too.

    The tolerance is max(floor_px, inside_tol * r). Every pass chooses from all the points, so a point
    dropped while the circle was still small comes back. Raises ValueError when fewer than 5 are left.
    """
    c = fit_taubin(x, y)
    keep = np.ones(x.size, dtype=bool)
    for _ in range(iterations):
        d = np.hypot(x - c.cx, y - c.cy) - c.r
        new = d > -max(floor_px, inside_tol * c.r)
        if new.sum() < 5:
            raise ValueError("too few edge points agree on a circle")
        if np.array_equal(new, keep):
            break
        keep = new
        c = fit_taubin(x[keep], y[keep])
    d = np.hypot(x - c.cx, y - c.cy) - c.r
    tol = max(floor_px, inside_tol * c.r)
    final = (d > -tol) & (d < 2 * tol)
    if final.sum() < 5:
        raise ValueError("too few edge points agree on a circle")
    if not np.array_equal(final, keep):
        c = fit_taubin(x[final], y[final])
    return c, final
