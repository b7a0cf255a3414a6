"""The assist in the control loop (control/assist_hook.py): off leaves the loop alone, snap blends the
commanded target, auto approaches a confirmed fruit through the safety gate and picks it, and moving
away, a lost hand or the stop cancel at once.

The fruit here come from a fixed list at the scene's fruit (a FruitSource standing in for perception, so
that the loop's hooks are tested alone); tests/test_assist_mission.py runs the real perception."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from tests.conftest import need_extra

need_extra("mujoco")

from palmpick.arm.kinematics import fk  # noqa: E402
from palmpick.assist import PickAssist, SeenFruit, attach  # noqa: E402
from palmpick.assist.intent import blend  # noqa: E402
from palmpick.control.payloads import AssistState  # noqa: E402
from tests.control_frames import BOX, FPS, frame, no_hand, palm_for_target  # noqa: E402
from tests.test_control_loop import T0, Rig, do_double_tap  # noqa: E402


class ListFruit:
    """The scene's fruit as a tracker would number them (ids from 1)."""

    def __init__(self, positions) -> None:
        self.positions = [np.asarray(p, dtype=float) for p in positions]
        self.calls = 0

    def fruit(self, t_s):
        self.calls += 1
        return [SeenFruit(i + 1, p, t_s) for i, p in enumerate(self.positions)]

    def close_up(self, t_s, near_m):
        """The gripper camera's view of the listed fruit nearest near_m (within the tracker's 4 cm gate)."""
        d = [float(np.linalg.norm(p - near_m)) for p in self.positions]
        k = int(np.argmin(d))
        return self.positions[k].copy() if d[k] <= 0.04 else None


class OffCloseUp(ListFruit):
    """A gripper camera that sees nothing where the fruit was confirmed (None), or a fruit `off_m` away."""

    def __init__(self, positions, off_m=None) -> None:
        super().__init__(positions)
        self.off_m = off_m
        self.asked = 0

    def close_up(self, t_s, near_m):
        self.asked += 1
        return None if self.off_m is None else np.asarray(near_m) + np.asarray(self.off_m)


def rig_with(config, mode, level=0.5):
    rig = Rig(config)
    src = ListFruit(rig.sim.fruit_positions())
    assist = attach(rig.loop, src)
    rig.loop.set_setting("assist", mode)
    rig.loop.set_setting("assist_level", level)
    rig.ready()
    return rig, src, assist


def hand_target(rig) -> np.ndarray:
    """The hand's own target (eq. 28 of the last filtered palm), before the assist."""
    palm = np.asarray(rig.loop.latest["hand/filtered"]["palm"])
    return np.asarray(rig.loop.path.target(palm, BOX, rig.loop.sensitivity).target_m)


def near(rig, k=0, off_m=(0.0, -0.03, 0.0)):
    return palm_for_target(rig.sim.fruit_positions()[k] + np.asarray(off_m))


def test_off_never_asks_the_assist(config):
    rig, src, assist = rig_with(config, "off")
    said = list(assist.published)  # the settings' own states (mode off, the level)
    rig.hold_at(near(rig), 1.5)
    assert src.calls == 0 and assist.published == said
    assert all(s.phase == "idle" for s in said)
    assert rig.loop.latest["assist"] == AssistState("off", 0.5, "idle")


def test_snap_blends_the_target_toward_the_highlighted_fruit_by_level_times_confidence(config):
    no_hold = replace(config, assist=replace(config.assist, snap_hold_m=0.0))  # the blend alone
    rig, _, assist = rig_with(no_hold, "snap", level=0.8)
    rig.hold_at(near(rig), 2.0)
    s = rig.loop.latest["assist"]
    assert s.phase == "intent" and s.fruit == 1 and s.confidence > 0.9
    hand = hand_target(rig)
    commanded = np.asarray(rig.loop.latest["target"].target_m)
    want = blend(hand, np.asarray(s.fruit_m), 0.8 * assist.confidence)
    assert np.allclose(commanded, want, atol=1e-9)
    assert np.linalg.norm(commanded - s.fruit_m) < 0.3 * np.linalg.norm(hand - s.fruit_m)


