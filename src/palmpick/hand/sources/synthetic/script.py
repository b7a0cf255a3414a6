"""A ready-made session of the synthetic operator: reach a few seeded targets in the interaction box,
settle, double-tap, rest. For `palmpick fake-leap synthetic[:SEED]` and for demos without a recording."""

from __future__ import annotations

import numpy as np

from palmpick.hand.frame import HandFrame
from palmpick.hand.sources.synthetic.operator import PAPER_BOX, SyntheticOperator


def session(
    seed: int = 0, targets: int = 5, noise: str = "recorded"
) -> tuple[list[HandFrame], SyntheticOperator]:
    """Frames of `targets` picks (reach, 0.6 s settle, double tap, 1 s rest) and the operator (its truth)."""
    op = SyntheticOperator(seed, noise=noise)
    rng = np.random.default_rng(seed + 7919)
    c, size = np.asarray(PAPER_BOX.center), np.asarray(PAPER_BOX.size)
    frames = list(op.dwell(1.0))
    for _ in range(targets):
        target = c + rng.uniform(-0.35, 0.35, 3) * size  # well inside the box
        frames += list(op.reach(target))
        frames += list(op.dwell(0.6))
        frames += list(op.tap(2, interval_s=float(rng.uniform(0.22, 0.32))))
        frames += list(op.dwell(1.0))
    return frames, op
