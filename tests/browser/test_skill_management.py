"""Teaching a skill from nothing in the browser: create it, upload demonstrations, fit, draw
and exclude demonstrations, undo a fit, plot, download the trajectory, rename and delete.

One test, driven with the real mouse (and the keyboard for text), the stored state checked
through the service after every step; screenshots of the creation form, the drawn
demonstrations and the plot are saved to :data:`SHOTS`.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np
from playwright.sync_api import expect

from app.studio.demo_panel import DEMO_COLOUR

from .conftest import BrowserSession
from .guide import guide_shot
from .studio_fixtures import (
    CANVAS,
    HALF_RESOLUTION,
    StudioServer,
    click_now,
    open_studio,
    wait_until_drawn,
    write_csv,
)
from .support import path_pixels, project, wait_for
from .test_studio import EXPECT_MS, REACH, unexpected_console_errors

#: Where the screenshots go (outside the repository).
SHOTS = Path("/tmp/vmp-shots")
NAME = "my reach"
#: Playwright's timeout for actions and screenshots here: the software-rendered page answers
#: between frames, which take seconds while other browsers share the machine's two cores.
SLOW_MS = 120_000


def label_locator(page: Any, label: str) -> Any:
    """The input of the viser control labelled exactly ``label``: the element the label points at,
    else the visible input in the label's row (viser's text inputs carry no id)."""
    row = f"xpath=//label[normalize-space(.)='{label}']"
    target = page.locator(row).first.get_attribute("for")
    by_id = page.locator(f'[id="{target}"]')
    if by_id.count():
        return by_id
    return page.locator(f"{row}/ancestor::div[.//input][1]//input[not(@type='hidden')]").first


def press(page: Any, locator: Any) -> None:
    """Scroll ``locator`` to the middle of the control panel (clear of its header) and click its
    middle with the mouse."""
    locator.evaluate("element => element.scrollIntoView({block: 'center'})", timeout=EXPECT_MS)
    click_now(page, locator)


def type_into(page: Any, label: str, text: str) -> None:
    """Click the text or number input ``label`` with the mouse and type ``text`` over its value."""
    field = label_locator(page, label)
    press(page, field)
    page.keyboard.press("Control+A")
    page.keyboard.type(text)
    page.keyboard.press("Tab")


def choose(page: Any, label: str, option: str) -> None:
    """Open the dropdown ``label`` with the mouse and click ``option``."""
    press(page, label_locator(page, label))
    item = page.get_by_role("option", name=option, exact=True)
    try:
        expect(item).to_be_visible(timeout=EXPECT_MS)
    except AssertionError:
        page.screenshot(path=str(SHOTS / "debug_choose.png"))
        raise
    press(page, item)
    expect(label_locator(page, label)).to_have_value(option, timeout=EXPECT_MS)


def click_button(page: Any, name: str) -> None:
    button = page.get_by_role("button", name=name, exact=True)
    expect(button).to_be_enabled(timeout=EXPECT_MS)
    press(page, button)


def upload(page: Any, path: Path) -> None:
    with page.expect_file_chooser() as chooser:
        click_button(page, "Upload demos")
    chooser.value.set_files(path)


def test_teach_a_new_skill_from_nothing(
    server: StudioServer, browser_page: BrowserSession, tmp_path: Path
) -> None:
    page, studio, front = browser_page.page, server.studio, server.front
    SHOTS.mkdir(parents=True, exist_ok=True)
    page.set_default_timeout(SLOW_MS)
    shot = "test_teach_a_new_skill_from_nothing"
    _, camera = open_studio(browser_page, server, HALF_RESOLUTION)
    wait_until_drawn(page, server, camera)  # the first frames compile shaders; inputs wait meanwhile
    expect(page.get_by_label("Skill", exact=True)).to_have_value(REACH, timeout=EXPECT_MS)
    reach = server.skill_id(REACH)
    bundled = studio.skills.demonstration(reach, studio.skills.demonstrations(reach)[0].id)
    times, poses = np.asarray(bundled.times), np.asarray(bundled.values)
    higher = poses.copy()
    higher[:, 2] += 0.04

    # ---- create: the form in the collapsed "Manage skills" folder
    press(page, page.get_by_text("Manage skills", exact=True))
    type_into(page, "Skill name", NAME)
    type_into(page, "Kernels", "15")
    wait_for(
        lambda: front.skill_panel.manage.n_kernels.value == 15, message="the kernels field did not reach 15"
    )
    page.screenshot(path=str(SHOTS / f"{shot}_form.png"))
    guide_shot(page, "create")
    click_button(page, "Create skill")
    created = wait_for(
        lambda: next((s for s in studio.skills.all() if s.name == NAME), None), message="no skill created"
    )
    assert (created.kind, created.config.n_kernels, created.fitted) == ("taskspace", 15, False)
    expect(page.get_by_label("Skill", exact=True)).to_have_value(NAME, timeout=EXPECT_MS)
    wait_for(lambda: front.skill_id == created.id, message="the new skill is not the drawn one")

    # ---- upload two CSV files, fit
    upload(page, write_csv(tmp_path / "reach.csv", times, poses))
    wait_for(lambda: len(studio.skills.demonstrations(created.id)) == 1, message="first upload not stored")
    upload(page, write_csv(tmp_path / "higher reach.csv", times, higher))
    wait_for(lambda: len(studio.skills.demonstrations(created.id)) == 2, message="second upload not stored")
    click_button(page, "Fit from demos")
    wait_for(lambda: studio.skills.get(created.id).fitted, message="the skill was not fitted")
    fitted = studio.skills.model(created.id).to_dict()
    wait_for(lambda: studio.simulation().skill_id == created.id, message="the fitted skill is not simulated")

    # ---- draw all demonstrations: one node each under /demos, drawn in their colour
    choose(page, "Draw", "all")
    demos = studio.skills.demonstrations(created.id)
    panel = front.skill_panel.demos
    wait_for(
        lambda: set(panel.lines) == {d.id for d in demos}, message=lambda: f"demos drawn: {set(panel.lines)}"
    )
    assert {handle.name for handle, _ in panel.lines.values()} == {f"/demos/demo_{d.id}" for d in demos}
    along = np.array([project(camera, p, CANVAS) for p in higher[:, :3]])

    def demo_colour(rgb: np.ndarray) -> np.ndarray:
        return np.abs(rgb - np.array(DEMO_COLOUR)).max(axis=-1) < 60

    wait_for(
        lambda: path_pixels(page, along, demo_colour, CANVAS) >= 6,
        timeout=60.0,
        interval=0.2,
        page=page,
        message="the higher demonstration is not drawn",
    )
    page.screenshot(path=str(SHOTS / f"{shot}_demos.png"))
    guide_shot(page, "demos")

    # ---- exclude the higher one, fit again, undo the fit
    choose(page, "Demonstration", panel.dropdown.options[1])
    use = label_locator(page, "Use for fitting")
    expect(use).to_be_checked(timeout=EXPECT_MS)
    press(page, use)
    wait_for(
        lambda: [d.excluded for d in studio.skills.demonstrations(created.id)] == [False, True],
        message="the higher demonstration was not excluded",
    )
    undo, redo = (page.get_by_role("button", name=name, exact=True) for name in ("Undo", "Redo"))
    expect(undo).to_be_disabled(timeout=EXPECT_MS)  # a first fit is not undoable
    expect(redo).to_be_disabled(timeout=EXPECT_MS)
    click_button(page, "Fit from demos")
    wait_for(lambda: studio.skills.model(created.id).to_dict() != fitted, message="no second fit")
    assert studio.skills.get(created.id).revision == 1
    expect(undo).to_be_enabled(timeout=EXPECT_MS)
    click_button(page, "Undo")
    wait_for(lambda: studio.skills.get(created.id).revision == 0, message="the fit was not undone")
    assert studio.skills.model(created.id).to_dict() == fitted
    assert studio.skills.via_points(created.id) == []
    expect(undo).to_be_disabled(timeout=EXPECT_MS)
    expect(redo).to_be_enabled(timeout=EXPECT_MS)  # the re-fit can come back

    # ---- the plot: mean +-2 sigma and both demonstrations' curves (the excluded one is not fitted)
    plots = front.skill_panel.plots
    labels = [series["label"] for series in plots.plot.series]
    assert (
        labels[:4] == ["time (s)", "x", "x +2σ", "x -2σ"]
        and "demo 1 x" in labels
        and "demo 2 x" not in labels
    )
    np.testing.assert_allclose(
        plots.data.curves[0].values, studio.skills.generate(created.id, 201).mean[:, 0], atol=1e-12
    )
    chart = page.locator(".uplot").first
    chart.evaluate("element => element.scrollIntoView({block: 'center'})")
    expect(chart).to_be_visible(timeout=EXPECT_MS)
    page.screenshot(path=str(SHOTS / f"{shot}_plot.png"))
    guide_shot(page, "plot")

    # ---- download the trajectory as CSV: the service's mean
    with page.expect_download(timeout=EXPECT_MS) as download:
        click_button(page, "Download trajectory")
    assert download.value.suggested_filename == "my_reach.csv"
    with open(download.value.path(), newline="") as file:
        rows = list(csv.reader(file))
    assert rows[0][:9] == ["phase", "time", "x", "y", "z", "qw", "qx", "qy", "qz"]
    np.testing.assert_array_equal(
        np.array(rows[1:], dtype=float)[:, 2:9], studio.skills.generate(created.id, 101).mean
    )

    # ---- rename, then delete after the confirmation
    type_into(page, "New name", "my reach v2")
    click_button(page, "Rename")
    wait_for(lambda: studio.skills.get(created.id).name == "my reach v2", message="not renamed")
    click_button(page, "Delete skill")
    confirm = page.get_by_role("dialog").get_by_role("button", name="Delete", exact=True)
    expect(confirm).to_be_visible(timeout=EXPECT_MS)
    press(page, confirm)
    wait_for(lambda: created.id not in {s.id for s in studio.skills.all()}, message="not deleted")
    expect(page.get_by_role("dialog")).to_have_count(0, timeout=EXPECT_MS)
    assert front.skill_id is None and panel.lines == {}
    assert not unexpected_console_errors(browser_page), browser_page.console_errors
