"""The thesis's experiments, run as background jobs, and the jobs themselves (poll their progress)."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter
from fastapi import Path as PathParam

from app.api.deps import StudioDep
from app.api.errors import finite_json
from app.api.schemas import MAX_ID, NOT_FOUND, ExperimentIn, JobOut
from app.service import EXPERIMENT_NAMES

router = APIRouter(prefix="/experiments", tags=["experiments"], responses={**NOT_FOUND})
jobs_router = APIRouter(prefix="/jobs", tags=["jobs"], responses={**NOT_FOUND})

JobId = Annotated[int, PathParam(ge=1, le=MAX_ID, description="Job id")]


@router.get("", response_model=list[str], summary="Names of the experiments")
def list_experiments() -> Any:
    return list(EXPERIMENT_NAMES)


@router.post(
    "/{name}",
    response_model=JobOut,
    status_code=202,
    summary="Start an experiment; poll the job at /api/jobs/{job_id}",
)
def start_experiment(
    name: Annotated[str, PathParam(max_length=100)], studio: StudioDep, body: ExperimentIn | None = None
) -> Any:
    body = body or ExperimentIn()
    return finite_json(studio.start_experiment(name, seed=body.seed, quick=body.quick).to_dict())


@jobs_router.get("", response_model=list[JobOut], summary="Every job of this process")
def list_jobs(studio: StudioDep) -> Any:
    return [finite_json(job.to_dict()) for job in studio.jobs.all()]


@jobs_router.get("/{job_id}", response_model=JobOut, summary="One job: status, progress, result")
def get_job(job_id: JobId, studio: StudioDep) -> Any:
    return finite_json(studio.jobs.get(job_id).to_dict())
