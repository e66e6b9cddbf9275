"""The leader of each chapter-5 task, decided from demonstrations generated in its scene (sec. 6.2.3)."""

from __future__ import annotations

import pytest

from app.sim.controller import site_pose
from app.sim.leader_choice import N_DEMOS, decide_task_leader, task_demos
from app.sim.scene import Scene
from vmp.exceptions import ConfigError


@pytest.mark.parametrize(
    ("name", "names", "leader"),
    [
        ("bimanual", ("left hand", "right hand"), "left hand"),
        ("board-wiping", ("hand", "board"), "board"),
        ("docking", ("target", "hand"), None),  # a still target: the frames cannot be told apart
    ],
)
def test_each_task_has_its_leader(name, names, leader):
    choice = decide_task_leader(name)
    assert (choice.names, choice.leader, choice.n_demos) == (names, leader, N_DEMOS)
    if leader is None:
        assert choice.ratio < 2.0
    else:
        assert choice.ratio > 5.0
        assert choice.summary().startswith(f"Leader: {leader} (spread in its frame ")


def test_the_bimanual_demonstrations_start_at_the_hands_home_poses():
    demos, _ = task_demos("bimanual")
    left = site_pose(Scene.load("bimanual"), "left")
    for _, a, _ in demos:
        assert abs(a[0, :3] - left[:3]).max() <= 0.05 + 0.005  # drawn within 5 cm, plus noise


def test_compliant_wiping_has_no_leader_to_decide():
    with pytest.raises(
        ConfigError, match=r"'compliant-wiping' has no two moving things.*docking, board-wiping, bimanual"
    ):
        decide_task_leader("compliant-wiping")
