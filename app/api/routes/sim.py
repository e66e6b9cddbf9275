"""The live simulation: select a skill, play/pause/stop/resume/reset, seek, speed, correct,
accept the correction as a via-point, and teach by dragging; run a chapter-5 task instead of a
skill (docking, board wiping, bimanual carrying, compliant wiping), move its leader, push the arm. 409 when the studio runs without
a simulation.

Each command is applied by the simulation's thread at its next control tick; the route returns
the state after it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from fastapi import APIRouter

from app.api.deps import StudioDep
from app.api.schemas import (
    CONFLICT,
    NOT_FOUND,
    AcceptIn,
    CorrectIn,
    DemonstrationOut,
    LeaderPoseIn,
    LeaderViaPointIn,
    PushIn,
    SeekIn,
    SelectIn,
    SimState,
    SpeedIn,
    TaskStartIn,
    TeachStartIn,
    TeachStopIn,
    ViaPointOut,
)
from vmp.taskspace import PoseViaPoint

router = APIRouter(prefix="/sim", tags=["simulation"], responses={**NOT_FOUND, **CONFLICT})


@router.get("", response_model=SimState, summary="What the simulation does now")
def get_state(studio: StudioDep) -> Any:
    return studio.sim_state()


@router.post("/select", response_model=SimState, summary="Make a skill the one the simulation plays")
def select(body: SelectIn, studio: StudioDep) -> Any:
    return studio.select(body.skill_id)


@router.post("/play", response_model=SimState, summary="Play the selected skill from the current phase")
def play(studio: StudioDep) -> Any:
    return studio.sim_command("play")


@router.post("/pause", response_model=SimState, summary="Freeze the phase (the hand holds the skill's pose)")
def pause(studio: StudioDep) -> Any:
    return studio.sim_command("pause")


@router.post("/stop", response_model=SimState, summary="Stop and hold the hand where it is (to correct it)")
def stop(studio: StudioDep) -> Any:
    return studio.sim_command("stop")


@router.post("/resume", response_model=SimState, summary="Continue from the current phase")
def resume(studio: StudioDep) -> Any:
    return studio.sim_command("resume")


@router.post("/reset", response_model=SimState, summary="Back to the home pose, phase 1")
def reset(studio: StudioDep) -> Any:
    return studio.sim_command("reset")


@router.post("/seek", response_model=SimState, summary="Jump to a phase")
def seek(body: SeekIn, studio: StudioDep) -> Any:
    return studio.sim_command("seek", phase=body.phase)


@router.post("/speed", response_model=SimState, summary="Temporal factor of the playback")
def speed(body: SpeedIn, studio: StudioDep) -> Any:
    return studio.sim_command("speed", factor=body.factor)


@router.post("/correct", response_model=SimState, summary="Hold and move the hand to a pose")
def correct(body: CorrectIn, studio: StudioDep) -> Any:
    return studio.sim_command("correct", position=list(body.position), orientation=list(body.orientation))


@router.post(
    "/accept",
    response_model=ViaPointOut,
    status_code=201,
    summary="Store the held hand pose as a via-point at the current phase (source 'correction')",
)
def accept(studio: StudioDep, body: AcceptIn | None = None) -> Any:
    return studio.accept_correction((body or AcceptIn()).tolerance)


@router.post("/teach/start", response_model=SimState, summary="Select a skill and record the dragged hand")
def teach_start(body: TeachStartIn, studio: StudioDep) -> Any:
    return studio.start_teaching(body.skill_id)


@router.post(
    "/teach/stop",
    response_model=DemonstrationOut,
    status_code=201,
    summary="Stop recording and store the recording as a demonstration (source 'teach')",
)
def teach_stop(studio: StudioDep, body: TeachStopIn | None = None) -> Any:
    return studio.stop_teaching((body or TeachStopIn()).name)


@router.post("/task/start", response_model=SimState, summary="Run a chapter-5 task instead of a skill")
def task_start(body: TaskStartIn, studio: StudioDep) -> Any:
    return studio.start_task(body.name)


@router.post("/task/stop", response_model=SimState, summary="End the task and return to the skills")
def task_stop(studio: StudioDep) -> Any:
    return studio.stop_task()


@router.post(
    "/task/leader", response_model=SimState, summary="Move the task's leader (target, board, left hand)"
)
def task_leader(body: LeaderPoseIn, studio: StudioDep) -> Any:
    studio.simulation().set_leader_pose(list(body.pose))
    return studio.sim_state()


@router.post("/task/push", response_model=SimState, summary="Push a body of the task's scene for a while")
def task_push(body: PushIn, studio: StudioDep) -> Any:
    studio.simulation().push(body.body, list(body.force), body.duration)
    return studio.sim_state()


@router.post(
    "/task/via-point",
    response_model=SimState,
    summary="Add a via-point to the task's leader (bimanual carrying)",
)
def task_via_point(body: LeaderViaPointIn, studio: StudioDep) -> Any:
    point = PoseViaPoint(
        body.phase,
        position=None if body.position is None else np.array(body.position),
        orientation=None if body.orientation is None else np.array(body.orientation),
    )
    studio.simulation().add_leader_via_point(point)
    return studio.sim_state()
