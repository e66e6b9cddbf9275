"""The live simulation: the robots and their scenes, load one; select a skill (on its own or
another robot), play/pause/stop/resume/reset, seek, speed, correct,
accept the correction as a via-point, and teach by dragging; run a chapter-5 task instead of a
skill (docking, board wiping, bimanual carrying, compliant wiping), move its leader, push the arm,
decide which of its two moving things leads;
download the last run's execution log (MCAP). 409 when the studio runs without a simulation.

Each route maps its body to one typed method of the simulation service
(:class:`app.service.simulation.Simulation`), applied by the simulation loop's thread before
its next control tick, and returns the state after it.
"""

from __future__ import annotations

from typing import Annotated, Any

import numpy as np
from fastapi import APIRouter, Query, Response

from app.api.deps import ENGINE_LANE, StudioDep
from app.api.downloads import attachment
from app.api.schemas import (
    CONFLICT,
    NOT_FOUND,
    AcceptIn,
    CorrectIn,
    DemonstrationOut,
    LeaderChoiceOut,
    LeaderPoseIn,
    LeaderViaPointIn,
    PushIn,
    RobotOut,
    SceneIn,
    SeekIn,
    SelectIn,
    SimState,
    SpeedIn,
    TaskStartIn,
    TeachStartIn,
    TeachStopIn,
    ViaPointOut,
)
from app.io.exports import encode_run_mcap
from app.service import simulation as service
from app.sim.live_tasks import LiveTaskName
from app.sim.robots import RobotEntry
from vmp.taskspace import PoseViaPoint

router = APIRouter(prefix="/sim", tags=["simulation"], responses={**NOT_FOUND, **CONFLICT})


def _out(state: service.SimState) -> SimState:
    return SimState.model_validate(state)


@router.get(
    "/last-run",
    summary="The execution log of the last run of a skill, as ROS 2 MCAP",
    description=(
        "What the simulation did while the running or last run of a skill played, at the snapshot "
        "rate: `/joint_states` (JointState), `/<arm>/hand_pose` and `/<arm>/planned_pose` "
        "(PoseStamped, world frame, quaternions x, y, z, w) and `/<arm>/wrist_wrench` (WrenchStamped, "
        "in the wrist sensor's site frame), stamped with the simulation time. 409 before the first run."
    ),
    response_class=Response,
    responses={200: {"content": {"application/x-mcap": {}}}},
)
def last_run(studio: StudioDep) -> Response:
    return attachment(encode_run_mcap(studio.simulation().last_run()))


@router.get("", response_model=SimState, summary="What the simulation does now")
def get_state(studio: StudioDep) -> SimState:
    return _out(studio.simulation().state())


@router.get("/robots", response_model=list[RobotOut], summary="The robots, their scenes and arms")
def list_robots(studio: StudioDep) -> list[RobotEntry]:
    return studio.robots()


@router.post("/scene", response_model=SimState, summary="Load a scene (another robot) with no skill active")
def load_scene(body: SceneIn, studio: StudioDep) -> SimState:
    return _out(studio.load_scene(body.scene))


@router.post("/select", response_model=SimState, summary="Make a skill the one the simulation plays")
def select(body: SelectIn, studio: StudioDep) -> SimState:
    return _out(studio.select(body.skill_id, body.scene, body.arm))


@router.post("/play", response_model=SimState, summary="Play the selected skill from the current phase")
def play(studio: StudioDep) -> SimState:
    sim = studio.simulation()
    sim.play()
    return _out(sim.state())


@router.post("/pause", response_model=SimState, summary="Freeze the phase (the hand holds the skill's pose)")
def pause(studio: StudioDep) -> SimState:
    sim = studio.simulation()
    sim.pause()
    return _out(sim.state())


@router.post("/stop", response_model=SimState, summary="Stop and hold the hand where it is (to correct it)")
def stop(studio: StudioDep) -> SimState:
    sim = studio.simulation()
    sim.stop()
    return _out(sim.state())


@router.post("/resume", response_model=SimState, summary="Continue from the current phase")
def resume(studio: StudioDep) -> SimState:
    sim = studio.simulation()
    sim.resume()
    return _out(sim.state())


@router.post("/reset", response_model=SimState, summary="Back to the home pose, phase 1")
def reset(studio: StudioDep) -> SimState:
    sim = studio.simulation()
    sim.reset()
    return _out(sim.state())


