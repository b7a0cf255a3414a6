"""The robot station on the MuJoCo arm, driven by an operator station over real Zenoh (loopback, tcp).

Both stations run in this process (the separate-process runs are in test_remote_processes.py), so the
test can look at the loop and the arm directly: what arrives stale, reordered or malformed is never
acted on; silence holds the arm (after the silence timeout, never before; how long it takes is
`palmpick bench remote`'s) and it stays held until the operator re-engages; the
resumption does not jump; the e-stop is acknowledged whoever holds the lease; the lease keeps one
operator.
"""

from __future__ import annotations

import logging
import time

import numpy as np
import pytest

from palmpick.control.payloads import to_json
from palmpick.hand.sources.replay import read_recording
from palmpick.remote.messages import Sender
from palmpick.remote.operator_station import LeaseRefused, OperatorStation
from palmpick.remote.zsession import ZenohOptions
from tests._remote_helpers import free_port, recording, sim_station, wait_for
from tests.conftest import need_extra

need_extra("zenoh")
need_extra("mujoco")


@pytest.fixture
def rig(config):
    with sim_station(config) as (st, robot, operator, port):
        yield st, robot, operator


def _frames():
    return list(read_recording(recording()))


def _stream(op, frames, rate_hz=100.0):
    t = time.monotonic()
    for f in frames:
        op.feed(f)
        t += 1.0 / rate_hz
        time.sleep(max(0.0, t - time.monotonic()))


def _engage(op, st):
    op.acquire()
    op.control.set_collaborative(True)
    assert wait_for(lambda: st.loop.tracking, 15.0), "the arm did not reach the ready pose"


def _stream_through_holds(op, st, frames, rate_hz=100.0) -> list[dict]:
    """Stream as _stream does; should the station hold for silence meanwhile, engage again (as an operator
    does) and go on. Returns the silence holds, with how many frames had been fed when each was seen.

    A host that starves this process's operator thread past the silence timeout makes the station hold,
    rightly (test_silence_holds_...'s subject): this is not a retry of the run, it is what the station
    promises, and the frames fed while it held are counted as refused (not_engaged), never applied."""
    holds: list[dict] = []
    t = time.monotonic()
    for i, f in enumerate(frames):
        if not st.engaged and st.hold_reason == "operator_silent":
            with st.lock:
                holds.append({"at_frame": i} | st.stats.last_hold)
            op.control.set_collaborative(True)
            t = time.monotonic()
        op.feed(f)
        t += 1.0 / rate_hz
        time.sleep(max(0.0, t - time.monotonic()))
    return holds


def _settled(st, holds_before: int) -> dict:
    """Wait for the silence hold that follows the end of a stream, then the station's accounts.

    That hold is the barrier: the watchdog trips only after a full timeout without a frame, so nothing sent
    is still arriving (Zenoh drops hand data under congestion rather than queue it, so "every frame sent
    arrived" is no event to wait for); a frame later still would be refused and counted. Returns the
    counters under the station's lock."""
    assert wait_for(lambda: st.stats.holds_on_silence > holds_before and not st.engaged, 10.0), st.hold_reason
    with st.lock:
        return {
            "received": st.stats.hand_received,
            "applied": st.stats.hand_applied,
            "dropped": dict(st.stats.dropped),
            "holds": st.stats.holds_on_silence,
        }


def _delta(after: dict, before: dict) -> dict:
    return {k: v - before.get(k, 0) for k, v in after.items() if v != before.get(k, 0)}


