"""Who may drive: real Zenoh sessions over mutual TLS on loopback with the ACL the robot station generates.

An operator listed by certificate CN may put and query below its own key; a CA-signed peer that is not
listed gets nothing through (no sample arrives, no query reaches the robot), cannot write under another
operator's key, and may watch the robot's state only when the robot allows watchers. A peer whose
certificate is expired, signed by another CA, or (seen from the operator) names another host, and a plain
tcp peer at the TLS listener, never get a session at all.

A refusal is decided by an event, never by a pause long enough to hope: a message a peer sends after the
refused one on the same link (Zenoh keeps one link's messages in order), or the robot seeing that peer's
link close, which it reads after every message sent on it before. And each refusal is a refusal by the
robot: the peer first learns the robot's subscriber (its publisher matches), so a message it sends does go
out and is dropped at the robot's door, not left unsent.
"""

from __future__ import annotations

import pytest

from palmpick.remote import keys
from palmpick.remote.pki import make_pki
from palmpick.remote.zsession import TlsFiles, ZenohOptions, open_session, robot_acl
from tests._remote_helpers import expired_cert, free_port, try_connect, wait_for
from tests.conftest import need_extra

need_extra("zenoh")


@pytest.fixture(scope="module")
def pki(tmp_path_factory):
    return make_pki(tmp_path_factory.mktemp("pki"), ["r1", "op-a", "op-b", "intruder"])


def _robot(pki, port, watchers, host="127.0.0.1", station="r1"):
    opts = ZenohOptions(
        listen=(f"tls/{host}:{port}",),
        tls=TlsFiles.from_dir(pki, station),
        operators=("op-a", "op-b"),
        watchers=watchers,
    )
    return open_session(opts, robot_acl("r1", opts.operators, opts.watchers))


def _peer(pki, port, who):
    return open_session(ZenohOptions(connect=(f"tls/127.0.0.1:{port}",), tls=TlsFiles.from_dir(pki, who)))


class Robot:
    """The robot's session with what reached its palmpick code: hand samples and lease queries."""

    def __init__(self, session):
        self.s = session
        self.samples: list[tuple[str, bytes]] = []
        self.queries: list[tuple[str, bytes]] = []
        self._decl = [
            session.declare_subscriber(
                keys.all_operators("r1", "hand"),
                lambda x: self.samples.append((str(x.key_expr), x.payload.to_bytes())),
            ),
            session.declare_queryable(keys.all_operators("r1", "lease"), self._on_query),
        ]

    def _on_query(self, q) -> None:
        self.queries.append((str(q.key_expr), q.payload.to_bytes() if q.payload is not None else b""))
        q.reply(q.key_expr, b"granted")

    def peers(self) -> set[str]:
        return {str(z) for z in self.s.info.peers_zid()}

    def saw_close(self, peer) -> None:
        """Close `peer` and return once the robot has seen its link close (so read all it sent before)."""
        zid = str(peer.zid())
        assert zid in self.peers()
        peer.close()
        assert wait_for(lambda: zid not in self.peers(), 10.0), "the robot never saw the peer leave"


@pytest.fixture(scope="module")
def robot(pki):
    port = free_port()
    r = Robot(_robot(pki, port, watchers=True))
    yield r, port
    r.s.close()


_KEEP: list = []  # a publisher or querier dropped is undeclared (and its query cancelled): keep them


def _send(peer, who, owner):
    """Put a hand sample and ask for a lease below `owner`'s key, once the robot's declarations reached the
    peer (its publisher and querier match): what it sends then leaves the peer for the robot."""
    pub = peer.declare_publisher(keys.operator_key("r1", owner, "hand"))
    qr = peer.declare_querier(keys.operator_key("r1", owner, "lease"))
    assert wait_for(lambda: pub.matching_status.matching and qr.matching_status.matching, 10.0)
    _KEEP.extend((pub, qr))
    replies: list[bytes] = []
    pub.put(who.encode())
    qr.get(
        lambda r: replies.append(r.ok.payload.to_bytes()) if r.ok is not None else None, payload=who.encode()
    )
    return replies


def test_listed_operator_puts_and_queries_below_its_own_key(pki, robot):
    r, port = robot
    peer = _peer(pki, port, "op-a")
    replies = _send(peer, "op-a", "op-a")
    assert wait_for(lambda: replies, 10.0) == [b"granted"]  # the answer: the query reached the robot
    assert ("palmpick/robot/r1/op/op-a/hand", b"op-a") in r.samples
    r.saw_close(peer)


def test_unlisted_peer_gets_nothing_through(pki, robot):
    r, port = robot
    n_samples, n_queries = len(r.samples), len(r.queries)
    peer = _peer(pki, port, "intruder")
    replies = _send(peer, "intruder", "intruder")
    r.saw_close(peer)  # the robot has read everything the intruder sent
    assert r.samples[n_samples:] == [] and r.queries[n_queries:] == [] and replies == []


