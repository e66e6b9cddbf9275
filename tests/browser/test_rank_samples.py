""" "Rank samples" in the Generalize folder, with the real mouse: the studio checks the modes and
samples of a hit-ball generalizer in the task's simulation, learns which succeed, shows each
mode's predicted success and then replays the best-ranked candidate."""

from __future__ import annotations

import numpy as np
from playwright.sync_api import expect

from .conftest import BrowserSession
from .studio_fixtures import HALF_RESOLUTION, StudioServer, open_studio, train_generalizer
from .support import wait_for
from .test_skill_management import SHOTS, choose, click_button
from .test_studio import EXPECT_MS, HIT_BALL, REPLAY_SPEED, unexpected_console_errors


def test_rank_samples_then_replay_runs_the_best_ranked_candidate(
    server: StudioServer, browser_page: BrowserSession
) -> None:
    page, front = browser_page.page, server.front
    front.replay_speed = REPLAY_SPEED
    front.generalize.rank_tasks, front.generalize.rank_draws = 4, 2  # 12 rollouts: a test's budget
    open_studio(browser_page, server, HALF_RESOLUTION)
    skill_id = server.skill_id(HIT_BALL)
    generalizer_id = train_generalizer(server, skill_id, "stops (kernel)", "kernel_regression", {})
    choose(page, "Skill", HIT_BALL)
    wait_for(lambda: front.generalize.folder.visible, message="the Generalize folder")
    shown = len(front.notifier.history)
    click_button(page, "Rank samples")

    def ranked() -> tuple[str, str, str] | None:
        return next(
            (n for n in list(front.notifier.history)[shown:] if n[0].startswith(("Samples", "Ranking"))), None
        )

    title, body, _ = wait_for(
        ranked, timeout=180.0, message=lambda: f"no ranking outcome: {front.notifier.history}"
    )
    assert title == "Samples ranked", body
    metrics = server.get(f"/api/generalizers/{generalizer_id}")["metrics"]["ranker"]
    assert body.startswith(f"{metrics['last_solved']} of 12 checked candidates succeeded")

    wait_for(lambda: "Replay runs" in front.generalize.info.content, message="the ranked query")
    label = front.generalize.labels[0].text
    assert label.startswith("mode 1: ") and " · success " in label
    expect(page.get_by_text("Replay runs", exact=False)).to_be_visible(timeout=EXPECT_MS)
    query = front.generalize.last_query
    assert query is not None and query.best is not None
    kind, index = query.best
    if kind == "sample":  # the best-ranked sample is drawn dashed beside the modes
        assert "/generalize/best" in [h.name for h in front.generalize.modes]
    page.screenshot(path=str(SHOTS / "rank_samples.png"))

    shown = len(front.notifier.history)
    click_button(page, "Replay")

    def outcome() -> tuple[str, str, str] | None:
        return next((n for n in list(front.notifier.history)[shown:] if n[0] in ("success", "failure")), None)

    _, body, _ = wait_for(
        outcome, timeout=60.0, message=lambda: f"no replay outcome: {front.notifier.history}"
    )
    expected = f"mode {index + 1}" if kind == "mode" else f"sample {index + 1}"
    assert f"It ran {expected} (predicted success" in body, body
    (replay,) = [e for e in server.get(f"/api/skills/{skill_id}/executions") if e["kind"] == "replay"]
    assert replay["details"]["details"]["candidate"] == expected
    best_weights = query.modes[index].weights if kind == "mode" else None
    if best_weights is not None:
        np.testing.assert_allclose(replay["details"]["weights"], best_weights)
    page.screenshot(path=str(SHOTS / "rank_samples_replayed.png"))
    assert not unexpected_console_errors(browser_page), browser_page.console_errors
