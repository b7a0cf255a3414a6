"""Stale or reordered hand data is dropped, never acted on (docs/remote.md, "Stale and reordered hand data").

Per stream (one operator session's hand messages) the gate keeps the highest sequence number seen and
the device timestamp of that message. A message is accepted only if
- it comes from the session the lease was granted to (a restarted operator must take the lease again);
- its sequence number is higher than every one accepted before (a late or repeated one is dropped);
- its device timestamp does not go back;
- it is not stale: its one-way age is within `max_age_ms`.

The one-way age on two machines needs their clocks; NTP keeps LAN hosts within a few ms but a laptop in a
field may be seconds off. So the gate measures age relative to the best delay it has seen in this stream:
age = (t_recv - t_sent) - min over the stream of (t_recv - t_sent). The minimum is the link's base delay
plus the clock offset; what exceeds it is queueing, i.e. staleness. On one host (loopback) it is the true age
within the base delay. A sender whose clock jumps shows up as stale (dropped) until the stream is reset.
With `synced_clocks` (hosts under NTP/PTP, or one host) the age is the plain t_recv - t_sent, which also
catches a first message that is already late.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from palmpick.remote.messages import Envelope


@dataclass
class DropCounts:
    accepted: int = 0
    reordered: int = 0  # seq not above the last accepted (late or repeated)
    stale: int = 0
    time_back: int = 0  # device timestamp went back
    wrong_session: int = 0

    def as_dict(self) -> dict[str, int]:
        return dict(self.__dict__)


@dataclass
class StreamGate:
    max_age_ms: float
    synced_clocks: bool = False
    session: str | None = None
    last_seq: int = 0
    last_t_dev_us: int | None = None
    base_delay_ns: int | None = None
    counts: DropCounts = field(default_factory=DropCounts)

    def reset(self, session: str | None) -> None:
        """A new lease: accept this session from its next message on."""
        self.session = session
        self.last_seq = 0
        self.last_t_dev_us = None
        self.base_delay_ns = None

    def check(self, env: Envelope, t_dev_us: int, recv_ns: int) -> str | None:
        """None to accept (and record) the message, or the reason it is dropped."""
        if self.session is None or env.session != self.session:
            self.counts.wrong_session += 1
            return "wrong_session"
        if env.seq <= self.last_seq:
            self.counts.reordered += 1
            return "reordered"
        if self.last_t_dev_us is not None and t_dev_us < self.last_t_dev_us:
            self.counts.time_back += 1
            return "time_back"
        delay = recv_ns - env.t_ns
        if self.synced_clocks:
            self.base_delay_ns = 0
        elif self.base_delay_ns is None or delay < self.base_delay_ns:
            self.base_delay_ns = delay
        if (delay - self.base_delay_ns) / 1e6 > self.max_age_ms:
            self.counts.stale += 1
            # a stale message still advances the sequence: an older one arriving after it is older still
            self.last_seq = env.seq
            return "stale"
        self.last_seq = env.seq
        self.last_t_dev_us = t_dev_us
        self.counts.accepted += 1
        return None