def test_snap_holds_the_gripper_on_the_fruit_inside_the_capture(config):
    """The hand's target within snap_hold_m of the highlighted fruit: the commanded target is the fruit, and
    the arm goes there (the person sees the gripper on it and taps); at level 0 there is no pull at all."""
    for level in (0.5, 0.0):
        rig, _, assist = rig_with(config, "snap", level=level)
        rig.hold_at(near(rig), 3.0)  # 30 mm from the fruit
        s = rig.loop.latest["assist"]
        hand = hand_target(rig)
        commanded = np.asarray(rig.loop.latest["target"].target_m)
        assert s.phase == "intent" and np.linalg.norm(hand - s.fruit_m) <= config.assist.snap_hold_m
        if level > 0:
            assert np.allclose(commanded, s.fruit_m, atol=1e-9)
            grip = fk(config.arm, rig.sim.joints_deg())
            print(f"gripper {1000 * np.linalg.norm(grip - s.fruit_m):.1f} mm from the fruit held")
            assert np.linalg.norm(grip - s.fruit_m) < 0.01
        else:
            assert np.allclose(commanded, hand, atol=1e-9)


def test_moving_away_cancels_at_the_frame_it_happens(config):
    rig, _, assist = rig_with(config, "snap")
    rig.hold_at(near(rig), 1.5)
    assert assist.phase == "intent"
    fruit = np.asarray(assist.fruit_m)
    start = np.asarray(near(rig))
    away = np.asarray(palm_for_target(fruit + np.array([0.0, -0.15, 0.05])))
    seen = []
    for i in range(int(0.6 * FPS)):  # a 0.6 s move of the palm away from the fruit
        rig.k += 1
        palm = start + (away - start) * min(1.0, (i + 1) / (0.5 * FPS))
        rig.feed(lambda t, p=palm: frame(T0 + int(t * 1e6), p, fid=rig.k), 1 / FPS)
        seen.append((float(np.linalg.norm(hand_target(rig) - fruit)), assist.phase))
    phases = [p for _, p in seen]
    assert "cancelled" in phases
    first = phases.index("cancelled")
    nearest = min(d for d, _ in seen[: first + 1])
    # never later than the frame the hand is cancel_m beyond its nearest (the heading may cancel sooner)
    late = next(i for i, (d, _) in enumerate(seen) if d > nearest + assist.cfg.cancel_m)
    print(f"cancelled at frame {first}, the distance rule due at frame {late}; reason {assist.reason!r}")
    assert first <= late and assist.reason and rig.loop.latest["assist"].phase == "cancelled"


def test_a_lost_hand_and_the_stop_cancel_with_their_reason(config):
    rig, _, assist = rig_with(config, "snap")
    rig.hold_at(near(rig), 1.5)
    rig.feed(lambda t: no_hand(T0 + int(t * 1e6), fid=rig.k), 0.1)
    assert assist.phase == "cancelled" and assist.reason.startswith("hand:")
    rig.hold_at(near(rig), 1.5)
    assert assist.phase == "intent"
    rig.loop.emergency_stop()
    assert assist.phase == "cancelled" and "e-stop" in assist.reason
    assert rig.loop.latest["assist"].reason == assist.reason


def _auto_pick(rig, assist, k=0):
    palm = near(rig, k, (0.0, -0.04, 0.0))
    rig.hold_at(palm, 1.5)
    assert assist.phase == "intent" and assist.fruit == k + 1
    do_double_tap(rig, palm)
    return palm


def test_auto_approaches_the_confirmed_fruit_through_the_gate_and_picks_it(config, record_property):
    rig, _, assist = rig_with(config, "auto")
    n0 = rig.loop.stats.commands
    palm = _auto_pick(rig, assist)
    rig.hold_at(palm, 14.0)
    rec = [p for p in rig.loop.picks if p.accepted]
    assert len(rec) == 1 and rec[0].result == "done" and rec[0].fruit_held
    # the targeting ended at the confirming tap, before the pick started on arrival
    assert rec[0].segment_s + rec[0].targeting_s < rec[0].trigger_s
    assert rig.sim.in_basket() == [True, False]
    moved = rig.loop.stats.commands - n0
    record_property("commands", moved)
    print(f"{moved} commands, max step ratio {rig.loop.stats.max_step_ratio:.3f}")
    assert rig.loop.stats.limit_violations == 0 and rig.loop.stats.max_step_ratio <= 1.0 + 1e-9
    assert rig.sim.violations == {"position": 0, "speed": 0}
    phases = [s.phase for s in assist.published]
    assert phases[-3:] == ["intent", "confirmed", "idle"] or phases[-2:] == ["confirmed", "idle"]


