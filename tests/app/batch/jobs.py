"""Module-level jobs for the backend tests (workers find them by name)."""

from __future__ import annotations

import time

import numpy as np


def noisy_dot(shared: np.ndarray, job: int) -> np.ndarray:
    """(3,) floating-point sums that change in their last bits if any input or order does."""
    rng = np.random.default_rng(job)
    return np.array([rng.standard_normal(len(shared)) @ shared for _ in range(3)]) / (job + 1)


def sleep_then_index(delays: list[float], job: int) -> int:
    """Sleeps ``delays[job]`` seconds, returns ``job``."""
    time.sleep(delays[job])
    return job


def fail_on_three(message: str, job: int) -> int:
    """``job``, except job 3, which raises a ValueError with ``message``."""
    if job == 3:
        raise ValueError(f"job {job} cannot run: {message}")
    return job


class CountedPickles:
    """Shared data that counts how often the process holding it pickles it (to send it)."""

    pickled = 0

    def __reduce__(self) -> tuple[type, tuple[()]]:
        type(self).pickled += 1
        return (CountedPickles, ())


def count_of(shared: CountedPickles, job: int) -> int:
    """``job``, once ``shared`` has arrived."""
    assert isinstance(shared, CountedPickles)
    return job
