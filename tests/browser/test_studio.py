"""The 3D studio end to end: the real app served in this process, its viser page in Chromium,
driven with the real mouse and keyboard.

Each test starts its own studio (fresh store, seeded examples) and browser. Gizmos are grabbed
where :func:`~tests.browser.support.arrow_grab` projects one of their arrows with the client's
camera, clear of every other gizmo, and only once the arrow shows the hover colour there.
The interactive tests open the page at half rendering resolution (``HALF_RESOLUTION``) to make
the software-rendered frames cheaper; the first test loads the plain URL.
"""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import numpy as np
import pytest
from playwright.sync_api import expect

from app.studio.drawing import N_STEPS
from app.studio.gizmo_style import HAND_OFFSET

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
    train_generalizer,
    wait_for_via_point,
    wait_until_drawn,
    write_csv,
)
from .support import Gizmo, arrow_grab, drag_from_here, hover_until, offset_along_line, wait_for

REACH = "reach to the gap"
HIT_BALL = "hit ball"

#: Console errors that a healthy studio page may log in headless Chromium; anything else fails.
#: With Debian's Chromium 156 the studio logs no error at all: its software-rendering notes
#: ("WebGL support: ... SwiftShader ...", "THREE.Clock: This module has been deprecated",
#: "[.WebGL-0x...]GL Driver Message (OpenGL, Performance, GL_CLOSE_PATH_NV, High): GPU stall due
#: to ReadPixels" when a screenshot reads the canvas back) are logs and warnings, which
#: ``console_errors`` does not collect. The GL driver's performance notes are the one kind let
#: through should a Chromium report them as errors; they say nothing about the page.
BENIGN_CONSOLE_ERRORS = (
    re.compile(
        r"^\[\.WebGL-0x[0-9a-f]+\]GL Driver Message \(OpenGL, Performance, GL_CLOSE_PATH_NV, High\): "
    ),
)
#: Replay frames play this many times faster than real time (the seeded hit-ball replay lasts
#: 11.6 s of simulated time; ``FrontEnd(replay_speed=...)`` exists for tests, ``Settings`` has no
#: such field, so the test sets the attribute of the running front end).
REPLAY_SPEED = 20.0
#: Timeout of Playwright's ``expect`` (its default is 5 s): the page answers once its first frames,
#: which compile shaders in software for seconds, are drawn.
EXPECT_MS = 60_000


def unexpected_console_errors(session: BrowserSession) -> list[str]:
    """The page's console errors that are not in :data:`BENIGN_CONSOLE_ERRORS`."""
    return [e for e in session.console_errors if not any(p.search(e) for p in BENIGN_CONSOLE_ERRORS)]


def test_studio_page_loads_and_connects(server: StudioServer, browser_page: BrowserSession) -> None:
    page, front = browser_page.page, server.front
    client, camera = open_studio(browser_page, server)
    assert list(front.server.get_clients().values()) == [client]

    expect(page.get_by_label("Skill", exact=True)).to_have_value(REACH, timeout=EXPECT_MS)
    assert front.skill_id == server.skill_id(REACH) == server.studio.simulation().state().skill_id
    expect(page.get_by_role("button", name="Play", exact=True)).to_be_visible(timeout=EXPECT_MS)
    buttons = {text.strip() for text in page.get_by_role("button").all_inner_texts()}
    wanted = {
        "Play",
        "Pause",
        "Stop",
        "Reset",
        "Stop and correct",
        "Accept",
        "Resume",
        "Add via-point",
        "Undo",
    }
    assert wanted <= buttons, f"buttons missing: {wanted - buttons}"
    assert "Replay" not in buttons  # the Generalize folder shows once the skill has a trained generalizer

    assert front.trajectory.mean is not None and front.trajectory.mean.name == "/skill/mean"
    assert {g.name for g in front.trajectory.gizmos.values()} == {"/skill/gizmos/start", "/skill/gizmos/goal"}
    assert front.correction.gizmo.name == "/hand/gizmo" and not front.correction.gizmo.visible
    assert front.generalize.marker.name == "/generalize/target" and not front.generalize.marker.visible
    assert front.scene_view is not None and front.scene_view.meshes
    assert all(m.name.startswith("/sim/") for m in front.scene_view.meshes)
    wait_until_drawn(page, server, camera)
    guide_shot(page, "studio")

    unexpected = unexpected_console_errors(browser_page)
    assert not unexpected, f"console errors: {unexpected}"


