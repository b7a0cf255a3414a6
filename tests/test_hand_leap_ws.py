"""The Leap WebSocket source against the fake Leap service, over loopback, with real WebSocket bytes."""

from __future__ import annotations

import asyncio
import itertools
import json
import math
import time

import pytest
from websockets.asyncio.client import connect
from websockets.exceptions import InvalidStatus

try:  # tests/ is a package when it has __init__.py, a plain folder otherwise
    from tests.hand_fixtures import data_file
except ImportError:
    from hand_fixtures import data_file

from palmpick.errors import DeviceNotFound
from palmpick.hand.fake_leap import FakeLeapService, load_frames, running
from palmpick.hand.sources.leap_ws import LeapWebSocketSource
from palmpick.hand.sources.replay import read_recording


@pytest.fixture(scope="module")
def wave() -> list[dict]:
    return load_frames(data_file("leapjs-playback/decoded/wave.json"))


@pytest.fixture(scope="module")
def flapping() -> list[dict]:
    return load_frames(data_file("leapjs-playback/decoded/flapping.json"))[:60]


def _take(service: FakeLeapService, n: int, **kw) -> tuple[list, LeapWebSocketSource, list[dict]]:
    events: list[dict] = []
    with running(service) as svc:
        src = LeapWebSocketSource(svc.url, on_event=events.append, **kw)
        frames = list(itertools.islice(src, n))
        src.close()
    return frames, src, events


@pytest.mark.parametrize(
    ("profile", "version", "refused"),
    [("v1", 4, [6, 5]), ("v2", 6, []), ("v3", 6, []), ("v4", 6, []), ("ultraleap", 6, [])],
)
def test_every_profile_delivers_the_recording(wave, profile, version, refused):
    svc = FakeLeapService(wave, profile=profile, port=0, speed=8)
    frames, src, events = _take(svc, len(wave))
    truth = list(read_recording(data_file("leapjs-playback/decoded/wave.json")))
    assert [f.frame_id for f in frames] == [f.frame_id for f in truth]
    assert [f.hands[0].palm_position for f in frames] == [f.hands[0].palm_position for f in truth]
    assert src.version == version and src.stats.dropped == 0
    assert [e["version"] for e in events if e["type"] == "version_refused"] == refused
    assert [c.path for c in svc.clients] == [f"/v{v}.json" for v in [*refused, version]]
    assert {"background": True} in svc.clients[-1].received  # leapjs's handshake: frames without focus
    if profile == "ultraleap":
        assert src.service_version is None
        assert all(f.interaction_box is None and f.hands[0].stabilized_palm_position is None for f in frames)
        assert all(fi.tip_velocity is None for f in frames for fi in f.hands[0].fingers)
    else:
        assert all(f.interaction_box is not None for f in frames)
    if version < 6:  # v1-era frames: no side, no finger type: types are inferred and match the device's
        assert all(f.hands[0].side is None for f in frames)
        assert [[x.type for x in f.hands[0].fingers] for f in frames] == [
            [x.type for x in f.hands[0].fingers] for f in truth
        ]
    else:
        assert all(f.hands[0].side == "right" for f in frames)


def test_device_event_is_reported(wave):
    _, _, events = _take(FakeLeapService(wave, profile="v2", port=0, speed=8), 5)
    dev = [e for e in events if e.get("type") == "deviceEvent"]
    assert dev and dev[0]["state"]["streaming"] is True


@pytest.mark.parametrize(
    ("profile", "enable", "expect"),
    [("v2", True, True), ("v2", False, False), ("v3", True, False), ("ultraleap", True, False)],
)
def test_gestures_only_from_old_services_that_were_asked(flapping, profile, enable, expect):
    frames, _, _ = _take(FakeLeapService(flapping, profile=profile, port=0, speed=8), 60, gestures=enable)
    assert any(f.gestures for f in frames) is expect


def test_bad_messages_on_the_wire_are_dropped_and_counted(wave):
    nan = json.loads(json.dumps(wave[3]))
    nan["hands"][0]["palmPosition"][0] = math.nan  # json.dumps writes NaN: invalid JSON for strict peers
    msgs = [
        wave[0],
        "{not json",
        wave[1],
        nan,
        "[1,2,3]",
        dict(wave[2], hands="x"),
        wave[2],
        wave[1],
        wave[4],
    ]
    # silent after its messages: the counts below are of these nine (a served session would go on with
    # frames that have no hands, and the source may count some before it is closed)
    frames, src, _ = _take(FakeLeapService(msgs, profile="v2", port=0, speed=8, after_end="silent"), 4)
    assert [f.frame_id for f in frames] == [wave[i]["id"] for i in (0, 1, 2, 4)]
    s = src.stats
    assert s.reasons == {"json": 1, "non_finite": 1, "not_object": 1, "bad_type": 1, "out_of_order": 1}
    assert s.frames == 4 and s.dropped == 5


