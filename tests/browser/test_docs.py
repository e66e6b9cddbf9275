"""The API docs (/docs: Swagger UI, /redoc: ReDoc) render with every non-loopback request blocked."""

from __future__ import annotations

import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

import pytest

from app.main import DOCS_ASSETS, free_port, serve_in_thread
from app.settings import Settings

from .conftest import BrowserSession

#: Screenshots of what the tests assert, outside the repository.
SHOTS = Path(tempfile.gettempdir()) / "vmp-shots"


@pytest.fixture
def docs_url(tmp_path: Path) -> Iterator[str]:
    """The REST server alone (no simulation, no 3D studio): its base URL."""
    settings = Settings(
        port=free_port(), viser_port=None, simulate=False, seed_examples=False, db=tmp_path / "s.db"
    )
    with serve_in_thread(settings) as (_app, url):
        yield url


#: ReDoc's "API docs by Redocly" badge: an image its bundle always loads from the vendor's CDN.
#: Blocked, the badge shows its alternative text; nothing else depends on it.
REDOC_BADGE = "https://cdn.redoc.ly/redoc/logo-mini.svg"


def offline(session: BrowserSession) -> tuple[list[str], list[str]]:
    """Abort every request that leaves this machine; the (blocked, served) URLs, in order.

    ``blob:`` and ``data:`` URLs (ReDoc's web worker) are the page's own and pass.
    """
    blocked: list[str] = []
    served: list[str] = []

    def handle(route: Any) -> None:
        url = urlsplit(route.request.url)
        if url.scheme in ("blob", "data") or url.hostname in ("127.0.0.1", "localhost"):
            served.append(route.request.url)
            route.continue_()
        else:
            blocked.append(route.request.url)
            route.abort("internetdisconnected")

    session.page.context.route("**/*", handle)
    return blocked, served


def test_swagger_ui_lists_the_operations_offline(docs_url: str, browser_page: BrowserSession) -> None:
    blocked, served = offline(browser_page)
    page = browser_page.page
    page.goto(f"{docs_url}/docs")
    operation = page.locator(".opblock-summary", has_text="/api/skills").filter(
        has=page.locator(".opblock-summary-method", has_text="GET")
    )
    operation.first.wait_for(state="visible")
    SHOTS.mkdir(exist_ok=True)
    page.screenshot(path=str(SHOTS / "test_swagger_ui_lists_the_operations_offline.png"))
    assert page.locator(".opblock-summary-path", has_text="/api/skills/{skill_id}/generate").count() == 1
    assert page.locator(".opblock").count() > 20
    assert f"{docs_url}{DOCS_ASSETS}/swagger-ui-bundle.js" in served
    assert blocked == [] and not [e for e in browser_page.console_errors if "SwaggerUIBundle" in e]


def test_redoc_lists_the_operations_offline(docs_url: str, browser_page: BrowserSession) -> None:
    blocked, served = offline(browser_page)
    page = browser_page.page
    page.goto(f"{docs_url}/redoc")
    menu = page.locator(".menu-content")
    menu.locator("label").filter(has_text="skills").first.click()  # the side menu's tag opens
    entry = menu.locator("label").filter(has_text="List the skills")
    assert entry.locator(".operation-type").inner_text() == "GET"
    entry.click()  # the operation scrolls into view
    operation = page.locator('[data-section-id="operation/list_skills_api_skills_get"]')
    operation.get_by_role("heading", name="List the skills").wait_for(state="visible")
    assert operation.get_by_text("/api/skills", exact=True).first.is_visible()
    SHOTS.mkdir(exist_ok=True)
    page.screenshot(path=str(SHOTS / "test_redoc_lists_the_operations_offline.png"))
    assert page.get_by_role("heading", name="The skill's trajectory through its via-points").count() == 1
    assert f"{docs_url}{DOCS_ASSETS}/redoc.standalone.js" in served
    assert set(blocked) <= {REDOC_BADGE}
