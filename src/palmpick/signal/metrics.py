"""The filter figures (docs/results.md, Signal), measured on a filtered palm against its noise-free path (Leap mm).

- rest path length per second: how much further the output travels than the true palm while the palm rests
  (after `settle_s`): the output's path per second less the truth's over the same samples, which for a palm
  held still is the output's own path. A resting hand still sways (a slow wander of a few mm,
  hand/sources/synthetic/noise.py) and the arm may follow that as it follows a reach; what it must not do is
  travel where the hand did not (jitter). Following the sway closely enough is the settle error's part;
- lag: the shift of the true path that best explains the output during reaches (least squares over shifts
  in 1 ms steps);
- settle error: the mean distance output-truth at rest once `settle_s` has passed since the reach ended, and
  its 95th percentile.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from palmpick.signal.paths import LabelledPath


@dataclass(frozen=True)
class FilterFigures:
    rest_mm_per_s: float
    lag_ms: float
    settle_error_mm: float
    reach_rms_mm: float  # RMS error during reaches at the best lag
    settle_p95_mm: float = float("nan")  # 95th percentile of the distance at rest after settle_s

    def as_dict(self) -> dict[str, float]:
        return {
            "rest_mm_per_s": round(self.rest_mm_per_s, 3),
            "lag_ms": round(self.lag_ms, 1),
            "settle_error_mm": round(self.settle_error_mm, 3),
            "reach_rms_mm": round(self.reach_rms_mm, 3),
            "settle_p95_mm": round(self.settle_p95_mm, 3),
        }


def rest_path_per_s(t_us: np.ndarray, out: np.ndarray, mask: np.ndarray) -> float:
    """Path length of `out` per second over consecutive sample pairs that both lie in `mask`."""
    both = mask[1:] & mask[:-1]
    if not both.any():
        return float("nan")
    step = np.linalg.norm(np.diff(out, axis=0), axis=1)
    dt = np.diff(t_us) * 1e-6
    return float(step[both].sum() / dt[both].sum())


def best_lag(t_us: np.ndarray, truth: np.ndarray, out: np.ndarray, mask: np.ndarray, max_ms: int = 250):
    """(lag ms, rms mm): the delay d minimising |out(t) - truth(t - d)| over the masked samples."""
    t = (t_us - t_us[0]) * 1e-6
    best = (float("nan"), float("inf"))
    for d_ms in range(-50, max_ms + 1):
        tt = t[mask] - d_ms * 1e-3
        shifted = np.stack([np.interp(tt, t, truth[:, k]) for k in range(3)], axis=1)
        rms = float(np.sqrt(np.mean(np.sum((out[mask] - shifted) ** 2, axis=1))))
        if rms < best[1]:
            best = (float(d_ms), rms)
    return best


def figures(path: LabelledPath, out: np.ndarray, settle_s: float = 0.5) -> FilterFigures:
    settled = (~path.reaching) & (path.rest_age_s >= settle_s) & np.isfinite(path.rest_age_s)
    settled |= (~path.reaching) & np.isinf(path.rest_age_s) & (path.t_us - path.t_us[0] >= settle_s * 1e6)
    lag, rms = best_lag(path.t_us, path.truth, out, path.reaching)
    err = np.linalg.norm(out - path.truth, axis=1)
    return FilterFigures(
        rest_mm_per_s=rest_path_per_s(path.t_us, out, settled)
        - rest_path_per_s(path.t_us, path.truth, settled),
        lag_ms=lag,
        settle_error_mm=float(err[settled].mean()),
        reach_rms_mm=rms,
        settle_p95_mm=float(np.percentile(err[settled], 95)),
    )
