"""A size limit on every request body, enforced as the body streams in.

:class:`BodyLimit` is a pure ASGI middleware: it counts the bytes of each ``http.request``
message as the app receives them and answers 413 as soon as the count passes the limit, whether
the body is chunked, declares its length honestly, or lies about it. A declared Content-Length
over the limit is refused before any byte is read; a body longer than its declared
Content-Length is refused with 400. The app never sees the rest of an oversized body, so nothing
of it is stored.

Two limits: JSON (and any body without a content type) gets ``max_body_bytes``; other content
types (multipart uploads of demonstration files) get ``max_upload_bytes``.
"""

from __future__ import annotations

import json

from starlette.exceptions import HTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send


class BodyRefused(HTTPException):
    """The body passed its limit or its declared length (raised from ``receive``, inside the app)."""


class BodyLimit:
    """Refuses request bodies over a size limit while they stream (see the module docstring).

    Attributes:
        max_body_bytes: Largest JSON body in bytes.
        max_upload_bytes: Largest body of any other content type in bytes.
    """

    def __init__(self, app: ASGIApp, max_body_bytes: int, max_upload_bytes: int) -> None:
        """Wraps ``app``.

        Args:
            app: The ASGI app whose requests are limited.
            max_body_bytes: Largest JSON body in bytes (>= 1).
            max_upload_bytes: Largest body of another content type in bytes (>= 1).
        """
        if max_body_bytes < 1 or max_upload_bytes < 1:
            raise ValueError(f"body limits must be >= 1 byte, got {max_body_bytes} and {max_upload_bytes}")
        self.app = app
        self.max_body_bytes = max_body_bytes
        self.max_upload_bytes = max_upload_bytes

    def limit_for(self, content_type: str) -> int:
        """The limit in bytes of a body of ``content_type`` (a Content-Type header value)."""
        kind = content_type.split(";", 1)[0].strip().lower()
        json_like = kind in ("", "application/json") or kind.endswith("+json")
        return self.max_body_bytes if json_like else self.max_upload_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        """Runs the app with a ``receive`` that counts, and answers 413/400 when the count is over."""
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = {key.decode("latin-1").lower(): value.decode("latin-1") for key, value in scope["headers"]}
        limit = self.limit_for(headers.get("content-type", ""))
        declared = headers.get("content-length")
        if declared is not None and not declared.strip().isdigit():
            await _answer(send, 400, f"Content-Length must be a number of bytes, got {declared!r}")
            return
        declared_bytes = None if declared is None else int(declared)
        if declared_bytes is not None and declared_bytes > limit:
            await _answer(send, 413, _too_large(limit))
            return
        refused: list[BodyRefused] = []
        started = answered = False  # the app began a response; the refusal was sent
        count = 0

        async def counting_receive() -> Message:
            nonlocal count
            message = await receive()
            if message["type"] == "http.request":
                count += len(message.get("body", b""))
                if count > limit:
                    refused.append(BodyRefused(413, _too_large(limit)))
                elif declared_bytes is not None and count > declared_bytes:
                    detail = f"the body is longer than its Content-Length of {declared_bytes} bytes"
                    refused.append(BodyRefused(400, detail))
                if refused:
                    raise refused[0]
            return message

        async def answer_refusal() -> None:
            nonlocal answered
            answered = True
            await _answer(send, refused[0].status_code, refused[0].detail)

        async def guarded_send(message: Message) -> None:
            nonlocal started
            if refused and not started:  # whatever the app made of the refusal, the client gets it
                if message["type"] == "http.response.start" and not answered:
                    await answer_refusal()
                return
            started = started or message["type"] == "http.response.start"
            await send(message)

        try:
            await self.app(scope, counting_receive, guarded_send)
        except Exception:
            if not refused or started:
                raise
            if not answered:
                await answer_refusal()


def _too_large(limit: int) -> str:
    return f"the request body is larger than the limit of {limit} bytes"


async def _answer(send: Send, status: int, detail: str) -> None:
    """Sends a whole JSON response ``{"detail": detail}``."""
    body = json.dumps({"detail": detail}).encode()
    headers = [
        (b"content-type", b"application/json"),
        (b"content-length", str(len(body)).encode()),
        (b"connection", b"close"),  # the rest of the request body is not read
    ]
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": body})