def test_an_operator_cannot_speak_for_another(pki, robot):
    r, port = robot
    n_samples, n_queries = len(r.samples), len(r.queries)
    peer = _peer(pki, port, "op-b")
    wrong = _send(peer, "op-b", "op-a")
    mine = _send(peer, "op-b", "op-b")  # then, on the same link, below its own key
    assert wait_for(lambda: mine, 10.0) == [b"granted"]
    # op-b's own sample and query came after the ones under op-a's key: those were dropped, not late
    assert r.samples[n_samples:] == [("palmpick/robot/r1/op/op-b/hand", b"op-b")]
    assert r.queries[n_queries:] == [("palmpick/robot/r1/op/op-b/lease", b"op-b")] and wrong == []
    r.saw_close(peer)


@pytest.mark.parametrize("watchers", [True, False])
def test_watchers_see_state_only_when_allowed(pki, watchers):
    port = free_port()
    r = Robot(_robot(pki, port, watchers))
    try:
        pub = r.s.declare_publisher(keys.state("r1", "mode"))
        matched: list[bool] = []
        listener = pub.declare_matching_listener(lambda m: matched.append(m.matching))
        w = _peer(pki, port, "intruder")
        seen: list[bytes] = []
        sub = w.declare_subscriber(keys.all_state("r1"), lambda x: seen.append(x.payload.to_bytes()))
        if watchers:
            # the watcher's subscription reached the robot: what it publishes now goes to the watcher
            assert wait_for(lambda: pub.matching_status.matching, 10.0)
            pub.put(b"ready")
            assert wait_for(lambda: seen, 10.0) == [b"ready"]
            r.saw_close(w)
        else:
            r.saw_close(w)  # the robot read the subscription, and refused it: nothing ever matched
            pub.put(b"ready")
            assert True not in matched and seen == []
        del sub, listener
    finally:
        r.s.close()


# -- sessions that must never open -------------------------------------------------------------------------
# try_connect makes one attempt and returns Zenoh's reason for failing (None if a session opened): the
# refusal itself, said by the side that refused.


def test_a_peer_with_a_certificate_of_another_ca_is_refused(pki, tmp_path):
    other = make_pki(tmp_path / "other", ["op-a"])  # same CN, another CA
    port = free_port()
    r = Robot(_robot(pki, port, watchers=True))
    try:
        assert try_connect(port, TlsFiles.from_dir(pki, "op-a")) is None  # the control: a good one opens
        why = try_connect(port, TlsFiles.from_dir(other, "op-a"))
        assert why is not None and "invalid peer certificate" in why and "BadSignature" in why, why
        # the same, trusting the robot's CA: now the robot is the one that refuses (mutual TLS), its alert
        why = try_connect(port, TlsFiles(pki / "ca.pem", other / "op-a.pem", other / "op-a.key"))
        assert why is not None and "received fatal alert: DecryptError" in why, why  # its signature fails
        assert r.samples == []
    finally:
        r.s.close()


def test_an_expired_certificate_is_refused_on_both_sides(pki, tmp_path):
    port = free_port()
    r = Robot(_robot(pki, port, watchers=True))
    try:
        old_op = expired_cert(pki, "op-a", tmp_path)  # signed by the right CA, expired in 2020
        why = try_connect(port, TlsFiles(pki / "ca.pem", *old_op))
        assert why is not None and "CertificateExpired" in why, why  # the robot's alert, received
    finally:
        r.s.close()
    # the robot's certificate expired: the operator refuses it
    old_robot = expired_cert(pki, "r1", tmp_path)
    port = free_port()
    opts = ZenohOptions(listen=(f"tls/127.0.0.1:{port}",), tls=TlsFiles(pki / "ca.pem", *old_robot))
    r = open_session(opts)
    try:
        why = try_connect(port, TlsFiles.from_dir(pki, "op-a"))
        assert why is not None and "invalid peer certificate: certificate expired" in why, why
    finally:
        r.close()


def test_a_robot_whose_certificate_names_another_host_is_refused(pki):
    """The operator dials 127.0.0.2 (loopback too); r1's certificate names 127.0.0.1 and localhost only."""
    port = free_port()
    r = _robot(pki, port, watchers=True, host="127.0.0.2")
    try:
        why = try_connect(port, TlsFiles.from_dir(pki, "op-a"), host="127.0.0.2")
        assert why is not None and 'certificate not valid for name "127.0.0.2"' in why, why
        # the same certificate chain, name check off (TlsFiles.verify_name=False): it opens
        assert try_connect(port, TlsFiles.from_dir(pki, "op-a", verify_name=False), host="127.0.0.2") is None
    finally:
        r.close()
    named = make_pki(pki, ["r1-far"], ips=("127.0.0.2",))  # a certificate that names the address: opens
    port = free_port()
    r = _robot(named, port, watchers=True, host="127.0.0.2", station="r1-far")
    try:
        assert try_connect(port, TlsFiles.from_dir(pki, "op-a"), host="127.0.0.2") is None
    finally:
        r.close()


def test_plain_tcp_at_the_tls_listener_is_refused(pki):
    port = free_port()
    r = Robot(_robot(pki, port, watchers=True))
    try:
        why = try_connect(port, None)
        assert why is not None and "early eof" in why, why  # the robot hung up on the plain-text hello
        assert r.peers() == set() and r.samples == []
    finally:
        r.s.close()
