"""The robot station's rules, without a network: freshness, the lease, the watchdog, the config, the ACL."""

from __future__ import annotations

import pytest

from palmpick.errors import ConfigError
from palmpick.remote.config import RemoteConfig
from palmpick.remote.freshness import StreamGate
from palmpick.remote.lease import LeaseTable
from palmpick.remote.messages import Envelope
from palmpick.remote.watchdog import HoldWatchdog
from palmpick.remote.zsession import ZenohOptions, robot_acl

MS = 1_000_000  # ns


def env(seq: int, t_ns: int, session: str = "s1") -> Envelope:
    return Envelope("hand", "op-a", session, seq, t_ns, {})


def test_gate_accepts_in_order_and_drops_reordered_repeated_and_foreign():
    g = StreamGate(max_age_ms=100)
    g.reset("s1")
    assert g.check(env(1, 0), 10, 1 * MS) is None
    assert g.check(env(3, 2 * MS), 30, 3 * MS) is None
    assert g.check(env(2, 1 * MS), 20, 4 * MS) == "reordered"  # late: seq 3 was already acted on
    assert g.check(env(3, 2 * MS), 30, 4 * MS) == "reordered"  # repeated
    assert g.check(env(4, 3 * MS, "other"), 40, 4 * MS) == "wrong_session"
    assert g.check(env(5, 4 * MS), 25, 5 * MS) == "time_back"  # device time went back
    assert g.counts.as_dict() == {
        "accepted": 2,
        "reordered": 2,
        "stale": 0,
        "time_back": 1,
        "wrong_session": 1,
    }


def test_gate_measures_age_against_the_best_delay_so_clock_offset_does_not_matter():
    g = StreamGate(max_age_ms=100)
    g.reset("s1")
    offset = 5_000 * MS  # the operator's clock is 5 s behind: every delay looks like 5 s
    for i in range(1, 6):
        assert g.check(env(i, i * 10 * MS), i, i * 10 * MS + offset + 1 * MS) is None
    # a message that waited 150 ms more than the link's best is stale, and dropped
    assert g.check(env(6, 60 * MS), 6, 60 * MS + offset + 151 * MS) == "stale"
    # and an older one arriving after it is dropped as reordered, not acted on
    assert g.check(env(5, 50 * MS), 5, 62 * MS + offset) == "reordered"
    assert g.check(env(7, 70 * MS), 7, 70 * MS + offset + 2 * MS) is None


def test_gate_with_synced_clocks_catches_a_first_message_that_is_already_old():
    g = StreamGate(max_age_ms=100, synced_clocks=True)
    g.reset("s1")
    assert g.check(env(1, 0), 1, 250 * MS) == "stale"
    assert g.check(env(2, 300 * MS), 2, 301 * MS) is None


def test_gate_without_a_lease_session_accepts_nothing():
    g = StreamGate(max_age_ms=100)
    assert g.check(env(1, 0), 1, 0) == "wrong_session"


def test_lease_one_operator_at_a_time_until_release_or_expiry():
    t = LeaseTable(ttl_s=2.0)
    assert t.acquire("op-a", "sa", 0.0).granted
    rep = t.acquire("op-b", "sb", 1.0)
    assert (rep.granted, rep.reason, rep.holder) == (False, "held_by_other", "op-a")
    assert rep.expires_in_s == pytest.approx(1.0)
    assert t.renew("op-a", "sa", 1.5).granted  # now good until 3.5
    assert not t.acquire("op-b", "sb", 3.0).granted
    assert t.release("op-b", "sb", 3.0).reason == "not_holder"  # only the holder releases
    assert t.tick(3.4) is None
    assert t.tick(3.5) == "op-a"  # expired: not renewed within its ttl
    assert t.acquire("op-b", "sb", 3.6).granted
    assert t.release("op-b", "sb", 4.0).granted and t.current(4.0) is None


def test_lease_a_restarted_operator_takes_it_again_and_its_old_session_is_dead():
    t = LeaseTable(ttl_s=2.0)
    t.acquire("op-a", "old", 0.0)
    assert t.acquire("op-a", "new", 0.5).granted
    assert t.renew("op-a", "old", 0.6).reason == "not_holder"
    assert t.holds("op-a", "new", 0.6) and not t.holds("op-a", "old", 0.6)


