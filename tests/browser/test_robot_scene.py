"""Another robot from the browser, with the real mouse: choose ALOHA's scene, load it, see the two
arms, play the humanoid's reach skill on ALOHA's arm (the studio says it is out of reach), and
run the bimanual CC-MP task on ALOHA from the chapter-5 panel.

Skipped where gym-aloha is not installed (``make robots``; CI installs it). Screenshots go to
``/tmp/vmp-shots/``.
"""

from __future__ import annotations

import importlib.util

import pytest
from playwright.sync_api import expect

from .conftest import BrowserSession
from .studio_fixtures import HALF_RESOLUTION, StudioServer, open_studio
from .support import animation_frames, wait_for
from .test_tasks_panel import EXPECT_MS, click, shot, start_from_panel

pytestmark = pytest.mark.skipif(
    importlib.util.find_spec("gym_aloha") is None, reason="gym-aloha is not installed (make robots)"
)


def choose(page, label: str, value: str) -> None:
    """Pick ``value`` in the dropdown labelled ``label`` with the mouse."""
    dropdown = page.get_by_label(label, exact=True)
    click(page, dropdown)
    option = page.get_by_role("option", name=value, exact=True)
    expect(option).to_be_visible(timeout=EXPECT_MS)
    click(page, option)
    expect(dropdown).to_have_value(value, timeout=EXPECT_MS)


def test_aloha_is_loaded_from_the_panel_and_runs_the_bimanual_task(
    server: StudioServer, browser_page: BrowserSession
) -> None:
    page = browser_page.page
    open_studio(browser_page, server, HALF_RESOLUTION)
    animation_frames(page, 2)
    sim = server.studio.simulation()
    click(page, page.get_by_text("Robot and scene", exact=True))
    choose(page, "Scene", "aloha/reach")
    wait_for(lambda: server.front.scenes.arm.options == ("left", "right"), message="the arms of ALOHA")
    click(page, page.get_by_role("button", name="Load scene"))
    wait_for(lambda: sim.scene_name == "aloha/reach", timeout=60.0, message=lambda: f"scene {sim.scene_name}")
    view = server.front.scene_view
    wait_for(lambda: server.front.scene_view is not view or view.n_meshes > 0, message="the scene drawn")
    assert sim.scene.model.nmesh >= 11 and server.front.scene_view.n_meshes > 0
    expect(page.get_by_text("aloha/reach loaded").first).to_be_visible(timeout=EXPECT_MS)
    animation_frames(page, 3)
    shot(page, "aloha_reach")

    # the humanoid's reach skill, played by ALOHA's right arm: the studio says it is out of reach
    choose(page, "Skill", "reach to the gap")
    wait_for(lambda: sim.scene_name == "reach", timeout=60.0, message=lambda: f"scene {sim.scene_name}")
    wait_for(lambda: server.front.scenes.scene.value == "reach", message="the panel follows the scene")
    choose(page, "Scene", "aloha/reach")
    choose(page, "Arm", "right")
    click(page, page.get_by_role("button", name="Play skill here"))
    wait_for(lambda: sim.state().out_of_reach is not None, timeout=60.0, message=lambda: f"{sim.state()}")
    assert (sim.scene_name, sim.state().arm) == ("aloha/reach", "right")
    expect(page.get_by_text("Out of reach").first).to_be_visible(timeout=EXPECT_MS)
    shot(page, "aloha_out_of_reach")

    click(page, page.get_by_text("Chapter 5 tasks", exact=True))
    shown = start_from_panel(page, server, "bimanual", ("playing", "finished"))
    assert sim.scene_name == "aloha/bimanual"  # the task runs on the loaded scene's robot
    wait_for(lambda: sim.state().state == "finished", timeout=60.0, message=lambda: f"{sim.state()}")
    assert sim.state().readout["relative_position_error"] < 0.01
    shot(page, "aloha_bimanual", shown)