def test_drag_via_point_gizmo(server: StudioServer, browser_page: BrowserSession) -> None:
    page, front = browser_page.page, server.front
    _, camera = open_studio(browser_page, server, HALF_RESOLUTION)
    skill_id = server.skill_id(REACH)
    trajectory = server.post(f"/api/skills/{skill_id}/generate", {"n_steps": N_STEPS})
    k = int(np.argmin(np.abs(np.asarray(trajectory["phase"]) - 0.5)))
    assert trajectory["phase"][k] == pytest.approx(0.5, abs=1e-12)  # the mean is drawn at these phases
    before = np.asarray(trajectory["positions"][k])
    added = server.post(f"/api/skills/{skill_id}/via-points", {"phase": 0.5, "position": before.tolist()})
    assert added["source"] == "api"

    gizmos = front.trajectory.gizmos
    wait_for(lambda: "via_0" in gizmos, message="the via-point's gizmo /skill/gizmos/via_0 did not appear")
    target = Gizmo.from_handle(gizmos["via_0"])
    assert target.name == "/skill/gizmos/via_0"
    np.testing.assert_allclose(target.position, before, atol=1e-9)
    grab = arrow_grab(camera, target, server.gizmos(exclude=target.name), viewport=CANVAS)
    end_px = grab.end_px(min(40.0, 0.06 * grab.pixels_per_metre))  # about 6 cm
    expected = offset_along_line(camera, end_px, grab.point, grab.direction, viewport=CANVAS)

    hover_until(page, grab.start_px, timeout=RENDER_TIMEOUT)
    drag_from_here(page, grab.start_px, end_px)

    moved = wait_for_via_point(server, skill_id, "drag")
    assert [v["id"] for v in server.via_points(skill_id)] == [moved["id"]]  # replaced, not added
    assert moved["phase"] == pytest.approx(0.5, abs=1e-12)
    delta = np.asarray(moved["position"]) - before
    along = float(delta @ grab.direction)
    assert along > 0.01, f"the via-point moved {along:.4f} m along arrow {grab.axis}: {delta}"
    assert along == pytest.approx(expected, rel=0.25, abs=0.003)
    np.testing.assert_allclose(delta, along * grab.direction, atol=1e-4)  # only along the arrow

    def drawn_at_phase() -> np.ndarray:
        mean = front.trajectory.mean
        return np.full(3, np.nan) if mean is None else np.asarray(mean.points, dtype=float)[k]

    wait_for(
        lambda: np.allclose(drawn_at_phase(), moved["position"], atol=1e-6, rtol=0.0),
        message=lambda: (
            f"the mean is drawn at {drawn_at_phase()} at phase 0.5, not through {moved['position']}"
        ),
    )
    np.testing.assert_allclose(np.asarray(gizmos["via_0"].position), moved["position"], atol=1e-6)
    guide_shot(page, "drag")
    assert not unexpected_console_errors(browser_page), browser_page.console_errors