def test_replayed_hand_moves_the_arm_within_limits(rig, record_property):
    """Every frame of the recording that reaches the station is applied, or refused for a reason the station
    counts; the arm follows within its limits. Decided by the station's own accounts, whatever the load: a
    silence hold during the run (this host starved the operator's thread) is one of those reasons, and the
    watchdog's rule holds for it (never before the timeout)."""
    st, robot, operator = rig
    op = operator()
    frames = _frames()
    _engage(op, st)
    received, applied, dropped = st.stats.hand_received, st.stats.hand_applied, dict(st.stats.dropped)
    holds0 = st.stats.holds_on_silence
    holds = _stream_through_holds(op, st, frames)
    end_of_run = _settled(st, holds0 + len(holds))
    refused = _delta(end_of_run["dropped"], dropped)
    n_applied, n_received = end_of_run["applied"] - applied, end_of_run["received"] - received
    record_property("silence_holds_during_run", len(holds))
    record_property("frames_applied", n_applied)
    record_property("frames_lost_on_the_way", len(frames) - n_received)
    assert n_received <= len(frames) and n_applied + sum(refused.values()) == n_received, (n_applied, refused)
    # a frame is refused only while a silence hold is in force (between a hold and the re-engage), or when
    # this loaded host delivered it later than the freshness gate allows (stale: the sender's clock says so)
    record_property("refused", refused)
    assert set(refused) <= {"not_engaged", "stale"}, refused
    # (counted by the station: a hold in the last frames is not seen by the loop above)
    assert (refused.get("not_engaged", 0) > 0) <= (end_of_run["holds"] > holds0), (refused, holds)
    for h in holds:
        _check_silence_hold(h, st.cfg)
    assert n_applied > 0.5 * len(frames), (n_applied, holds)  # most of the run drove the arm
    end = np.array(robot.joints_deg())
    # the recording's hand moves to the operator's right: the waist turns from the ready pose's 90 deg
    # toward 30 (Fig. 10)
    assert end[0] < float(st.loop.ready_deg[0]) - 10.0
    assert st.loop.stats.limit_violations == 0
    assert st.loop.stats.max_step_ratio <= 1.0 + 1e-6
    assert robot.violations == {"position": 0, "speed": 0}


def test_the_operator_reports_its_own_pauses(rig, caplog):
    """A pause in the operator's own stream near the robot's silence timeout is counted, put in the summary
    (`max_send_gap_ms`, `long_send_gaps`) and logged: the operator can tell a busy host from a bad link."""
    st, robot, operator = rig
    op = operator()
    frames = _frames()
    with caplog.at_level(logging.WARNING, logger="palmpick.remote.operator_station"):
        _stream(op, frames[:20])
        n = op.long_gaps
        time.sleep(0.15)  # past 80 % of the 100 ms timeout
        op.feed(frames[20])
    assert op.long_gaps == n + 1 and op.max_send_gap_ms >= 150.0
    assert "this host paused the hand stream for" in caplog.text


def test_stale_reordered_and_malformed_hand_data_is_never_acted_on(rig):
    st, robot, operator = rig
    op = operator()
    _engage(op, st)
    # this test is about the freshness and order gates: a pause of this loaded host must not hold the arm
    # for silence meanwhile (that is the watchdog's test), so its timeout is set out of the way
    st.watchdog.timeout_s = 30.0
    frames = _frames()
    _stream(op, frames[:50])
    palms: list[list[float]] = []  # every hand the loop takes in (its hand/raw events), in order
    st.loop.bus.subscribe(lambda topic, t, p: palms.append(p["palm"]) if topic == "hand/raw" else None)
    pub = op._hand_pub
    from palmpick.remote.messages import encode, hand_body

    near = lambda a, b: np.linalg.norm(np.subtract(a, b)) < 1e-6  # noqa: E731
    f = frames[200]  # far from where the hand is: acting on it would move the arm
    body = hand_body(f, f.hands[0], f.hands[0].palm_position)
    old = op.sender.envelope("hand", body)
    good = frames[51].hands[0].palm_position
    newer = op.sender.envelope("hand", hand_body(frames[51], frames[51].hands[0], good))
    pub.put(encode(newer))
    assert wait_for(lambda: any(near(p, good) for p in palms), 10.0)  # the good one reached the loop
    with st.lock:
        applied, dropped, n_palms = st.stats.hand_applied, dict(st.stats.dropped), len(palms)
    pub.put(encode(old))  # reordered: an older sequence number after a newer one
    stale = op.sender.envelope("hand", body, t_ns=time.time_ns() - 2_000_000_000)  # 2 s old
    pub.put(encode(stale))
    pub.put(b'{"v": 1, "kind": "hand", "nonsense": true}')
    pub.put(encode(op.sender.envelope("hand", body | {"palm_mm": [0.0, None, 3.0]})))
    foreign = Sender("op-a")  # same name, another session that holds no lease
    pub.put(foreign.encode("hand", body))
    # the station's counters are the events: each of the five was dropped, for its reason
    want = {"reordered": 1, "stale": 1, "malformed": 2, "no_lease": 1}

    def counted() -> bool:
        now = st.stats.dropped
        return all(now.get(k, 0) - dropped.get(k, 0) >= n for k, n in want.items())

    assert wait_for(counted, 10.0), (dropped, st.stats.dropped)
    assert st.stats.hand_applied == applied
    assert not any(near(p, f.hands[0].palm_position) for p in palms[n_palms:]), palms  # none reached the loop


