"""Helpers of ``test_studio.py``: the whole studio served in this process, opened in Chromium.

:func:`serve_studio` starts the real app (REST API, service, live simulation, viser front end)
on a fresh SQLite file seeded with the example skills: "reach to the gap" (task space, active in
the simulation), "pick and place" and "hit ball" (2-D positions, with an untrained MDN
generalizer). :func:`open_studio` loads the 3D studio in a page and waits for its client and
the studio's initial camera, so world points can be projected to the pixels the mouse presses.

Headless Chromium renders WebGL in software (SwiftShader): a frame of the studio takes 0.2 to
0.5 s on a shared 2-core machine, the first one several seconds (shader compilation), and the
renderer acknowledges every mouse or keyboard event only between frames. The helpers wait for
what they need (a pixel, a server state), never for fixed times.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx
import numpy as np

from app.main import free_port, serve_in_thread
from app.seed import EXAMPLES
from app.service import Studio
from app.settings import Settings
from app.studio.front import CAMERA_LOOK_AT, CAMERA_POSITION, FrontEnd

from .conftest import VIEWPORT, BrowserSession
from .support import (
    CameraPose,
    Gizmo,
    arrow_grab,
    connected_client,
    is_arrow_colour,
    wait_for,
    wait_for_camera,
    wait_for_pixels,
)

#: The page's size in CSS pixels: viser's canvas fills it, and ``page.mouse`` addresses it.
CANVAS = (float(VIEWPORT["width"]), float(VIEWPORT["height"]))
#: Query of the studio's URL that renders the 3D view at half resolution (viser's ``fixedDpr``
#: setting): software-rendered frames take about half as long. Pointer coordinates are CSS pixels
#: and do not change; thin gizmo lines still show their colours.
HALF_RESOLUTION = "?fixedDpr=0.5"
#: Seconds to wait for anything that needs the 3D view drawn (the first frame compiles shaders).
RENDER_TIMEOUT = 90.0


@dataclass
class StudioServer:
    """A running studio: the FastAPI app, its service and front end, and a REST client."""

    app: Any
    rest_url: str
    http: httpx.Client
    """An ``httpx.Client`` on ``rest_url`` (paths like ``/api/skills``)."""

    @property
    def studio(self) -> Studio:
        """The service (``app.state.studio``)."""
        return self.app.state.studio

    @property
    def front(self) -> FrontEnd:
        """The viser front end (``app.state.front``)."""
        return self.app.state.front

    @property
    def viser_url(self) -> str:
        """The 3D studio's page."""
        return f"http://127.0.0.1:{self.front.port}"

    def get(self, path: str) -> Any:
        """GET ``path`` and return its JSON (asserting a 2xx answer)."""
        response = self.http.get(path)
        assert response.is_success, f"GET {path}: {response.status_code} {response.text}"
        return response.json()

    def post(self, path: str, body: Any = None) -> Any:
        """POST ``body`` as JSON to ``path`` and return the JSON answer (asserting a 2xx answer)."""
        response = self.http.post(path, json=body)
        assert response.is_success, f"POST {path}: {response.status_code} {response.text}"
        return response.json()

    def skill_id(self, name: str) -> int:
        """The id of the skill called ``name``."""
        return next(s["id"] for s in self.get("/api/skills") if s["name"] == name)

    def via_points(self, skill_id: int) -> list[dict[str, Any]]:
        """The skill's stored via-points, from phase 1 to 0."""
        return list(self.get(f"/api/skills/{skill_id}/via-points"))

    def gizmos(self, exclude: str = "") -> list[Gizmo]:
        """Every transform-controls node shown now, except the one named ``exclude``.

        viser unmounts hidden transform controls, so hidden ones cannot catch the mouse.
        """
        front = self.front
        handles = [*front.trajectory.gizmos.values(), front.correction.gizmo, front.generalize.marker]
        return [Gizmo.from_handle(h) for h in handles if h.visible and h.name != exclude]


@contextmanager
def serve_studio(tmp_path: Path) -> Iterator[StudioServer]:
    """The studio served by uvicorn in a thread, its store in ``tmp_path``; stopped on exit."""
    # viser_port=0: viser binds a free port itself (no race with another xdist worker).
    settings = Settings(port=free_port(), viser_port=0, db=tmp_path / "studio.db", train_examples=False)
    with serve_in_thread(settings) as (app, rest_url), httpx.Client(base_url=rest_url, timeout=60.0) as http:
        yield StudioServer(app=app, rest_url=rest_url, http=http)


