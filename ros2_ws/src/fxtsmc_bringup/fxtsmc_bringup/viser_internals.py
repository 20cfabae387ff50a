"""The one place the view borrows viser's internals (docs/architecture.md, "Borrowed internals").

viser serves its page and its WebSocket from one `websockets.asyncio.server.serve` call
(viser/infra/_infra.py, WebsockServer.start) and offers no hook to refuse a request. The view
wraps that function, for the server it starts only, so that every request passes
`view_model.gate` first (Host and Origin): the wrapped `serve` puts the gate before viser's own
`process_request` (its HTTP file server). Written against viser 1.1.1 and websockets 16.1.1;
tests/test_view.py checks that a foreign Origin is refused and the page's own is served.
"""

from __future__ import annotations

import contextlib
import http
import inspect

import websockets.asyncio.server
from websockets.datastructures import Headers
from websockets.http11 import Response

from fxtsmc_bringup.view_model import gate

DISTRIBUTION = "viser"
WRITTEN_AGAINST = "1.1.1"


@contextlib.contextmanager
def gated_serve(port: int, on_refused=None):
    """While open, websockets' `serve` refuses (403) what `gate(port, ...)` refuses, before viser's
    own handling; `on_refused(reason)` is told each refusal."""
    original = websockets.asyncio.server.serve

    def serve(handler, host, port_attempt, *args, process_request=None, **kwargs):
        async def checked(connection, request):
            reason = gate(port, request.headers.get("Host"), request.headers.get("Origin"),
                          request.headers.get("Upgrade", "").lower() == "websocket")
            if reason is not None:
                if on_refused is not None:
                    on_refused(reason)
                body = f"refused: {reason}\n".encode()
                return Response(http.HTTPStatus.FORBIDDEN, "Forbidden",
                                Headers({"Content-Type": "text/plain", "Content-Length": str(len(body))}), body)
            if process_request is None:
                return None
            answer = process_request(connection, request)
            return await answer if inspect.isawaitable(answer) else answer

        return original(handler, host, port_attempt, *args, process_request=checked, **kwargs)

    websockets.asyncio.server.serve = serve
    try:
        yield
    finally:
        websockets.asyncio.server.serve = original
