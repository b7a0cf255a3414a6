"""Zenoh sessions for the two stations: explicit endpoints, no multicast scouting unless asked, mutual
TLS, and on the robot station an access-control list generated from the configured operators.

Who may drive (docs/remote.md, "Who may drive"): with TLS every peer shows a certificate signed by the site's CA; its
common name (CN) is its id. The robot's ACL (default deny) lets operator <cn> put and query only below
`palmpick/robot/<robot>/op/<cn>/`, so no operator can speak for another, and a peer whose CN is not listed
can at most subscribe to the robot's state and camera (`watchers = True`) or nothing at all.
Zenoh enforces this in the robot's session, before any palmpick code sees a message.
"""

from __future__ import annotations

import ipaddress
import json
import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from palmpick.errors import ConfigError
from palmpick.remote import keys

log = logging.getLogger(__name__)

MODES = ("peer", "client", "router")


@dataclass(frozen=True)
class TlsFiles:
    """The CA that signs every station, and this station's key and certificate (PEM)."""

    ca: Path
    cert: Path
    key: Path
    verify_name: bool = True  # check the robot's certificate names the address dialled (SAN)

    def __post_init__(self) -> None:
        for name in ("ca", "cert", "key"):
            p = Path(getattr(self, name))
            if not p.is_file():
                raise ConfigError(f"tls.{name}", f"no such file: {p}")

    @classmethod
    def from_dir(cls, d: str | Path, station: str, verify_name: bool = True) -> TlsFiles:
        d = Path(d)
        return cls(d / "ca.pem", d / f"{station}.pem", d / f"{station}.key", verify_name)


@dataclass(frozen=True)
class ZenohOptions:
    mode: str = "peer"
    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    multicast_scouting: bool = False  # LAN discovery: off unless asked (tests and sites use endpoints)
    tls: TlsFiles | None = None
    operators: tuple[str, ...] = ()  # robot station: the certificate CNs allowed to drive
    watchers: bool = False  # robot station: may an unlisted (CA-signed) peer watch state and camera?
    extra: dict[str, Any] = field(default_factory=dict)  # further Zenoh config keys, json5 path -> value

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ConfigError("zenoh.mode", f"must be one of {MODES}, got {self.mode!r}")
        for what in ("listen", "connect"):
            for ep in getattr(self, what):
                _check_endpoint(ep, f"zenoh.{what}")
                if ep.startswith("tls/") and self.tls is None:
                    raise ConfigError(f"zenoh.{what}", f"{ep} needs TLS files (--tls-dir)")
                if self.tls is not None and not ep.startswith(("tls/", "quic/")):
                    raise ConfigError(
                        f"zenoh.{what}", f"{ep}: with TLS configured, endpoints must be tls/..."
                    )
        for op in self.operators:
            keys.check_name(op, "operator id")
        if self.operators and self.tls is None:
            raise ConfigError(
                "zenoh.operators", "naming operators needs TLS: the ACL matches certificate CNs"
            )

    @property
    def loopback_only(self) -> bool:
        return all(_is_loopback(ep) for ep in self.listen + self.connect) and not self.multicast_scouting


def _check_endpoint(ep: str, what: str) -> None:
    proto, _, addr = ep.partition("/")
    if proto not in ("tcp", "tls", "udp", "quic", "unixsock-stream") or not addr:
        raise ConfigError(what, f"{ep!r} is not a Zenoh endpoint like tcp/127.0.0.1:7447")