def test_no_service_is_a_clear_error_naming_the_url():
    src = LeapWebSocketSource("ws://127.0.0.1:9", connect_timeout_s=0.3)
    with pytest.raises(DeviceNotFound, match=r"no Leap service at ws://127\.0\.0\.1:9/v6\.json"):
        next(iter(src))


def test_the_source_reconnects_when_the_service_restarts(wave):
    events: list[dict] = []
    # silent after its frames, so the source has read exactly those when the service goes away
    first = FakeLeapService(wave[:30], profile="v2", port=0, speed=8, after_end="silent")
    with running(first) as svc:
        port = svc.port
        src = LeapWebSocketSource(svc.url, on_event=events.append, reconnect_s=0.05)
        it = iter(src)
        got = [next(it) for _ in range(30)]
    # the service went away; a new one comes up on the same port with the rest of the recording
    with running(FakeLeapService(wave[30:60], profile="v2", port=port, speed=8)):
        got += [next(it) for _ in range(30)]
    src.close()
    assert [f.frame_id for f in got] == [f["id"] for f in wave[:60]]
    kinds = [e["type"] for e in events]
    assert kinds.count("connected") == 2 and "disconnected" in kinds
    assert src.connections == 2


def test_a_restarted_service_with_an_earlier_clock_is_followed(wave):
    first = FakeLeapService(wave[50:70], profile="v2", port=0, speed=8, after_end="silent")
    with running(first) as svc:
        port = svc.port
        src = LeapWebSocketSource(svc.url, reconnect_s=0.05)
        it = iter(src)
        got = [next(it) for _ in range(20)]
    with running(FakeLeapService(wave[:20], profile="v2", port=port, speed=8)):  # its clock is earlier
        got += [next(it) for _ in range(20)]
    src.close()
    assert [f.frame_id for f in got] == [f["id"] for f in wave[50:70] + wave[:20]]
    assert src.stats.dropped == 0


def test_loop_keeps_time_running_forward(wave):
    frames, src, _ = _take(FakeLeapService(wave, profile="v2", port=0, loop=True, speed=16), 250)
    ts = [f.timestamp_us for f in frames]
    assert len(frames) == 250 and all(b > a for a, b in zip(ts, ts[1:], strict=False))
    assert src.stats.dropped == 0
    assert frames[111].hands[0].palm_position == frames[0].hands[0].palm_position  # the second lap


def test_frames_are_paced_not_dumped(wave):
    t0 = time.monotonic()
    frames, _, _ = _take(FakeLeapService(wave[:56], profile="v2", port=0, speed=2), 56)
    span = (frames[-1].timestamp_us - frames[0].timestamp_us) / 1e6
    assert time.monotonic() - t0 >= span / 2 * 0.95  # a lower bound only: the recorded pace, not faster


def test_the_service_holds_frames_until_background_or_focus(wave):
    async def main(port: int) -> tuple[list, list]:
        async with connect(f"ws://127.0.0.1:{port}/v6.json") as ws:
            first = [json.loads(await ws.recv()), json.loads(await ws.recv())]
            with pytest.raises(TimeoutError):
                await asyncio.wait_for(ws.recv(), 0.3)  # no frame before the client says background
            await ws.send(json.dumps({"background": True}))
            return first, [json.loads(await ws.recv()) for _ in range(3)]

    with running(FakeLeapService(wave, profile="v2", port=0, speed=4)) as svc:
        head, frames = asyncio.run(main(svc.port))
    assert head[0] == {"version": 6, "serviceVersion": "2.3.1+31549"}
    assert head[1]["event"]["type"] == "deviceEvent"
    assert [f["id"] for f in frames] == [f["id"] for f in wave[:3]]


def test_wrong_path_is_404(wave):
    async def main(port: int) -> None:
        async with connect(f"ws://127.0.0.1:{port}/socket"):
            pass

    with running(FakeLeapService(wave, port=0)) as svc, pytest.raises(InvalidStatus, match="404"):
        asyncio.run(main(svc.port))


def test_protocol_v2_clients_send_heartbeats(wave):
    svc = FakeLeapService(wave, profile="v2", port=0, speed=1)
    frames, src, _ = _take(svc, 100, version=2)  # ~0.87 s of recording at its own pace
    assert src.version == 2 and svc.clients[-1].path == "/v2.json"
    assert {"heartbeat": True} in svc.clients[-1].received  # one every 0.5 s (v1/v2 services want them)
    assert all(f.hands[0].side is None for f in frames)  # a v2 frame has no v6 fields


