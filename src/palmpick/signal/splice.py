"""A real double tap from a real recording: two real single taps cut together `gap_s` apart.

finger-tap-54fps holds two real taps about 1 s apart: too slow for a double tap. Splicing keeps every frame
as recorded except for a time shift: the frames up to a cut in the first tap's return, then the second tap's
frames from the matching point of its descent, shifted so that the two lowest points lie `gap_s` apart. The
cut is where the tapping finger's dip and the palm agree best across the join, so the splice adds no jump a real hand
would not make; the second part is moved rigidly by the palm's drift between the takes. The lowest points are found here from the dip signal alone (not by the tap detector).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from palmpick.hand.frame import HandFrame


def _dips(frame: HandFrame) -> dict[int, float]:
    if not frame.hands:
        return {}
    h = frame.hands[0]
    n = np.asarray(h.palm_normal or (0.0, -1.0, 0.0), dtype=float)
    p = np.asarray(h.palm_position, dtype=float)
    return {f.type: float((np.asarray(f.tip_position) - p) @ n) for f in h.fingers}


def lowest_points(frames: list[HandFrame]) -> tuple[int, int, int]:
    """(finger type, index of its lowest point in the first half, in the second half) for the finger whose
    dip varies most over the recording."""
    dips = [_dips(f) for f in frames]
    types = sorted({k for d in dips for k in d})
    best = max(types, key=lambda k: np.ptp([d.get(k, np.nan) for d in dips if k in d]))
    series = np.array([d.get(best, -np.inf) for d in dips])
    mid = len(frames) // 2
    return best, int(np.argmax(series[:mid])), mid + int(np.argmax(series[mid:]))


def splice_double_tap(frames: list[HandFrame], gap_s: float = 0.3) -> tuple[list[HandFrame], int, int]:
    """(spliced frames, timestamp of the first lowest point, of the second) with the lowest points gap_s apart."""
    finger, i1, i2 = lowest_points(frames)
    t1, t2 = frames[i1].timestamp_us, frames[i2].timestamp_us
    shift = t2 - t1 - int(round(gap_s * 1e6))
    if shift <= 0:
        raise ValueError(f"the taps are already within {gap_s} s of each other")
    best: tuple[float, int, int] | None = None
    for a in range(i1 + 1, len(frames)):
        if frames[a].timestamp_us - t1 >= gap_s * 1e6:
            break
        # the first frame of the second tap that lands after frame a once shifted
        b = next(
            (j for j in range(i1 + 1, i2) if frames[j].timestamp_us - shift > frames[a].timestamp_us), None
        )
        if b is None or not frames[a].hands or not frames[b].hands:
            continue
        da, db = _dips(frames[a]), _dips(frames[b])
        if finger not in da or finger not in db:
            continue
        pa = np.asarray(frames[a].hands[0].palm_position)
        pb = np.asarray(frames[b].hands[0].palm_position)
        # the tapping finger's dip must join (mm), and so must the palm
        cost = abs(da[finger] - db[finger]) + float(np.linalg.norm(pa - pb))
        if best is None or cost < best[0]:
            best = (cost, a, b)
    if best is None:
        raise ValueError("no place to cut the recording")
    _, a, b = best
    head = frames[: a + 1]
    last_id = head[-1].frame_id
    id_step = max(1, frames[1].frame_id - frames[0].frame_id) if len(frames) > 1 else 1
    # The palm drifted ~10 mm between the two recorded taps: move the second part rigidly (palm and fingertips
    # together, finger motion relative to the palm untouched) so the palm does not jump at the join.
    delta = np.asarray(frames[a].hands[0].palm_position) - np.asarray(frames[b].hands[0].palm_position)
    tail = [
        replace(
            _translated(f, delta), timestamp_us=f.timestamp_us - shift, frame_id=last_id + id_step * (k + 1)
        )
        for k, f in enumerate(frames[b:])
    ]
    return head + tail, t1, t2 - shift


def _move(p, delta: np.ndarray):
    return None if p is None else tuple(float(v) for v in np.asarray(p) + delta)


def _translated(frame: HandFrame, delta: np.ndarray) -> HandFrame:
    hands = tuple(
        replace(
            h,
            palm_position=_move(h.palm_position, delta),
            stabilized_palm_position=_move(h.stabilized_palm_position, delta),
            fingers=tuple(replace(f, tip_position=_move(f.tip_position, delta)) for f in h.fingers),
        )
        for h in frame.hands
    )
    return replace(frame, hands=hands)
