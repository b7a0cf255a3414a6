"""Finger identity for protocol v1 data, which sends pointables with no `type` and ids that change.

Tap detection needs to know which finger dipped. Protocol v6 says so (`type` 0 thumb .. 4 pinky); for v1
we infer it from the hand's geometry:

1. The palm's lateral axis is L = direction x palmNormal. For a palm-down hand it points to the operator's
   left: toward the thumb of a right hand, toward the pinky of a left hand.
2. Each fingertip, relative to the palm centre, is projected on L; sorting the projections gives the
   fingers in anatomical order up to a reversal.
3. The reversal is settled by the thumb: of the two end fingers, the thumb is the one that stands apart from
   its neighbour (the thumb-index gap is the widest gap of a hand) and reaches least far along `direction`
   (the thumb tip sits back toward the wrist). L is fixed in the hand, so which end holds the thumb is the
   hand's chirality and cannot change while its id lives: FingerTyper sums the frames' votes (each
   clipped, so a fist with no clear thumb cannot outvote a history of open hands). With a known `side`
   the sign of L settles it directly.

With five fingers in view this fixes every type. With fewer, FingerTyper (stateful, one per stream) keeps
the type an id had while that id stays in view, and gives a new id the free type whose last seen lateral
offset is nearest; without history it leaves the type -1 (unknown) rather than guess.

tests/test_hand_fingers.py measures this against the v6 recordings with their `type` removed.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from palmpick.hand.frame import Finger, Hand


def _axes(hand: Hand) -> tuple[np.ndarray, np.ndarray] | None:
    if hand.direction is None or hand.palm_normal is None:
        return None
    d = np.asarray(hand.direction, dtype=float)
    lateral = np.cross(d, np.asarray(hand.palm_normal, dtype=float))
    n = float(np.linalg.norm(lateral))
    if n < 1e-6:
        return None
    return lateral / n, d


def _order(
    hand: Hand, fingers: list[Finger], vote: float = 0.0
) -> tuple[list[int], np.ndarray, float] | None:
    """Indices of `fingers` from thumb to pinky (five fingers only), their lateral offsets, and this frame's
    chirality vote (> 0: the thumb is at the low end of L, a left hand). `vote` is the stream's running
    vote for this hand id: L is fixed in the hand, so the thumb's end of L never changes for one hand."""
    axes = _axes(hand)
    if axes is None or len(fingers) != 5:
        return None
    lateral, along = axes
    rel = np.array([f.tip_position for f in fingers]) - np.asarray(hand.palm_position)
    s = rel @ lateral
    a = rel @ along
    idx = list(np.argsort(s))
    if hand.side == "right":
        thumb_first = False  # L points toward a right thumb: it has the largest projection
    elif hand.side == "left":
        thumb_first = True
    else:
        gap_lo, gap_hi = s[idx[1]] - s[idx[0]], s[idx[4]] - s[idx[3]]
        # Score each end: its gap to the neighbour (mm) minus how far it reaches along the hand (mm).
        score_lo = gap_lo - a[idx[0]]
        score_hi = gap_hi - a[idx[4]]
        # One frame votes at most 50 mm so a fist (no clear thumb) cannot outvote a history of open hands.
        frame_vote = float(np.clip(score_lo - score_hi, -50.0, 50.0))
        thumb_first = (vote + frame_vote) > 0
        if not thumb_first:
            idx.reverse()
        return [int(i) for i in idx], s, frame_vote
    if not thumb_first:
        idx.reverse()
    return [int(i) for i in idx], s, 0.0


def infer_types(hand: Hand, fingers: list[Finger]) -> list[Finger]:
    """Stateless: types for a hand with exactly five fingers in view, else -1 for each."""
    found = _order(hand, fingers)
    if found is None:
        return [replace(f, type=-1) for f in fingers]
    order = found[0]
    out = list(fingers)
    for ftype, i in enumerate(order):
        out[i] = replace(fingers[i], type=ftype)
    return out


class FingerTyper:
    """Keeps inferred finger types stable across the frames of one stream (see the module text)."""

    def __init__(self) -> None:
        self._types: dict[int, dict[int, int]] = {}  # hand id -> pointable id -> type
        self._offsets: dict[int, dict[int, float]] = {}  # hand id -> type -> last lateral offset (mm)
        self._votes: dict[int, float] = {}  # hand id -> running chirality vote (see _order)

    def retain(self, hand_ids: set[int]) -> None:
        """Forget hands no longer in view: the Leap gives a returning hand a new id, so nothing is lost,
        and a long session does not accumulate state."""
        for table in (self._types, self._offsets, self._votes):
            for hid in [h for h in table if h not in hand_ids]:
                del table[hid]

    def assign(self, hand: Hand, fingers: list[Finger]) -> list[Finger]:
        known = self._types.setdefault(hand.id, {})
        offsets = self._offsets.setdefault(hand.id, {})
        found = _order(hand, fingers, self._votes.get(hand.id, 0.0))
        out = list(fingers)
        if found is not None:
            order, s, vote = found
            self._votes[hand.id] = self._votes.get(hand.id, 0.0) + vote
            known.clear()
            for ftype, i in enumerate(order):
                out[i] = replace(fingers[i], type=ftype)
                known[fingers[i].id] = ftype
                offsets[ftype] = float(s[i])
            return out
        axes = _axes(hand)
        taken: set[int] = set()
        pending: list[int] = []
        for i, f in enumerate(fingers):
            kt = known.get(f.id)
            if kt is not None and kt not in taken:
                out[i] = replace(f, type=kt)
                taken.add(kt)
            else:
                pending.append(i)
        for i in pending:
            f = fingers[i]
            t = -1
            free = [t_ for t_ in offsets if t_ not in taken]
            if axes is not None and free:
                along = float((np.asarray(f.tip_position) - np.asarray(hand.palm_position)) @ axes[0])
                t = min(free, key=lambda t_: abs(offsets[t_] - along))
                taken.add(t)
                known[f.id] = t
            out[i] = replace(f, type=t)
        # forget ids that left the view so a reused id does not inherit a stale type
        present = {f.id for f in fingers}
        for pid in [p for p in known if p not in present]:
            del known[pid]
        return out
