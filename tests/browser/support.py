"""Helpers for browser tests that drive a viser page through Playwright.

Camera convention (viser 1.1.1, checked against rendered pixels in
``test_viser_harness.py``): ``camera.wxyz`` is ``R_world_camera`` in the OpenCV
convention, so the camera looks along its local **+Z**, its local **+X** points
right on screen and its local **+Y** points *down* on screen. ``camera.fov`` is
the *vertical* field of view in radians. The first camera message a client
sends is its default pose (3, 3, 3); a pose set by the server
(``server.initial_camera`` or ``client.camera``) arrives a moment later, so
wait for it with :func:`wait_for_camera` before projecting anything.
"""

from __future__ import annotations

import io
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

T = TypeVar("T")

DEFAULT_TIMEOUT = 30.0


def wait_for(
    predicate: Callable[[], T],
    timeout: float = DEFAULT_TIMEOUT,
    interval: float = 0.05,
    message: str | Callable[[], str] = "condition was not met",
    page: Any = None,
) -> T:
    """Poll ``predicate`` until it returns something truthy and return that value.

    Raises ``AssertionError`` with ``message`` (and the timeout) when it never does;
    ``message`` may be a callable, evaluated only then, to report the last state seen.
    Exceptions raised by the predicate propagate at once. Pass ``page`` when the
    predicate depends on Playwright events (console messages, websocket frames): the
    sync API only delivers them while it is inside a call, so the wait then sleeps
    with ``page.wait_for_timeout`` instead of ``time.sleep``.
    """
    deadline = time.monotonic() + timeout
    while True:
        result = predicate()
        if result:
            return result
        if time.monotonic() >= deadline:
            text = message() if callable(message) else message
            raise AssertionError(f"{text} (waited {timeout:.1f} s)")
        if page is not None:
            page.wait_for_timeout(interval * 1000.0)
        else:
            time.sleep(interval)


@dataclass(frozen=True)
class CameraPose:
    """A snapshot of a viser camera, enough to project world points to pixels.

    ``rotation`` is ``R_world_camera`` (OpenCV: columns are the camera's right,
    down and forward axes in world coordinates).
    """

    position: np.ndarray
    rotation: np.ndarray
    fov: float
    image_width: int | None = None
    image_height: int | None = None

    @classmethod
    def from_camera(cls, camera: Any) -> CameraPose:
        """Snapshot a ``viser.CameraHandle`` (or anything with the same attributes).

        Uses ``wxyz`` when present, otherwise ``look_at`` and ``up_direction``.
        """
        if isinstance(camera, CameraPose):
            return camera
        position = np.asarray(camera.position, dtype=float).copy()
        wxyz = getattr(camera, "wxyz", None)
        if wxyz is not None and np.linalg.norm(np.asarray(wxyz, dtype=float)) > 0.5:
            rotation = quaternion_to_matrix(wxyz)
        else:
            rotation = look_at_rotation(position, camera.look_at, camera.up_direction)
        width = getattr(camera, "image_width", None)
        height = getattr(camera, "image_height", None)
        return cls(
            position=position,
            rotation=rotation,
            fov=float(camera.fov),
            image_width=int(width) if width else None,
            image_height=int(height) if height else None,
        )


def quaternion_to_matrix(wxyz: Sequence[float] | np.ndarray) -> np.ndarray:
    """Rotation matrix of a (w, x, y, z) quaternion (normalised first)."""
    w, x, y, z = np.asarray(wxyz, dtype=float) / np.linalg.norm(np.asarray(wxyz, dtype=float))
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def look_at_rotation(
    position: Sequence[float] | np.ndarray,
    look_at: Sequence[float] | np.ndarray,
    up_direction: Sequence[float] | np.ndarray,
) -> np.ndarray:
    """``R_world_camera`` (OpenCV convention) of a camera at ``position`` looking at ``look_at``."""
    forward = np.asarray(look_at, dtype=float) - np.asarray(position, dtype=float)
    forward /= np.linalg.norm(forward)
    up = np.asarray(up_direction, dtype=float)
    right = np.cross(forward, up)
    if np.linalg.norm(right) < 1e-9:
        raise ValueError("up_direction is parallel to the viewing direction")
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    return np.stack([right, down, forward], axis=1)


