"""The "Generalize" folder on a real hit-ball skill with a (fast) kernel-regression generalizer."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from app.seed import EXAMPLES
from app.service import Studio
from app.sim.rollout import HitBallSetup
from app.studio.drawing import PATH_HEIGHT, TABLE_HEIGHT
from app.studio.front import FrontEnd

from .conftest import wait_until


@pytest.fixture
def hit_ball(studio: Studio) -> dict[str, Any]:
    """The hit-ball skill from the bundled paths, with a trained generalizer (stop -> weights)."""
    setup = HitBallSetup()
    config = {"kind": "position", "n_dims": 2, "n_kernels": setup.n_kernels, "elementary": "linear"}
    skill = studio.skills.create("hit ball", config, scene="hit_ball", arm="right")
    with np.load(EXAMPLES, allow_pickle=False) as data:
        times, paths, stops = data["hit_ball_times"], data["hit_ball_paths"], data["hit_ball_stops"]
    demos = [(f"hit {i}", t, p) for i, (t, p) in enumerate(zip(times[:20], paths[:20], strict=True))]
    views = studio.skills.add_demonstrations(skill.id, demos)
    studio.skills.fit(skill.id)
    generalizer = studio.generalizers.create(
        "stops",
        skill.id,
        "kernel_regression",
        ["stop_x", "stop_y"],
        task_name="hit_ball",
        weight_scale=100.0,
    )
    job = studio.generalizers.train(generalizer.id, stops[:20], demonstration_ids=[v.id for v in views])
    wait_until(lambda: studio.job(job.id).status == "done", timeout=30.0, message="training done")
    assert studio.generalizers.get(generalizer.id).trained
    return {"skill": skill, "generalizer": generalizer, "stop": stops[0]}


def test_generalize_folder_queries_and_replays(studio: Studio, hit_ball: dict[str, Any]) -> None:
    front = FrontEnd(studio, port=0, replay_speed=200.0)
    try:
        assert not front.generalize.folder.visible
        front.select_skill(hit_ball["skill"].id)
        assert front.generalize.folder.visible and front.generalize.marker.visible
        assert front.generalize.marker.name == "/generalize/target"
        assert front.generalize.marker.position[2] == pytest.approx(TABLE_HEIGHT)

        result = front.generalize.query(None, hit_ball["stop"])
        assert len(result.modes) == len(front.generalize.modes) >= 1
        assert front.generalize.modes[0].name == "/generalize/mode_0"
        np.testing.assert_allclose(np.asarray(front.generalize.modes[0].points)[:, 2], PATH_HEIGHT, atol=1e-6)
        assert front.generalize.labels[0].text.startswith("mode 1: ")
        np.testing.assert_allclose(front.generalize.target, hit_ball["stop"])  # the marker moved there

        front.generalize.replay(None, hit_ball["stop"]).join(timeout=30.0)
        title, body, _ = front.notifier.history[-1]
        assert title in ("success", "failure") and "m from the target" in body
        replayed = front.generalize.last_replay
        assert replayed is not None and replayed.tries == 1 and len(replayed.frames) > 30  # what it animated

        front.generalize.replay(None, hit_ball["stop"], n_samples=3).join(timeout=30.0)
        assert " after " in front.notifier.history[-1][0] and "tries" in front.notifier.history[-1][0]
        assert not front.generalize.busy
    finally:
        front.stop()


def _drawn_mean(front: FrontEnd) -> np.ndarray:
    """(n, 3) points of the skill's drawn mean."""
    assert front.trajectory.mean is not None
    return np.array(front.trajectory.mean.points)  # a copy: the handle may reuse its array


def test_improve_draws_the_learning_curve_and_stores_a_revision_undo_returns(
    studio: Studio, hit_ball: dict[str, Any]
) -> None:
    front = FrontEnd(studio, port=0)
    skill_id = hit_ball["skill"].id
    before, revision = studio.skills.position_vmp(skill_id).weight_mean, studio.skills.get(skill_id).revision
    try:
        front.select_skill(skill_id)
        drawn = _drawn_mean(front)
        improver = front.generalize.improver
        improver.batch_size, improver.workers, improver.updates.value = 3, 1, 2
        improver.method.value = "PI^BB"
        improver.improve().join(timeout=60.0)
        assert [point[0] for point in improver.curve] == [0, 3, 6]
        assert improver.plot is not None and len(improver.plot.data) == 4
        np.testing.assert_array_equal(improver.plot.data[0], [0.0, 3.0, 6.0])
        assert improver.curve[2][1] <= improver.curve[1][1] <= improver.curve[0][1]
        title, body, _ = front.notifier.history[-1]
        best = improver.curve[-1][1]
        assert title == "Skill improved"
        assert (
            body == f"revision {revision + 1}: best stop {100 * best:.1f} cm from the target after 6 rollouts"
        )
        assert studio.skills.get(skill_id).revision == revision + 1
        assert not improver.improve_button.disabled and improver.stop_button.disabled
        expected = studio.skills.mean(skill_id, front.trajectory.phase)[:, :2]
        wait_until(lambda: np.allclose(_drawn_mean(front)[:, :2], expected), message="redraw")
        assert not np.allclose(_drawn_mean(front), drawn)
        improver.start.value = "the skill's weights"  # from the stored weights, seeded 1 (the second run)
        improver.improve().join(timeout=60.0)
        title, body, _ = front.notifier.history[-1]
        assert title == "Skill improved" and body.startswith(f"revision {revision + 2}: ")
        assert improver.curve[0][1] == pytest.approx(best, abs=1e-9)  # it starts where the first run ended
        front.undo()
        front.undo()
        np.testing.assert_array_equal(studio.skills.position_vmp(skill_id).weight_mean, before)
        wait_until(lambda: np.allclose(_drawn_mean(front), drawn), message="the drawing before")
    finally:
        front.stop()
