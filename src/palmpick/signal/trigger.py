"""The pick trigger: which gesture picks (a setting, paper 2.8.2 / Fig. 13), one pick each, then a rest.

- double_tap (default, the paper's choice: it misjudges less than a single tap): palmpick.signal.taps.
- pinch / grab: the hand's pinchStrength / grabStrength reaches `strength_on` and stays there for `hold_s`
  while the palm stays slower than the taps' `max_palm_speed_mm_s` (test-paddle-rightwards sweeps a fist: no
  pick); it re-arms only after the strength falls below `strength_off` (hysteresis: a wavering pinch is one
  pick).

After a pick, nothing triggers for `refractory_s`, and taps made before the pick cannot start a double tap.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from palmpick.hand.frame import HandFrame
from palmpick.signal.taps import Tap, TapDetector, hand_key
from palmpick.signal.trigger_config import TriggerConfig


@dataclass(frozen=True)
class Pick:
    timestamp_us: int  # the frame at which the decision was made
    gesture: str
    hand: str
    fingers: tuple[str, ...]
    onset_us: int  # the gesture's start (double tap: the first tap's onset)
    latency_us: int  # double tap: from the second tap's lowest point; pinch/grab: from crossing strength_on

    def as_event(self) -> dict[str, Any]:
        return {
            "type": "pick",
            "timestamp": self.timestamp_us,
            "fingers": list(self.fingers),
            "gesture": self.gesture,
            "hand": self.hand,
            "latency_ms": round(self.latency_us / 1e3, 1),
            "gesture_ms": round((self.timestamp_us - self.onset_us) / 1e3, 1),
        }


class PickTrigger:
    """Per frame: `update(frame)` -> (taps recognised, a Pick or None)."""

    def __init__(self, cfg: TriggerConfig | None = None):
        self.cfg = cfg or TriggerConfig()
        self.taps = TapDetector(self.cfg.tap)
        self.reset()

    def reset(self) -> None:
        self.taps.reset()
        self._last_pick_us: int | None = None
        self._strength_since: dict[str, int] = {}
        self._armed: dict[str, bool] = {}

    def tracker_stats(self) -> dict[str, Any]:
        """What the hand panel and the session report show of the tracker: its frame rate over the last second
        of device time, and the frames and fingertip samples the detector's outlier stage rejected."""
        d = self.taps
        return {
            "tracker_hz": round(d.frame_rate_hz(), 1),
            "rejected_per_s": round(d.rejected_per_s(), 1),
            "rejected": d.rejected_frames + d.clipped_tips,
        }

    def _refractory(self, t_us: int) -> bool:
        return self._last_pick_us is not None and t_us - self._last_pick_us < self.cfg.refractory_s * 1e6

    def update(self, frame: HandFrame) -> tuple[list[Tap], Pick | None]:
        t = frame.timestamp_us
        taps, doubles = self.taps.update(frame)
        pick: Pick | None = None
        if self.cfg.gesture == "double_tap":
            if doubles and not self._refractory(t):
                d = doubles[0]
                # a double tap whose first tap came before the last pick is no new request
                if self._last_pick_us is None or d.first.t_onset_us > self._last_pick_us:
                    pick = Pick(
                        t, "double_tap", d.hand, tuple(sorted(d.fingers)), d.first.t_onset_us, d.latency_us
                    )
        else:
            pick = self._strength(frame)
        if pick is not None:
            self._last_pick_us = t
            self.taps.consume_all()
        return taps, pick

    def _strength(self, frame: HandFrame) -> Pick | None:
        t = frame.timestamp_us
        cfg = self.cfg
        present = set()
        for hand in frame.hands:
            hk = hand_key(hand)
            present.add(hk)
            s = hand.pinch_strength if cfg.gesture == "pinch" else hand.grab_strength
            if s is None:
                continue  # protocol v1 sends neither: this gesture cannot trigger with such a source
            armed = self._armed.setdefault(hk, True)
            if s < cfg.strength_off:
                self._armed[hk] = True
                self._strength_since.pop(hk, None)
                continue
            if s < cfg.strength_on or not armed:
                self._strength_since.pop(hk, None) if s < cfg.strength_on else None
                continue
            since = self._strength_since.setdefault(hk, t)
            if self.taps.palm_speed(hk, since) > cfg.tap.max_palm_speed_mm_s:
                # a fist swung across the tree is steering, not a pick request: start the hold again
                self._strength_since[hk] = t
                continue
            if t - since >= cfg.hold_s * 1e6 and not self._refractory(t):
                self._armed[hk] = False
                self._strength_since.pop(hk, None)
                return Pick(t, cfg.gesture, hk, (), since, t - since)
        for hk in [h for h in self._strength_since if h not in present]:
            del self._strength_since[hk]  # the hand left: a pinch must be held in view
        return None
