"""Who may open the operator interface and drive the robot through it.

A web page open in the same browser can open a WebSocket to any host and port, loopback included, and
the browser does not stop it: the server has to. The rules:

1. Listen on 127.0.0.1 unless told otherwise; any other address needs a token (AccessPolicy refuses to
   be built without one).
2. A WebSocket upgrade whose Origin is not this server's own page is refused with 403 before the
   handshake completes, so a foreign page never gets a socket. A page served by a DNS-rebinding
   attacker has a foreign Host header too, which is refused on a loopback bind.
3. No page may frame the interface (X-Frame-Options DENY, CSP frame-ancestors 'none'): a transparent
   iframe under a foreign page's buttons would otherwise click the robot's (clickjacking).
4. With a token, every request needs it: `?token=` on the first page load (the server answers with an
   HttpOnly, SameSite=Strict cookie the browser then sends on the WebSocket upgrade), the cookie, or an
   `Authorization: Bearer` header for scripts. Compared in constant time.
"""

from __future__ import annotations

import hmac
import http
import ipaddress
import logging
from dataclasses import dataclass
from http.cookies import SimpleCookie
from urllib.parse import parse_qs, urlsplit

from palmpick.errors import ConfigError

log = logging.getLogger(__name__)

LOOPBACK_NAMES = frozenset({"localhost", "127.0.0.1", "::1"})
MIN_TOKEN_LEN = 16


def is_loopback(host: str) -> bool:
    if host.lower() in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def _hostname(host_header: str) -> str:
    """'127.0.0.1:8080' -> '127.0.0.1', '[::1]:8080' -> '::1'."""
    h = host_header.strip().lower()
    if h.startswith("["):
        return h[1 : h.find("]")] if "]" in h else h
    return h.rsplit(":", 1)[0] if h.count(":") == 1 else h


@dataclass(frozen=True)
class Refusal:
    status: int
    reason: str


@dataclass(frozen=True)
class AccessPolicy:
    host: str = "127.0.0.1"
    token: str | None = None
    allowed_origins: tuple[str, ...] = ()  # e.g. a reverse proxy's https://robot.example

    def __post_init__(self) -> None:
        if not isinstance(self.host, str) or not self.host:
            raise ConfigError("hmi.host", f"must be an address, got {self.host!r}")
        if self.token is not None and (not isinstance(self.token, str) or len(self.token) < MIN_TOKEN_LEN):
            raise ConfigError("hmi.token", f"must be a string of at least {MIN_TOKEN_LEN} characters")
        if not is_loopback(self.host) and self.token is None:
            raise ConfigError(
                "hmi.token",
                f"listening on {self.host} (not loopback) needs --token: anyone on the network could "
                "otherwise drive the arm",
            )
        for o in self.allowed_origins:
            if urlsplit(o).scheme not in ("http", "https") or not urlsplit(o).netloc:
                raise ConfigError("hmi.allowed_origins", f"{o!r} is not an http(s)://host[:port] origin")

    def cookie_name(self, port: int) -> str:
        # Cookies ignore ports; naming the port keeps two palmpick servers on one host apart.
        return f"palmpick_token_{port}"

    def _presented_token(self, path: str, headers, port: int) -> str | None:
        auth = headers.get("Authorization", "")
        if auth.startswith("Bearer "):
            return auth[len("Bearer ") :].strip()
        query = parse_qs(urlsplit(path).query)
        if "token" in query:
            return query["token"][0]
        cookie_header = headers.get("Cookie")
        if cookie_header:
            jar = SimpleCookie()
            try:
                jar.load(cookie_header)
            except Exception:  # noqa: BLE001 - a garbled cookie header is just no token
                return None
            morsel = jar.get(self.cookie_name(port))
            if morsel is not None:
                return morsel.value
        return None

    def token_in_query(self, path: str) -> bool:
        return "token" in parse_qs(urlsplit(path).query)

    def check(self, path: str, headers, port: int) -> Refusal | None:
        """None if the request may proceed; else the HTTP status and why (logged, never the token)."""
        host_header = headers.get("Host", "")
        hostname = _hostname(host_header)
        if is_loopback(self.host) and not is_loopback(hostname):
            return Refusal(
                http.HTTPStatus.FORBIDDEN, f"Host {host_header!r} is not loopback (DNS rebinding?)"
            )
        if headers.get("Upgrade", "").lower() == "websocket":
            origin = headers.get("Origin")
            if origin is not None and not self._origin_ok(origin, host_header):
                return Refusal(http.HTTPStatus.FORBIDDEN, f"WebSocket from foreign origin {origin!r}")
        if self.token is not None:
            presented = self._presented_token(path, headers, port)
            if presented is None:
                return Refusal(http.HTTPStatus.UNAUTHORIZED, "no token (open the page with ?token=...)")
            if not hmac.compare_digest(presented.encode(), self.token.encode()):
                return Refusal(http.HTTPStatus.UNAUTHORIZED, "wrong token")
        return None

    def _origin_ok(self, origin: str, host_header: str) -> bool:
        if origin in self.allowed_origins:
            return True
        parts = urlsplit(origin)
        # The page's own origin: same host:port as the Host header it was served under.
        return parts.scheme in ("http", "https") and parts.netloc.lower() == host_header.strip().lower() != ""
