"""The FastAPI app factory (its lifespan opens the store, simulation and 3D studio) and its servers."""

from __future__ import annotations

import logging
import socket
import threading
import time
from collections.abc import AsyncIterator, Callable, Iterator
from contextlib import asynccontextmanager, contextmanager, suppress

import uvicorn
from fastapi import FastAPI
from fastapi.staticfiles import StaticFiles
from fastapi_offline import FastAPIOffline
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app.api import install_error_handlers, router
from app.api.limits import BodyLimit
from app.ports import reserve
from app.resources import STATIC
from app.seed import seed_examples, select_default
from app.service import Studio
from app.settings import Settings
from app.store import Store, StoreError, parse_location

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


def banner(settings: Settings, rest_port: int, viser_port: int | None) -> str:
    """Where the studio listens: the REST and 3D-studio addresses bound, and a port viser moved off.

    Args:
        settings: What was asked for (hosts, the 3D studio's port).
        rest_port: The REST port bound.
        viser_port: The 3D studio's port bound (None: it does not run).
    """
    lines = [f"VMP Studio: http://{settings.host}:{rest_port}  (API docs /docs)"]
    if viser_port is None:
        lines.append("3D studio: off")
    else:
        lines.append(f"3D studio: http://{settings.viser_host}:{viser_port}")
        if settings.viser_port and viser_port != settings.viser_port:
            lines[-1] += f"  (port {settings.viser_port} was taken when it started)"
    lines.append(f"skill store: {parse_location(settings.db)}")  # a URL without its password
    return "\n".join(lines)


class AnnouncingServer(uvicorn.Server):
    """uvicorn's server that, once it listens, hands :func:`banner` of the bound ports to ``announce``.

    uvicorn starts the app (its lifespan: store, simulation, 3D studio) before it binds, so the
    banner can only be written after both.
    """

    def __init__(self, config: uvicorn.Config, app: FastAPI, announce: Callable[[str], None]) -> None:
        super().__init__(config)
        self.app, self.announce = app, announce

    async def startup(self, sockets: list[socket.socket] | None = None) -> None:
        """Starts the app and listens, then announces where."""
        await super().startup(sockets)
        if not self.started:
            return
        rest_port = int(self.servers[0].sockets[0].getsockname()[1])
        front = self.app.state.front
        self.announce(banner(self.app.state.settings, rest_port, None if front is None else front.port))


def serve(settings: Settings, rest: socket.socket, announce: Callable[[str], None]) -> None:
    """Serves the studio on the listening socket ``rest`` until Ctrl-C or SIGTERM.

    Args:
        settings: The studio's settings (``host`` and ``port`` are ``rest``'s).
        rest: The REST socket, bound and listening (see :func:`app.ports.listen`).
        announce: Called once with the banner when both servers listen.
    """
    app = create_app(settings)
    server = AnnouncingServer(uvicorn.Config(app, log_level="info"), app, announce)
    with suppress(KeyboardInterrupt):  # uvicorn shuts down on Ctrl-C, then raises it again
        server.run(sockets=[rest])


@contextmanager
def serve_in_thread(
    settings: Settings, timeout: float = 120.0, announce: Callable[[str], None] = logger.info
) -> Iterator[tuple[FastAPI, str]]:
    """The whole studio served by uvicorn in a thread of this process (benchmarks, browser tests).

    Yields the app (its ``state`` holds the studio and the front end) and the REST base URL; on
    exit the server shuts down through the lifespan. ``announce`` gets the :func:`banner`.

    Raises:
        PortInUseError: If a port of ``settings`` is taken (before anything starts).
    """
    rest = reserve(settings.host, settings.port, settings.viser_host, settings.viser_port)
    port = int(rest.getsockname()[1])  # settings.port may be 0
    app = create_app(settings.model_copy(update={"port": port}))
    server = AnnouncingServer(uvicorn.Config(app, log_level="warning"), app, announce)
    thread = threading.Thread(target=server.run, kwargs={"sockets": [rest]}, name="uvicorn", daemon=True)
    thread.start()
    deadline = time.monotonic() + timeout
    try:
        while not server.started:
            if time.monotonic() > deadline or not thread.is_alive():
                raise RuntimeError(f"the studio did not start within {timeout} s")
            time.sleep(0.05)
        yield app, f"http://{settings.host}:{port}"
    finally:
        server.should_exit = True
        thread.join(30)
        rest.close()
