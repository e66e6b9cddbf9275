"""The front end's worker keeps order, coalesces drag bursts and ends its thread."""

from __future__ import annotations

import threading

from app.studio.worker import Worker


def test_runs_in_order_and_coalesces_the_newest_pending_item() -> None:
    worker = Worker("test-worker")
    gate, seen = threading.Event(), []
    try:
        worker.submit(gate.wait)
        for k in range(5):
            worker.submit(seen.append, ("update", k), coalesce="drag")
        worker.submit(seen.append, ("end", 5))
        worker.submit(seen.append, ("update", 6), coalesce="drag")
        gate.set()
        assert worker.wait_idle(5.0)
        assert seen == [("update", 4), ("end", 5), ("update", 6)]
    finally:
        worker.close()


def test_a_failing_item_does_not_stop_the_worker_and_close_ends_the_thread() -> None:
    worker = Worker("test-worker-2")
    seen: list[int] = []
    worker.submit(lambda: 1 / 0)
    worker.submit(seen.append, 1)
    assert worker.wait_idle(5.0) and seen == [1]
    worker.close()
    assert not any(t.name == "test-worker-2" for t in threading.enumerate())
    worker.submit(seen.append, 2)  # dropped
    assert seen == [1]