def _check_silence_hold(hold, cfg) -> float:
    """The watchdog's own promise, whatever the load: the hold comes on the first tick past the silence
    timeout, never before it. Returns the station's scheduling delay in this hold (ms): how late its ticker
    ran plus the wait from the trip to the hold being applied."""
    timeout, tick, late = cfg.silence_timeout_ms, cfg.tick_ms, hold["tick_late_ms"]
    assert timeout - 0.1 <= hold["silent_ms"] <= timeout + tick + late + 0.2, hold  # 0.1 ms: rounding
    assert hold["silent_ms"] - 0.1 <= hold["since_last_frame_ms"], hold
    return late + hold["since_last_frame_ms"] - hold["silent_ms"]


def test_silence_holds_after_the_last_frame_and_only_reengaging_resumes_without_a_jump(rig):
    """The order of events, decided by the station's own clock and records: frames applied, then silence,
    then the hold on the first tick past the timeout (never before), then nothing applied until the operator
    engages again. How long that takes on this host (the issue's 150 ms) is a measurement, not a test:
    `palmpick bench remote` reports it (hold_after_loss_ms)."""
    st, robot, operator = rig
    op = operator()
    _engage(op, st)
    frames = _frames()
    n_holds = st.stats.holds_on_silence
    # a stall of this process's own thread past the timeout holds the station mid-stream, as it must: then
    # the operator engages again, and the silence after the last frame is the one looked at here
    _stream_through_holds(op, st, frames[:150])
    assert wait_for(lambda: st.hold_reason == "operator_silent" and not st.engaged, 10.0), st.hold_reason
    with st.lock:
        hold = dict(st.stats.last_hold)
        applied_at_hold = st.stats.hand_applied
    assert hold["hold"] == "operator_silent" and st.stats.holds_on_silence > n_holds
    # the watchdog's rule on the station's clock: at least the timeout, and on the first tick past it
    _check_silence_hold(hold, st.cfg)
    # this hold stopped a stream that was moving: since the last applied frame as long as the silence
    assert "since_last_frame_ms" in hold, hold
    # the operator hears of the hold after its last frame (the robot's message is later than that frame)
    assert wait_for(lambda: any(p["hold"] == "operator_silent" for _, p in list(op.station_holds)), 10.0), (
        "the operator never heard of the hold"
    )
    assert st.stats.hand_applied == applied_at_hold  # and nothing was applied after it
    q_hold = st.loop.safety.last.copy()
    time.sleep(0.3)
    np.testing.assert_array_equal(st.loop.safety.last, q_hold)  # it stays where it held
    assert np.max(np.abs(np.array(robot.joints_deg()) - q_hold)) < 0.5  # and the arm is there
    # the stream comes back by itself: not acted on until the operator re-engages
    applied = st.stats.hand_applied
    not_engaged = st.stats.dropped.get("not_engaged", 0)
    _stream(op, frames[150:200])
    # the returning frames are refused (the event: the station counts them), none applied while held
    assert wait_for(lambda: st.stats.dropped.get("not_engaged", 0) > not_engaged, 10.0), st.stats.dropped
    assert st.stats.hand_applied == applied
    np.testing.assert_array_equal(st.loop.safety.last, q_hold)
    op.control.set_collaborative(True)
    with st.lock:
        received, before, holds_before = (
            st.stats.hand_received,
            dict(st.stats.dropped),
            st.stats.holds_on_silence,
        )
    again = _stream_through_holds(
        op, st, frames[300:367]
    )  # the hand is elsewhere: the arm ramps there, no jump
    end = _settled(st, holds_before + len(again))
    # refused only while a silence hold was in force, or delivered late on this loaded host
    refused = _delta(end["dropped"], before)
    assert set(refused) <= {"not_engaged", "stale"}, refused
    assert end["applied"] - applied + sum(refused.values()) == end["received"] - received
    assert end["applied"] > applied
    assert st.loop.stats.max_step_ratio <= 1.0 + 1e-6 and st.loop.stats.limit_violations == 0
    assert robot.violations == {"position": 0, "speed": 0}


