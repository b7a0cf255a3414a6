"""The serial link's corner cases against the firmware emulator over a real pty: the sequence number's wrap,
a late reply to an older line, and a pick start that must not be resent once the board's one-line cache
holds another reply (docs/protocol.md, "At most once")."""

from __future__ import annotations

import pytest

from palmpick.link.codec import Refused, encode
from palmpick.link.transport import LinkLost, SerialLink
from palmpick.robots.lower import open_lower
from tests.lower_fixtures import emulator, executed, quick_cfg  # noqa: F401


@pytest.fixture
def robot(emulator, quick_cfg):  # noqa: F811
    r = open_lower(emulator.port, quick_cfg)
    r.connect()
    yield r
    r.close()


def test_next_seq_wraps_from_65535_to_1_never_0():
    link = SerialLink("/dev/null-not-opened")
    link.skip_to(65533)
    assert [link.next_seq() for _ in range(4)] == [65534, 65535, 1, 2]


def test_commands_across_the_wrap_run_once_each(emulator, robot):  # noqa: F811
    """65535 and then 1: the board answers each with its own seq and runs both (1 is not mistaken for a
    retransmission of anything, 0 is never used)."""
    link = robot.link
    link.skip_to(65534)
    targets = [(1000, 1000, -1000, 1000), (1200, 1000, -1000, 1000)]
    replies = [link.request("c", (*t, 3000)) for t in targets]
    assert [r.seq for r in replies] == [65535, 1]
    controls = [ln.split("*")[0] for ln in executed(emulator) if ln.startswith("c ")]
    assert controls == ["c 65535 1000 1000 -1000 1000 3000", "c 1 1200 1000 -1000 1000 3000"]
    assert [s[2] for s in emulator.stats()["servos"]][0] == 2048 + round(12 * 4096 / 360)  # the second ran


def test_a_late_reply_to_an_older_line_is_discarded(emulator, robot):  # noqa: F811
    link = robot.link
    before = link.stats.stale_replies
    old = link.next_seq()
    link.send_line(encode("s", old))  # its reply is still on its way when the next request goes out
    reply = link.request("v")
    assert reply.seq == old + 1 and reply.extras["proto"] == "1"  # the answer to 'v', not the status
    assert link.stats.stale_replies == before + 1


def test_a_pick_start_is_not_resent_after_another_line(emulator, robot):  # noqa: F811
    """'d' answered, then a 'c' (refused busy: the board caches that refusal in place of the 'd''s reply),
    then the same 'd' line again, as a retry would send it: the board would take it for a new pick. The link
    does not send it, neither while the pick runs nor after it has ended; one pick runs."""
    link = robot.link
    seq = link.next_seq()
    d_line = encode("d", seq)
    assert link.request_line(seq, d_line).kind == "A"
    with pytest.raises(Refused, match="busy"):
        link.request("c", (0, 0, 0, 0, 3000))
    with pytest.raises(LinkLost, match="not resent"):
        link.request_line(seq, d_line)
    report = robot.wait_pick(timeout_s=20.0)
    assert (report.seq, report.code) == (seq, "done")
    with pytest.raises(LinkLost, match="not resent"):
        link.request_line(seq, d_line)
    assert [ln for ln in executed(emulator) if ln.startswith("d ")] == [d_line.decode().rstrip("\n")]
    assert robot.state().picks_done == 1


def test_a_pick_start_is_resent_while_the_board_holds_its_reply(emulator, robot):  # noqa: F811
    """The same line again with only a status in between ('s' is never cached): the board answers from its
    cache, byte for byte the first reply, and runs nothing."""
    link = robot.link
    seq = link.next_seq()
    d_line = encode("d", seq)
    first = link.request_line(seq, d_line)
    link.request("s")
    again = link.request_line(seq, d_line)
    assert again.raw == first.raw
    assert len([ln for ln in executed(emulator) if ln.startswith("d ")]) == 1
    assert robot.wait_pick(timeout_s=20.0).code == "done"
    assert robot.state().picks_done == 1
