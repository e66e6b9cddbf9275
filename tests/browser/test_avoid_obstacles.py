""" "Avoid obstacles" in the Via-points folder, with the real mouse: the pick-and-place motion cuts
the obstacle's corner after a low via-point; the planner's via-points clear it, show as ordinary
draggable via-points, and one Undo removes them."""

from __future__ import annotations

from app.service.avoidance import DEFAULT_MARGIN

from .conftest import BrowserSession
from .studio_fixtures import HALF_RESOLUTION, StudioServer, open_studio
from .support import wait_for
from .test_skill_management import SHOTS, choose, click_button
from .test_studio import unexpected_console_errors

PICK_PLACE = "pick and place"


def test_avoid_obstacles_places_draggable_via_points_and_undo_removes_them(
    server: StudioServer, browser_page: BrowserSession
) -> None:
    page, front = browser_page.page, server.front
    open_studio(browser_page, server, HALF_RESOLUTION)
    skill_id = server.skill_id(PICK_PLACE)
    choose(page, "Skill", PICK_PLACE)
    wait_for(lambda: front.skill_id == skill_id, message="the pick-and-place skill drawn")
    url = f"/api/skills/{skill_id}/via-points"
    user = server.post(url, {"phase": 0.85, "position": [0.42, -0.28, 0.82], "source": "drag"})
    wait_for(
        lambda: len(front.trajectory.gizmos) == 3, message="the user's via-point gizmo"
    )  # start, via, goal

    shown = len(front.notifier.history)
    click_button(page, "Avoid obstacles")

    def avoided() -> tuple[str, str, str] | None:
        return next((n for n in list(front.notifier.history)[shown:] if "bstacles" in n[0]), None)

    title, body, level = wait_for(
        avoided, timeout=60.0, message=lambda: f"no outcome: {front.notifier.history}"
    )
    assert (title, level) == ("Obstacles avoided", "success"), body
    stored = server.get(url)
    placed = [v for v in stored if v["source"] == "planner"]
    assert placed and [v["id"] for v in stored if v["source"] != "planner"] == [user["id"]]
    plural = "s" if len(placed) > 1 else ""
    assert (
        body.startswith(f"{len(placed)} via-point{plural} at phase{plural} ") and "Undo removes them" in body
    )
    gap_after = float(body.split(" m to ")[1].split(" m.")[0])
    assert gap_after >= DEFAULT_MARGIN
    # ordinary via-points: a gizmo each to drag, listed in the Via-point dropdown
    wait_for(lambda: len(front.trajectory.gizmos) == 3 + len(placed), message="a gizmo per placed via-point")
    assert sum("· planner" in label for label in front.via_panel.dropdown.options) == len(placed)
    page.screenshot(path=str(SHOTS / "avoid_obstacles.png"))

    click_button(page, "Undo")
    wait_for(lambda: server.get(url) == [user], message="one Undo removes every placed via-point")
    wait_for(lambda: len(front.trajectory.gizmos) == 3, message="the placed gizmos gone")
    assert not unexpected_console_errors(browser_page), browser_page.console_errors
