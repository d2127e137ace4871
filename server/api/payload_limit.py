"""Refusing request bodies larger than ``Settings.payload_limit_bytes`` (HTTP 413).

A declared ``Content-Length`` above the limit is answered before any byte is read; a body
without one is counted as it arrives: once past the limit the client gets the 413 and the
app sees a disconnect, so it stops reading and its own answer is dropped.
"""

from __future__ import annotations

import json

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from server.errors import PayloadTooLarge


class PayloadLimitMiddleware:
    """ASGI middleware enforcing ``limit_bytes`` on every HTTP request body."""

    def __init__(self, app: ASGIApp, limit_bytes: int) -> None:
        self.app = app
        self.limit_bytes = limit_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        declared = dict(scope["headers"]).get(b"content-length", b"0")
        if declared.isdigit() and int(declared) > self.limit_bytes:
            await self._refuse(send, PayloadTooLarge(int(declared), self.limit_bytes))
            return
        received = 0
        refused = False

        async def counting_receive() -> Message:
            nonlocal received, refused
            if refused:
                return {"type": "http.disconnect"}
            message = await receive()
            received += len(message.get("body", b""))
            if received > self.limit_bytes:
                refused = True
                await self._refuse(send, PayloadTooLarge(received, self.limit_bytes))
                return {"type": "http.disconnect"}  # the app stops reading
            return message

        async def guarded_send(message: Message) -> None:
            if not refused:  # the 413 was sent already; drop the app's own answer
                await send(message)

        await self.app(scope, counting_receive, guarded_send)

    @staticmethod
    async def _refuse(send: Send, error: PayloadTooLarge) -> None:
        body = json.dumps({"detail": error.message, "code": error.code, "field": None}).encode()
        headers = [(b"content-type", b"application/json"), (b"content-length", b"%d" % len(body))]
        await send({"type": "http.response.start", "status": 413, "headers": headers})
        await send({"type": "http.response.body", "body": body})
