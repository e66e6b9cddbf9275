"""Gizmos in the browser: apart from each other at the initial view, each kind visible, camera presets.

Every gizmo handle (start, goal, numbered via-points, the hand gizmo of "Stop and correct", the
hit-ball target marker) is projected to pixels with the client's camera; no two may lie within
:data:`MIN_APART_PX`. The camera presets of the "View" folder are clicked with the mouse and the
client must report the preset's camera. Screenshots of what is asserted go to :data:`SHOTS`.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import viser
from playwright.sync_api import expect

from app.studio.camera_panel import FOCUS_DISTANCE, PRESETS
from app.studio.front import CAMERA_LOOK_AT, CAMERA_POSITION
from app.studio.gizmo_style import HAND_OFFSET, HIGHLIGHT_SIZE, STYLES
from app.studio.trajectory_view import BAND_OPACITY

from .conftest import BrowserSession
from .studio_fixtures import (
    CANVAS,
    HALF_RESOLUTION,
    RENDER_TIMEOUT,
    StudioServer,
    click_now,
    open_studio,
    slider_thumb,
    train_generalizer,
)
from .support import (
    CameraPose,
    animation_frames,
    pixels_around,
    project,
    wait_for,
    wait_for_camera,
    wait_for_pixels,
)

REACH = "reach to the gap"
HIT_BALL = "hit ball"
#: Where the screenshots go (outside the repository).
SHOTS = Path("/tmp/vmp-shots")
#: No two gizmo handles may be drawn closer than this, in CSS pixels.
MIN_APART_PX = 20.0
EXPECT_MS = 60_000
#: Playwright's timeout for these tests' screenshots and clicks (ms): a software-rendered frame of
#: the studio takes seconds when the machine is busy.
ACTION_MS = 120_000


def shot(page: Any, name: str) -> None:
    """Save a screenshot of the page as SHOTS/<name>.png."""
    SHOTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(SHOTS / f"{name}.png"))


def handle_pixels(camera: CameraPose, handles: dict[str, Any]) -> dict[str, tuple[float, float]]:
    """Canvas pixel of each shown gizmo handle's origin (asserting it is on the canvas)."""
    pixels = {name: project(camera, h.position, CANVAS) for name, h in handles.items() if h.visible}
    for name, (x, y) in pixels.items():
        assert 0.0 <= x <= CANVAS[0] and 0.0 <= y <= CANVAS[1], f"{name} is drawn off the canvas at {x, y}"
    return pixels


def assert_apart(pixels: dict[str, tuple[float, float]]) -> None:
    """No two handles within MIN_APART_PX of each other."""
    for (a, pa), (b, pb) in itertools.combinations(pixels.items(), 2):
        distance = math.dist(pa, pb)
        assert distance >= MIN_APART_PX, f"{a} at {pa} and {b} at {pb} are {distance:.1f} px apart"