def test_stop_and_correct_then_accept(server: StudioServer, browser_page: BrowserSession) -> None:
    page, front, studio = browser_page.page, server.front, server.studio
    _, camera = open_studio(browser_page, server, HALF_RESOLUTION)
    skill_id = server.skill_id(REACH)
    stop_and_correct = page.get_by_role("button", name="Stop and correct")
    stop_and_correct.evaluate("element => element.scrollIntoView({block: 'center'})")  # Play stays in view
    speed = slider_thumb(page, "Speed")
    speed.focus()
    page.keyboard.press("Home")  # the slowest speed, 0.25: 10 s for the whole reach
    wait_for(lambda: front.playback.speed.value == 0.25, message="the Speed slider did not go to 0.25")
    assert front.worker.wait_idle(), "the speed change did not run"
    wait_until_drawn(page, server, camera)  # the first frames are drawn: clicks now land in a frame or two
    click_now(page, page.get_by_role("button", name="Play", exact=True))
    wait_for(
        lambda: studio.simulation().state().state == "playing" and studio.simulation().state().phase < 0.9,
        message=lambda: f"the skill did not play past phase 0.9: {studio.simulation().state()}",
    )
    click_now(page, stop_and_correct)
    wait_for(lambda: front.correction.visible, message="the hand gizmo did not appear")
    held = studio.simulation().state()
    assert held.state == "holding" and 0.0 < held.phase < 0.9, held
    stopped_at = np.asarray(held.hand_pose[:3])
    hand = Gizmo.from_handle(front.correction.gizmo)
    assert hand.name == "/hand/gizmo"
    np.testing.assert_allclose(hand.position, stopped_at + HAND_OFFSET, atol=5e-3)

    others = server.gizmos(exclude=hand.name)
    grabs = []  # up first (the hand's x axis points up): free space whatever the phase
    for axes in ((0,), (1,), (2,)):
        with contextlib.suppress(AssertionError):  # no clear point on this arrow
            grabs.append(arrow_grab(camera, hand, others, viewport=CANVAS, axes=axes))
    assert grabs, "no arrow of the hand gizmo has a clear point to press"
    for index, grab in enumerate(grabs):  # the stop's pose varies: an arrow may lie on the arm
        try:
            hover_until(page, grab.start_px, timeout=RENDER_TIMEOUT / len(grabs))
            break
        except AssertionError:
            if index == len(grabs) - 1:
                raise
    drag_from_here(page, grab.start_px, grab.end_px(min(40.0, 0.05 * grab.pixels_per_metre)))  # ~5 cm

    def hand_followed() -> bool:
        gizmo = np.asarray(front.correction.gizmo.position)
        hand_now = np.asarray(studio.simulation().state().hand_pose[:3])
        return float((gizmo - hand.position) @ grab.direction) > 0.01 and bool(
            np.linalg.norm(hand_now - (gizmo - HAND_OFFSET)) < 2e-3
        )

    wait_for(
        hand_followed,
        message=lambda: (
            f"the held hand {studio.simulation().state().hand_pose[:3]} did not follow "
            f"the gizmo {front.correction.gizmo.position} (stopped at {stopped_at})"
        ),
    )
    held_phase = studio.simulation().state().phase
    assert held_phase == held.phase  # holding keeps the phase
    guide_shot(page, "correct")
    click_now(page, page.get_by_role("button", name="Accept"))

    accepted = wait_for_via_point(server, skill_id, "correction")
    assert accepted["phase"] == pytest.approx(held.phase, abs=1e-12)
    position = np.asarray(accepted["position"])
    np.testing.assert_allclose(position, front.correction.gizmo.position - HAND_OFFSET, atol=3e-3)
    assert float((position - stopped_at) @ grab.direction) > 0.01, (position, stopped_at)
    assert accepted["orientation"] is not None
    wait_for(lambda: not front.correction.visible, message="Accept did not hide the hand gizmo")
    notice = ("Correction accepted", f"Via-point at phase {held.phase:.3f}", "success")
    wait_for(lambda: notice in front.notifier.history, message=lambda: f"{list(front.notifier.history)}")

    speed.focus()
    page.keyboard.press("End")  # the fastest speed for the rest
    wait_for(lambda: front.playback.speed.value == 3.0, message="the Speed slider did not go to 3")
    click_now(page, page.get_by_role("button", name="Resume"))
    wait_for(
        lambda: studio.simulation().state().state == "finished",
        message=lambda: f"the resumed skill did not finish: {studio.simulation().state()}",
    )
    runs: list[tuple[str, str]] = []

    def both_runs_ended() -> bool:  # the finished state reaches the store at the next snapshot
        runs[:] = [(e["kind"], e["outcome"]) for e in server.get(f"/api/skills/{skill_id}/executions")]
        return "running" not in {outcome for _, outcome in runs}

    wait_for(both_runs_ended, message=lambda: f"executions still running: {runs}")
    assert runs == [("play", "stopped"), ("play", "success")]
    assert not unexpected_console_errors(browser_page), browser_page.console_errors