def test_lease_keeps_one_operator_and_passes_on_release(rig):
    st, robot, operator = rig
    a, b = operator("op-a"), operator("op-b")
    a.acquire()
    with pytest.raises(LeaseRefused) as exc:
        b.acquire()
    assert exc.value.reason == "held_by_other" and exc.value.holder == "op-a"
    with pytest.raises(ValueError, match="no lease"):
        b.control.set_mode("ready")  # no lease, no control
    _engage(a, st)
    holds_a = st.stats.holds_on_silence
    held_a = _stream_through_holds(a, st, _frames()[:100])
    # the silence after a's stream is the barrier: none of a's frames is still on its way when a lets go
    # (a late one would be refused for a lease that is no longer a's, and counted as b's)
    _settled(st, holds_a + len(held_a))
    a.release()
    assert b.acquire()["granted"]
    # b's device time starts over (its own recording): after its engage the robot follows it
    b.control.set_collaborative(True)
    with st.lock:
        applied, received, dropped, holds = (
            st.stats.hand_applied,
            st.stats.hand_received,
            dict(st.stats.dropped),
            st.stats.holds_on_silence,
        )
    held = _stream_through_holds(b, st, _frames()[:100])
    end = _settled(st, holds + len(held))
    # every frame of b's that arrived was applied, or refused while a silence hold of this loaded host was
    # in force (or late): none for a lease, a session or a sequence that is not b's
    refused = _delta(end["dropped"], dropped)
    assert set(refused) <= {"not_engaged", "stale"}, refused
    assert end["applied"] - applied + sum(refused.values()) == end["received"] - received
    assert end["applied"] - applied > 50, (end, held)
    assert st.loop.stats.holds.get("bad_frame", 0) == 0


def test_emergency_stop_is_acknowledged_from_an_operator_without_the_lease(rig):
    st, robot, operator = rig
    a, b = operator("op-a"), operator("op-b")
    _engage(a, st)
    ack = b.emergency_stop()
    assert ack["stopped"] is True and ack["mode"] == "stopped" and ack["by"] == "op-b"
    assert st.loop.modes.mode == "stopped" and robot.stopped
    assert st.stats.estops == 1  # put and query of the same stop count once
    q = st.loop.safety.last.copy()
    _stream(a, _frames()[100:150])
    np.testing.assert_array_equal(st.loop.safety.last, q)
    assert np.max(np.abs(np.array(robot.joints_deg()) - q)) < 1.0  # the servos hold where they stopped


def test_a_request_on_a_closed_session_is_a_remote_error_not_a_crashed_thread(rig):
    """The lease's renewal thread asks on the operator's session; once that session is gone (a closed link,
    the test's crash below) each request must fail as a RemoteError the thread handles, not kill it."""
    from palmpick.remote.operator_station import RemoteError

    _st, _robot, operator = rig
    a = operator("op-a")
    a.acquire()
    a.session.close()
    with pytest.raises(RemoteError, match="session"):
        a.request("lease", {"op": "renew"}, timeout_s=0.5)
    a.has_lease = False


def test_a_crashed_operator_loses_the_lease_and_the_robot_holds(rig):
    st, robot, operator = rig
    a = operator("op-a")
    _engage(a, st)
    _stream(a, _frames()[:60])
    a.session.close()  # as a killed process: no release is sent, the link closes
    a.session = None
    a.has_lease = False
    holds = ("operator_gone", "operator_silent", "lease_expired")
    # the lease goes first, then the hold (two steps of the station's): wait for both; the hold's own time is
    # judged below (since_last_frame_ms)
    assert wait_for(lambda: st.lease.holder is None and st.hold_reason in holds, 3.0), st.hold_reason
    with st.lock:  # the station sets a hold's reason and its details together, under its lock
        last = st.stats.last_hold
    # this hold stopped the stream, or the stream had already been held for silence; a silence hold keeps the
    # watchdog's rule (its ticker's lateness is the OS's), the liveliness one came within 150 ms
    assert "since_last_frame_ms" in last or last["already_held"]
    if last["hold"] == "operator_silent" and "since_last_frame_ms" in last:
        _check_silence_hold(last, st.cfg)
    else:
        assert last.get("since_last_frame_ms", 0.0) <= 150.0, last
    b = operator("op-b")
    assert b.acquire()["granted"]