def test_v6_clients_send_no_heartbeat(wave):
    svc = FakeLeapService(wave, profile="v2", port=0, speed=1)
    _take(svc, 100)
    assert {"heartbeat": True} not in svc.clients[-1].received


def _raw_server(handler):
    """A bare WebSocket server on loopback (for servers that are not a Leap service)."""
    import contextlib
    import threading

    from websockets.asyncio.server import serve

    @contextlib.contextmanager
    def cm():
        port: list[int] = []
        ready, stop = threading.Event(), threading.Event()

        async def main() -> None:
            async with serve(handler, "127.0.0.1", 0) as server:
                port.append(server.sockets[0].getsockname()[1])
                ready.set()
                while not stop.is_set():
                    await asyncio.sleep(0.02)

        th = threading.Thread(target=lambda: asyncio.run(main()), daemon=True)
        th.start()
        ready.wait()
        try:
            yield port[0]
        finally:
            stop.set()
            th.join(timeout=5)

    return cm()


def test_a_server_refusing_every_version_is_device_not_found():
    async def refuse(ws) -> None:
        await ws.close(1001, "no")

    with _raw_server(refuse) as port:
        events: list[dict] = []
        src = LeapWebSocketSource(f"ws://127.0.0.1:{port}", connect_timeout_s=0.5, on_event=events.append)
        with pytest.raises(DeviceNotFound, match="/v1.json"):
            next(iter(src))
    assert [e["version"] for e in events if e["type"] == "version_refused"] == [6, 5, 4, 3, 2]


def test_a_server_that_is_not_a_leap_service_is_device_not_found():
    async def chatter(ws) -> None:
        await ws.send("hello, I am a chat server")
        await ws.wait_closed()

    with _raw_server(chatter) as port:
        src = LeapWebSocketSource(f"ws://127.0.0.1:{port}", connect_timeout_s=0.5)
        with pytest.raises(DeviceNotFound, match="no Leap service"):
            next(iter(src))


def test_a_full_leapjs_url_is_understood(wave):
    with running(FakeLeapService(wave, profile="v2", port=0, speed=8)) as svc:
        src = LeapWebSocketSource(f"{svc.url}/v5.json")
        frames = list(itertools.islice(src, 3))
        src.close()
        assert svc.clients[-1].path == "/v5.json" and src.version == 5 and len(frames) == 3


def test_a_clock_jump_in_a_recording_does_not_stall_the_service(wave):
    t = wave[0]["timestamp"]
    jumpy = [wave[0], dict(wave[1], timestamp=t + 10**12), dict(wave[2], timestamp=t + 10**12 + 9000)]
    # the third frame arriving is the event: a service that waited out the 11.6 days the timestamps say
    # would never send it (and the test's timeout would end it); the pace restarts after the jump
    frames, _, _ = _take(FakeLeapService(jumpy, profile="v2", port=0, max_wait_s=0.2), 3)
    assert [f.frame_id for f in frames] == [w["id"] for w in wave[:3]]


def test_after_the_recording_the_service_sends_frames_without_hands(wave):
    """A real service keeps streaming when the hand leaves: empty frames, ids and timestamps going on, at
    the device's rate; "silent" keeps the old behaviour (the connection open, nothing sent)."""
    n = len(wave)
    frames, _, _ = _take(FakeLeapService(wave[-40:], profile="v2", port=0, speed=4), 40 + 30)
    played, after = frames[:40], frames[40:]
    assert all(f.hands for f in played) and not any(f.hands for f in after)
    ids = [f.frame_id for f in frames]
    ts = [f.timestamp_us for f in frames]
    assert ids == sorted(set(ids)) and ts == sorted(ts) and ids[40] == ids[39] + 1
    # the no-hand frames come at the recording's own rate (device time)
    rec = (wave[-1]["timestamp"] - wave[-40]["timestamp"]) / 39
    step = (ts[-1] - ts[40]) / (len(after) - 1)
    assert step == pytest.approx(rec, rel=0.1), (step, rec, n)
    assert all(f.interaction_box is not None for f in after)  # the service still describes its box

    svc = FakeLeapService(wave[-10:], profile="v2", port=0, speed=8, after_end="silent")
    with running(svc) as s:
        src = LeapWebSocketSource(s.url)
        got = list(itertools.islice(src, 10))
        time.sleep(0.5)
        assert svc.clients[-1].sent_frames == 10  # nothing after the recording
        src.close()
    assert len(got) == 10
    with pytest.raises(ValueError, match="after_end"):
        FakeLeapService(wave, after_end="loop")
