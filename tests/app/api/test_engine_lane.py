"""The engine lane: requests that compute run one at a time; the others never wait for them.

A gate on the service's ``generate`` (the real method runs once the gate opens) holds one
engine request inside the lane, so what waits and what answers is seen without timing anything.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any

from fastapi.testclient import TestClient

from .conftest import fitted_position_skill, ok, wait_for


class Gate:
    """Wraps ``generate``: the first call waits until :meth:`open`; counts calls running at once."""

    def __init__(self, generate: Callable[..., Any]) -> None:
        self._generate = generate
        self._lock = threading.Lock()
        self.entered, self.opened = threading.Event(), threading.Event()
        self.calls = self.running = self.most_at_once = 0

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        with self._lock:
            self.calls += 1
            self.running += 1
            self.most_at_once = max(self.most_at_once, self.running)
            first = self.calls == 1
        try:
            if first:
                self.entered.set()
                assert self.opened.wait(30.0), "the gate was never opened"
            return self._generate(*args, **kwargs)
        finally:
            with self._lock:
                self.running -= 1

    def open(self) -> None:
        self.opened.set()


def test_engine_requests_queue_behind_one_another_and_other_requests_do_not_wait(
    sim_client: TestClient,
) -> None:
    client = sim_client
    shared = fitted_position_skill(client, "shared")
    other = fitted_position_skill(client, "other")
    point = ok(
        client.post(f"/api/skills/{other['id']}/via-points", json={"phase": 0.5, "position": [0.5, 0.9]}), 201
    )
    skills = client.app.state.studio.skills  # type: ignore[attr-defined]
    gate = Gate(skills.generate)
    skills.generate = gate
    with ThreadPoolExecutor(max_workers=4) as pool:
        held = pool.submit(client.post, f"/api/skills/{shared['id']}/generate", json={"n_steps": 50})
        assert gate.entered.wait(30.0), "the first generate never started"
        queued: list[Future[Any]] = [
            pool.submit(
                client.post, f"/api/skills/{shared['id']}/generate", json={"n_steps": 50, "n_samples": 2}
            ),
            pool.submit(
                client.patch,
                f"/api/skills/{other['id']}/via-points/{point['id']}",
                json={"position": [0.5, 1.1]},
            ),
        ]
        # while the lane is held: reads, listings and simulation commands answer
        assert ok(client.get(f"/api/skills/{other['id']}/via-points"))[0]["position"] == [0.5, 0.9]
        assert {s["name"] for s in ok(client.get("/api/skills"))} >= {"shared", "other"}
        assert ok(client.get("/api/sim"))["scene"] == "reach"
        assert ok(client.post("/api/sim/reset"))["state"] in ("idle", "reset")
        deadline = time.monotonic() + 0.3  # time for a lane that let them through to show it
        while time.monotonic() < deadline:
            assert not any(f.done() for f in queued) and gate.calls == 1, (
                "an engine request passed the held one"
            )
            time.sleep(0.01)
        gate.open()
        assert len(ok(held.result(30.0))["mean"]) == 50
        assert len(ok(queued[0].result(30.0))["samples"]) == 2
        assert ok(queued[1].result(30.0))["position"] == [0.5, 1.1]
    assert gate.calls == 2 and gate.most_at_once == 1
    wait_for(lambda: ok(client.get(f"/api/skills/{other['id']}/via-points"))[0]["position"] == [0.5, 1.1])
