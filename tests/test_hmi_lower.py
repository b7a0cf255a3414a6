"""The interface on the lower computer (the firmware emulator on a real pty): the line protocol's traffic
shows in the page's sent/received areas (paper 2.8.3) and lands in the session."""

from __future__ import annotations

from pathlib import Path

from palmpick.hmi.live import start_live
from palmpick.hmi.server import ServeOptions
from palmpick.record.mcap_reader import read_session
from tests._wait import until as _until
from tests.lower_fixtures import emulator, quick_cfg  # noqa: F401


def _seq(line: str) -> str:
    """The sequence number of a link line: 'c 3661 0 0 -50 0 6000*E9E8' -> '3661' (the CRC follows '*')."""
    parts = line.split("*")[0].split()
    return parts[1] if len(parts) > 1 else ""


def _is_motion(tx, seq: str) -> bool:
    return any(_seq(e.payload["line"]) == seq and e.payload["line"].startswith("c ") for e in tx)


def test_serial_traffic_is_shown_and_recorded(emulator, quick_cfg, tmp_path: Path) -> None:  # noqa: F811
    session = tmp_path / "lower.mcap"
    live = start_live(
        quick_cfg, f"serial:{emulator.port}", "dragged", ServeOptions(port=0, camera_hz=0), session
    )
    try:
        assert live.interface.extras.robot.name == f"lower computer on {emulator.port}"
        assert live.loop.stop_cause == "board stopped at connect"  # the board boots stopped
        live.interface.control.reset()  # the operator's Reset, then zero mode streams 'c' lines
        live.interface.control.set_mode("zero")
        assert _until(lambda: len(live.interface.state.view().rx) >= 5)
        view = live.interface.state.view()
        # what the host sent and what the board answered, in order, as lines of the link protocol
        assert view.tx and view.rx and all(line and "\n" not in line for _, line in view.tx + view.rx)
        # "c": the paper's motion-control message (Fig. 11); every "A <seq>" reply answers a line we sent
        assert any(line.startswith("c ") for _, line in view.tx)
        sent = {_seq(line) for _, line in view.tx}
        assert {_seq(line) for _, line in view.rx if line.startswith("A ")} <= sent | {
            _seq(line) for _, line in live.interface.state.view().tx
        }
        # the page's "Data sent / received" areas show them (refreshed at 10 Hz)
        assert _until(lambda: live.interface.tx_md.content.startswith("```"))
        assert _until(lambda: live.interface.rx_md.content.startswith("```"))
    finally:
        live.close(park=False)
    s = read_session(session)
    tx, rx = s.topic("serial/tx"), s.topic("serial/rx")
    assert len(tx) >= 5 and len(rx) >= 5
    # the session holds the whole conversation from the host's first line, each reply after its request
    # (the board may announce itself with a boot line "B 0 ..." before the host says anything)
    assert tx[0].payload["line"].split()[0] == "v"
    assert all(e.payload["line"].startswith("B ") for e in rx if e.log_time_ns < tx[0].log_time_ns)
    replies = {_seq(e.payload["line"]): e.log_time_ns for e in rx if e.payload["line"].startswith("A ")}
    requests = {_seq(e.payload["line"]): e.log_time_ns for e in tx}
    assert replies and all(seq in requests and requests[seq] <= t for seq, t in replies.items())
    assert s.metadata["robot"] == f"serial:{emulator.port}"
    # and Table 4's response time comes from those pairs: the emulator answers in a few ms
    from palmpick.record.table4 import table4

    live_acks = [(replies[q] - requests[q]) / 1e6 for q in replies if q in requests and _is_motion(tx, q)]
    assert live_acks and all(0 < a < 500 for a in live_acks)
    assert table4(s).rows == ()  # no pick in this session: no row, and no invented one
