"""The operator interface in the browser (viser): hmi.server builds the page, hmi.security and
hmi.viser_gate decide who may open it, hmi.live runs a robot + hand + loop + recorder behind it."""

from __future__ import annotations

from typing import Any


def serve_loop(loop: Any, host: str = "127.0.0.1", port: int = 8080, token: str | None = None, **kw: Any):
    """The interface on a running control loop; see palmpick.hmi.server.serve_loop."""
    from palmpick.hmi.server import serve_loop as _serve_loop

    return _serve_loop(loop, host, port, token, **kw)
