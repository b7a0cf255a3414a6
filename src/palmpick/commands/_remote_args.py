"""Options both remote stations take: endpoints, TLS, discovery (the Zenoh side of docs/remote.md)."""

from __future__ import annotations

import argparse

from palmpick.errors import ConfigError


def add_zenoh_options(
    p: argparse.ArgumentParser, listen_default: list[str] | None, connect_default: list[str] | None
) -> None:
    g = p.add_argument_group("network (Zenoh)")
    g.add_argument(
        "--listen",
        action="append",
        metavar="ENDPOINT",
        help=f"listen here, e.g. tcp/127.0.0.1:7447 or tls/0.0.0.0:7447 (default {listen_default or 'none'})",
    )
    g.add_argument(
        "--connect",
        action="append",
        metavar="ENDPOINT",
        help=f"connect to a station or a router (default {connect_default or 'none'})",
    )
    g.add_argument(
        "--zenoh-mode",
        choices=("peer", "client"),
        default="peer",
        help="peer (default), or client of a Zenoh router (sites behind NAT)",
    )
    g.add_argument("--tls-dir", metavar="DIR", help="mutual TLS: DIR/ca.pem, DIR/<id>.pem, DIR/<id>.key")
    g.add_argument(
        "--no-verify-name",
        action="store_true",
        help="TLS: do not check that the robot's certificate names the address dialled",
    )
    g.add_argument(
        "--lan", action="store_true", help="find the other station by multicast scouting on the LAN"
    )
    g.add_argument(
        "--insecure",
        action="store_true",
        help="allow a non-loopback endpoint without TLS (anyone on the network could drive)",
    )
    p.set_defaults(_listen_default=listen_default or [], _connect_default=connect_default or [])


def zenoh_options(args: argparse.Namespace, station_id: str, **extra):
    from palmpick.remote.zsession import TlsFiles, ZenohOptions

    tls = None
    if args.tls_dir:
        tls = TlsFiles.from_dir(args.tls_dir, station_id, verify_name=not args.no_verify_name)
    listen = tuple(args.listen or ([] if args.connect and not args._listen_default else args._listen_default))
    connect = tuple(args.connect or args._connect_default)
    if tls is not None:  # the defaults are plain tcp: with TLS they become tls on the same address
        listen = tuple(
            e.replace("tcp/", "tls/", 1) if e.startswith("tcp/") and not args.listen else e for e in listen
        )
        connect = tuple(
            e.replace("tcp/", "tls/", 1) if e.startswith("tcp/") and not args.connect else e for e in connect
        )
    opts = ZenohOptions(
        mode=args.zenoh_mode, listen=listen, connect=connect, multicast_scouting=args.lan, tls=tls, **extra
    )
    if tls is None and not opts.loopback_only and not args.insecure:
        raise ConfigError(
            "--tls-dir", "a non-loopback endpoint or --lan needs TLS (--tls-dir), or --insecure"
        )
    return opts
