"""The latched stop across the network (real Zenoh over loopback tcp, the MuJoCo arm): after an e-stop, no
mode or engage request releases the robot; only the `reset` control message does, from the lease holder
(or anyone authorised while nobody holds the lease); it moves nothing; a repeated reset message is not run
again, so it cannot release a later stop; `palmpick operator --send-reset` sends only that message."""

from __future__ import annotations

import json

import numpy as np
import pytest

from palmpick.remote import keys
from palmpick.remote.messages import decode
from tests._remote_helpers import sim_station, wait_for
from tests.conftest import need_extra, run_cli

need_extra("zenoh")  # tests/conftest.py's one rule: skipped locally, failed under CI=true
need_extra("mujoco")


@pytest.fixture
def rig(config):
    with sim_station(config) as (st, robot, operator, port):
        yield st, robot, operator, port


def _engaged_and_tracking(op, st):
    op.acquire()
    op.control.set_collaborative(True)
    assert wait_for(lambda: st.loop.tracking, 15.0), "the arm did not reach the ready pose"


def _ticks_pass(st, n: int) -> bool:
    """Waits, by the station's own loop frame count (its ticker feeds the loop), for n more frames."""
    start = st.loop.stats.frames
    return bool(wait_for(lambda: st.loop.stats.frames >= start + n, 10.0))


def _settled(st, robot) -> np.ndarray:
    """The arm's pose once the stop's hold has settled (the servos brake from their last speed): two
    readings 10 station frames apart within 0.005 deg. Measured, so the reset is judged against rest."""
    last = np.array(robot.joints_deg())
    for _ in range(100):
        assert _ticks_pass(st, 10)
        now = np.array(robot.joints_deg())
        if np.max(np.abs(now - last)) < 0.005:
            return now
        last = now
    raise AssertionError("the arm did not come to rest after the stop")


def test_only_a_reset_message_releases_a_remote_estop_and_it_moves_nothing(rig):
    st, robot, operator, _port = rig
    a, b = operator("op-a"), operator("op-b")
    _engaged_and_tracking(a, st)
    ack = b.emergency_stop()
    assert ack["mode"] == "stopped"
    assert st.loop.stop_cause == "remote e-stop by op-b"
    stops = []
    a.on_event = lambda topic, payload: stops.append(payload) if topic == "stop" else None
    # the lease holder's mode and engage requests are refused while the stop is latched
    for request in (lambda: a.control.set_mode("ready"), lambda: a.control.set_collaborative(True)):
        with pytest.raises(ValueError, match=r"the stop is latched \(remote e-stop by op-b\)"):
            request()
    assert not st.engaged and st.loop.modes.mode == "stopped"
    # a reset from an operator who does not hold the lease is refused while another one holds it
    rep = b.reset_stop()
    assert rep["ok"] is False and "held by op-a" in rep["error"]
    assert st.loop.modes.mode == "stopped"
    before = _settled(st, robot)
    commands = st.loop.stats.commands
    assert a.control.reset() == "remote e-stop by op-b"
    assert st.loop.modes.mode == "idle" and not st.engaged and not st.loop.modes.collaborative
    assert _ticks_pass(st, 30)
    moved = float(np.max(np.abs(np.array(robot.joints_deg()) - before)))
    print(f"largest joint motion across the remote reset and 30 idle frames: {moved:.4f} deg")
    assert moved < 0.05 and st.loop.stats.commands == commands
    assert wait_for(lambda: any(p.get("latched") is False for p in stops), 5.0), stops  # published
    # then the operator engages again, and the arm follows
    a.control.set_collaborative(True)
    assert wait_for(lambda: st.loop.tracking, 15.0)


def test_a_repeated_reset_message_does_not_release_a_later_stop(rig):
    st, _robot, operator, _port = rig
    a = operator("op-a")
    a.emergency_stop()
    payload = a.sender.encode("control", {"action": "reset"})  # one message, sent twice
    key = keys.operator_key("r1", "op-a", "control")

    def ask() -> dict:
        for r in a.session.get(key, payload=payload, timeout=2.0):
            if r.ok is not None:
                return decode(r.ok.payload.to_bytes(), "reply").body
        raise AssertionError("no reply")

    first = ask()
    assert first["ok"] and first["cleared"] == "remote e-stop by op-a" and st.loop.modes.mode == "idle"
    a.emergency_stop()
    assert st.loop.modes.mode == "stopped"
    again = ask()
    assert again == first | {"repeated": True}
    assert st.loop.modes.mode == "stopped" and st.loop.stop_cause == "remote e-stop by op-a"


def test_the_one_shot_command_sends_only_the_reset(rig):
    st, _robot, operator, port = rig
    operator("op-b").emergency_stop()
    frames = st.stats.hand_received
    r = run_cli("operator", "--id", "op-a", "--robot-id", "r1", "--connect", f"tcp/127.0.0.1:{port}",
                "--send-reset", timeout=60)  # fmt: skip
    assert r.returncode == 0, r.stderr
    out = [json.loads(x) for x in r.stdout.splitlines()]
    assert out[-1]["type"] == "reset_ack" and out[-1]["cleared"] == "remote e-stop by op-b", out
    assert st.loop.modes.mode == "idle" and st.lease.holder is None  # no lease taken, nothing else sent
    assert st.stats.hand_received == frames
    # refused when another operator holds the lease: exit 3, still stopped
    holder = operator("op-b")
    holder.acquire()
    holder.emergency_stop()
    r = run_cli("operator", "--id", "op-a", "--robot-id", "r1", "--connect", f"tcp/127.0.0.1:{port}",
                "--send-reset", timeout=60)  # fmt: skip
    assert r.returncode == 3, (r.stdout, r.stderr)
    assert json.loads(r.stdout.splitlines()[-1])["type"] == "reset_refused"
    assert st.loop.modes.mode == "stopped"


def test_the_one_shot_reset_takes_nothing_else():
    r = run_cli("operator", "--send-reset", "--engage", timeout=60)
    assert r.returncode == 2 and "--send-reset" in r.stderr and "one-shot" in r.stderr