def test_lease_drop_on_liveliness_loss_and_allowed_list():
    t = LeaseTable(ttl_s=2.0, allowed=frozenset({"op-a"}))
    assert t.acquire("op-x", "s", 0.0).reason == "not_allowed"
    t.acquire("op-a", "s", 0.0)
    assert not t.drop("op-x") and t.drop("op-a") and t.current(0.1) is None
    with pytest.raises(ValueError):
        LeaseTable(ttl_s=0)


def test_watchdog_trips_once_at_the_timeout_and_latches_until_rearmed():
    w = HoldWatchdog(timeout_s=0.1)
    assert w.check(10.0) is None  # nothing streamed yet: nothing to watch
    assert w.feed(10.0)
    assert w.check(10.099) is None
    assert w.check(10.1) == pytest.approx(0.1)
    assert w.check(10.2) is None  # once
    assert not w.feed(10.25)  # latched: a stream that flickers back is not acted on
    w.disarm()
    assert w.feed(11.0) and w.check(11.05) is None and w.trips == 1


def test_remote_config_defaults_hold_within_the_issue_bound_and_errors_name_the_field():
    c = RemoteConfig()
    assert c.hold_bound_ms <= 150.0
    with pytest.raises(ConfigError, match="remote.tick_ms"):
        RemoteConfig(silence_timeout_ms=50, tick_ms=60)
    with pytest.raises(ConfigError, match="remote"):
        RemoteConfig.from_dict({"silence_timeout": 1})
    with pytest.raises(ConfigError, match="remote.camera_size"):
        RemoteConfig.from_dict({"camera_size": [10]})
    assert RemoteConfig.from_dict({"camera_size": [60, 80]}).camera_size == (60, 80)


def test_acl_lets_each_operator_write_only_below_its_own_key():
    acl = robot_acl("r1", ("op-a", "op-b"), watchers=False)
    assert acl["enabled"] and acl["default_permission"] == "deny"
    rules = {r["id"]: r for r in acl["rules"]}
    assert rules["drive-op-a"]["key_exprs"] == ["palmpick/robot/r1/op/op-a/**"]
    assert "put" in rules["drive-op-a"]["messages"] and rules["drive-op-a"]["flows"] == ["ingress"]
    subjects = {s["id"]: s for s in acl["subjects"]}
    assert subjects["operator-op-a"] == {"id": "operator-op-a", "cert_common_names": ["op-a"]}
    assert not any("cert_common_names" not in s for s in acl["subjects"])  # nobody else matches
    watch = robot_acl("r1", ("op-a",), watchers=True)
    anyone = [s for s in watch["subjects"] if "cert_common_names" not in s]
    assert len(anyone) == 1
    pol = [p for p in watch["policies"] if anyone[0]["id"] in p["subjects"]][0]
    assert not any(r.startswith("drive") for r in pol["rules"])  # watchers never drive


def test_zenoh_options_refuse_unsafe_combinations():
    with pytest.raises(ConfigError, match="TLS"):
        ZenohOptions(listen=("tcp/127.0.0.1:7447",), operators=("op-a",))
    with pytest.raises(ConfigError, match="endpoint"):
        ZenohOptions(listen=("127.0.0.1:7447",))
    assert ZenohOptions(listen=("tcp/127.0.0.1:1",)).loopback_only
    assert not ZenohOptions(listen=("tcp/0.0.0.0:1",)).loopback_only


def test_lease_expiry_noticed_by_any_call_is_still_reported_by_tick():
    t = LeaseTable(ttl_s=1.0)
    t.acquire("op-a", "s", 0.0)
    assert t.acquire("op-b", "sb", 1.5).granted  # this call found op-a's lease expired
    assert t.tick(1.6) == "op-a"  # and the station still hears of it (to hold and say why)
    assert t.tick(1.7) is None


def test_the_robot_config_carries_a_checked_remote_section(config):
    from palmpick.config import RobotConfig

    assert config.remote == RemoteConfig()
    bad = dict(config.raw, remote={"silence_timeout_ms": 5000.0, "lease_ttl_s": -1})
    with pytest.raises(ConfigError, match="remote.lease_ttl_s"):
        RobotConfig.from_dict(bad)
