"""The browser harness itself, proved on a plain viser server (no studio code).

- the projection in ``support.project`` lands on the pixels viser renders,
- dragging a transform gizmo's X arrow moves the handle server-side,
- a GUI button is reachable by its accessible role and runs its callback.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator

import numpy as np
import pytest
import viser

from .conftest import BrowserSession
from .support import (
    CameraPose,
    connected_client,
    drag,
    look_at_rotation,
    pixels_around,
    project,
    screenshot_rgb,
    wait_for,
    wait_for_camera,
)

CAMERA_POSITION = (2.0, -2.0, 1.5)
CAMERA_LOOK_AT = (0.0, 0.0, 0.0)


@pytest.fixture
def viser_server() -> Iterator[viser.ViserServer]:
    """A plain viser server whose new clients start at CAMERA_POSITION looking at CAMERA_LOOK_AT.

    Tests list it *before* ``browser_page`` so the browser closes first: stopping a
    viser server while a page is still connected takes about 6 s longer.
    """
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    server.initial_camera.position = CAMERA_POSITION
    server.initial_camera.look_at = CAMERA_LOOK_AT
    try:
        yield server
    finally:
        server.stop()


def open_viewer(session: BrowserSession, server: viser.ViserServer) -> tuple[viser.ClientHandle, CameraPose]:
    """Load the viewer, wait for its client and for the server's initial camera."""
    session.page.goto(f"http://127.0.0.1:{server.get_port()}")
    client = connected_client(server)
    pose = wait_for_camera(client, position=CAMERA_POSITION, look_at=CAMERA_LOOK_AT)
    return client, pose


def magenta_centre(rgb: np.ndarray, x_range: tuple[int, int]) -> tuple[float, float] | None:
    """Centre of the bounding box of the magenta pixels of a screenshot within ``x_range``."""
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    mask = (r - g > 80) & (b - g > 80)
    mask[:, : x_range[0]] = False
    mask[:, x_range[1] :] = False
    ys, xs = np.nonzero(mask)
    if len(xs) < 20:
        return None
    return float(xs.min() + xs.max() + 1) / 2.0, float(ys.min() + ys.max() + 1) / 2.0


def is_arrow_red(rgb: np.ndarray) -> np.ndarray:
    """Which pixels have the colour of the transform gizmo's X arrow (about 249, 45, 104)."""
    return (rgb[..., 0] - rgb[..., 1] > 120) & (rgb[..., 0] - rgb[..., 2] > 80)


def test_projection_matches_rendered_pixels(
    viser_server: viser.ViserServer, browser_page: BrowserSession
) -> None:
    # Two small magenta spheres off the view axis, one left and one right of the
    # screen centre, in different directions: their rendered centres pin down the
    # signs of both screen axes and the focal length. (Magenta stays saturated under
    # viser's lights; a lit cyan washes out to white at the top.)
    points = {"right": (0.6, 0.3, 0.4), "left": (-0.3, -0.5, -0.2)}
    halves = {"right": (640, 1280), "left": (0, 640)}
    for name, point in points.items():
        viser_server.scene.add_icosphere(f"/{name}", radius=0.06, color=(255, 0, 255), position=point)
    client, pose = open_viewer(browser_page, viser_server)
    page = browser_page.page

    # The reported orientation and the look-at description agree (OpenCV convention).
    np.testing.assert_allclose(
        pose.rotation,
        look_at_rotation(client.camera.position, client.camera.look_at, client.camera.up_direction),
        atol=1e-4,
    )
    assert pose.image_width == 1280 and pose.image_height == 800
    assert project(pose, CAMERA_LOOK_AT) == pytest.approx((640.0, 400.0), abs=1e-6)

    expected = {name: project(pose, point) for name, point in points.items()}
    assert expected["right"][0] > 700 and expected["right"][1] < 380, expected
    assert expected["left"][0] < 580 and expected["left"][1] > 420, expected
    measured: dict[str, tuple[float, float] | None] = {}

    def spheres_where_projected() -> bool:
        rgb = screenshot_rgb(page)
        for name in points:
            measured[name] = magenta_centre(rgb, halves[name])
        return all(
            found is not None and np.hypot(found[0] - expected[name][0], found[1] - expected[name][1]) < 3.0
            for name, found in measured.items()
        )

    # The first software-rendered frame (shader compilation) can take several seconds.
    wait_for(
        spheres_where_projected,
        timeout=60.0,
        interval=0.25,
        page=page,
        message=lambda: f"rendered sphere centres {measured} differ from projections {expected}",
    )
    assert browser_page.websockets, "page.on('websocket') did not see viser's websocket"


def test_drag_gizmo_x_arrow(viser_server: viser.ViserServer, browser_page: BrowserSession) -> None:
    gizmo = viser_server.scene.add_transform_controls(
        "/gizmo", scale=0.5, position=(0.0, 0.0, 0.0), disable_rotations=True, disable_sliders=True
    )
    phases: list[str] = []

    # An async callback runs on viser's event loop, in message order (a plain `def`
    # runs in a thread pool, where phases may be recorded out of order).
    @gizmo.on_update
    async def _(event: viser.TransformControlsEvent) -> None:
        phases.append(event.phase)

    _, pose = open_viewer(browser_page, viser_server)
    page = browser_page.page
    start = project(pose, (0.35, 0.0, 0.0))
    end = project(pose, (0.8, 0.0, 0.0))
    # Press only once the arrow is drawn where we project it: the gizmo is mounted
    # (pointer events would miss it before) and the projection is right.
    wait_for(
        lambda: is_arrow_red(pixels_around(page, start)).any(),
        timeout=60.0,
        interval=0.25,
        page=page,
        message=lambda: f"the gizmo's red X arrow is not drawn at {start}",
    )
    drag(page, start, end)

    wait_for(
        lambda: "end" in phases,
        message=lambda: f"gizmo drag did not finish (phases so far: {phases})",
    )
    assert gizmo.position[0] > 0.1, f"gizmo x did not move enough: {gizmo.position}"
    assert abs(gizmo.position[1]) < 1e-6 and abs(gizmo.position[2]) < 1e-6, gizmo.position
    assert phases[0] == "start" and phases[-1] == "end", phases


def test_gui_button_click_runs_callback(
    viser_server: viser.ViserServer, browser_page: BrowserSession
) -> None:
    clicked = threading.Event()
    button = viser_server.gui.add_button("Ping")
    button.on_click(lambda _event: clicked.set())

    open_viewer(browser_page, viser_server)
    browser_page.page.get_by_role("button", name="Ping").click()

    wait_for(clicked.is_set, message="the Ping button's on_click callback did not run")
