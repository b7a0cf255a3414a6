"""The interface's access rules, over real sockets: loopback by default, a token elsewhere, and no
WebSocket from a foreign origin (nor from a DNS-rebound host name)."""

from __future__ import annotations

import asyncio
import http.client
import socket
import subprocess
import sys
from pathlib import Path

import pytest
import viser
from websockets.asyncio.client import connect
from websockets.exceptions import InvalidStatus

from palmpick.errors import ConfigError
from palmpick.hmi.security import AccessPolicy
from palmpick.hmi.viser_gate import open_viser

TOKEN = "s3cret-token-0123456789"
PROTO = [f"viser-v{viser.__version__}"]


def _ws(
    port: int,
    origin: str | None = None,
    headers: dict | None = None,
    host: str | None = None,
    addr: str = "127.0.0.1",
) -> int:
    """Open a WebSocket like a browser would; 101 if it opened (and a first message arrived), else the status.

    `host` is the name in the URL (and so in the Host header); the TCP connection always goes to
    `addr`, as it would after DNS rebinding."""

    async def go() -> int:
        sock = socket.create_connection((addr, port), timeout=10)
        sock.setblocking(False)
        try:
            async with connect(
                f"ws://{host or f'127.0.0.1:{port}'}",
                sock=sock,
                origin=origin,
                subprotocols=PROTO,
                additional_headers=headers,
            ) as ws:
                await asyncio.wait_for(ws.recv(), timeout=10)  # viser sends its state: the socket is live
                return 101
        except InvalidStatus as exc:
            return exc.response.status_code

    return asyncio.run(go())


def _get(
    port: int, path: str = "/", headers: dict | None = None, addr: str = "127.0.0.1"
) -> http.client.HTTPResponse:
    conn = http.client.HTTPConnection(addr, port, timeout=10)
    conn.request("GET", path, headers=headers or {})
    resp = conn.getresponse()
    resp.read()
    return resp


@pytest.fixture()
def loopback_server():
    srv = open_viser(AccessPolicy(), 0)
    yield srv.get_port()
    assert srv._share_tunnel is None  # noqa: SLF001 - no tunnel was ever opened
    srv.stop()


def test_non_loopback_needs_a_token_and_a_real_one() -> None:
    with pytest.raises(ConfigError, match="hmi.token.*needs --token"):
        AccessPolicy(host="0.0.0.0")
    with pytest.raises(ConfigError, match="hmi.token.*16 characters"):
        AccessPolicy(host="0.0.0.0", token="short")
    with pytest.raises(ConfigError, match="hmi.allowed_origins"):
        AccessPolicy(allowed_origins=("evil.example",))
    assert AccessPolicy(host="::1").token is None  # IPv6 loopback is loopback
    assert AccessPolicy(host="0.0.0.0", token=TOKEN).token == TOKEN


def test_loopback_bind_is_loopback_only(loopback_server: int) -> None:
    # Listening on 127.0.0.1 only: the machine's other addresses are not served.
    others = {a[4][0] for a in socket.getaddrinfo(socket.gethostname(), None, socket.AF_INET)} - {"127.0.0.1"}
    others = {a for a in others if not a.startswith("127.")}
    for addr in others:
        with pytest.raises(OSError):
            socket.create_connection((addr, loopback_server), timeout=2).close()
    assert _get(loopback_server).status == 200
    # and the kernel's table of listening sockets says so: 127.0.0.1 (0100007F), not 0.0.0.0
    listening = [
        line.split()[1]
        for line in Path("/proc/net/tcp").read_text().splitlines()[1:]
        if line.split()[3] == "0A" and int(line.split()[1].split(":")[1], 16) == loopback_server
    ]
    assert listening == [f"0100007F:{loopback_server:04X}"]


