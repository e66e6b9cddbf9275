"""Generalizers: from task parameters to a position skill's weights; training runs as a job."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Response

from app.api.deps import ENGINE_LANE, StudioDep
from app.api.downloads import attachment
from app.api.errors import finite_json
from app.api.schemas import (
    CONFLICT,
    MAX_ID,
    NOT_FOUND,
    GeneralizerCreate,
    GeneralizerOut,
    ImproveIn,
    JobOut,
    ModeExportIn,
    QueryIn,
    QueryOut,
    RankerIn,
    ReplayIn,
    ReplayOut,
    TrainIn,
)
from app.service.views import GeneralizerView

router = APIRouter(prefix="/generalizers", tags=["generalizers"], responses={**NOT_FOUND, **CONFLICT})

GeneralizerId = Annotated[int, Path(ge=1, le=MAX_ID, description="Generalizer id")]


@router.get("", response_model=list[GeneralizerOut], summary="List the generalizers")
def list_generalizers(studio: StudioDep) -> list[GeneralizerOut]:
    return [_generalizer(g) for g in studio.generalizers.all()]


@router.post("", response_model=GeneralizerOut, status_code=201, summary="Create an untrained generalizer")
def create_generalizer(body: GeneralizerCreate, studio: StudioDep) -> GeneralizerOut:
    view = studio.generalizers.create(
        body.name,
        body.skill_id,
        body.kind,
        body.parameter_names,
        config=body.config,
        task_name=body.task,
        weight_scale=body.weight_scale,
    )
    return _generalizer(view)


@router.get("/{generalizer_id}", response_model=GeneralizerOut, summary="One generalizer (status, progress)")
def get_generalizer(generalizer_id: GeneralizerId, studio: StudioDep) -> GeneralizerOut:
    return _generalizer(studio.generalizers.get(generalizer_id))


@router.delete("/{generalizer_id}", status_code=204, summary="Delete a generalizer and its trained state")
def delete_generalizer(generalizer_id: GeneralizerId, studio: StudioDep) -> Response:
    studio.generalizers.delete(generalizer_id)
    return Response(status_code=204)


@router.post(
    "/{generalizer_id}/train",
    response_model=JobOut,
    status_code=202,
    summary="Start training; poll the job at /api/jobs/{job_id}",
)
def train_generalizer(generalizer_id: GeneralizerId, body: TrainIn, studio: StudioDep) -> JobOut:
    return JobOut.of(
        studio.generalizers.train(generalizer_id, body.queries, body.weights, body.demonstration_ids)
    )


@router.post(
    "/{generalizer_id}/query",
    dependencies=[ENGINE_LANE],
    response_model=QueryOut,
    summary="The mixture over the skill's weights for one query, with each mode's path",
)
def query_generalizer(generalizer_id: GeneralizerId, body: QueryIn, studio: StudioDep) -> QueryOut:
    return QueryOut.of(
        studio.generalizers.query(
            generalizer_id, body.query, body.n_samples, body.seed, body.n_steps, rank=body.rank
        )
    )


@router.post(
    "/{generalizer_id}/ranker",
    response_model=JobOut,
    status_code=202,
    summary="Learn to rank the generalizer's modes and samples by predicted success (checks them in "
    "its task); poll the job at /api/jobs/{job_id}",
)
def train_ranker(generalizer_id: GeneralizerId, body: RankerIn, studio: StudioDep) -> JobOut:
    return JobOut.of(
        studio.generalizers.train_ranker(generalizer_id, body.n_tasks, body.n_samples, body.seed)
    )


@router.post(
    "/{generalizer_id}/improve",
    response_model=JobOut,
    status_code=202,
    summary="Improve the skill's weights at a query by reinforcement learning in the generalizer's task "
    "(CMA-ES or PI^BB); poll the job at /api/jobs/{job_id}: its result holds the learning curve",
    description="The best weights found become the skill's weight mean as one undoable revision. "
    "POST .../improve/stop ends the search after the update under way and keeps the best weights; "
    "POST /api/jobs/{job_id}/cancel ends it and stores nothing.",
)
def improve(generalizer_id: GeneralizerId, body: ImproveIn, studio: StudioDep) -> JobOut:
    return JobOut.of(
        studio.generalizers.improve(
            generalizer_id,
            body.query,
            body.start,
            body.mode,
            body.method,
            body.n_updates,
            body.batch_size,
            body.seed,
        )
    )


@router.post(
    "/{generalizer_id}/improve/stop",
    response_model=JobOut,
    summary="Stop the running improvement after its update under way, keeping the best weights found",
)
def stop_improving(generalizer_id: GeneralizerId, studio: StudioDep) -> JobOut:
    return JobOut.of(studio.generalizers.stop_improving(generalizer_id))


@router.post(
    "/{generalizer_id}/export",
    dependencies=[ENGINE_LANE],
    response_class=Response,
    responses={200: {"content": {"text/csv": {}, "application/x-npz": {}, "application/json": {}}}},
    summary="Download a generalized mode: the skill run with its weights, at a rate",
)
def export_mode(generalizer_id: GeneralizerId, body: ModeExportIn, studio: StudioDep) -> Response:
    return attachment(studio.export_mode(generalizer_id, body.query, body.format, body.rate, body.mode).file)


@router.post(
    "/{generalizer_id}/replay",
    response_model=ReplayOut,
    summary="Run the generalized motion in the generalizer's task and store the execution",
)
def replay_generalizer(generalizer_id: GeneralizerId, body: ReplayIn, studio: StudioDep) -> ReplayOut:
    replay = ReplayOut.of(studio.replay(generalizer_id, body.query, body.n_samples, body.seed, body.rank))
    return replay.model_copy(update={"details": finite_json(replay.details)})


def _generalizer(view: GeneralizerView) -> GeneralizerOut:
    out = GeneralizerOut.model_validate(view)
    return out.model_copy(update={"metrics": finite_json(out.metrics), "config": finite_json(out.config)})
