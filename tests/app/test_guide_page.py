"""The user guide page shows exactly the pictures the browser tests take, and they are there."""

from __future__ import annotations

import re
from pathlib import Path

from app.resources import STATIC
from tests.browser.guide import GUIDE_SHOTS

BROWSER_TESTS = Path(__file__).resolve().parents[1] / "browser"


def guide_page() -> str:
    return (STATIC / "guide.html").read_text(encoding="utf-8")


def test_the_guide_shows_each_picture_a_browser_test_takes_once() -> None:
    shown = re.findall(r'<img src="/static/guide/([\w-]+)\.jpg"', guide_page())
    assert sorted(shown) == sorted(GUIDE_SHOTS), "guide.html and GUIDE_SHOTS list different pictures"
    assert len(set(shown)) == len(shown), f"a picture is shown twice: {shown}"
    taken: set[str] = set()
    for test_file in BROWSER_TESTS.glob("test_*.py"):
        taken |= set(re.findall(r'guide_shot\(page, "([\w-]+)"\)', test_file.read_text(encoding="utf-8")))
    assert taken == set(GUIDE_SHOTS), f"pictures no browser test takes: {set(GUIDE_SHOTS) - taken}"


def test_every_picture_is_made_and_is_a_jpeg() -> None:
    for name in GUIDE_SHOTS:
        path = STATIC / "guide" / f"{name}.jpg"
        assert path.is_file(), f"{path.name} is not made yet: run `make guide` and commit static/guide"
        assert path.read_bytes()[:3] == b"\xff\xd8\xff", f"{path.name} is not a JPEG"


def test_every_caption_is_the_registered_one() -> None:
    page = guide_page()
    for name, caption in GUIDE_SHOTS.items():
        assert f"<figcaption>{caption}.</figcaption>" in page, (
            f"the caption of {name!r} differs from GUIDE_SHOTS"
        )