def test_after_a_cancelled_approach_the_next_confirm_approaches_again(config):
    """The assist cancelled its own approach (the hand left); the loop must forget it, so that the next
    confirm starts a new approach, timed from its own tap (it was refused 'assist:approach' before)."""
    rig, _, assist = rig_with(config, "auto")
    speed = rig.loop.safety.moving_speed
    rig.loop.set_setting("moving_speed_deg_s", 3.0)  # a slow arm: the hand leaves before it arrives
    palm = _auto_pick(rig, assist)
    assert assist.phase == "confirmed" and rig.loop.modes.mode == "ready"
    away = palm_for_target(rig.sim.fruit_positions()[0] + np.array([0.0, -0.12, 0.06]))
    rig.hold_at(away, 0.3)
    assert assist.phase == "cancelled" and not rig.loop.picks
    rig.loop.set_setting("moving_speed_deg_s", speed)
    rig.hold_at(away, 1.0)
    palm = _auto_pick(rig, assist)
    rig.hold_at(palm, 14.0)
    rec = rig.loop.picks
    assert [p.refusal for p in rec] == [None], [p.refusal for p in rec]
    assert (
        rec[0].accepted and rec[0].fruit_held and 0 < rec[0].targeting_s < rec[0].trigger_s - rec[0].segment_s
    )


@pytest.mark.parametrize("off_m", [None, (0.0, 0.06, 0.0)], ids=["unseen", "60mm-off"])
def test_an_approach_the_gripper_camera_disagrees_with_is_cancelled_and_nothing_cut(config, off_m):
    """The gripper camera sees no fruit where the tree camera placed it (or one 60 mm away, beyond the
    servo's gate): no pick starts; after servo_lost_s the approach is cancelled with the reason on
    "assist", and the operator steers again."""
    rig = Rig(config)
    src = OffCloseUp(rig.sim.fruit_positions(), off_m)
    assist = attach(rig.loop, src)
    rig.loop.set_setting("assist", "auto")
    rig.ready()
    palm = _auto_pick(rig, assist)
    rig.hold_at(palm, 3.0)
    why = [s.reason for s in assist.published if s.phase == "cancelled"]
    print(src.asked, "close-ups asked;", why)
    assert src.asked > 0 and not rig.loop.picks and rig.sim.cut == set()
    assert why and "gripper camera" in why[0]
    # the page got it (the loop's bus), and the hand still on the fruit is offered it again afterwards
    sent = [p for topic, _, p in rig.events if topic == "assist" and p["phase"] == "cancelled"]
    assert sent and sent[0]["reason"] == why[0]


def test_a_pick_assist_refuses_nothing_it_was_not_asked(config):
    """snap's tap, and auto's tap with no highlight, are the operator's own pick (as with the assist off)."""
    rig, _, assist = rig_with(config, "auto")
    far = palm_for_target(rig.sim.fruit_positions()[0] + np.array([0.0, -0.2, 0.0]))
    rig.hold_at(far, 1.5)
    assert assist.phase == "idle"
    assert assist.confirm(rig.t) == "pick"
    assert isinstance(assist, PickAssist)


def test_a_level_change_mid_intent_publishes_the_meant_fruit_with_the_new_level(config):
    """The page follows the loop's "assist" topic: a level set while a fruit is meant must not say idle."""
    rig, _, assist = rig_with(config, "snap", level=0.5)
    rig.hold_at(near(rig), 1.5)
    assert assist.phase == "intent"
    meant = rig.loop.latest["assist"]
    rig.loop.set_setting("assist_level", 0.9)
    s = rig.loop.latest["assist"]
    assert (s.phase, s.fruit, s.level) == ("intent", meant.fruit, 0.9), s
    assert s.fruit_m == meant.fruit_m
