"""A teaching session's controls in Chromium with the real mouse: only what the state allows is
enabled, the Phase slider follows playback, and a recorded demonstration is the drag, not the wait.

The studio runs in this process (real service, real-time simulation, viser front end). Buttons
are found by their role and name, as a user reads them; the stored state is read from the
service and REST, what is drawn from the front end's scene nodes and the page's pixels.
Screenshots go to :data:`SHOTS` (outside the repository).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from playwright.sync_api import expect

from app.studio.gizmo_style import HAND_OFFSET
from app.studio.sim_panels import RECORD_DEMO, RECORD_PATH

from .conftest import BrowserSession
from .guide import guide_shot
from .studio_fixtures import (
    CANVAS,
    HALF_RESOLUTION,
    RENDER_TIMEOUT,
    StudioServer,
    click_now,
    open_studio,
    slider_thumb,
    wait_until_drawn,
)
from .support import Gizmo, arrow_grab, drag_from_here, hover_until, path_pixels, project, wait_for

REACH = "reach to the gap"
SHOTS = Path("/tmp/vmp-shots")
EXPECT_MS = 60_000
#: Every control of the two folders, by the name its button or slider shows.
BUTTONS = (
    "Play",
    "Pause",
    "Stop",
    "Reset",
    "Stop and correct",
    "Accept",
    "Resume",
    "Record demo",
    "Stop recording",
    "Fit from demos",
)
#: Seconds of simulated waiting after the drag, trimmed from the demonstration.
IDLE = 5.0


def button(page: Any, name: str) -> Any:
    return page.get_by_role("button", name=name, exact=name != "Stop recording")  # its label grows


def enabled_buttons(page: Any) -> set[str]:
    return {name for name in BUTTONS if not button(page, name).is_disabled()}


def wait_for_buttons(page: Any, wanted: set[str], what: str) -> None:
    seen: list[set[str]] = [set()]

    def matches() -> bool:
        seen[0] = enabled_buttons(page)
        return seen[0] == wanted

    wait_for(
        matches, timeout=60.0, interval=0.2, message=lambda: f"{what}: enabled {seen[0]}, wanted {wanted}"
    )


def is_demo_colour(rgb: np.ndarray) -> np.ndarray:
    """Pixels of the recorded demonstration's magenta (200, 40, 200), shaded."""
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return (r - g > 70) & (b - g > 70) & (np.abs(r - b) < 60)


