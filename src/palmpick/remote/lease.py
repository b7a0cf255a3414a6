"""One operator per robot at a time (docs/remote.md, Messages: `lease`): a lease another operator cannot
take while held.

The holder renews it (every ttl/3 by default); it ends when the holder releases it (on exit), when it is
not renewed within its ttl (a crashed or cut-off operator), or when the holder's Zenoh liveliness token
disappears (the robot station calls `drop`). The table is pure logic driven by the caller's clock, so its
rules are tested without a network.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class LeaseReply:
    granted: bool
    holder: str | None
    expires_in_s: float | None
    reason: str | None  # None when granted; "held_by_other", "not_holder", "not_allowed", "bad_request"

    def as_dict(self) -> dict:
        return {
            "granted": self.granted,
            "holder": self.holder,
            "expires_in_s": self.expires_in_s,
            "reason": self.reason,
        }


class LeaseTable:
    def __init__(self, ttl_s: float, allowed: frozenset[str] | None = None) -> None:
        if not ttl_s > 0:
            raise ValueError(f"lease ttl must be > 0 s, got {ttl_s!r}")
        self.ttl_s = float(ttl_s)
        self.allowed = allowed  # None: whoever the access control let through
        self.holder: str | None = None
        self.session: str | None = None
        self._expires: float = float("-inf")
        self._unreported: str | None = None

    def _expire(self, now: float) -> str | None:
        """Drop an expired lease; returns the operator that lost it."""
        if self.holder is not None and now >= self._expires:
            lost, self.holder, self.session = self.holder, None, None
            self._unreported = lost
            return lost
        return None

    def current(self, now: float) -> str | None:
        self._expire(now)
        return self.holder

    def acquire(self, operator: str, session: str, now: float) -> LeaseReply:
        self._expire(now)
        if self.allowed is not None and operator not in self.allowed:
            return LeaseReply(False, self.holder, None, "not_allowed")
        if self.holder is not None and self.holder != operator:
            return LeaseReply(False, self.holder, self._expires - now, "held_by_other")
        self.holder, self.session = operator, session
        self._expires = now + self.ttl_s
        return LeaseReply(True, operator, self.ttl_s, None)

    def renew(self, operator: str, session: str, now: float) -> LeaseReply:
        self._expire(now)
        if self.holder != operator or self.session != session:
            return LeaseReply(False, self.holder, None, "not_holder")
        self._expires = now + self.ttl_s
        return LeaseReply(True, operator, self.ttl_s, None)

    def release(self, operator: str, session: str, now: float) -> LeaseReply:
        self._expire(now)
        if self.holder != operator or self.session != session:
            return LeaseReply(False, self.holder, None, "not_holder")
        self.holder, self.session = None, None
        return LeaseReply(True, None, None, None)

    def drop(self, operator: str) -> bool:
        """The holder vanished (liveliness lost): end its lease now. True if it held one."""
        if self.holder == operator:
            self.holder, self.session = None, None
            return True
        return False

    def tick(self, now: float) -> str | None:
        """Call periodically: the operator whose lease expired since the last tick (whoever noticed it)."""
        self._expire(now)
        lost, self._unreported = self._unreported, None
        return lost

    def holds(self, operator: str, session: str, now: float) -> bool:
        self._expire(now)
        return self.holder == operator and self.session == session
