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
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from tests.support.waiting import DEFAULT_TIMEOUT, wait_for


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
    if radius < 0 or not all(math.isfinite(float(c)) for c in point_px):
        raise ValueError(f"no pixels around {tuple(point_px)} with radius {radius}")
    x = max(0.0, round(float(point_px[0])) - radius)
    y = max(0.0, round(float(point_px[1])) - radius)
    clip = {"x": x, "y": y, "width": 2.0 * radius + 1, "height": 2.0 * radius + 1}
    return screenshot_rgb(page, clip).reshape(-1, 3)


def path_pixels(
    page: Any,
    along: np.ndarray,
    is_match: Callable[[np.ndarray], np.ndarray],
    viewport: Sequence[float],
    reach: int = 5,
) -> int:
    """Pixels passing ``is_match`` within ``reach`` px of a path projected to (n, 2) pixels.

    A thin line in the 3D view is hidden in parts (by the robot, the ladder's rungs): this counts
    its colour anywhere along it, in one screenshot of the path's bounding box.
    """
    low = np.maximum(np.floor(along.min(axis=0)) - reach, 0.0)
    high = np.minimum(np.ceil(along.max(axis=0)) + reach, np.asarray(viewport, dtype=float))
    clip = {"x": low[0], "y": low[1], "width": high[0] - low[0], "height": high[1] - low[1]}
    rows, columns = np.nonzero(is_match(screenshot_rgb(page, clip)))
    if rows.size == 0:
        return 0
    found = np.column_stack([columns, rows]) + low  # (m, 2) canvas pixels of the colour
    return int((np.linalg.norm(found[:, None, :] - along[None, :, :], axis=2).min(axis=1) <= reach).sum())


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

    Returns a :class:`CameraPose` snapshot of that camera for :func:`project`. viser's camera
    setters change the server's copy field by field (position, then look-at, then the
    orientation), so a snapshot is taken only once its orientation looks at its look-at point.
    """

    def matches() -> CameraPose | None:
        if not _camera_received(client):
            return None
        camera = client.camera
        if position is not None and not np.allclose(camera.position, position, atol=atol):
            return None
        if look_at is not None and not np.allclose(camera.look_at, look_at, atol=atol):
            return None
        pose = CameraPose.from_camera(camera)
        forward = np.asarray(camera.look_at, dtype=float) - pose.position
        if np.linalg.norm(forward) > 1e-6 and pose.rotation[:, 2] @ forward < (1.0 - 1e-4) * np.linalg.norm(
            forward
        ):
            return None  # the orientation of an earlier pose: not updated yet
        return pose

    return wait_for(
        matches,
        timeout=timeout,
        message=f"client camera did not reach position={position} look_at={look_at}",
    )


# ---------------------------------------------------------------------- transform-control gizmos
#
# viser draws ``add_transform_controls`` with drei's ``PivotControls`` (``fixed=False``, so every
# size is in world units, proportional to the handle's ``scale``), in the handle's frame
# (``position``, ``wxyz``): per active axis an arrow from the origin to ``scale`` along +axis
# (its invisible hit cylinder has radius 0.07 scale), per pair of axes a filled square over
# [0.13, 0.355] scale in their positive quadrant (plane slider) and a quarter arc of radius
# 0.65 scale between them (rotator; its hit line is 4 * line_width pixels wide). Colours:
# x, y, z arrows #ff2060, #20df80, #2080ff; whatever the pointer hovers turns #ffff40.

GIZMO_AXIS_COLOURS = ((255, 32, 96), (32, 223, 128), (32, 128, 255))
GIZMO_HOVER_COLOUR = (255, 255, 64)
_ARROW_HIT_RADIUS = 0.07  # x scale
_SLIDER_SPAN = (1.7 / 7.0 - 0.225 / 2.0, 1.7 / 7.0 + 0.225 / 2.0)  # x scale
_ROTATOR_RADIUS = 0.65  # x scale
_AXIS_PAIRS = ((0, 1), (2, 0), (1, 2))


@dataclass(frozen=True)
class Gizmo:
    """The drawn shape of a viser transform-controls node, in world coordinates."""

    name: str
    position: np.ndarray
    rotation: np.ndarray
    """``R_world_gizmo``: column k is the direction of the gizmo's arrow k."""
    scale: float
    line_width: float
    axes: tuple[int, ...]
    """Indices of the arrows drawn (its active axes, none when axes are disabled)."""
    planes: tuple[tuple[int, int], ...]
    """Axis pairs of the plane sliders drawn."""
    arcs: tuple[tuple[int, int], ...]
    """Axis pairs of the rotators drawn."""

    @classmethod
    def from_handle(cls, handle: Any) -> Gizmo:
        """Snapshot a ``viser.TransformControlsHandle`` (its pose and the props that shape it)."""
        active = tuple(bool(a) for a in handle.active_axes)
        pairs = tuple(p for p in _AXIS_PAIRS if active[p[0]] and active[p[1]])
        return cls(
            name=str(handle.name),
            position=np.asarray(handle.position, dtype=float).copy(),
            rotation=quaternion_to_matrix(handle.wxyz),
            scale=float(handle.scale),
            line_width=float(handle.line_width),
            axes=() if handle.disable_axes else tuple(k for k in range(3) if active[k]),
            planes=() if handle.disable_sliders else pairs,
            arcs=() if handle.disable_rotations else pairs,
        )

    def arrow_point(self, axis: int, fraction: float) -> np.ndarray:
        """The point ``fraction`` of the way along arrow ``axis`` (0 = origin, 1 = tip)."""
        return self.position + fraction * self.scale * self.rotation[:, axis]

    def parts(self, skip_axis: int | None = None) -> list[tuple[np.ndarray, float, float]]:
        """Sampled hit regions: ``(points (n, 3), half-width in m, half-width in px)`` per part.

        ``skip_axis`` leaves one arrow out (the one being grabbed).
        """
        s, r, c = self.scale, self.rotation, self.position
        out: list[tuple[np.ndarray, float, float]] = []
        t = np.linspace(0.0, 1.0, 41)[:, None]
        for k in self.axes:
            if k != skip_axis:
                out.append((c + t * s * r[:, k], _ARROW_HIT_RADIUS * s, 0.0))
        u = np.linspace(*_SLIDER_SPAN, 9)
        uu, vv = (g.reshape(-1, 1) for g in np.meshgrid(u, u))
        for i, j in self.planes:
            out.append((c + s * (uu * r[:, i] + vv * r[:, j]), 0.0, 1.0))
        angle = np.linspace(0.0, np.pi / 2.0, 33)[:, None]
        for i, j in self.arcs:
            arc = c + _ROTATOR_RADIUS * s * (np.cos(angle) * r[:, i] + np.sin(angle) * r[:, j])
            out.append((arc, 0.0, 2.0 * self.line_width))
        return out


