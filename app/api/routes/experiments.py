"""The thesis's experiments, run as background jobs, and the jobs themselves (poll, cancel)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter
from fastapi import Path as PathParam

from app.api.deps import StudioDep
from app.api.schemas import CONFLICT, MAX_ID, NOT_FOUND, ExperimentIn, ExperimentName, JobOut
from app.experiments.report import EXPERIMENTS

router = APIRouter(prefix="/experiments", tags=["experiments"], responses={**NOT_FOUND})
jobs_router = APIRouter(prefix="/jobs", tags=["jobs"], responses={**NOT_FOUND})

JobId = Annotated[int, PathParam(ge=1, le=MAX_ID, description="Job id")]


@router.get("", response_model=list[str], summary="Names of the experiments")
def list_experiments() -> list[str]:
    return list(EXPERIMENTS)


@router.post(
    "/{name}",
    response_model=JobOut,
    status_code=202,
    summary="Start an experiment; poll the job at /api/jobs/{job_id}",
)
def start_experiment(name: ExperimentName, studio: StudioDep, body: ExperimentIn | None = None) -> JobOut:
    body = body or ExperimentIn()
    return JobOut.of(studio.start_experiment(name, seed=body.seed, quick=body.quick))


@jobs_router.get("", response_model=list[JobOut], summary="Every job of this process")
def list_jobs(studio: StudioDep) -> list[JobOut]:
    return [JobOut.of(job) for job in studio.jobs()]


@jobs_router.get("/{job_id}", response_model=JobOut, summary="One job: status, progress, result")
def get_job(job_id: JobId, studio: StudioDep) -> JobOut:
    return JobOut.of(studio.job(job_id))


@jobs_router.post(
    "/{job_id}/cancel",
    response_model=JobOut,
    responses={**CONFLICT},
    summary="Cancel a job: a queued one at once, a running one at its next progress report",
)
def cancel_job(job_id: JobId, studio: StudioDep) -> JobOut:
    return JobOut.of(studio.cancel_job(job_id))
