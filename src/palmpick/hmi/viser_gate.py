"""Put an AccessPolicy in front of viser's server, at the WebSocket handshake.

viser 1.1 (viser/infra/_infra.py, WebsockServer._background_worker) starts its server with
`websockets.asyncio.server.serve(..., process_request=viser_http_server)` from a closure and offers no
hook for the handshake: it accepts any Origin. websockets calls `process_request(connection, request)`
before it answers an upgrade, and a Response returned there refuses the upgrade. So palmpick swaps the
`websockets` name inside viser's infra module (only there: no other user of websockets is touched) for a
view whose `asyncio.server.serve` wraps that `process_request` with the policy of the server being
built. The policy is handed over under a lock while ViserServer() runs, which is when viser calls
serve(): ViserServer.__init__ -> WebsockServer.start() waits until the socket is bound.
"""

from __future__ import annotations

import logging
import threading
import types
from typing import Any

import websockets
import websockets.asyncio.server

from palmpick.hmi.security import AccessPolicy

log = logging.getLogger(__name__)

_lock = threading.Lock()
_pending: AccessPolicy | None = None
_installed = False


def _guard(policy: AccessPolicy, inner):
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
        response = inner(connection, request) if inner is not None else None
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


def _guarded_serve(*args: Any, **kwargs: Any):  # websockets.serve's own arguments, passed on
    policy = _pending
    if policy is None:
        # A ViserServer built elsewhere in this process: it gets the strictest policy (loopback pages
        # only, own origin only) rather than none. Raising here would kill viser's server thread and
        # leave ViserServer() waiting forever for its socket.
        log.warning("viser server started outside palmpick.hmi.open_viser(): loopback-only policy")
        policy = AccessPolicy()
    kwargs["process_request"] = _guard(policy, kwargs.get("process_request"))
    return websockets.asyncio.server.serve(*args, **kwargs)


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
    tunnel."""
    global _pending
    with _lock:
        _install()
        _pending = policy
        try:
            return _guarded_class()(host=policy.host, port=port, label=label, verbose=False)
        finally:
            _pending = None