def test_own_origin_opens_foreign_origin_is_refused(loopback_server: int) -> None:
    port = loopback_server
    assert _ws(port, origin=f"http://127.0.0.1:{port}") == 101
    assert _ws(port, origin=f"http://localhost:{port}", host=f"localhost:{port}") == 101
    assert _ws(port, origin="http://evil.example") == 403
    assert _ws(port, origin=f"http://127.0.0.1:{port + 1}") == 403  # another local page, another port
    assert _ws(port, origin="null") == 403  # sandboxed iframes, file:// pages
    assert _ws(port, origin=None) == 101  # not a browser (browsers always send Origin on WebSocket)


def test_the_page_may_not_be_framed(loopback_server: int) -> None:
    resp = _get(loopback_server)
    assert resp.status == 200
    assert resp.getheader("X-Frame-Options") == "DENY"
    assert resp.getheader("Content-Security-Policy") == "frame-ancestors 'none'"


def test_dns_rebinding_host_is_refused(loopback_server: int) -> None:
    port = loopback_server
    # evil.example resolved to 127.0.0.1: Origin and Host agree, but the Host is not loopback.
    assert _ws(port, origin=f"http://evil.example:{port}", host=f"evil.example:{port}") == 403
    assert _get(loopback_server, headers={"Host": f"evil.example:{port}"}).status == 403


def test_token_server_wants_the_token_everywhere() -> None:
    srv = open_viser(AccessPolicy(host="0.0.0.0", token=TOKEN), 0)
    port = srv.get_port()
    own = f"http://127.0.0.1:{port}"
    try:
        assert _get(port).status == 401
        assert _get(port, f"/?token={TOKEN}x").status == 401
        ok = _get(port, f"/?token={TOKEN}")
        assert ok.status == 200
        cookie = ok.getheader("Set-Cookie")
        assert cookie.startswith(f"palmpick_token_{port}={TOKEN}") and "HttpOnly" in cookie
        assert "SameSite=Strict" in cookie
        assert _ws(port, origin=own) == 401
        assert _ws(port, origin=own, headers={"Cookie": f"palmpick_token_{port}={TOKEN}"}) == 101
        assert _ws(port, origin=own, headers={"Cookie": f"palmpick_token_{port}=nope"}) == 401
        assert _ws(port, origin=None, headers={"Authorization": f"Bearer {TOKEN}"}) == 101
        # a wrong Bearer token is refused, on the page and on the socket, even beside a right cookie:
        # the header a script sends is the one it meant
        for wrong in (f"{TOKEN}x", TOKEN[:-1], "", TOKEN.upper()):
            bearer = {"Authorization": f"Bearer {wrong}"}
            assert _get(port, headers=bearer).status == 401, wrong
            assert _ws(port, origin=own, headers=bearer) == 401, wrong
        both = {"Authorization": "Bearer nope-nope-nope-nope", "Cookie": f"palmpick_token_{port}={TOKEN}"}
        assert _ws(port, origin=own, headers=both) == 401
        assert _get(port, headers={"Authorization": f"Bearer {TOKEN}"}).status == 200
        # the token does not excuse a foreign origin
        assert _ws(port, origin="http://evil.example", headers={"Authorization": f"Bearer {TOKEN}"}) == 403
    finally:
        srv.stop()


def test_an_allowed_origin_opens_and_only_it() -> None:
    """A reverse proxy serves the page as https://robot.example: its WebSockets arrive with that Origin
    and the proxy's Host, and allowed_origins lets exactly that origin in."""
    srv = open_viser(AccessPolicy(allowed_origins=("https://robot.example",)), 0)
    port = srv.get_port()
    try:
        assert _ws(port, origin="https://robot.example") == 101
        assert _ws(port, origin=f"http://127.0.0.1:{port}") == 101  # its own page still opens
        for near in (
            "http://robot.example",  # another scheme is another origin
            "https://robot.example:8443",  # another port
            "https://robot.example.evil",  # a suffix
            "https://evil.robot.example",  # a subdomain
        ):
            assert _ws(port, origin=near) == 403, near
    finally:
        srv.stop()


