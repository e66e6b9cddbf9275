"""What the task panel says about a running task: the controller's state and why, with units."""

from __future__ import annotations

import math
from types import MappingProxyType

import pytest

from app.sim.loop import ControllerStatus
from app.studio.readouts import progress_text
from app.studio.task_readout import describe, progress

COMPLIANT = {
    "stiffness": 0.0,
    "abnormal_score": -412.4,
    "threshold": -231.9,
    "score": -80.0,
    "normal_force": 20.3,
    "target_force": 8.0,
    "predicted_force": 8.1,
    "force_error": 12.2,
    "explained_by": 1.0,
    "push_force": 38.6,
    "tracking_error": 0.0612,
    "stage_time": 0.84,
    "recovery_time": 0.0,
    "mode": 1.0,
    "model_ready": 1.0,
    "period": 2.0,
}


def status(stage: str, phase: float, **readout: float) -> ControllerStatus:
    return ControllerStatus(phase, stage, None, MappingProxyType({**COMPLIANT, **readout}))


def test_periodic_tasks_count_cycles_and_discrete_ones_the_share_done():
    assert progress_text(0.0, periodic=True) == "cycle 1, 0 %"
    assert progress_text(2 * math.pi * 2.42, periodic=True) == "cycle 3, 42 %"
    assert progress("board-wiping", 2 * math.pi * 13.99) == "cycle 14, 99 %"
    assert progress("docking", 0.25) == "75 % done"


def test_compliant_says_how_far_the_force_is_from_the_models_prediction():
    text = describe("compliant-wiping", status("compliant", 2 * math.pi * 4.5), 12.34)
    assert text.split("  \n") == [
        "**compliant-wiping** · compliant · cycle 5, 50 % · t 12.3 s",
        "compliant: force 12.2 N above the model's prediction (20.3 N measured, 8.1 N predicted); "
        "abnormal score -412 < threshold -232",
        "stiffness 0 % of max · tracking error 61 mm · push 39 N · 0.8 s in this stage",
    ]


@pytest.mark.parametrize(
    ("stage", "readout", "line"),
    [
        (
            "recovering",
            {"explained_by": 2.0},
            "recovering: second model: the arm at rest is what the recovery model expects; "
            "stiffness rising, returning over the stroke before pressing",
        ),
        ("wiping", {"normal_force": 8.04}, "stiff: tracking, 8.0 N for 8.0 N, as the model predicts"),
        (
            "wiping",
            {"recovery_time": 0.774},
            "stiff: tracking, 20.3 N for 8.0 N, as the model predicts; stiff again 0.77 s after the last push ended",
        ),
        ("wiping", {"model_ready": 0.0}, "stiff: tracking; force models still training (no adaptation yet)"),
        ("approaching", {}, "approaching: moving stiffly over the stroke's start"),
    ],
)
def test_each_stage_of_compliant_wiping_says_what_the_controller_does(stage, readout, line):
    assert describe("compliant-wiping", status(stage, 0.0, **readout), 1.0).split("  \n")[1] == line


def test_leader_follower_tasks_show_their_error_in_millimetres():
    docking = ControllerStatus(0.4, "docking", None, MappingProxyType({"relative_position_error": 0.0123}))
    assert describe("docking", docking, 3.0) == (
        "**docking** · docking · 60 % done · t 3.0 s  \nfollower error in the leader's frame: 12.3 mm"
    )


def test_a_snapshot_of_the_task_before_a_switch_is_described_without_compliant_figures():
    board = ControllerStatus(0.0, "approach", None, MappingProxyType({"contact_force": 0.0}))
    assert describe("compliant-wiping", board, 0.5) == (
        "**compliant-wiping** · approach · cycle 1, 0 % · t 0.5 s  \ncontact force 0.0 N"
    )
