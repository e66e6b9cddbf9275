"""Push the wiping arm with the real mouse: the page shows it compliant, recovering and stiff again.

Compliant wiping runs from the panel with its two force models; in the Front view the test grabs
the push tool's y arrow (along the board), drags it past a person's reach, lets go as soon as the
arm is compliant, and reads the stages the page showed from a log kept by the page itself (a
recovery lasts under a second, shorter than a screenshot of the software-rendered page).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from playwright.sync_api import expect

from app.sim.grip import PERSON_FORCE, PERSON_REACH
from app.studio.camera_panel import PRESETS

from .conftest import BrowserSession
from .studio_fixtures import CANVAS, RENDER_TIMEOUT, StudioServer
from .support import Gizmo, animation_frames, arrow_grab, hover_until, wait_for, wait_for_camera
from .test_tasks_panel import EXPECT_MS, click, on_hand, open_tasks_panel, shot, wipe_with_models

#: Installs a MutationObserver logging, into ``window.readoutLines``, each new line of the GUI
#: text that names a compliant-wiping stage (a stage shown for a fraction of a second is kept).
WATCH_READOUT = """() => {
    window.readoutLines = [];
    const stages = /^(stiff|compliant|recovering)[^:]*:/;
    const log = () => {
        for (const line of document.body.innerText.split("\\n")) {
            if (stages.test(line) && window.readoutLines.at(-1) !== line) window.readoutLines.push(line);
        }
    };
    new MutationObserver(log).observe(document.body, {subtree: true, childList: true, characterData: true});
}"""
#: Largest tracking error [m] a push may cause: the wiping target runs on while the person holds
#: the hand back (before the grip and the damping floor: 537 mm, and the arm never became stiff).
MAX_PUSH_ERROR = 0.25
#: Seconds after the release within which the arm tracks stiffly again.
MAX_RECOVERY = 2.0


def test_the_pushed_arm_goes_compliant_then_recovers_and_the_page_shows_each_stage(
    server: StudioServer, browser_page: BrowserSession
) -> None:
    page, front = browser_page.page, server.front
    client, training = open_tasks_panel(browser_page, server)
    seen, body = wipe_with_models(page, server, training)
    tool = front.tasks.push

    # the Front view: the push tool's y arrow (along the board) lies across the screen. A push up
    # would lift the sponge off the board, which the second model explains: the arm stays stiff.
    front_view = PRESETS["Front"]
    click(page, page.get_by_role("button", name="Front", exact=True))
    camera = wait_for_camera(client, front_view.position, front_view.look_at, timeout=RENDER_TIMEOUT)
    animation_frames(page, 2)
    push = Gizmo.from_handle(tool)
    grab = arrow_grab(camera, push, [Gizmo.from_handle(front.tasks.leader)], viewport=CANVAS, axes=(1,))
    hover_until(page, grab.start_px, timeout=RENDER_TIMEOUT)
    before = len(seen)
    page.evaluate(WATCH_READOUT)
    page.mouse.down()
    for k in (1, 2, 3):  # to 1.5 times the reach: the tool stops at the reach
        page.mouse.move(*grab.end_px(k / 3 * 1.5 * PERSON_REACH * grab.pixels_per_metre))

    def reach() -> float:  # how far the tool is from where the drag began [m]
        return float(np.linalg.norm(np.asarray(tool.position) - push.position))

    def went_compliant() -> bool:  # in any snapshot since the press: compliance may last 0.5 s only
        return any(s.status.stage == "compliant" for s in seen[before:])

    wait_for(
        went_compliant,
        timeout=30.0,
        interval=0.02,
        message=lambda: f"the held push did not make the arm compliant: {dict(seen[-1].status.readout)}",
    )
    wait_for(  # the tool stops at the reach (it goes back on the hand when let go)
        lambda: reach() == pytest.approx(PERSON_REACH, abs=1e-6),
        timeout=30.0,
        interval=0.02,
        message=lambda: f"the push tool is {reach():.4f} m from where it was grabbed, not at the reach",
    )
    page.mouse.up()  # let go at once: a long hold lets the wiping target run away from the hand
    released = len(seen)
    while_held = seen[before:released]
    compliant_error = max(
        s.status.readout["tracking_error"] for s in while_held if s.status.stage == "compliant"
    )
    # the limp hand leaves the wiping target (a hand position alone would not show it: it wipes along y)
    assert compliant_error > 0.02, compliant_error

    def shown_stages() -> list[str]:  # the stages the page showed, in order, each once
        lines = page.evaluate("() => window.readoutLines")
        stages = [line.split(":")[0].split(" ")[0] for line in lines]
        return [stage for i, stage in enumerate(stages) if i == 0 or stage != stages[i - 1]]

    wait_for(
        lambda: shown_stages()[-3:] == ["compliant", "recovering", "stiff"],
        timeout=30.0,
        message=lambda: f"the page did not show compliance, recovery and stiffness in turn: {shown_stages()}",
    )
    again = page.get_by_text("stiff again")
    expect(again).to_be_visible(timeout=EXPECT_MS)
    shot(page, "stiff_again", again)

    pushed = seen[before:]
    stages = [s.status.stage for s in pushed]
    changes = [s for i, s in enumerate(stages) if i == 0 or s != stages[i - 1]]
    # a held push may go compliant and recover more than once (the second model explains the
    # hand pulled off the board, as it explains the limp arm resting off it): each change is one
    # of the method's, and the push ends stiff again
    allowed = {
        ("wiping", "compliant"),
        ("compliant", "recovering"),
        ("recovering", "wiping"),
        ("recovering", "compliant"),
    }
    assert changes[:2] == ["wiping", "compliant"] and changes[-1] == "wiping", changes
    assert set(itertools.pairwise(changes)) <= allowed, changes
    assert max(s.status.readout["push_force"] for s in pushed) <= PERSON_FORCE + 1e-9
    pressed = next(s.time for s in pushed if s.status.readout["push_force"] > 0.0)
    after = pushed[released - before :]
    release_time = next(s.time for s in after if s.status.readout["push_force"] == 0.0)
    back = next(s.time for s in after if s.time >= release_time and s.status.stage == "wiping")
    peak = max(s.status.readout["tracking_error"] for s in pushed)
    print(
        f"push in the studio: held {release_time - pressed:.2f} s, tracking error while compliant and held {1e3 * compliant_error:.0f} mm, peak tracking error "
        f"{1e3 * peak:.0f} mm, stiff {back - release_time:.2f} s after the release"
    )
    assert peak < MAX_PUSH_ERROR and back - release_time < MAX_RECOVERY
    wait_for(
        lambda: on_hand(tool, seen[released:], body), message="the push tool did not come back onto the hand"
    )
