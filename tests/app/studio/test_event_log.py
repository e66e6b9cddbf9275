"""The event log keeps the last results and errors in full, newest first, without repeats."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
import viser

from app.studio.notify import EVENT_LOG_SIZE, Notifier


@pytest.fixture
def notifier() -> Iterator[Notifier]:
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        yield Notifier(server)
    finally:
        server.stop()


def test_the_log_shows_every_result_and_error_in_full_newest_first(notifier: Notifier) -> None:
    long = "The ball stopped 0.286 m from the target after 10 tries: " + "x" * 300
    notifier.notify("failed after 10 tries", long, "warning")
    notifier.guard(lambda: {}["nothing to undo"])
    assert [(e.level, e.title, e.body) for e in notifier.log] == [
        ("warning", "failed after 10 tries", long),
        ("error", "Error", "nothing to undo"),
    ]
    shown = notifier.log_view.content
    assert shown.index("**Error**") < shown.index("**failed after 10 tries**")  # newest first
    assert "· error · **Error**  \nnothing to undo" in shown
    assert "The ball stopped 0\\.286 m from the target after 10 tries: " + "x" * 300 in shown


def test_the_log_keeps_the_last_entries_and_no_repeats(notifier: Notifier) -> None:
    for k in range(EVENT_LOG_SIZE + 5):
        notifier.notify(f"result {k}")
    notifier.notify(f"result {EVENT_LOG_SIZE + 4}")  # a repeat within seconds: neither shown nor logged
    assert [e.title for e in notifier.log] == [f"result {k}" for k in range(5, EVENT_LOG_SIZE + 5)]
    assert "result 4**" not in notifier.log_view.content
    assert len(notifier.history) == EVENT_LOG_SIZE + 6