def test_replay_generalized_motion(server: StudioServer, browser_page: BrowserSession) -> None:
    page, front = browser_page.page, server.front
    front.replay_speed = REPLAY_SPEED
    open_studio(browser_page, server, HALF_RESOLUTION)
    skill_id = server.skill_id(HIT_BALL)
    generalizer_id = train_generalizer(server, skill_id, "stops (gpr)", "gpr", {"variance": 1.0})

    skill = page.get_by_label("Skill", exact=True)
    expect(skill).to_have_value(REACH, timeout=EXPECT_MS)
    click_now(page, skill)
    option = page.get_by_role("option", name=HIT_BALL, exact=True)
    expect(option).to_be_visible(timeout=EXPECT_MS)
    click_now(page, option)
    expect(skill).to_have_value(HIT_BALL, timeout=EXPECT_MS)
    wait_for(
        lambda: (
            front.skill_id == skill_id
            and front.generalize.folder.visible
            and server.studio.simulation().state().scene == "hit_ball"
        ),
        message=lambda: (
            f"selecting the hit-ball skill did not show it with its Generalize folder "
            f"(drawn skill {front.skill_id}, simulation {server.studio.simulation().state().scene})"
        ),
    )
    assert front.generalize.generalizer_id() == generalizer_id
    shown = len(front.notifier.history)
    click_now(page, page.get_by_role("button", name="Replay", exact=True))

    def outcome() -> tuple[str, str, str] | None:
        return next((n for n in list(front.notifier.history)[shown:] if n[0] in ("success", "failure")), None)

    title, body, level = wait_for(
        outcome, timeout=60.0, message=lambda: f"no replay outcome notified: {list(front.notifier.history)}"
    )
    executions = server.get(f"/api/skills/{skill_id}/executions")
    replays = [e for e in executions if e["kind"] == "replay"]
    assert len(replays) == 1, executions
    replay = replays[0]
    assert replay["outcome"] == title and level == ("success" if title == "success" else "warning")
    assert replay["details"]["generalizer_id"] == generalizer_id
    assert replay["details"]["tries"] == 1
    assert body == f"The ball stopped {replay['details']['details']['distance']:.3f} m from the target."
    guide_shot(page, "replay")
    assert not unexpected_console_errors(browser_page), browser_page.console_errors


def test_upload_demos_file(server: StudioServer, browser_page: BrowserSession, tmp_path: Path) -> None:
    page, studio = browser_page.page, server.studio
    open_studio(browser_page, server, HALF_RESOLUTION)
    skill_id = server.skill_id(REACH)
    before = studio.skills.demonstrations(skill_id)
    first = server.get(f"/api/skills/{skill_id}/demonstrations/{before[0].id}")
    times, poses = np.asarray(first["times"]), np.asarray(first["values"])
    poses[:, 2] += 0.03  # the same reach, 3 cm higher
    path = write_csv(tmp_path / "higher reach.csv", times, poses)

    button = page.get_by_role("button", name="Upload demos")
    expect(button).to_be_visible(timeout=EXPECT_MS)
    with page.expect_file_chooser() as chooser:
        click_now(page, button)
    chooser.value.set_files(path)

    added = wait_for(
        lambda: studio.skills.demonstrations(skill_id)[len(before) :],
        message=lambda: f"no demonstration added: {studio.skills.demonstrations(skill_id)}",
    )
    assert [(d.name, d.source, d.n_steps) for d in added] == [("higher reach", "api", len(times))]
    stored = studio.skills.demonstration(skill_id, added[0].id)
    np.testing.assert_array_equal(stored.values, poses)
    body = f"1 demonstration(s), {len(times)} samples, {times[-1] - times[0]:.2f} s from 'higher reach.csv'"
    notice = ("Demonstrations added", body, "success")
    history = server.front.notifier.history
    wait_for(lambda: notice in history, message=lambda: f"{notice} not notified: {list(history)}")
    expect(page.get_by_text(body, exact=True)).to_be_visible(timeout=EXPECT_MS)  # the toast, not the log
    guide_shot(page, "upload")
    assert not unexpected_console_errors(browser_page), browser_page.console_errors


def test_upload_a_ros2_recording_with_its_topic_typed(
    server: StudioServer, browser_page: BrowserSession, tmp_path: Path
) -> None:
    from tests.app.io.writers import ros_topics, write_mcap

    from .test_skill_management import type_into

    page, studio = browser_page.page, server.studio
    open_studio(browser_page, server, HALF_RESOLUTION)
    skill_id = server.skill_id(REACH)
    before = studio.skills.demonstrations(skill_id)
    topics = ros_topics(30)
    path = write_mcap(tmp_path / "session.mcap", topics)

    type_into(page, "Recording picks", "/hand_pose")  # the mouse into the field, then the keys
    wait_for(lambda: server.front.skill_panel.pick.value == "/hand_pose", message="the typed topic")
    with page.expect_file_chooser() as chooser:
        click_now(page, page.get_by_role("button", name="Upload demos"))
    chooser.value.set_files(path)

    added = wait_for(
        lambda: studio.skills.demonstrations(skill_id)[len(before) :],
        message=lambda: f"no demonstration added: {list(server.front.notifier.history)}",
    )
    assert [(d.name, d.n_steps) for d in added] == [("session /hand_pose", 30)]
    stored = studio.skills.demonstration(skill_id, added[0].id)
    np.testing.assert_allclose(stored.values[:, :3], topics.poses[:, :3])
    body = "1 demonstration(s), 30 samples, 1.45 s from 'session.mcap'"
    expect(page.get_by_text(body, exact=True)).to_be_visible(timeout=EXPECT_MS)
    page.screenshot(path="/tmp/vmp-shots/test_studio_upload_mcap.png")
    assert not unexpected_console_errors(browser_page), browser_page.console_errors