def project(
    camera: Any,
    point_world: Sequence[float] | np.ndarray,
    viewport: tuple[float, float] | None = None,
) -> tuple[float, float]:
    """Project a world point to CSS pixels of viser's canvas.

    ``camera`` is a ``viser.CameraHandle`` or a :class:`CameraPose`. ``viewport`` is the
    canvas size in CSS pixels; by default the image size the client reported (which is
    the canvas size at a device pixel ratio of 1). The result is relative to the
    canvas's top-left corner; viser's canvas fills the page, so it is also a page
    coordinate for ``page.mouse``. Raises ``ValueError`` for points behind the camera.
    """
    pose = CameraPose.from_camera(camera)
    if viewport is None:
        if not pose.image_width or not pose.image_height:
            raise ValueError("camera has no image size; pass viewport=(width, height)")
        viewport = (pose.image_width, pose.image_height)
    width, height = float(viewport[0]), float(viewport[1])
    p_camera = pose.rotation.T @ (np.asarray(point_world, dtype=float) - pose.position)
    if p_camera[2] <= 1e-9:
        raise ValueError(f"point {tuple(point_world)} is behind the camera")
    focal = (height / 2.0) / math.tan(pose.fov / 2.0)
    px = width / 2.0 + focal * p_camera[0] / p_camera[2]
    py = height / 2.0 + focal * p_camera[1] / p_camera[2]
    return float(px), float(py)


def drag(
    page: Any,
    start_px: Sequence[float],
    end_px: Sequence[float],
    steps: int = 20,
) -> None:
    """Press the left mouse button at ``start_px``, move to ``end_px`` in ``steps``, release."""
    x0, y0 = float(start_px[0]), float(start_px[1])
    x1, y1 = float(end_px[0]), float(end_px[1])
    page.mouse.move(x0, y0)
    page.mouse.down()
    for i in range(1, steps + 1):
        t = i / steps
        page.mouse.move(x0 + (x1 - x0) * t, y0 + (y1 - y0) * t)
    page.mouse.up()


def screenshot_rgb(page: Any, clip: dict[str, float] | None = None) -> np.ndarray:
    """A screenshot of the page (or of ``clip``: x, y, width, height in CSS px) as an RGB array."""
    from PIL import Image  # matplotlib's dependency; imported here to keep collection light

    png = page.screenshot(clip=clip) if clip is not None else page.screenshot()
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)


def pixels_around(page: Any, point_px: Sequence[float], radius: int = 4) -> np.ndarray:
    """RGB pixels of the square of half-size ``radius`` around ``point_px``, shape (n, 3)."""
    x = max(0.0, round(float(point_px[0])) - radius)
    y = max(0.0, round(float(point_px[1])) - radius)
    clip = {"x": x, "y": y, "width": 2.0 * radius + 1, "height": 2.0 * radius + 1}
    return screenshot_rgb(page, clip).reshape(-1, 3)


def _camera_received(client: Any) -> bool:
    # viser's camera properties assert until the first camera message arrived.
    return client.camera._state.update_timestamp != 0.0


def connected_client(server: Any, timeout: float = DEFAULT_TIMEOUT) -> Any:
    """Wait until ``server`` has exactly one client whose camera was received; return it."""

    def one_client() -> Any:
        clients = list(server.get_clients().values())
        if len(clients) == 1 and _camera_received(clients[0]):
            return clients[0]
        return None

    return wait_for(
        one_client,
        timeout=timeout,
        message="no browser client with a camera connected to the viser server",
    )


def wait_for_camera(
    client: Any,
    position: Sequence[float] | None = None,
    look_at: Sequence[float] | None = None,
    timeout: float = DEFAULT_TIMEOUT,
    atol: float = 1e-3,
) -> CameraPose:
    """Wait until the client reports a camera at ``position`` looking at ``look_at``.

    Returns a :class:`CameraPose` snapshot of that camera for :func:`project`.
    """

    def matches() -> CameraPose | None:
        if not _camera_received(client):
            return None
        camera = client.camera
        if position is not None and not np.allclose(camera.position, position, atol=atol):
            return None
        if look_at is not None and not np.allclose(camera.look_at, look_at, atol=atol):
            return None
        return CameraPose.from_camera(camera)

    return wait_for(
        matches,
        timeout=timeout,
        message=f"client camera did not reach position={position} look_at={look_at}",
    )
