"""Request-size limits, applied before a handler sees the body.

``BodyLimitMiddleware`` answers 413 at once for a declared ``Content-Length`` over the limit, and
counts the bytes of undeclared (chunked) bodies as they arrive, failing with 413 as soon as they
pass it — so nothing, not even a multipart spool file, grows beyond ``max_upload_bytes``.
"""

from __future__ import annotations

import asyncio
import json

from fastapi import HTTPException, Request


class BodyTooLarge(HTTPException):
    """Raised from ``receive`` when a streamed body passes the limit (FastAPI answers 413)."""

    def __init__(self, limit: int) -> None:
        super().__init__(413, f"request body is over the limit of {limit} bytes (KINEGRAPH_MAX_UPLOAD_BYTES)")


class BodyTimeout(HTTPException):
    """Raised from ``receive`` when the next piece of a body does not arrive in time (408)."""

    def __init__(self, timeout: float, seen: int) -> None:
        super().__init__(408, f"the request body stopped arriving: nothing for {timeout:g} s after {seen} bytes "
                              f"(KINEGRAPH_BODY_READ_TIMEOUT_S); send the whole body at once",
                         headers={"Connection": "close"})


class BodyLimitMiddleware:
    """413 for request bodies over ``limit`` bytes, declared or streamed; 408 for bodies that stall.

    ``timeout`` bounds the wait for each next piece of the body: a client that declares 100 MB
    and sends 10 bytes is answered 408 after ``timeout`` seconds instead of holding a worker
    and its buffers forever.
    """

    def __init__(self, app, limit: int, timeout: float | None = None) -> None:
        self.app, self.limit, self.timeout = app, limit, timeout

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        for k, v in scope.get("headers", []):
            if k == b"content-length":
                try:
                    n = int(v)
                except ValueError:
                    n = -1
                if n < 0 or n > self.limit:
                    return await self._refuse(send, v.decode(errors="replace"))
        seen, complete = 0, False

        async def counted():
            nonlocal seen, complete
            if self.timeout is None or complete:
                msg = await receive()  # after the body, receive waits for the disconnect: no timeout
            else:
                try:
                    msg = await asyncio.wait_for(receive(), self.timeout)
                except asyncio.TimeoutError:
                    raise BodyTimeout(self.timeout, seen) from None
            if msg["type"] != "http.request" or not msg.get("more_body", False):
                complete = True
            if msg["type"] == "http.request":
                seen += len(msg.get("body", b""))
                if seen > self.limit:
                    raise BodyTooLarge(self.limit)
            return msg

        await self.app(scope, counted, send)

    async def _refuse(self, send, declared: str) -> None:
        body = json.dumps({"detail": f"request body of {declared} bytes is over the limit of {self.limit} bytes "
                                     f"(KINEGRAPH_MAX_UPLOAD_BYTES)"}).encode()
        await send({"type": "http.response.start", "status": 413,
                    "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()),
                                (b"connection", b"close")]})
        await send({"type": "http.response.body", "body": body})


async def read_body(request: Request) -> bytes:
    """The whole request body (its size is bounded by ``BodyLimitMiddleware``)."""
    return b"".join([part async for part in request.stream()])
