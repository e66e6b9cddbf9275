"""Fixtures for tests that drive the studio in a real (headless) Chromium.

Every test in this folder is marked ``browser``; select or skip them with
``-m browser`` / ``-m "not browser"``. They use Debian's Chromium at
``/usr/bin/chromium`` (install it with ``scripts/install-chromium``; Playwright's
own browser download fails offline). Without it the tests are skipped, or fail when the
``CI`` environment variable is set.

``browser_page`` yields a :class:`BrowserSession`: ``session.page`` is a fresh
Playwright ``Page`` (1280x800) in a throw-away profile, ``session.console_errors``
collects the page's console errors and uncaught exceptions, and
``session.websockets`` the page's websockets (viser's lives in a web worker;
Playwright still reports it through ``page.on("websocket")``).

Request the server fixture *before* ``browser_page`` in a test's arguments, so
pytest closes the browser first: a viser server stopped while a page is still
connected takes about 6 s more to stop.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

CHROMIUM = Path("/usr/bin/chromium")
MISSING_REASON = "Chromium is missing: run scripts/install-chromium"
VIEWPORT = {"width": 1280, "height": 800}
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
# Playwright's own timeouts for actions and expectations (ms). The machine is shared.
PLAYWRIGHT_TIMEOUT_MS = 120_000

_HERE = Path(__file__).parent.resolve()


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "browser: drives a headless Chromium through Playwright")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if _HERE in Path(str(item.path)).resolve().parents:
            item.add_marker(pytest.mark.browser)


def _require_chromium() -> None:
    if CHROMIUM.exists():
        return
    if os.environ.get("CI"):
        pytest.fail(MISSING_REASON, pytrace=False)
    pytest.skip(MISSING_REASON)


@pytest.fixture(autouse=True)
def _chromium_available() -> None:
    """Skip (or, under CI, fail) every browser test when Chromium is not installed."""
    _require_chromium()


@pytest.fixture(scope="session")
def playwright_instance() -> Iterator[Any]:
    """One Playwright driver per pytest(-xdist) worker."""
    _require_chromium()
    from playwright.sync_api import sync_playwright

    manager = sync_playwright()
    playwright = manager.start()
    try:
        yield playwright
    finally:
        manager.__exit__(None, None, None)


@dataclass
class BrowserSession:
    """What ``browser_page`` yields."""

    page: Any
    """A Playwright ``Page`` at 1280x800."""
    console_errors: list[str] = field(default_factory=list)
    """Console messages of type ``error`` and uncaught page exceptions, in order."""
    websockets: list[Any] = field(default_factory=list)
    """Playwright ``WebSocket`` objects the page opened, in order."""


def _browser_env(root: Path) -> dict[str, str]:
    """The browser's environment: every cache and config folder inside ``root``."""
    env = dict(os.environ)
    for name in ("HOME", "XDG_CACHE_HOME", "XDG_CONFIG_HOME", "TMPDIR", "MESA_SHADER_CACHE_DIR"):
        folder = root / name.lower()
        folder.mkdir()
        env[name] = str(folder)
    return env


@pytest.fixture
def server(tmp_path: Path) -> Iterator[Any]:
    """A running studio with the seeded examples (:class:`~tests.browser.studio_fixtures.StudioServer`);
    tests list it before ``browser_page``, so the page closes before the server stops."""
    from .studio_fixtures import serve_studio  # it imports this module

    with serve_studio(tmp_path) as running:
        yield running


@pytest.fixture
def browser_page(playwright_instance: Any) -> Iterator[BrowserSession]:
    """A fresh page in its own persistent Chromium profile, closed after the test.

    The profile, HOME, caches and TMPDIR of the browser live in one temporary folder
    that is deleted afterwards, so a run leaves nothing behind.
    """
    root = Path(tempfile.mkdtemp(prefix="vmp-chromium-"))
    try:
        yield from _session(playwright_instance, root)
    finally:
        shutil.rmtree(root, ignore_errors=True)


def _session(playwright_instance: Any, root: Path) -> Iterator[BrowserSession]:
    context = playwright_instance.chromium.launch_persistent_context(
        str(root / "profile"),
        executable_path=str(CHROMIUM),
        headless=True,
        args=CHROMIUM_ARGS,
        env=_browser_env(root),
        viewport=VIEWPORT,
        timeout=PLAYWRIGHT_TIMEOUT_MS * 2,
    )
    try:
        context.set_default_timeout(PLAYWRIGHT_TIMEOUT_MS)
        context.set_default_navigation_timeout(PLAYWRIGHT_TIMEOUT_MS)
        page = context.pages[0] if context.pages else context.new_page()
        session = BrowserSession(page=page)
        page.on(
            "console",
            lambda message: session.console_errors.append(message.text) if message.type == "error" else None,
        )
        page.on("pageerror", lambda error: session.console_errors.append(f"pageerror: {error}"))
        page.on("websocket", session.websockets.append)
        yield session
    finally:
        context.close()