def hue_saturation_value(rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hue in degrees, saturation and value (0-1) of (..., 3) RGB values (0-255)."""
    rgb = np.asarray(rgb, dtype=float) / 255.0
    high, low = rgb.max(axis=-1), rgb.min(axis=-1)
    spread = np.where(high - low > 1e-9, high - low, 1.0)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    hue = np.select(
        [high == r, high == g], [(g - b) / spread % 6.0, (b - r) / spread + 2.0], (r - g) / spread + 4.0
    )
    return 60.0 * hue, np.where(high > 0, (high - low) / np.where(high > 0, high, 1.0), 0.0), high


def is_colour(
    rgb: tuple[int, int, int], hue_tolerance: float = 12.0, min_saturation: float = 0.3
) -> Callable[[np.ndarray], np.ndarray]:
    """Pixels of the colour ``rgb`` whatever the lighting: same hue for a saturated colour, dark grey
    for a dark grey one (lighting washes a marker out or darkens it but keeps its hue)."""
    target_hue, target_saturation, _ = hue_saturation_value(np.asarray(rgb))

    def test(pixels: np.ndarray) -> np.ndarray:
        hue, saturation, value = hue_saturation_value(pixels)
        if target_saturation < 0.3:
            return (value < 0.4) & (saturation < 0.4)
        off = np.abs((hue - target_hue + 180.0) % 360.0 - 180.0)
        return (off < hue_tolerance) & (saturation > min_saturation) & (value > 0.3)

    return test


def marker_radius_px(camera: CameraPose, handle: Any, size: float) -> float:
    """How many pixels a marker of radius ``size`` [m] at the gizmo's origin spans."""
    depth = (np.asarray(handle.position, dtype=float) - camera.position) @ camera.rotation[:, 2]
    return size * (CANVAS[1] / 2.0) / math.tan(camera.fov / 2.0) / float(depth)


def add_via_point(server: StudioServer, skill_id: int, phase: float) -> None:
    """Store a via-point on the skill's mean at ``phase`` over REST."""
    position = server.studio.skills.mean(skill_id, [phase])[0][:3]
    server.post(f"/api/skills/{skill_id}/via-points", {"phase": phase, "position": position.tolist()})


def test_gizmos_apart_at_the_initial_view_and_camera_presets(
    server: StudioServer, browser_page: BrowserSession
) -> None:
    page, front = browser_page.page, server.front
    page.set_default_timeout(ACTION_MS)
    client, camera = open_studio(browser_page, server, HALF_RESOLUTION)
    skill_id = server.skill_id(REACH)
    add_via_point(server, skill_id, 0.5)
    gizmos, styled = front.trajectory.gizmos, front.trajectory.styled
    wait_for(lambda: "via_0" in gizmos, message="the via-point gizmo did not appear")
    animation_frames(page, 2)  # the first frames compile shaders for a long while (no timeout here)
    wait_for_pixels(  # the first frames are drawn: clicks now land at once
        page,
        project(camera, gizmos["start"].position, CANVAS),
        is_colour(STYLES["start"].colour),
        timeout=RENDER_TIMEOUT,
        radius=6,
        message="the start marker is not drawn",
    )

    # play at the slowest speed and stop on the way: the hand is held on the skill's path, where
    # its gizmo would lie on the via-points' if it were not offset and styled apart
    sim = server.studio.simulation()
    speed = slider_thumb(page, "Speed")
    speed.focus()
    page.keyboard.press("Home")
    wait_for(lambda: front.playback.speed.value == 0.25, message="the Speed slider did not go to 0.25")
    click_now(page, page.get_by_role("button", name="Play", exact=True))
    wait_for(lambda: sim.state().state == "playing", message=lambda: f"Play did not play: {sim.state()}")
    stop_and_correct = page.get_by_role("button", name="Stop and correct")
    expect(stop_and_correct).to_be_enabled(timeout=EXPECT_MS)
    click_now(page, stop_and_correct)
    wait_for(lambda: front.correction.visible, message="the hand gizmo did not appear")
    assert sim.state().state == "holding", sim.state()
    hand = server.studio.simulation().state().hand_pose
    np.testing.assert_allclose(front.correction.gizmo.position, np.add(hand[:3], HAND_OFFSET), atol=5e-3)

    handles = {**{f"skill {k}": g for k, g in gizmos.items()}, "hand": front.correction.gizmo}
    pixels = handle_pixels(camera, handles)
    assert set(pixels) == {"skill start", "skill via_0", "skill goal", "hand"}
    assert_apart(pixels)
    assert [styled[k].label.text for k in ("start", "via_0", "goal")] == ["start", "1", "goal"]
    for name, kind in (("hand", "hand"), ("skill start", "start"), ("skill via_0", "via")):
        style = STYLES[kind]  # type: ignore[index]
        wait_for_pixels(  # the marker's colour shows around the handle's origin
            page,
            pixels[name],
            is_colour(style.colour),
            timeout=RENDER_TIMEOUT,
            radius=round(marker_radius_px(camera, handles[name], style.size)) + 1,
            min_pixels=4,
            message=f"the {kind} marker is not drawn",
        )
    goal_marker = styled["goal"].marker
    assert isinstance(goal_marker, viser.BoxHandle) and goal_marker.color == STYLES["goal"].colour
    band = front.trajectory.band
    assert band is not None and band.name == "/skill/band" and band.opacity == BAND_OPACITY < 1.0
    assert band.vertices.shape[0] > 100 and band.faces.shape[1] == 3
    shot(page, "test_gizmos-initial_view")

    # a second via-point, picked with the mouse in the dropdown, is highlighted
    add_via_point(server, skill_id, 0.35)
    wait_for(lambda: "via_1" in gizmos and styled["via_0"].highlighted, message="the second via-point")
    assert styled["via_1"].label.text == "2" and not styled["via_1"].highlighted
    dropdown = page.get_by_label("Via-point", exact=True)
    click_now(page, dropdown)
    second = page.get_by_role("option", name="2: phase 0.350 · api", exact=True)
    expect(second).to_be_visible(timeout=EXPECT_MS)
    click_now(page, second)
    wait_for(lambda: styled["via_1"].highlighted, message="picking via-point 2 did not highlight its gizmo")
    assert not styled["via_0"].highlighted and styled["via_1"].marker.scale == HIGHLIGHT_SIZE

    for name, preset in PRESETS.items():
        click_now(page, page.get_by_role("button", name=name, exact=True))
        wait_for_camera(client, position=preset.position, look_at=preset.look_at, timeout=RENDER_TIMEOUT)
        np.testing.assert_allclose(client.camera.up_direction, preset.up, atol=1e-6)
        animation_frames(page, 2)
        shot(page, f"test_gizmos-preset_{name.lower()}")

    selected = next(v for v in server.via_points(skill_id) if v["phase"] == pytest.approx(0.35))
    direction = np.subtract(CAMERA_POSITION, CAMERA_LOOK_AT)
    look_at = np.asarray(selected["position"])
    position = look_at + FOCUS_DISTANCE * direction / np.linalg.norm(direction)
    click_now(page, page.get_by_role("button", name="Focus selection", exact=True))
    focused = wait_for_camera(client, position=position, look_at=look_at, timeout=RENDER_TIMEOUT)
    animation_frames(page, 2)
    shot(page, "test_gizmos-preset_focus_selection")
    violet = is_colour(STYLES["via"].colour, min_saturation=0.15)  # the highlight is lighter
    plain_px = marker_radius_px(focused, gizmos["via_1"], STYLES["via"].size)
    reach = round(HIGHLIGHT_SIZE * plain_px)
    offsets = np.arange(-reach, reach + 1)
    centre = project(focused, look_at, CANVAS)
    first = np.subtract(project(focused, gizmos["via_0"].position, CANVAS), centre)
    dx, dy = np.meshgrid(offsets, offsets)
    beyond = (np.hypot(dx, dy) > plain_px + 2.0) & (np.hypot(dx - first[0], dy - first[1]) > plain_px + 2.0)
    beyond = beyond.reshape(-1)  # (n,): beyond the plain size of via-point 2 and clear of via-point 1

    def enlarged() -> int:  # pixels of the marker's colour where only the enlarged marker reaches
        return int((violet(pixels_around(page, centre, reach)) & beyond).sum())

    wait_for(
        lambda: enlarged() >= 30,
        timeout=RENDER_TIMEOUT,
        interval=0.1,
        message=lambda: (
            f"the selected via-point's marker is not drawn beyond {plain_px:.1f} px: {enlarged()}"
        ),
    )


def test_hit_ball_target_marker_starts_in_view_and_stands_out_on_the_table(
    server: StudioServer, browser_page: BrowserSession
) -> None:
    page, front = browser_page.page, server.front
    page.set_default_timeout(ACTION_MS)
    _, camera = open_studio(browser_page, server, HALF_RESOLUTION)
    skill_id = server.skill_id(HIT_BALL)
    train_generalizer(server, skill_id, "stops (gpr)", "gpr", {"variance": 1.0})
    skill = page.get_by_label("Skill", exact=True)
    expect(skill).to_have_value(REACH, timeout=EXPECT_MS)
    click_now(page, skill)
    option = page.get_by_role("option", name=HIT_BALL, exact=True)
    expect(option).to_be_visible(timeout=EXPECT_MS)
    click_now(page, option)
    wait_for(
        lambda: (
            front.skill_id == skill_id
            and front.generalize.marker.visible
            and server.studio.simulation().state().scene == "hit_ball"
        ),
        message="selecting the hit-ball skill did not show its target marker on the hit-ball scene",
    )
    marker = front.generalize.marker
    replay = page.get_by_role("button", name="Replay", exact=True)
    expect(replay).to_be_visible(timeout=EXPECT_MS)
    box = replay.bounding_box()
    assert box is not None
    panel_left = box["x"] - 10.0  # the GUI panel's left edge lies left of its buttons

    style = STYLES["target"]
    tips = [np.add(marker.position, style.scale * np.eye(3)[k]) for k in (0, 1)]  # its x and y arrows
    for point in (marker.position, *tips):
        x, _ = project(camera, point, CANVAS)
        assert 0.0 < x < panel_left, (
            f"{point} is drawn at x = {x:.0f} px, under the GUI panel (from {panel_left})"
        )
    handles = {**{f"skill {k}": g for k, g in front.trajectory.gizmos.items()}, "target": marker}
    assert_apart(handle_pixels(camera, handles))

    disc = np.add(marker.position, (-0.6 * style.size / math.sqrt(2), -0.6 * style.size / math.sqrt(2), 0.0))
    disc_px = project(camera, disc, CANVAS)  # inside the disc, away from the arrows
    wait_for_pixels(
        page,
        disc_px,
        is_colour(style.colour),
        timeout=RENDER_TIMEOUT,
        radius=3,
        min_pixels=20,
        message="the target marker's disc is not drawn on the table",
    )
    table_px = project(camera, np.add(marker.position, (-0.15, 0.0, 0.0)), CANVAS)
    green = pixels_around(page, table_px, 3).mean(axis=0)
    assert green[1] > green[0] and green[1] > green[2], f"no green table next to the marker: {green}"
    contrast = np.linalg.norm(np.asarray(style.colour, dtype=float) - green)
    assert contrast > 200.0, f"the marker colour {style.colour} hardly differs from the table {green}"
    shot(page, "test_gizmos-hit_ball_target")