def test_export_for_the_robot_downloads_an_mcap_with_the_joint_trajectory(
    server: StudioServer, browser_page: BrowserSession
) -> None:
    from tests.app.service.test_exports import read_mcap

    from .test_skill_management import choose, click_button

    page, studio = browser_page.page, server.studio
    open_studio(browser_page, server, HALF_RESOLUTION)
    skill_id = server.skill_id(REACH)
    choose(page, "Robot export", "mcap")
    with page.expect_download(timeout=EXPECT_MS) as download:
        click_button(page, "Export for the robot")
    assert download.value.suggested_filename == "reach_to_the_gap.mcap"
    with open(download.value.path(), "rb") as file:
        topics, _ = read_mcap(file.read())
    joints = studio.exports.joints(skill_id, 100.0)
    ((_, trajectory),) = topics["/skill/joint_trajectory"]
    assert trajectory.joint_names == list(joints.joint_names)
    np.testing.assert_array_equal([p.positions for p in trajectory.points], joints.positions)
    summary = joints.report.summary()
    expect(page.get_by_text(summary, exact=True).first).to_be_visible(timeout=EXPECT_MS)
    page.screenshot(path="/tmp/vmp-shots/test_studio_export_mcap.png")


def test_download_the_last_run_as_mcap_after_playing(
    server: StudioServer, browser_page: BrowserSession
) -> None:
    from tests.app.service.test_exports import read_mcap

    from .test_skill_management import click_button

    page, studio = browser_page.page, server.studio
    open_studio(browser_page, server, HALF_RESOLUTION)
    sim = studio.simulation()
    click_button(page, "Download last run")  # nothing has run yet: the studio says so
    expect(page.get_by_text("no run of a skill has been recorded yet", exact=False).first).to_be_visible(
        timeout=EXPECT_MS
    )
    click_button(page, "Play")
    wait_for(lambda: sim.state().state == "finished", timeout=120.0, message=lambda: f"{sim.state()}")
    with page.expect_download(timeout=EXPECT_MS) as download:
        click_button(page, "Download last run")
    with open(download.value.path(), "rb") as file:
        topics, _ = read_mcap(file.read())
    run = sim.last_run()
    assert len(topics["/joint_states"]) == len(run.time) > 30
    assert len(topics["/right/hand_pose"]) == len(run.time)


def test_download_a_generalized_mode(server: StudioServer, browser_page: BrowserSession) -> None:
    from .test_skill_management import choose, click_button

    page, front = browser_page.page, server.front
    open_studio(browser_page, server, HALF_RESOLUTION)
    skill_id = server.skill_id(HIT_BALL)
    generalizer_id = train_generalizer(server, skill_id, "stops (gpr)", "gpr", {"variance": 1.0})
    choose(page, "Skill", HIT_BALL)
    wait_for(lambda: front.generalize.folder.visible, message="the Generalize folder")
    with page.expect_download(timeout=EXPECT_MS) as download:
        click_button(page, "Download mode")
    name = download.value.suggested_filename
    assert name.startswith("hit_ball_mode_0_of_stops_gpr_at_") and name.endswith(".csv"), name
    table = np.loadtxt(download.value.path(), delimiter=",", skiprows=1)
    expected = server.studio.export_mode(generalizer_id, front.generalize.target, "csv", 100.0)
    np.testing.assert_array_equal(
        table, np.loadtxt(io.StringIO(expected.file.content.decode()), delimiter=",", skiprows=1)
    )
    assert table.shape[1] >= 4 and np.all(np.diff(table[:, 1]) > 0)  # phase, time, then the path
