"""Who may drive: real Zenoh sessions over mutual TLS on loopback with the ACL the robot station generates.

An operator listed by certificate CN may put and query below its own key; a CA-signed peer that is not
listed gets nothing through (no sample arrives, no query is answered), cannot write under another
operator's key, and may watch the robot's state only when the robot allows watchers.
"""

from __future__ import annotations

import time

import pytest

from palmpick.remote import keys
from palmpick.remote.pki import make_pki
from palmpick.remote.zsession import TlsFiles, ZenohOptions, open_session, robot_acl
from tests._remote_helpers import free_port, wait_for

pytest.importorskip("zenoh")


@pytest.fixture(scope="module")
def pki(tmp_path_factory):
    return make_pki(tmp_path_factory.mktemp("pki"), ["r1", "op-a", "op-b", "intruder"])


def _robot(pki, port, watchers):
    opts = ZenohOptions(
        listen=(f"tls/127.0.0.1:{port}",),
        tls=TlsFiles.from_dir(pki, "r1"),
        operators=("op-a", "op-b"),
        watchers=watchers,
    )
    return open_session(opts, robot_acl("r1", opts.operators, opts.watchers))


def _peer(pki, port, who):
    return open_session(ZenohOptions(connect=(f"tls/127.0.0.1:{port}",), tls=TlsFiles.from_dir(pki, who)))


@pytest.fixture(scope="module")
def robot(pki):
    port = free_port()
    s = _robot(pki, port, watchers=True)
    got: list[tuple[str, bytes]] = []
    subs = [
        s.declare_subscriber(
            keys.all_operators("r1", "hand"), lambda x: got.append((str(x.key_expr), x.payload.to_bytes()))
        ),
        s.declare_queryable(keys.all_operators("r1", "lease"), lambda q: q.reply(q.key_expr, b"granted")),
    ]
    yield s, port, got
    del subs
    s.close()


def _try(pki, port, who, key_owner):
    peer = _peer(pki, port, who)
    try:
        time.sleep(0.4)  # the robot's declarations reach the peer
        peer.put(keys.operator_key("r1", key_owner, "hand"), who.encode())
        replies = [
            r for r in peer.get(keys.operator_key("r1", key_owner, "lease"), timeout=1.0) if r.ok is not None
        ]
        time.sleep(0.2)
        return [r.ok.payload.to_bytes() for r in replies]
    finally:
        peer.close()


def test_listed_operator_puts_and_queries_below_its_own_key(pki, robot):
    _, port, got = robot
    assert _try(pki, port, "op-a", "op-a") == [b"granted"]
    assert wait_for(lambda: ("palmpick/robot/r1/op/op-a/hand", b"op-a") in got, 2.0)


def test_unlisted_peer_gets_nothing_through(pki, robot):
    _, port, got = robot
    n = len(got)
    assert _try(pki, port, "intruder", "intruder") == []  # the query is dropped: no answer at all
    assert len(got) == n and not any(p == b"intruder" for _, p in got)


def test_an_operator_cannot_speak_for_another(pki, robot):
    _, port, got = robot
    assert _try(pki, port, "op-b", "op-a") == []
    assert not any(p == b"op-b" for _, p in got)


@pytest.mark.parametrize("watchers", [True, False])
def test_watchers_see_state_only_when_allowed(pki, watchers):
    port = free_port()
    r = _robot(pki, port, watchers)
    try:
        w = _peer(pki, port, "intruder")
        seen: list[bytes] = []
        sub = w.declare_subscriber(keys.all_state("r1"), lambda x: seen.append(x.payload.to_bytes()))
        time.sleep(0.5)
        for _ in range(5):
            r.put(keys.state("r1", "mode"), b"ready")
            time.sleep(0.05)
        time.sleep(0.3)
        assert (len(seen) > 0) is watchers
        del sub
        w.close()
    finally:
        r.close()


def test_a_peer_without_a_certificate_of_the_ca_cannot_connect(pki, tmp_path):
    other = make_pki(tmp_path / "other", ["op-a"])  # same CN, another CA
    port = free_port()
    r = _robot(pki, port, watchers=True)
    try:
        got = []
        sub = r.declare_subscriber(keys.all_operators("r1", "hand"), lambda x: got.append(1))
        p = _peer(other, port, "op-a")
        time.sleep(0.5)
        p.put(keys.operator_key("r1", "op-a", "hand"), b"x")
        time.sleep(0.3)
        assert got == [] and list(p.info.peers_zid()) == []
        p.close()
        del sub
    finally:
        r.close()