def _is_loopback(ep: str) -> bool:
    proto, _, addr = ep.partition("/")
    if proto == "unixsock-stream":
        return True
    host = addr.rsplit(":", 1)[0].strip("[]")
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def config_dict(opts: ZenohOptions, acl: dict[str, Any] | None = None) -> dict[str, Any]:
    """The Zenoh configuration as json5 path -> value (inspectable; `open_session` applies it)."""
    c: dict[str, Any] = {
        "mode": opts.mode,
        "listen/endpoints": list(opts.listen),
        "connect/endpoints": list(opts.connect),
        "scouting/multicast/enabled": opts.multicast_scouting,
        # gossip would tell peers about each other and open links we did not configure; the ACL's reach
        # depends on the topology (Zenoh ACL guidelines), so keep it explicit unless LAN discovery is on
        "scouting/gossip/enabled": opts.multicast_scouting,
    }
    if opts.tls is not None:
        t = opts.tls
        c["transport/link/tls"] = {
            "root_ca_certificate": str(t.ca),
            "listen_certificate": str(t.cert),
            "listen_private_key": str(t.key),
            "connect_certificate": str(t.cert),
            "connect_private_key": str(t.key),
            "enable_mtls": True,
            "verify_name_on_connect": t.verify_name,
        }
    if acl is not None:
        c["access_control"] = acl
    c.update(opts.extra)
    return c


def open_session(opts: ZenohOptions, acl: dict[str, Any] | None = None):
    import zenoh

    conf = zenoh.Config()
    for path, value in config_dict(opts, acl).items():
        try:
            conf.insert_json5(path, json.dumps(value))
        except Exception as exc:  # zenoh raises ZError for a key or value it does not know
            raise ConfigError(f"zenoh.{path}", str(exc)) from exc
    try:
        return zenoh.open(conf)
    except Exception as exc:
        raise ConfigError(
            "zenoh", f"cannot open a Zenoh session ({opts.listen or opts.connect}): {exc}"
        ) from exc


_DECLARE = ["declare_subscriber", "declare_queryable", "declare_liveliness_subscriber", "liveliness_token"]


def robot_acl(robot: str, operators: tuple[str, ...], watchers: bool) -> dict[str, Any]:
    """The robot station's access control: default deny; listed operators drive, others may watch."""
    root = keys.robot_root(robot)
    watch_keys = [f"{root}/state/**", keys.camera(robot), keys.alive(robot)]
    rules: list[dict[str, Any]] = [
        # the robot's own declarations (subscribers on op/*/..., queryables, its liveliness token) must
        # reach its peers, or no operator would route anything to it
        {
            "id": "robot-declares",
            "permission": "allow",
            "flows": ["egress"],
            "messages": _DECLARE,
            "key_exprs": [f"{root}/**"],
        },
        {
            "id": "watch",
            "permission": "allow",
            "flows": ["ingress"],
            "messages": ["declare_subscriber", "declare_liveliness_subscriber", "liveliness_query"],
            "key_exprs": watch_keys,
        },
        {
            "id": "watch-out",
            "permission": "allow",
            "flows": ["egress"],
            "messages": ["put", "reply", "liveliness_token"],
            "key_exprs": watch_keys,
        },
    ]
    subjects: list[dict[str, Any]] = []
    policies: list[dict[str, Any]] = []
    op_subjects = []
    for op in operators:
        sid = f"operator-{op}"
        mine = f"{keys.operator_root(robot, op)}/**"
        rules.append(
            {
                "id": f"drive-{op}",
                "permission": "allow",
                "flows": ["ingress"],
                "messages": ["put", "query", "liveliness_token", "declare_queryable", "declare_subscriber"],
                "key_exprs": [mine],
            }
        )
        rules.append(
            {
                "id": f"answer-{op}",
                "permission": "allow",
                "flows": ["egress"],
                "messages": ["reply", "put"],
                "key_exprs": [mine],
            }
        )
        subjects.append({"id": sid, "cert_common_names": [op]})
        policies.append({"rules": [f"drive-{op}", f"answer-{op}"], "subjects": [sid]})
        op_subjects.append(sid)
    if watchers:
        subjects.append({"id": "anyone-with-a-ca-certificate"})  # no field: matches every peer
        policies.append(
            {"rules": ["robot-declares", "watch", "watch-out"], "subjects": ["anyone-with-a-ca-certificate"]}
        )
    elif op_subjects:
        policies.append({"rules": ["robot-declares", "watch", "watch-out"], "subjects": op_subjects})
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    }
