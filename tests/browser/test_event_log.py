"""The "Event log" folder keeps results and errors in full after their notifications close."""

from __future__ import annotations

import re
import tempfile
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np
from playwright.sync_api import expect

from app.studio.generalize_view import N_TRY

from .conftest import BrowserSession
from .studio_fixtures import (
    CANVAS,
    HALF_RESOLUTION,
    StudioServer,
    click_now,
    open_studio,
    train_generalizer,
)
from .support import wait_for

#: Screenshots of what the tests assert, outside the repository.
SHOTS = Path(tempfile.gettempdir()) / "vmp-shots"
REACH = "reach to the gap"
EXPECT_MS = 60_000


def toasts(page: Any, text: str) -> list[dict[str, float]]:
    """Boxes of the notifications showing ``text``: drawn at the left, the GUI panel is at the right.

    Read in one step in the page: a notification may close while they are read.
    """
    boxes = page.get_by_text(text).evaluate_all(
        "elements => elements.map(e => { const r = e.getBoundingClientRect();"
        " return {x: r.x, y: r.y, width: r.width, height: r.height}; })"
    )
    return [box for box in boxes if box["width"] > 0 and box["x"] < CANVAS[0] / 2]


def test_the_log_keeps_a_failure_and_a_success_after_their_toasts_close(
    server: StudioServer, browser_page: BrowserSession
) -> None:
    page, history = browser_page.page, server.front.notifier.history
    open_studio(browser_page, server, HALF_RESOLUTION)
    skill_id = server.skill_id(REACH)
    listed = server.get(f"/api/skills/{skill_id}/demonstrations")[0]
    first = server.get(f"/api/skills/{skill_id}/demonstrations/{listed['id']}")
    higher = np.asarray(first["values"])
    higher[:, 2] += 0.03  # the same reach, 3 cm higher
    demo = {"name": "higher", "times": first["times"], "values": higher.tolist()}
    server.post(f"/api/skills/{skill_id}/demonstrations", {"demonstrations": [demo]})
    before = server.get(f"/api/skills/{skill_id}")
    mean_before = np.asarray(server.post(f"/api/skills/{skill_id}/generate", {"n_steps": 3})["positions"])
    undo = page.get_by_role("button", name="Undo", exact=True)
    expect(undo).to_be_disabled(timeout=EXPECT_MS)  # nothing to undo yet

    click_now(page, page.get_by_text("Chapter 5 tasks", exact=True))
    click_now(page, page.get_by_role("button", name="Start task"))  # no task chosen: an error
    failure = ("Error", "choose a task in the 'Task' dropdown first", "error")
    wait_for(lambda: failure in history, message=lambda: f"{failure} not notified: {list(history)}")
    wait_for(lambda: toasts(page, failure[1]), page=page, message="no error notification drawn")
    assert server.via_points(skill_id) == [] and server.get(f"/api/skills/{skill_id}") == before

    click_now(page, page.get_by_role("button", name="Fit from demos"))
    success = ("Fitted", f"{REACH}: {before['n_demonstrations']} demonstration(s)", "success")
    wait_for(lambda: success in history, message=lambda: f"{success} not notified: {list(history)}")
    wait_for(lambda: toasts(page, success[1]), page=page, message="no success notification drawn")
    mean_after = np.asarray(server.post(f"/api/skills/{skill_id}/generate", {"n_steps": 3})["positions"])
    assert mean_after[1, 2] - mean_before[1, 2] > 0.003  # the refit averages the higher reach in

    wait_for(
        lambda: not toasts(page, failure[1]) and not toasts(page, success[1]),
        timeout=60.0,
        page=page,
        message="the notifications did not close",
    )
    entries = page.get_by_text(re.compile(r"^\d\d:\d\d:\d\d · (success · Fitted|error · Error)"))
    expect(entries).to_have_count(2, timeout=EXPECT_MS)
    entries.last.scroll_into_view_if_needed()
    texts = [" ".join(text.split()) for text in entries.all_inner_texts()]
    assert re.fullmatch(rf"\d\d:\d\d:\d\d · success · Fitted {re.escape(success[1])}", texts[0]), texts
    older_entry = rf"\d\d:\d\d:\d\d · error · Error {re.escape(failure[1])}"
    assert re.fullmatch(older_entry, texts[1]), texts  # newest first
    boxes = [entries.nth(k).bounding_box() for k in range(2)]
    assert all(box is not None and box["x"] > CANVAS[0] / 2 for box in boxes)  # in the GUI panel
    SHOTS.mkdir(exist_ok=True)
    page.screenshot(
        path=str(SHOTS / "test_the_log_keeps_a_failure_and_a_success_after_their_toasts_close.png")
    )


def test_try_samples_shows_progress_until_its_result_replaces_it(
    server: StudioServer, browser_page: BrowserSession
) -> None:
    page, front = browser_page.page, server.front
    front.replay_speed = 20.0  # the frames' playback is not what this test watches
    open_studio(browser_page, server, HALF_RESOLUTION)
    skill_id = server.skill_id("hit ball")
    generalizer_id = train_generalizer(server, skill_id, "stops (gpr)", "gpr", {"variance": 1.0})
    skill = page.get_by_label("Skill", exact=True)
    expect(skill).to_have_value(REACH, timeout=EXPECT_MS)
    click_now(page, skill)
    option = page.get_by_role("option", name="hit ball", exact=True)
    expect(option).to_be_visible(timeout=EXPECT_MS)
    click_now(page, option)
    wait_for(
        lambda: front.skill_id == skill_id and front.generalize.folder.visible, message="hit ball not shown"
    )
    assert front.generalize.generalizer_id() == generalizer_id

    shown = len(front.notifier.history)
    click_now(page, page.get_by_role("button", name="Try samples", exact=True))
    progress = f"Trying up to {N_TRY} samples"
    wait_for(
        lambda: toasts(page, progress), timeout=60.0, page=page, message="no progress notification drawn"
    )
    SHOTS.mkdir(exist_ok=True)
    page.screenshot(path=str(SHOTS / "test_try_samples_shows_progress_until_its_result_replaces_it-1.png"))

    def result() -> tuple[str, str, str] | None:
        return next((n for n in list(front.notifier.history)[shown:] if " after " in n[0]), None)

    title, body, _level = wait_for(
        result, timeout=120.0, message=lambda: f"no result: {list(front.notifier.history)}"
    )
    wait_for(lambda: toasts(page, title), timeout=60.0, page=page, message="the result is not drawn")
    wait_for(lambda: not toasts(page, progress), timeout=60.0, page=page, message="the progress stayed")
    (tried,) = [e for e in server.get(f"/api/skills/{skill_id}/executions") if e["kind"] == "samples"]
    assert (
        title
        == f"{'succeeded' if tried['outcome'] == 'success' else 'failed'} after {tried['details']['tries']} tries"
    )
    assert datetime.fromisoformat(tried["started_at"]) <= datetime.fromisoformat(tried["finished_at"])
    entry = page.get_by_text(re.compile(rf"^\d\d:\d\d:\d\d · \w+ · {re.escape(title)}"))
    expect(entry).to_have_count(1, timeout=EXPECT_MS)
    assert body in " ".join(entry.inner_text().split())
    entry.scroll_into_view_if_needed()
    page.screenshot(path=str(SHOTS / "test_try_samples_shows_progress_until_its_result_replaces_it-2.png"))
