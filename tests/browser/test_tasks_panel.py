"""The chapter-5 panel end to end, with the real mouse: start each task from the panel (docking,
board wiping, bimanual), then compliant wiping until it wipes with its two force models and the
push tool sits on the hand.

The force models of compliant wiping train once per process, at the first start of the task;
the test asks for them (the same call the task makes) while it runs the other three tasks.
Screenshots go to ``/tmp/vmp-shots/``.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from playwright.sync_api import expect

from app.sim.loop import Snapshot
from app.sim.wiping import live

from .conftest import BrowserSession
from .guide import guide_shot
from .studio_fixtures import (
    HALF_RESOLUTION,
    StudioServer,
    open_studio,
)
from .support import animation_frames, wait_for

SHOTS = Path("/tmp/vmp-shots")
#: Milliseconds Playwright's ``expect`` waits (the software-rendered page is slow).
EXPECT_MS = 60_000
#: Milliseconds a click or a screenshot may wait for the page (on a loaded machine a software-rendered
#: frame has taken more than Playwright's 30 s default).
PAGE_MS = 120_000
#: Each task and the stages its snapshots show once it runs.
TASKS = {
    "docking": ("approaching", "docked"),
    "board-wiping": ("approach", "wiping"),
    "bimanual": ("playing", "finished"),
}


def shot(page, name: str, readout=None) -> None:
    """Save a screenshot, the panel scrolled to ``readout`` (a locator of its text) if given."""
    if readout is not None:
        readout.scroll_into_view_if_needed(timeout=PAGE_MS)
    SHOTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(SHOTS / f"test_tasks_panel_{name}.png"), timeout=PAGE_MS)


def click(page, locator) -> None:
    """Click the middle of ``locator`` with the mouse (scrolled into view first)."""
    locator.scroll_into_view_if_needed(timeout=PAGE_MS)
    box = locator.bounding_box(timeout=PAGE_MS)
    assert box is not None, f"{locator} is not displayed"
    page.mouse.click(box["x"] + box["width"] / 2.0, box["y"] + box["height"] / 2.0)


def start_from_panel(page, server: StudioServer, name: str, stages: tuple[str, ...]):
    """Choose ``name`` in the panel's Task dropdown and click Start task, with the mouse; the
    locator of the readout's first line once it shows the task running."""
    dropdown = page.get_by_label("Task", exact=True)
    click(page, dropdown)
    option = page.get_by_role("option", name=name, exact=True)
    expect(option).to_be_visible(timeout=EXPECT_MS)
    click(page, option)
    expect(dropdown).to_have_value(name, timeout=EXPECT_MS)
    click(page, page.get_by_role("button", name="Start task"))
    sim = server.studio.simulation

    def running() -> bool:
        snapshot = sim().latest()
        return sim().task_name == name and snapshot is not None and snapshot.status.stage in stages

    wait_for(running, timeout=60.0, message=lambda: f"{name} did not reach {stages}: {sim().state()}")
    shown = page.get_by_text(re.compile(f"{re.escape(name)} · ({'|'.join(stages)})"))
    expect(shown).to_be_visible(timeout=EXPECT_MS)
    return shown


def on_hand(tool, snapshots: list[Snapshot], body: int) -> bool:
    """Whether the push tool stands where one of ``snapshots`` had the hand (the panel puts it
    there from a snapshot when the stage changes)."""
    return min(np.linalg.norm(np.asarray(tool.position) - s.body_poses[body, :3]) for s in snapshots) < 1e-9


def open_tasks_panel(browser_page: BrowserSession, server: StudioServer):
    """Open the studio, start training the force models (what the task's first start does) and
    unfold the "Chapter 5 tasks" folder with the mouse; returns the viser client and the training."""
    page = browser_page.page
    client, _ = open_studio(browser_page, server, HALF_RESOLUTION)
    animation_frames(page, 2)  # the first frames (shader compilation) are drawn: inputs land now
    training = live.force_model_training(0)
    folder = page.get_by_text("Chapter 5 tasks", exact=True)
    expect(folder).to_be_visible(timeout=EXPECT_MS)
    click(page, folder)
    return client, training


def wipe_with_models(page, server: StudioServer, training) -> tuple[list[Snapshot], int]:
    """Start compliant wiping from the panel once its force models are trained; returns the
    snapshots from then on (growing) and the body id of the pushed hand, once the readout says
    it tracks stiffly and the push tool sits on the hand."""
    training.wait(120)
    sim = server.studio.simulation()
    seen: list[Snapshot] = []
    sim.on_snapshot(seen.append)  # before the start: the approach may end before the start returns
    start_from_panel(page, server, "compliant-wiping", ("approaching", "wiping"))
    wait_for(
        lambda: seen and seen[-1].status.stage == "wiping" and seen[-1].status.readout["model_ready"] == 1.0,
        timeout=60.0,
        message=lambda: f"compliant wiping did not wipe with its models: {sim.state()}",
    )
    stiff = page.get_by_text("stiff: tracking,")
    expect(stiff).to_be_visible(timeout=EXPECT_MS)
    shot(page, "compliant-wiping", stiff)
    body = sim.gripped_body()
    tool = server.front.tasks.push
    wait_for(lambda: on_hand(tool, seen, body), message="the push tool was not put on the hand")
    return seen, body


def test_tasks_panel_runs_every_task_and_compliant_wiping_with_its_models(
    server: StudioServer, browser_page: BrowserSession
) -> None:
    page, front = browser_page.page, server.front
    _, training = open_tasks_panel(browser_page, server)
    for name, stages in TASKS.items():
        shot(page, name, start_from_panel(page, server, name, stages))

    wipe_with_models(page, server, training)
    guide_shot(page, "tasks")
    assert (
        front.tasks.push.visible and front.tasks.leader.visible
    )  # the push tool on the hand, the board's gizmo
