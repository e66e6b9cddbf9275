""" "Improve" in the Generalize folder, with the real mouse and keyboard: the studio searches the
hit-ball skill's weights at the marker in the task's simulation, draws the learning curve as each
update ends, and stores the best weights as a revision of the skill; Undo returns to the weights
before it; a second run is stopped after its first update and keeps its best."""

from __future__ import annotations

import numpy as np
from playwright.sync_api import expect

from app.seed import EXAMPLES

from .conftest import BrowserSession
from .studio_fixtures import (
    HALF_RESOLUTION,
    StudioServer,
    click_now,
    open_studio,
    slider_thumb,
    train_generalizer,
)
from .support import wait_for
from .test_skill_management import SHOTS, choose, click_button
from .test_studio import EXPECT_MS, HIT_BALL, unexpected_console_errors


def test_improve_draws_its_curve_stores_a_revision_and_stop_keeps_the_best(
    server: StudioServer, browser_page: BrowserSession
) -> None:
    page, front = browser_page.page, server.front
    improver = front.generalize.improver
    improver.batch_size, improver.workers = 3, 1  # 3 rollouts per update in this process: a test's budget
    open_studio(browser_page, server, HALF_RESOLUTION)
    skill_id = server.skill_id(HIT_BALL)
    train_generalizer(server, skill_id, "stops (kernel)", "kernel_regression", {})
    choose(page, "Skill", HIT_BALL)
    wait_for(lambda: front.generalize.folder.visible, message="the Generalize folder")
    with np.load(EXAMPLES, allow_pickle=False) as data:
        target = data["hit_ball_stops"][0]  # where the mode stops the ball 17 cm away: room to improve
    front.generalize.query(None, target)  # moves the marker there, as a drag would
    revision = server.get(f"/api/skills/{skill_id}")["revision"]
    before = server.studio.skills.position_vmp(skill_id).weight_mean

    choose(page, "Method", "PI^BB")
    updates = slider_thumb(page, "Updates")
    updates.focus()
    page.keyboard.press("Home")  # 1
    page.keyboard.press("ArrowRight")  # 2
    wait_for(lambda: improver.updates.value == 2, message=lambda: f"Updates is {improver.updates.value}")
    shown = len(front.notifier.history)
    click_button(page, "Improve")
    wait_for(lambda: improver.curve, timeout=60.0, message="no point of the learning curve")
    chart = page.locator(".uplot", has_text="stop distance (m) against rollouts")
    expect(chart).to_be_visible(timeout=EXPECT_MS)
    chart.evaluate("element => element.scrollIntoView({block: 'center'})")

    def ended() -> tuple[str, str, str] | None:
        return next(
            (n for n in list(front.notifier.history)[shown:] if "Improve" in n[0] or "improved" in n[0]), None
        )

    title, body, _ = wait_for(ended, timeout=120.0, message=lambda: f"no outcome: {front.notifier.history}")
    expect(page.get_by_role("alert").filter(has_text=body)).to_be_visible(timeout=EXPECT_MS)
    page.screenshot(path=str(SHOTS / "improve_done.png"))  # with the notification, before it closes
    assert title == "Skill improved", body
    assert [point[0] for point in improver.curve] == [0, 3, 6]
    best = improver.curve[-1][1]
    assert body == f"revision {revision + 1}: best stop {100 * best:.1f} cm from the target after 6 rollouts"
    assert server.get(f"/api/skills/{skill_id}")["revision"] == revision + 1
    expect(page.get_by_text(f"revision {revision + 1}: best stop", exact=False).first).to_be_visible(
        timeout=EXPECT_MS
    )

    # Undo: the weights before the run
    click_button(page, "Undo")
    wait_for(
        lambda: server.get(f"/api/skills/{skill_id}")["revision"] == revision,
        message="Undo did not return to the revision before the run",
    )
    np.testing.assert_array_equal(server.studio.skills.position_vmp(skill_id).weight_mean, before)

    # a longer CMA-ES run, stopped with the mouse after its first update: it keeps the best found
    choose(page, "Method", "CMA-ES")
    updates.focus()
    page.keyboard.press("End")  # 200
    wait_for(lambda: improver.updates.value == 200, message=lambda: f"Updates is {improver.updates.value}")
    shown, first_job = len(front.notifier.history), improver.job_id
    click_button(page, "Improve")
    wait_for(
        lambda: improver.job_id != first_job and len(improver.curve) > 1, timeout=60.0, message="no update"
    )
    stop = page.get_by_role("button", name="Stop improving", exact=True)
    expect(stop).to_be_enabled(timeout=EXPECT_MS)
    click_now(page, stop)
    title, body, _ = wait_for(ended, timeout=120.0, message=lambda: f"no outcome: {front.notifier.history}")
    chart.evaluate("element => element.scrollIntoView({block: 'center'})")
    expect(page.get_by_role("alert").filter(has_text=body)).to_be_visible(timeout=EXPECT_MS)
    page.screenshot(path=str(SHOTS / "improve_stopped.png"))
    result = server.get(f"/api/jobs/{improver.job_id}")["result"]
    assert result["stored"] and result["stopped"] and result["rollouts"] < 600, result
    assert title == "Skill improved" and body.endswith("(stopped early)"), body
    assert body.startswith(f"revision {revision + 1}: ") and f"after {result['rollouts']} rollouts" in body
    assert (
        server.get(f"/api/skills/{skill_id}")["revision"] == revision + 1
    )  # the undone run's branch is gone
    np.testing.assert_array_equal(
        server.studio.skills.position_vmp(skill_id).weight_mean, result["best_weights"]
    )
    expect(page.get_by_role("button", name="Improve", exact=True)).to_be_enabled(timeout=EXPECT_MS)
    assert not unexpected_console_errors(browser_page), browser_page.console_errors
