"""The FastAPI app factory; its lifespan opens the store, the simulation and the 3D studio."""

from __future__ import annotations

import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path

from fastapi import FastAPI
from fastapi.staticfiles import StaticFiles

from app.api import install_error_handlers, router
from app.seed import seed_examples, select_default
from app.service import Studio
from app.settings import Settings
from app.store import Store

logger = logging.getLogger(__name__)

STATIC = Path(__file__).resolve().parent.parent / "static"


def create_app(settings: Settings | None = None) -> FastAPI:
    """The studio's web app. Everything it starts, its lifespan stops (no thread or port left)."""
    settings = settings or Settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        store = Store(settings.db)
        studio = Studio(store, scene=settings.scene, realtime=settings.realtime, simulate=settings.simulate)
        front = None
        try:
            if settings.seed_examples:
                seed_examples(studio)
            select_default(studio)
            if settings.viser_port is not None:
                from app.studio.front import FrontEnd

                front = FrontEnd(studio, host=settings.viser_host, port=settings.viser_port)
                logger.info("3D studio at http://%s:%d", settings.viser_host, front.port)
            app.state.studio, app.state.settings, app.state.front = studio, settings, front
            yield
        finally:
            if front is not None:
                front.stop()
            studio.close()
            store.close()

    app = FastAPI(
        title="VMP Studio",
        summary="Teach, correct and generalise Via-points Movement Primitives",
        version="0.1.0",
        lifespan=lifespan,
    )
    app.state.settings = settings
    install_error_handlers(app)
    app.include_router(router)
    app.mount("/static", StaticFiles(directory=STATIC), name="static")
    return app
