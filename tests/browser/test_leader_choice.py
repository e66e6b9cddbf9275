"""Deciding the leader (sec. 6.2.3) from the chapter-5 panel, with the real mouse: pick a task in
the Task dropdown, click "Decide leader" and read the panel's text (bimanual: the left hand;
board wiping: the board; compliant wiping: none to decide). Screenshots go to ``/tmp/vmp-shots/``.
"""

from __future__ import annotations

import re

from playwright.sync_api import expect

from app.sim.leader_choice import decide_task_leader

from .conftest import BrowserSession
from .studio_fixtures import HALF_RESOLUTION, StudioServer, open_studio
from .support import animation_frames
from .test_tasks_panel import EXPECT_MS, PAGE_MS, SHOTS, click


def choose(page, name: str) -> None:
    """Choose ``name`` in the panel's Task dropdown with the mouse."""
    dropdown = page.get_by_label("Task", exact=True)
    click(page, dropdown)
    option = page.get_by_role("option", name=name, exact=True)
    expect(option).to_be_visible(timeout=EXPECT_MS)
    click(page, option)
    expect(dropdown).to_have_value(name, timeout=EXPECT_MS)


def decide(page, name: str, expected: str):
    """Choose ``name``, click Decide leader; the locator of the panel's text once it shows ``expected``."""
    choose(page, name)
    click(page, page.get_by_role("button", name="Decide leader"))
    shown = page.get_by_text(expected, exact=False)
    expect(shown).to_be_visible(timeout=EXPECT_MS)
    return shown


def test_the_panel_decides_the_leader_of_each_task(
    server: StudioServer, browser_page: BrowserSession
) -> None:
    page = browser_page.page
    open_studio(browser_page, server, HALF_RESOLUTION)
    animation_frames(page, 2)  # the first frames (shader compilation) are drawn: inputs land now
    folder = page.get_by_text("Chapter 5 tasks", exact=True)
    expect(folder).to_be_visible(timeout=EXPECT_MS)
    click(page, folder)
    expect(page.get_by_text("Leader: choose a task, then Decide leader.")).to_be_visible(timeout=EXPECT_MS)

    bimanual = decide_task_leader("bimanual")
    assert bimanual.leader == "left hand"
    shown = decide(page, "bimanual", bimanual.summary())
    text = shown.inner_text(timeout=PAGE_MS)
    spreads = re.search(
        r"Leader: left hand \(spread in its frame ([\d.]+) mm vs ([\d.]+) mm in the right hand's; ratio ([\d.]+)\)",
        text,
    )
    assert spreads is not None, text
    mine, other, ratio = (float(v) for v in spreads.groups())
    assert mine < 5.0 < 50.0 < other and ratio > 10.0
    expect(
        page.get_by_text("from 6 generated demonstrations of the left hand and the right hand")
    ).to_be_visible(timeout=EXPECT_MS)
    shown.scroll_into_view_if_needed(timeout=PAGE_MS)
    SHOTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(SHOTS / "test_leader_choice_bimanual.png"), timeout=PAGE_MS)

    wiping = decide_task_leader("board-wiping")
    decide(page, "board-wiping", wiping.summary())
    assert wiping.summary().startswith("Leader: board (spread in its frame")
    page.screenshot(path=str(SHOTS / "test_leader_choice_board_wiping.png"), timeout=PAGE_MS)

    decide(page, "compliant-wiping", "not decided, task 'compliant-wiping' has no two moving things")
    assert server.front.tasks.leader_text.content.startswith("Leader of **compliant-wiping**: not decided")
    assert server.studio.simulation().task_name is None  # deciding runs no task