def test_controls_follow_the_state_and_a_recording_keeps_the_drag(
    server: StudioServer, browser_page: BrowserSession
) -> None:
    page, front, studio = browser_page.page, server.front, server.studio
    sim = studio.simulation()
    SHOTS.mkdir(exist_ok=True)
    _, camera = open_studio(browser_page, server, HALF_RESOLUTION)
    skill_id = server.skill_id(REACH)

    # no skill: nothing to play, record or fit; then select the reach with the mouse
    skill = page.get_by_label("Skill", exact=True)
    expect(skill).to_have_value(REACH, timeout=EXPECT_MS)
    for name, wanted in (("(none)", {"Reset"}), (REACH, {"Play", "Reset", "Record demo", "Fit from demos"})):
        click_now(page, skill)
        option = page.get_by_role("option", name=name, exact=True)
        expect(option).to_be_visible(timeout=EXPECT_MS)
        click_now(page, option)
        expect(skill).to_have_value(name, timeout=EXPECT_MS)
        wait_for_buttons(page, wanted, f"with {name!r} selected")
    assert sim.state().skill_id == skill_id and sim.state().state == "idle"

    speed = slider_thumb(page, "Speed")
    speed.focus()
    page.keyboard.press("End")  # 3x: the 2.6 s reach plays in under a second
    wait_for(lambda: front.playback.speed.value == 3.0, message="the Speed slider did not go to 3")
    wait_until_drawn(page, server, camera)
    click_now(page, button(page, "Play"))
    wait_for(lambda: sim.state().state == "finished", timeout=60.0, message=lambda: f"{sim.state()}")
    finished = {"Play", "Reset", "Record demo", "Fit from demos"}
    wait_for_buttons(page, finished, "after the skill finished")  # Resume off: nothing to resume
    phase = slider_thumb(page, "Phase")
    expect(phase).to_have_attribute("aria-valuenow", "0", timeout=EXPECT_MS)  # it had stayed at 1
    expect(page.get_by_text("phase 0.000 (100 %)")).to_be_visible(timeout=EXPECT_MS)
    assert server.http.post("/api/sim/resume").status_code == 409  # the service refuses it too
    runs = [(e["kind"], e["outcome"]) for e in server.get(f"/api/skills/{skill_id}/executions")]
    assert runs == [("play", "success")]

    # seek with the mouse: a click in the middle of the Phase slider's track
    box = phase.locator("xpath=..").bounding_box()
    assert box is not None
    page.mouse.click(box["x"] + box["width"] / 2.0, box["y"] + box["height"] / 2.0)
    wait_for(
        lambda: 0.3 < sim.state().phase < 0.7 and abs(front.playback.phase.value - sim.state().phase) < 0.011,
        message=lambda: (
            f"seeking did not move the runner: {sim.state().phase}, slider {front.playback.phase.value}"
        ),
    )
    sought = sim.state().phase
    target = studio.skills.mean(skill_id, [sought])[0, :3]
    wait_for(
        lambda: np.linalg.norm(np.asarray(sim.state().hand_pose[:3]) - target) < 0.005,
        message="the hand did not settle on the skill at the sought phase",
    )

    # record: the hand gizmo appears, the indicator says it waits for motion
    click_now(page, button(page, "Record demo"))
    wait_for(lambda: front.correction.visible and sim.recording, message="the recording did not start")
    wait_for_buttons(page, {"Stop recording"}, "while recording")
    indicator = page.locator("p", has_text="● Recording")
    expect(indicator).to_contain_text("waiting for the hand to move", timeout=EXPECT_MS)
    hand = Gizmo.from_handle(front.correction.gizmo)
    others = server.gizmos(exclude=hand.name)
    try:  # up (the hand's x axis points up): free space whatever the phase
        grab = arrow_grab(camera, hand, others, viewport=CANVAS, axes=(0,))
    except AssertionError:
        grab = arrow_grab(camera, hand, others, viewport=CANVAS)
    pixels = min(90.0, 0.09 * grab.pixels_per_metre)  # 9 cm, or as far as 90 px take the gizmo
    hover_until(page, grab.start_px, timeout=RENDER_TIMEOUT)
    pressed = sim.state().time
    drag_from_here(page, grab.start_px, grab.end_px(pixels), steps=4)
    released = sim.state().time

    def gizmo_moved() -> float:
        return float((np.asarray(front.correction.gizmo.position) - hand.position) @ grab.direction)

    def hand_to_gizmo() -> float:  # the gizmo is drawn HAND_OFFSET above the hand it moves
        below = np.subtract(front.correction.gizmo.position, HAND_OFFSET)
        return float(np.linalg.norm(np.asarray(sim.state().hand_pose[:3]) - below))

    wait_for(lambda: gizmo_moved() > 0.02, message=lambda: f"the hand gizmo moved {gizmo_moved():.3f} m")
    wait_for(lambda: hand_to_gizmo() < 2e-3, message=lambda: f"the hand is {hand_to_gizmo():.4f} m off")
    moved = gizmo_moved()
    expect(indicator).to_contain_text("mm from the start", timeout=EXPECT_MS)
    expect(button(page, "Stop recording")).to_contain_text(" mm", timeout=EXPECT_MS)
    path = front.correction.path
    assert path is not None and path.name == RECORD_PATH and len(path.points) >= 2
    np.testing.assert_allclose(
        path.points[-1], np.subtract(front.correction.gizmo.position, HAND_OFFSET), atol=3e-3
    )
    wait_for(lambda: sim.state().time > released + IDLE, timeout=60.0, message="the idle wait")
    indicator.scroll_into_view_if_needed()
    page.screenshot(
        path=str(SHOTS / "test_controls_follow_the_state_and_a_recording_keeps_the_drag-recording.png")
    )
    guide_shot(page, "record")

    before = len(studio.skills.demonstrations(skill_id))
    duration_before = server.get(f"/api/skills/{skill_id}")["duration"]
    click_now(page, button(page, "Stop recording"))
    added = wait_for(
        lambda: studio.skills.demonstrations(skill_id)[before:], message="no demonstration was stored"
    )
    recorded = sim.state().time - pressed
    (demo,) = added
    assert demo.source == "teach"
    # about the drag's duration (the hand lags the gizmo by up to a second), not the recording's
    assert demo.duration < (released - pressed) + 1.5, (demo.duration, released - pressed)
    assert demo.duration < recorded - IDLE, (demo.duration, recorded)
    values = studio.skills.demonstration(skill_id, demo.id).values
    assert float((values[-1, :3] - values[0, :3]) @ grab.direction) == pytest.approx(moved, abs=0.005)
    stored = server.get(f"/api/skills/{skill_id}")
    assert stored["n_demonstrations"] == before + 1 and stored["duration"] == duration_before  # not fitted
    kept = f"{demo.n_steps} samples, {demo.duration:.2f} s of motion kept; "
    wait_for(
        lambda: any(body.startswith(kept) for _, body, _ in front.notifier.history),
        message=lambda: f"no notification of {kept!r}: {list(front.notifier.history)}",
    )
    held = {"Play", "Reset", "Accept", "Resume", "Record demo", "Fit from demos"}  # held mid-motion
    wait_for_buttons(page, held, "after recording")
    expect(indicator).to_be_hidden(timeout=EXPECT_MS)
    drawn = front.correction.demo
    assert drawn is not None and drawn.name == RECORD_DEMO and front.correction.path is None
    along = np.array([project(camera, p, CANVAS) for p in values[:, :3]])  # (n, 2): rungs hide parts
    wait_for(
        lambda: path_pixels(page, along, is_demo_colour, CANVAS) >= 6,
        timeout=RENDER_TIMEOUT,
        interval=0.2,
        page=page,
        message=lambda: (
            f"the recorded demonstration is not drawn: {path_pixels(page, along, is_demo_colour, CANVAS)} px"
        ),
    )
    page.screenshot(path=str(SHOTS / "test_controls_follow_the_state_and_a_recording_keeps_the_drag.png"))
