"""Every route of the studio: the REST API under /api (bearer token when one is set) and the pages."""

from __future__ import annotations

from fastapi import APIRouter, Depends

from app.api.deps import require_token
from app.api.routes import demos, experiments, generalizers, pages, sim, skills, viapoints
from app.api.schemas import UNAUTHORIZED

api_router = APIRouter(prefix="/api", dependencies=[Depends(require_token)], responses={**UNAUTHORIZED})
for module_router in (
    pages.info_router,
    skills.router,
    demos.router,
    viapoints.router,
    generalizers.router,
    sim.router,
    experiments.router,
    experiments.jobs_router,
):
    api_router.include_router(module_router)

router = APIRouter()
router.include_router(api_router)
router.include_router(pages.router)

__all__ = ["api_router", "router"]
