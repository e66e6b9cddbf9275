"""A real studio (store, service, simulation) with a fitted task-space skill, and its 3D front end."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TypeVar

import numpy as np
import pytest

from app.service import Studio
from app.service.views import SkillView
from app.sim.controller import site_pose
from app.sim.scene import Scene
from app.store import Store
from app.studio.front import FrontEnd

T = TypeVar("T")


def reach_demo(n: int = 100) -> tuple[np.ndarray, np.ndarray]:
    """(t, poses): a smooth 2 s reach from the right hand's home pose, 15 cm forward and up."""
    home = site_pose(Scene.load("reach"), "right")
    t = np.linspace(0.0, 2.0, n)
    s = 0.5 - 0.5 * np.cos(np.pi * t / 2.0)
    poses = np.tile(home, (n, 1))
    poses[:, 0] += 0.15 * s
    poses[:, 1] += 0.10 * np.sin(np.pi * s)
    poses[:, 2] += 0.05 * s
    return t, poses


def wait_until(predicate: Callable[[], T], timeout: float = 5.0, message: str = "condition") -> T:
    """Poll ``predicate`` until it is truthy (AssertionError after ``timeout`` seconds)."""
    deadline = time.monotonic() + timeout
    while True:
        result = predicate()
        if result:
            return result
        if time.monotonic() > deadline:
            raise AssertionError(f"{message} not met after {timeout} s")
        time.sleep(0.01)


@pytest.fixture
def studio(tmp_path: Path) -> Iterator[Studio]:
    """A studio on the reach scene (simulation as fast as possible) with no skill yet."""
    store = Store(tmp_path / "s.db")
    studio = Studio(store, scene="reach", realtime=False)
    try:
        yield studio
    finally:
        studio.close()
        store.close()


@pytest.fixture
def skill(studio: Studio) -> SkillView:
    """A fitted, selected task-space skill "reach" (right arm) made through the service."""
    view = studio.skills.create("reach", {"kind": "taskspace"}, scene="reach", arm="right")
    t, poses = reach_demo()
    studio.skills.add_demonstrations(view.id, [("demo", t, poses)])
    studio.skills.fit(view.id)
    studio.select(view.id)
    return studio.skills.get(view.id)


@pytest.fixture
def threads_before(studio: Studio) -> set[str]:
    """Names of the threads running before the front end starts."""
    return {t.name for t in threading.enumerate()}


@pytest.fixture
def front(studio: Studio, skill: SkillView, threads_before: set[str]) -> Iterator[FrontEnd]:
    """The front end of ``studio`` on a free port, showing ``skill``."""
    front = FrontEnd(studio, port=0, replay_speed=100.0)
    try:
        yield front
    finally:
        front.stop()
