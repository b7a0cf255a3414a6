"""Put an AccessPolicy in front of viser's server, at the WebSocket handshake.

viser 1.1 (viser/infra/_infra.py, WebsockServer._background_worker) starts its server with
`websockets.asyncio.server.serve(..., process_request=viser_http_server)` from a closure and offers no
hook for the handshake: it accepts any Origin. websockets calls `process_request(connection, request)`
before it answers an upgrade, and a Response returned there refuses the upgrade. So palmpick swaps the
`websockets` name inside viser's infra module (only there: no other user of websockets is touched) for a
view whose `asyncio.server.serve` wraps that `process_request` with the policy of the server being
built. The policy is handed over under a lock while ViserServer() runs, which is when viser calls
serve(): ViserServer.__init__ -> WebsockServer.start() waits until the socket is bound.

The same wrap mounts palmpick's own endpoints on viser's port (`Mounts`, `server.mounts`): WebSocket paths
served by palmpick's handlers instead of viser's (the camera stream, hmi/camera_stream.py), small static
files, and scripts named in the page's head. They sit behind the same policy check as the page itself:
nothing is served that the page would not be.
"""

from __future__ import annotations

import gzip
import http
import logging
import threading
import types
from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field
from typing import Any

import websockets
import websockets.asyncio.server
from websockets.datastructures import Headers
from websockets.http11 import Response

from palmpick.hmi.security import AccessPolicy

log = logging.getLogger(__name__)

_lock = threading.Lock()
_pending: tuple[AccessPolicy, Mounts] | None = None
_installed = False
PAGE_PATHS = ("/", "/index.html")


@dataclass
class Mounts:
    """palmpick's endpoints on a viser server's port (see the module's docstring). Looked up per request,
    so a mount added after the server started serves from then on; a head script must be mounted before
    the page is first loaded."""

    sockets: dict[str, Callable[[Any], Awaitable[None]]] = field(default_factory=dict)  # path -> handler
    files: dict[str, tuple[str, bytes]] = field(default_factory=dict)  # path -> (content type, body)
    head_scripts: list[str] = field(default_factory=list)  # paths of scripts the page loads in its head
    _page: dict[tuple[bytes, bool, tuple[str, ...]], bytes] = field(
        default_factory=dict, init=False, repr=False
    )

    def page(self, body: bytes, gzipped: bool) -> bytes:
        """viser's index.html with the head scripts named in it (cached per page body and scripts)."""
        key = (body, gzipped, tuple(self.head_scripts))
        if key not in self._page:
            html = gzip.decompress(body) if gzipped else body
            tags = "".join(f'<script src="{p}"></script>' for p in self.head_scripts).encode()
            html = html.replace(b"<head>", b"<head>" + tags, 1) if b"<head>" in html else tags + html
            self._page[key] = gzip.compress(html) if gzipped else html
        return self._page[key]

    def respond(self, path: str, response: Response | None) -> Response | None:
        if path in self.files:
            kind, body = self.files[path]
            return Response(
                http.HTTPStatus.OK,
                "OK",
                Headers(
                    **{"Content-Type": kind, "Content-Length": str(len(body)), "Cache-Control": "no-store"}
                ),
                body,
            )
        if (
            response is not None
            and self.head_scripts
            and path in PAGE_PATHS
            and response.status_code == http.HTTPStatus.OK
        ):
            gzipped = response.headers.get("Content-Encoding") == "gzip"
            body = self.page(bytes(response.body), gzipped)
            del response.headers["Content-Length"]  # (a multi-dict: a plain set would add a second one)
            response.headers["Content-Length"] = str(len(body))
            return Response(response.status_code, response.reason_phrase, response.headers, body)
        return response


def _route(mounts: Mounts, inner):
    """viser's connection handler, but for the paths palmpick mounted."""

    async def handler(connection) -> None:
        own = mounts.sockets.get(connection.request.path.split("?")[0])
        await (own(connection) if own is not None else inner(connection))

    return handler


