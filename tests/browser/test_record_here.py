""" "Record a demonstration here" (thesis 6.2.1) with the real mouse: a via-point dragged far out of
the demonstrated band makes the Via-points folder say how far, warns, and offers to record; the
recording taught there is stored and the skill refit with it."""

from __future__ import annotations

import numpy as np
from playwright.sync_api import expect

from app.studio.drawing import N_STEPS

from .conftest import BrowserSession
from .studio_fixtures import (
    CANVAS,
    HALF_RESOLUTION,
    RENDER_TIMEOUT,
    StudioServer,
    click_now,
    open_studio,
    wait_for_via_point,
)
from .support import Gizmo, arrow_grab, drag_from_here, hover_until, wait_for
from .test_session_controls import EXPECT_MS, REACH, SHOTS, button
from .test_studio import unexpected_console_errors

RECORD_HERE = "Record a demonstration here"


def test_a_via_point_dragged_out_of_the_band_asks_for_a_demonstration_recorded_and_fitted_there(
    server: StudioServer, browser_page: BrowserSession
) -> None:
    page, front, studio = browser_page.page, server.front, server.studio
    sim = studio.simulation()
    SHOTS.mkdir(exist_ok=True)
    _, camera = open_studio(browser_page, server, HALF_RESOLUTION)
    skill_id = server.skill_id(REACH)
    generate = f"/api/skills/{skill_id}/generate"
    trajectory = server.post(generate, {"n_steps": N_STEPS})
    assert trajectory["departure"]["peak_sigma"] == 0.0
    k = int(np.argmin(np.abs(np.asarray(trajectory["phase"]) - 0.5)))
    on_mean = np.asarray(trajectory["positions"][k])
    server.post(f"/api/skills/{skill_id}/via-points", {"phase": 0.5, "position": on_mean.tolist()})
    wait_for(lambda: "via_0" in front.trajectory.gizmos, message="the via-point's gizmo")
    expect(page.get_by_text("Departure from the demonstrations: 0.0 σ")).to_be_visible(timeout=EXPECT_MS)
    expect(page.get_by_role("button", name=RECORD_HERE)).to_be_hidden()

    # drag the via-point 8 cm (or 80 px) off the mean: the demonstrations vary by 1.3-1.6 cm there
    target = Gizmo.from_handle(front.trajectory.gizmos["via_0"])
    grab = arrow_grab(camera, target, server.gizmos(exclude=target.name), viewport=CANVAS)
    hover_until(page, grab.start_px, timeout=RENDER_TIMEOUT)
    drag_from_here(page, grab.start_px, grab.end_px(min(80.0, 0.08 * grab.pixels_per_metre)))
    moved = wait_for_via_point(server, skill_id, "drag")
    assert float(np.linalg.norm(np.asarray(moved["position"]) - on_mean)) > 0.04
    departure = server.post(generate, {"n_steps": 11})["departure"]
    assert departure["ask_for_demonstration"], departure

    offer = page.get_by_role("button", name=RECORD_HERE)
    expect(offer).to_be_visible(timeout=EXPECT_MS)
    expect(page.get_by_text(f"{departure['peak_sigma']:.1f} σ", exact=False).first).to_be_visible()
    expect(page.get_by_text("Beyond 3 σ", exact=False)).to_be_visible()
    warned = [n for n in front.notifier.history if n[0] == "Beyond the demonstrations"]
    assert len(warned) == 1 and warned[0][2] == "warning", list(front.notifier.history)
    offer.scroll_into_view_if_needed()
    page.screenshot(path=str(SHOTS / "record_here_offer.png"))

    # record there: the hand gizmo appears; drag it up, stop: stored and refit with it
    before = studio.skills.get(skill_id)
    click_now(page, offer)
    wait_for(lambda: front.correction.visible and sim.recording, message="the recording did not start")
    hand = Gizmo.from_handle(front.correction.gizmo)
    grab = arrow_grab(camera, hand, server.gizmos(exclude=hand.name), viewport=CANVAS)
    hover_until(page, grab.start_px, timeout=RENDER_TIMEOUT)
    drag_from_here(page, grab.start_px, grab.end_px(min(90.0, 0.09 * grab.pixels_per_metre)), steps=4)
    expect(button(page, "Stop recording")).to_contain_text(" mm", timeout=EXPECT_MS)
    click_now(page, button(page, "Stop recording"))
    wait_for(
        lambda: any(title == "Fitted" for title, _, _ in list(front.notifier.history)),
        timeout=60.0,
        message=lambda: f"the skill was not refit: {list(front.notifier.history)}",
    )
    recorded = next(body for title, body, _ in front.notifier.history if title.startswith("Demonstration "))
    assert recorded.endswith("Refitting the skill with it."), recorded
    after = studio.skills.get(skill_id)
    assert after.n_demonstrations == before.n_demonstrations + 1
    assert after.revision == before.revision + 1  # the refit is one undoable revision
    assert [v["id"] for v in server.via_points(skill_id)] == [moved["id"]]  # the via-point is kept
    page.screenshot(path=str(SHOTS / "record_here_refit.png"))
    assert not unexpected_console_errors(browser_page), browser_page.console_errors