def test_ipv6_loopback_host_header(loopback_server: int) -> None:
    """[::1] is loopback: a browser that opened http://[::1]:port/ sends Host [::1]:port and its Origin."""
    port = loopback_server
    assert _get(port, headers={"Host": f"[::1]:{port}"}).status == 200
    assert _get(port, headers={"Host": "[::1]"}).status == 200
    assert _ws(port, origin=f"http://[::1]:{port}", host=f"[::1]:{port}") == 101
    assert _ws(port, origin=f"http://[::1]:{port + 1}", host=f"[::1]:{port}") == 403
    # a bracketed name that is not loopback is rebinding as much as evil.example is
    assert _get(port, headers={"Host": f"[2001:db8::1]:{port}"}).status == 403


def test_ipv6_loopback_bind() -> None:
    """Listening on ::1 is loopback without a token, and serves [::1] only."""
    if not socket.has_ipv6:
        pytest.fail("this Python has no IPv6")
    srv = open_viser(AccessPolicy(host="::1"), 0)
    port = srv.get_port()
    try:
        assert _get(port, headers={"Host": f"[::1]:{port}"}, addr="::1").status == 200
        assert _ws(port, origin=f"http://[::1]:{port}", host=f"[::1]:{port}", addr="::1") == 101
        assert _ws(port, origin="http://evil.example", host=f"[::1]:{port}", addr="::1") == 403
        with pytest.raises(OSError):
            socket.create_connection(("127.0.0.1", port), timeout=2).close()
    finally:
        srv.stop()


def test_serve_refuses_a_public_host_without_token() -> None:
    r = subprocess.run(
        [sys.executable, "-m", "palmpick.cli", "serve", "--host", "0.0.0.0", "--port", "0"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 1
    assert "needs --token" in r.stderr and r.stdout == ""


def test_no_public_share_tunnel(loopback_server: int, caplog) -> None:
    """viser's share button asks the server for a tunnel through share.viser.studio; palmpick refuses it."""
    import logging
    import time

    import msgspec

    from palmpick.hmi import viser_gate

    port = loopback_server

    async def ask() -> None:
        async with connect(
            f"ws://127.0.0.1:{port}", origin=f"http://127.0.0.1:{port}", subprotocols=PROTO
        ) as ws:
            await ws.recv()
            await ws.send(msgspec.msgpack.encode({"type": "ShareUrlRequest"}))  # what the share button sends
            await asyncio.sleep(1.0)

    with caplog.at_level(logging.WARNING, logger=viser_gate.__name__):
        asyncio.run(ask())
        end = time.monotonic() + 5
        while time.monotonic() < end and "share URL" not in caplog.text:
            time.sleep(0.05)
    assert "refused a request for a public viser share URL" in caplog.text


def test_serve_loop_on_the_real_loop() -> None:
    """The hook `palmpick demo` (or any program) calls: palmpick.hmi.serve_loop(loop, host, port, token)."""
    import threading

    from palmpick.config import load_config
    from palmpick.control.loop import ControlLoop
    from palmpick.hmi.server import serve_loop
    from palmpick.robots.sim.robot import SimRobot
    from palmpick.robots.sim.scene import make_scene

    cfg = load_config()
    sim = SimRobot(cfg, make_scene(cfg, 1, 1))
    loop = ControlLoop(cfg, sim, sim.clock)
    loop.start()
    with pytest.raises(ConfigError, match="needs --token"):
        serve_loop(loop, "0.0.0.0", 0)
    ui = serve_loop(loop, "127.0.0.1", 0, lock=threading.RLock())
    try:
        assert _get(ui.port).status == 200
        ui.control.set_mode("ready")  # through the lock, to the loop
        assert loop.modes.mode == "ready" and loop.modes.collaborative
    finally:
        ui.close()