def test_one_operator_switches_between_two_robots(config):
    from palmpick.remote.operator_station import discover_robots
    from palmpick.remote.robot_station import RobotStation, station_loop
    from palmpick.robots.sim.robot import SimRobot
    from palmpick.robots.sim.scene import make_scene

    stations, ports = [], []
    for rid in ("r1", "r2"):
        port = free_port()
        robot = SimRobot(config, make_scene(config, 1, 1))
        st = RobotStation(rid, station_loop(config, robot), ZenohOptions(listen=(f"tcp/127.0.0.1:{port}",)))
        st.start()
        stations.append(st)
        ports.append(port)
    op = OperatorStation(
        "op-a", "r1", ZenohOptions(connect=tuple(f"tcp/127.0.0.1:{p}" for p in ports)), config
    )
    try:
        op.open()
        assert wait_for(lambda: discover_robots(op.session, 0.5) == ["r1", "r2"], 10.0)
        op.acquire()
        assert stations[0].lease.holder == "op-a" and stations[1].lease.holder is None
        # the operator's page: the Communication panel is the robot switch (its field: the robot id)
        from palmpick.hmi.server import OperatorInterface, ServeOptions
        from palmpick.remote.operator_page import RobotSwitch, operator_extras

        switch = RobotSwitch(op)
        ui = OperatorInterface(
            op.control, op.bus, config, ServeOptions(port=0), operator_extras(switch, "none")
        )
        switch.interface = ui
        try:
            assert ui.comm.port_text.value == "r1" and "`r1`, `r2`" in ui.comm.ports_md.content
            with pytest.raises(ValueError, match="no robot 'r9' answers"):
                ui.extras.connect("r9", 0)
            with pytest.raises(ValueError, match="robot id"):
                ui.extras.connect("r1/../x", 0)
            assert stations[0].lease.holder == "op-a"  # refused: nothing changed
            # r1 is released (and holds); r2 is now this operator's
            assert ui.extras.connect("r2", 0) == "connected: remote r2"
            assert stations[0].lease.holder is None and stations[0].hold_reason == "operator_released"
            assert stations[1].lease.holder == "op-a" and op.robot_id == "r2"
            assert wait_for(lambda: ui.extras.robot.name == "remote r2", 5.0)
            op.control.set_collaborative(True)
            assert wait_for(lambda: stations[1].engaged and stations[1].loop.modes.mode == "ready", 5.0)
            assert stations[0].loop.modes.mode == "zero"  # the other robot was not touched
            assert ui.extras.disconnect() == "released remote r2 (it holds)"
            assert wait_for(lambda: stations[1].lease.holder is None, 5.0)
        finally:
            ui.close()
    finally:
        op.close()
        for st in stations:
            st.close()


def test_a_failing_backend_holds_says_why_and_the_watchdog_lives_on(rig):
    st, robot, operator = rig
    op = operator()
    _engage(op, st)
    errors = []
    op.bus.subscribe(
        lambda topic, t, p: errors.append(to_json(p)) if to_json(p).get("hold") == "robot_error" else None
    )
    real = robot.command_joints

    def broken(*a, **k):
        raise OSError("serial port vanished")

    robot.command_joints = broken
    _stream(op, _frames()[:20])
    assert wait_for(lambda: errors, 2.0) and errors[0]["error"] == "serial port vanished"
    assert st.hold_reason == "robot_error" and not st.engaged
    robot.command_joints = real
    op.control.set_collaborative(True)  # the operator re-engages once the arm is back
    applied = st.stats.hand_applied
    _stream(op, _frames()[20:60])
    assert st.stats.hand_applied >= applied + 35
    assert wait_for(lambda: st.hold_reason == "operator_silent", 2.0)  # the ticker (watchdog) still runs
