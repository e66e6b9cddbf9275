"""The FastAPI app factory; its lifespan opens the store, the simulation and the 3D studio."""

from __future__ import annotations

import logging
import socket
import threading
import time
from collections.abc import AsyncIterator, Iterator
from contextlib import asynccontextmanager, contextmanager

import uvicorn
from fastapi import FastAPI
from fastapi.staticfiles import StaticFiles
from fastapi_offline import FastAPIOffline
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app.api import install_error_handlers, router
from app.api.limits import BodyLimit
from app.resources import STATIC
from app.seed import seed_examples, select_default
from app.service import Studio
from app.settings import Settings
from app.store import Store, StoreError

logger = logging.getLogger(__name__)

#: Where the API docs' scripts and styles are served (from the installed fastapi-offline package).
DOCS_ASSETS = "/docs-assets"


def create_app(settings: Settings | None = None) -> FastAPI:
    """The studio's web app. Everything it starts, its lifespan stops (no thread or port left)."""
    settings = settings or Settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        try:
            store = Store(settings.db, max_bytes=settings.db_max_bytes)
        except StoreError as error:  # in use by another server, damaged, of another program
            logger.error("cannot start: %s", error)
            raise
        studio = Studio(store, scene=settings.scene, realtime=settings.realtime, simulate=settings.simulate)
        front = None
        try:
            if settings.seed_examples:
                seed_examples(studio, train=settings.train_examples)
            select_default(studio)
            if settings.viser_port is not None:
                from app.studio.front import FrontEnd

                front = FrontEnd(
                    studio,
                    host=settings.viser_host,
                    port=settings.viser_port,
                    max_upload_bytes=settings.max_upload_bytes,
                )
                logger.info("3D studio at http://%s:%d", settings.viser_host, front.port)
            app.state.studio, app.state.settings, app.state.front = studio, settings, front
            yield
        finally:
            if front is not None:
                front.stop()
            studio.close()
            store.close()

    app = FastAPIOffline(  # /docs and /redoc load Swagger UI and ReDoc from the package, not a CDN
        title="VMP Studio",
        summary="Teach, correct and generalise Via-points Movement Primitives",
        version="0.1.0",
        lifespan=lifespan,
        static_url=DOCS_ASSETS,
    )
    app.state.settings = settings

    app.add_middleware(ServerTiming)
    app.add_middleware(
        BodyLimit, max_body_bytes=settings.max_body_bytes, max_upload_bytes=settings.max_upload_bytes
    )  # outermost: no other layer sees an oversized body
    install_error_handlers(app)
    app.include_router(router)
    app.mount("/static", StaticFiles(directory=STATIC), name="static")
    return app


class ServerTiming:
    """Adds ``Server-Timing: app;dur=<ms>`` to every HTTP response: the time from the request
    reaching this layer to its response headers, without the network.

    A pure ASGI middleware: it wraps ``send`` only, so it costs no task or stream per request.
    """

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        """Runs the app, adding the header to its ``http.response.start`` message."""
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        start = time.perf_counter()

        async def timed_send(message: Message) -> None:
            if message["type"] == "http.response.start":
                duration = f"app;dur={1e3 * (time.perf_counter() - start):.3f}".encode("latin-1")
                message = {**message, "headers": [*message.get("headers", []), (b"server-timing", duration)]}
            await send(message)

        await self.app(scope, receive, timed_send)


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port that was free a moment ago on ``host``."""
    with socket.socket() as sock:
        sock.bind((host, 0))
        return int(sock.getsockname()[1])


@contextmanager
def serve_in_thread(settings: Settings, timeout: float = 120.0) -> Iterator[tuple[FastAPI, str]]:
    """The whole studio served by uvicorn in a thread of this process (benchmarks, browser tests).

    Yields the app (its ``state`` holds the studio and the front end) and the REST base URL; on
    exit the server shuts down through the lifespan.
    """
    app = create_app(settings)
    server = uvicorn.Server(uvicorn.Config(app, host=settings.host, port=settings.port, log_level="warning"))
    thread = threading.Thread(target=server.run, name="uvicorn", daemon=True)
    thread.start()
    deadline = time.monotonic() + timeout
    while not server.started:
        if time.monotonic() > deadline or not thread.is_alive():
            server.should_exit = True
            raise RuntimeError(f"the studio did not start within {timeout} s")
        time.sleep(0.05)
    port = server.servers[0].sockets[0].getsockname()[1]  # the bound one (settings.port may be 0)
    try:
        yield app, f"http://{settings.host}:{port}"
    finally:
        server.should_exit = True
        thread.join(30)