def _viewport(camera: CameraPose, viewport: tuple[float, float] | None) -> tuple[float, float]:
    if viewport is not None:
        return float(viewport[0]), float(viewport[1])
    if not camera.image_width or not camera.image_height:
        raise ValueError("camera has no image size; pass viewport=(width, height)")
    return float(camera.image_width), float(camera.image_height)


def _focal(camera: CameraPose, viewport: tuple[float, float]) -> float:
    return (viewport[1] / 2.0) / math.tan(camera.fov / 2.0)


def pixel_ray(
    camera: Any, point_px: Sequence[float], viewport: tuple[float, float] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """``(origin, unit direction)`` in world coordinates of the ray through a canvas pixel."""
    pose = CameraPose.from_camera(camera)
    width, height = _viewport(pose, viewport)
    focal = _focal(pose, (width, height))
    local = np.array(
        [(float(point_px[0]) - width / 2.0) / focal, (float(point_px[1]) - height / 2.0) / focal, 1.0]
    )
    direction = pose.rotation @ local
    return pose.position.copy(), direction / np.linalg.norm(direction)


def offset_along_line(
    camera: Any,
    point_px: Sequence[float],
    origin: Sequence[float] | np.ndarray,
    direction: Sequence[float] | np.ndarray,
    viewport: tuple[float, float] | None = None,
) -> float:
    """Where along the line ``origin + s * direction`` (unit) the ray through ``point_px`` passes
    closest: the offset an arrow drag to that pixel moves the gizmo by (drei's arrow drag)."""
    ray_origin, ray_direction = pixel_ray(camera, point_px, viewport)
    d = np.asarray(direction, dtype=float)
    d /= np.linalg.norm(d)
    w = np.asarray(origin, dtype=float) - ray_origin
    b = float(d @ ray_direction)
    denominator = 1.0 - b * b
    if denominator < 1e-12:
        raise ValueError("the line is parallel to the ray")
    return float((b * (w @ ray_direction) - (w @ d)) / denominator)


@dataclass(frozen=True)
class ArrowGrab:
    """Where to press on one arrow of a gizmo, and which way it moves on screen."""

    axis: int
    direction: np.ndarray
    """The arrow's unit direction in world coordinates."""
    point: np.ndarray
    """The world point pressed (on the arrow's axis)."""
    start_px: tuple[float, float]
    screen_direction: np.ndarray
    """Unit (2,) pixel direction in which the arrow points on screen."""
    pixels_per_metre: float
    """Screen length of 1 m along the arrow, at the pressed point."""
    clearance_px: float
    """Pixels between the pressed point and the nearest other hit region drawn."""

    def end_px(self, pixels: float) -> tuple[float, float]:
        """The pixel ``pixels`` further along the arrow's screen direction."""
        x, y = np.asarray(self.start_px) + pixels * self.screen_direction
        return float(x), float(y)


def arrow_grab(
    camera: Any,
    target: Gizmo,
    others: Sequence[Gizmo] = (),
    viewport: tuple[float, float] | None = None,
    fractions: Sequence[float] = (0.95, 0.9, 0.85, 0.8),
    axes: Sequence[int] | None = None,
    min_clearance_px: float = 6.0,
    min_pixels_per_metre: float = 150.0,
) -> ArrowGrab:
    """The best point to press on one of ``target``'s arrows with ``others`` drawn too.

    Candidates are points ``fractions`` of the way along each arrow of ``axes`` (default: all
    drawn), past the rotator arcs, which cross the arrows at 0.65 of their length. A candidate
    qualifies when no other hit region (of ``target`` or of ``others``) is drawn within
    ``min_clearance_px`` of it, so a press there cannot grab anything else whatever lies in
    front, and the arrow shows at least ``min_pixels_per_metre`` on screen. The least
    foreshortened arrow wins (in steps of 100 px/m), then the clearest point. Raises
    ``AssertionError`` when none qualifies.
    """
    pose = CameraPose.from_camera(camera)
    size = _viewport(pose, viewport)
    focal = _focal(pose, size)
    best: ArrowGrab | None = None
    rejected: list[str] = []
    for axis in target.axes if axes is None else [a for a in target.axes if a in axes]:
        direction = target.rotation[:, axis]
        regions = target.parts(skip_axis=axis) + [p for g in others for p in g.parts()]
        for fraction in fractions:
            point = target.arrow_point(axis, fraction)
            start = np.asarray(project(pose, point, size))
            ahead = np.asarray(project(pose, point + 0.01 * direction, size))
            screen = (ahead - start) / 0.01
            pixels_per_metre = float(np.linalg.norm(screen))
            clearance = math.inf
            for points, radius_m, radius_px in regions:
                depth = (points - pose.position) @ pose.rotation[:, 2]
                pixels = np.array([project(pose, p, size) for p in points])
                distance = np.linalg.norm(pixels - start, axis=1) - radius_m * focal / depth - radius_px
                clearance = min(clearance, float(distance.min()))
            if clearance < min_clearance_px or pixels_per_metre < min_pixels_per_metre:
                rejected.append(
                    f"axis {axis} at {fraction}: {clearance:.1f} px clear, {pixels_per_metre:.0f} px/m"
                )
                continue
            candidate = ArrowGrab(
                axis=axis,
                direction=direction.copy(),
                point=point,
                start_px=(float(start[0]), float(start[1])),
                screen_direction=screen / pixels_per_metre,
                pixels_per_metre=pixels_per_metre,
                clearance_px=clearance,
            )
            key = (round(pixels_per_metre, -2), clearance)
            if best is None or key > (round(best.pixels_per_metre, -2), best.clearance_px):
                best = candidate
    if best is None:
        raise AssertionError(f"no arrow of {target.name} can be grabbed clear of other gizmos: {rejected}")
    return best


def is_hover_colour(rgb: np.ndarray) -> np.ndarray:
    """Which pixels have (about) the colour of a hovered gizmo part, #ffff40, even blended."""
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return (r > 200) & (g > 200) & (np.minimum(r, g) - b > 70)


def is_arrow_colour(axis: int) -> Callable[[np.ndarray], np.ndarray]:
    """A pixel test for the colour of a gizmo's arrow ``axis`` (not hovered).

    Strict enough to tell the x arrow's pink-red (#ff2060) from orange and brown paths.
    """

    def test(rgb: np.ndarray) -> np.ndarray:
        r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
        if axis == 0:
            return (r - g > 100) & (b - g > 30)
        if axis == 1:
            return (g - r > 100) & (g - b > 50)
        return (b - r > 100) & (b - g > 60)

    return test


def wait_for_pixels(
    page: Any,
    point_px: Sequence[float],
    is_match: Callable[[np.ndarray], np.ndarray],
    timeout: float = DEFAULT_TIMEOUT,
    radius: int = 4,
    min_pixels: int = 2,
    before: Callable[[], None] | None = None,
    message: str = "the expected colour is not drawn",
) -> None:
    """Screenshot the square around ``point_px`` until ``min_pixels`` of it pass ``is_match``.

    ``before`` runs before every screenshot. Raises ``AssertionError`` after ``timeout``.
    """
    tries = [0]

    def matched() -> bool:
        tries[0] += 1
        if before is not None:
            before()
        return int(is_match(pixels_around(page, point_px, radius)).sum()) >= min_pixels

    wait_for(
        matched,
        timeout=timeout,
        interval=0.1,
        page=page,
        message=lambda: f"{message} at ({point_px[0]:.1f}, {point_px[1]:.1f}) after {tries[0]} screenshots",
    )


def animation_frames(page: Any, n: int = 1) -> None:
    """Wait until the page has run ``n`` more animation frames (scene updates received before
    are then mounted)."""
    page.evaluate(
        "n => new Promise(resolve => { const step = k => k ? requestAnimationFrame(() => step(k - 1)) : resolve(); step(n); })",
        n,
    )


def hover_until(page: Any, point_px: Sequence[float], timeout: float = DEFAULT_TIMEOUT) -> None:
    """Move the mouse to ``point_px`` until what is drawn there turns to the hover colour.

    Proves that the gizmo part under the pointer is mounted and is what a press there grabs
    (drei colours only the nearest hit part). A pointer event only reaches objects mounted
    before it, so this first lets the page run two animation frames, and every further try
    nudges the mouse by half a pixel and back. The mouse is left at ``point_px``.
    """
    x, y = float(point_px[0]), float(point_px[1])
    animation_frames(page, 2)
    tries = [0]

    def move() -> None:
        tries[0] += 1
        if tries[0] > 1:
            page.mouse.move(x + (0.5 if tries[0] % 2 else -0.5), y)
        page.mouse.move(x, y)

    wait_for_pixels(
        page,
        (x, y),
        is_hover_colour,
        timeout=timeout,
        before=move,
        message="nothing turned to the gizmo hover colour under the mouse",
    )


def drag_from_here(page: Any, start_px: Sequence[float], end_px: Sequence[float], steps: int = 2) -> None:
    """Like :func:`drag`, for a mouse already at ``start_px`` (after :func:`hover_until`).

    Every mouse event waits for the renderer's acknowledgement, a frame of a slow page, so
    skipping the move to where the mouse already is saves one.
    """
    x0, y0 = float(start_px[0]), float(start_px[1])
    x1, y1 = float(end_px[0]), float(end_px[1])
    page.mouse.down()
    for i in range(1, steps + 1):
        t = i / steps
        page.mouse.move(x0 + (x1 - x0) * t, y0 + (y1 - y0) * t)
    page.mouse.up()