def open_studio(session: BrowserSession, server: StudioServer, query: str = "") -> tuple[Any, CameraPose]:
    """Load the 3D studio (``query`` appended to its URL); its viser client and initial camera."""
    session.page.goto(server.viser_url + query)
    client = connected_client(server.front.server, timeout=60.0)
    camera = wait_for_camera(client, position=CAMERA_POSITION, look_at=CAMERA_LOOK_AT, timeout=60.0)
    return client, camera


def wait_until_drawn(page: Any, server: StudioServer, camera: CameraPose) -> None:
    """Wait until the 3D view shows the skill's start gizmo (its red x arrow) where projected.

    The first frames compile shaders for seconds, and until then every input waits: after
    this, clicks land within a frame or two.
    """
    start = Gizmo.from_handle(server.front.trajectory.gizmos["start"])
    grab = arrow_grab(camera, start, server.gizmos(exclude=start.name), viewport=CANVAS, axes=(0,))
    wait_for_pixels(
        page,
        grab.start_px,
        is_arrow_colour(0),
        timeout=RENDER_TIMEOUT,
        message="the start gizmo's x arrow is not drawn",
    )


def wait_for_via_point(
    server: StudioServer, skill_id: int, source: str, timeout: float = 30.0
) -> dict[str, Any]:
    """The first stored via-point of ``source``, once there is one."""
    seen: list[list[dict[str, Any]]] = [[]]

    def found() -> dict[str, Any] | None:
        seen[0] = server.via_points(skill_id)
        return next((v for v in seen[0] if v["source"] == source), None)

    return wait_for(
        found,
        timeout=timeout,
        interval=0.1,
        message=lambda: f"no via-point with source {source!r}; stored: {seen[0]}",
    )


def slider_thumb(page: Any, label: str) -> Any:
    """The keyboard-operable thumb (role "slider") of the viser slider labelled ``label``."""
    target = page.locator("label", has_text=re.compile(f"^{re.escape(label)}$")).get_attribute("for")
    return page.locator(f'[id="{target}"]').get_by_role("slider")


def click_now(page: Any, locator: Any) -> None:
    """Click the middle of ``locator`` with the mouse at once (scrolled into view if needed).

    ``locator.click()`` first waits for the element's box to stay put over two animation
    frames, which the software-rendered page may take seconds to draw; a click that must land
    at a moment (or need not wait for the 3D view) uses this instead.
    """
    box = locator.bounding_box()
    assert box is not None, f"{locator} is not displayed"
    if box["y"] < 0 or box["y"] + box["height"] > CANVAS[1]:
        locator.evaluate("element => element.scrollIntoView({block: 'center'})")
        box = locator.bounding_box()
        assert box is not None, f"{locator} is not displayed"
    page.mouse.click(box["x"] + box["width"] / 2.0, box["y"] + box["height"] / 2.0)


def train_generalizer(
    server: StudioServer, skill_id: int, name: str, kind: str, config: dict[str, Any]
) -> int:
    """Create and train a hit-ball generalizer of ``skill_id`` over REST, as a user would; its id.

    It maps where the ball stopped to the skill's weights, trained on the bundled stops of the
    seeded demonstrations ("hit 1", "hit 2", ..., in that order).
    """
    with np.load(EXAMPLES, allow_pickle=False) as data:
        stops = data["hit_ball_stops"]
    demos = sorted(server.get(f"/api/skills/{skill_id}/demonstrations"), key=lambda d: d["id"])
    assert [d["name"] for d in demos] == [f"hit {i + 1}" for i in range(len(stops))]
    created = server.post(
        "/api/generalizers",
        {
            "name": name,
            "skill_id": skill_id,
            "kind": kind,
            "parameter_names": ["stop_x", "stop_y"],
            "config": config,
            "task": "hit_ball",
            "weight_scale": 100.0,
        },
    )
    job = server.post(
        f"/api/generalizers/{created['id']}/train",
        {"queries": stops.tolist(), "demonstration_ids": [d["id"] for d in demos]},
    )
    last = [job]

    def ended() -> bool:
        last[0] = server.get(f"/api/jobs/{job['id']}")
        return last[0]["status"] != "running"

    wait_for(ended, timeout=60.0, interval=0.1, message=lambda: f"training did not end: {last[0]}")
    assert last[0]["status"] == "done", last[0]
    assert server.get(f"/api/generalizers/{created['id']}")["trained"]
    return int(created["id"])


def write_csv(path: Path, times: np.ndarray, poses: np.ndarray) -> Path:
    """Write (n,) times and (n, 7) poses as the CSV "Upload demos" takes (a t column, then x..qz)."""
    np.savetxt(
        path,
        np.column_stack([times, poses]),
        fmt="%.17g",
        delimiter=",",
        header="t,x,y,z,qw,qx,qy,qz",
        comments="",
    )
    return path