@router.post("/seek", response_model=SimState, summary="Jump to a phase")
def seek(body: SeekIn, studio: StudioDep) -> SimState:
    sim = studio.simulation()
    sim.seek(body.phase)
    return _out(sim.state())


@router.post("/speed", response_model=SimState, summary="Temporal factor of the playback")
def speed(body: SpeedIn, studio: StudioDep) -> SimState:
    sim = studio.simulation()
    sim.set_speed(body.factor)
    return _out(sim.state())


@router.post("/correct", response_model=SimState, summary="Hold and move the hand to a pose")
def correct(body: CorrectIn, studio: StudioDep) -> SimState:
    sim = studio.simulation()
    sim.correct(list(body.position), list(body.orientation))
    return _out(sim.state())


@router.post(
    "/accept",
    response_model=ViaPointOut,
    status_code=201,
    summary="Store the held hand pose as a via-point at the current phase (source 'correction')",
)
def accept(studio: StudioDep, body: AcceptIn | None = None) -> Any:
    return studio.accept_correction((body or AcceptIn()).tolerance)


@router.post("/teach/start", response_model=SimState, summary="Select a skill and record the dragged hand")
def teach_start(body: TeachStartIn, studio: StudioDep) -> SimState:
    return _out(studio.start_teaching(body.skill_id))


@router.post(
    "/teach/stop",
    response_model=DemonstrationOut,
    status_code=201,
    summary="Stop recording and store the recording as a demonstration (source 'teach')",
)
def teach_stop(studio: StudioDep, body: TeachStopIn | None = None) -> Any:
    return studio.stop_teaching((body or TeachStopIn()).name).demonstration.summary


@router.post("/task/start", response_model=SimState, summary="Run a chapter-5 task instead of a skill")
def task_start(body: TaskStartIn, studio: StudioDep) -> SimState:
    return _out(studio.start_task(body.name, body.robot))


@router.post("/task/stop", response_model=SimState, summary="End the task and return to the skills")
def task_stop(studio: StudioDep) -> SimState:
    return _out(studio.stop_task())


@router.get(
    "/task/{name}/leader",
    response_model=LeaderChoiceOut,
    dependencies=[ENGINE_LANE],  # generates and compares demonstrations
    summary="Which of the task's two moving things leads, with the evidence",
    description=(
        "Decided from the task's generated demonstrations (sec. 6.2.3): the leader is the thing in whose "
        "frame the other's demonstrations vary least (RMS position spread across demonstrations on a "
        "common phase grid, in m), undecided when the spreads are within a factor of 2. 422 for a task "
        "with no second moving thing (compliant-wiping)."
    ),
)
def task_leader_choice(
    name: LiveTaskName,
    studio: StudioDep,
    robot: Annotated[
        str | None,
        Query(
            pattern=r"^[A-Za-z_][A-Za-z0-9_]*$",
            max_length=100,
            description="Robot whose scene of the task anchors the demonstrations; default the humanoid",
        ),
    ] = None,
) -> LeaderChoiceOut:
    choice = studio.leader_choice(name, robot)
    return LeaderChoiceOut.model_validate(
        {**vars(choice), "follower": choice.follower, "decided": choice.decided, "summary": choice.summary()}
    )


@router.post(
    "/task/leader", response_model=SimState, summary="Move the task's leader (target, board, left hand)"
)
def task_leader(body: LeaderPoseIn, studio: StudioDep) -> SimState:
    sim = studio.simulation()
    sim.set_leader_pose(list(body.pose))
    return _out(sim.state())


@router.post("/task/push", response_model=SimState, summary="Push a body of the task's scene for a while")
def task_push(body: PushIn, studio: StudioDep) -> SimState:
    sim = studio.simulation()
    sim.push(body.body, list(body.force), body.duration)
    return _out(sim.state())


@router.post(
    "/task/via-point",
    response_model=SimState,
    summary="Add a via-point to the task's leader (bimanual carrying)",
)
def task_via_point(body: LeaderViaPointIn, studio: StudioDep) -> SimState:
    point = PoseViaPoint(
        body.phase,
        position=None if body.position is None else np.array(body.position),
        orientation=None if body.orientation is None else np.array(body.orientation),
    )
    sim = studio.simulation()
    sim.add_leader_via_point(point)
    return _out(sim.state())