def _guard(policy: AccessPolicy, inner, mounts: Mounts | None = None):
    def process_request(connection, request):
        port = connection.local_address[1]
        refusal = policy.check(request.path, request.headers, port)
        if refusal is not None:
            log.warning(
                "refused %s %s from %s: %s",
                "WebSocket" if request.headers.get("Upgrade", "").lower() == "websocket" else "GET",
                request.path.split("?")[0],
                connection.remote_address[0] if connection.remote_address else "?",
                refusal.reason,
            )
            return connection.respond(refusal.status, f"palmpick: {refusal.reason}\n")
        path = request.path.split("?")[0]
        is_socket = request.headers.get("Upgrade", "").lower() == "websocket"
        own = mounts is not None and not is_socket and path in mounts.files
        response = inner(connection, request) if inner is not None and not own else None
        if mounts is not None and not is_socket:
            response = mounts.respond(path, response)
        if response is not None:
            # No framing by other pages: an invisible iframe of the interface under a foreign page's
            # buttons would turn the user's clicks into the robot's (clickjacking).
            response.headers["X-Frame-Options"] = "DENY"
            response.headers["Content-Security-Policy"] = "frame-ancestors 'none'"
            response.headers["Referrer-Policy"] = "no-referrer"  # the ?token= URL stays on this host
        if response is not None and policy.token is not None and policy.token_in_query(request.path):
            response.headers["Set-Cookie"] = (
                f"{policy.cookie_name(port)}={policy.token}; HttpOnly; SameSite=Strict; Path=/"
            )
        return response

    return process_request


def _guarded_serve(handler, *args: Any, **kwargs: Any):  # websockets.serve's own arguments, passed on
    if _pending is None:
        # A ViserServer built elsewhere in this process: it gets the strictest policy (loopback pages
        # only, own origin only) rather than none. Raising here would kill viser's server thread and
        # leave ViserServer() waiting forever for its socket.
        log.warning("viser server started outside palmpick.hmi.open_viser(): loopback-only policy")
        policy, mounts = AccessPolicy(), Mounts()
    else:
        policy, mounts = _pending
    kwargs["process_request"] = _guard(policy, kwargs.get("process_request"), mounts)
    return websockets.asyncio.server.serve(_route(mounts, handler), *args, **kwargs)


class _Forward(types.ModuleType):
    """A module view: every attribute of `real`, except the ones given."""

    def __init__(self, real: types.ModuleType, **override: Any) -> None:  # module attributes
        super().__init__(real.__name__)
        self._real = real
        self.__dict__.update(override)

    def __getattr__(self, name: str) -> Any:  # whatever the real module holds
        return getattr(self._real, name)


def _install() -> None:
    global _installed
    if _installed:
        return
    from viser.infra import _infra

    server_view = _Forward(websockets.asyncio.server, serve=_guarded_serve)
    asyncio_view = _Forward(websockets.asyncio, server=server_view)
    _infra.websockets = _Forward(websockets, asyncio=asyncio_view)
    _installed = True


def _guarded_class():
    import viser

    class GuardedViserServer(viser.ViserServer):
        """viser's server without its public share tunnel.

        viser lets any connected page ask for a share URL (a ShareUrlRequest message, the share button
        in the panel's header): the server then opens a tunnel through share.viser.studio and anyone with
        the URL reaches the page, past the loopback bind and the token. A robot with a knife must not be
        one click from the internet, so the request is refused here, whoever sends it.
        """

        def request_share_url(self, verbose: bool = True) -> str | None:
            log.warning("refused a request for a public viser share URL (palmpick never tunnels the robot)")
            return None

    return GuardedViserServer


def open_viser(policy: AccessPolicy, port: int, label: str | None = None):
    """A viser server bound to policy.host:port with the policy enforced at every request and no share
    tunnel; `server.mounts` takes palmpick's own endpoints on its port."""
    global _pending
    mounts = Mounts()
    with _lock:
        _install()
        _pending = (policy, mounts)
        try:
            server = _guarded_class()(host=policy.host, port=port, label=label, verbose=False)
        finally:
            _pending = None
    server.mounts = mounts
    return server
