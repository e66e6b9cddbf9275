"""Shared demonstrations for the engine tests (seeded, small)."""

from __future__ import annotations

import numpy as np
import pytest


def wavy_demos(
    n_demos: int = 5, n_dims: int = 2, seed: int = 0, independent: bool = False
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Smooth demos with different durations and lengths, varying amplitude (a band to learn).

    The amplitude is shared by every dimension (a rank-one band), or drawn for each with
    ``independent``.
    """
    rng = np.random.default_rng(seed)
    demos = []
    for i in range(n_demos):
        duration = 1.5 + 0.5 * rng.random()
        n_steps = 120 + 17 * i
        t = np.linspace(0.0, duration, n_steps)
        s = t / duration
        amplitude = 1.0 + 0.3 * rng.standard_normal(n_dims if independent else 1)
        columns = [
            s * (1 + d)
            + amplitude[d if independent else 0] * np.sin(np.pi * s * (d + 1)) * (0.5 + 0.2 * d)
            + 0.02 * rng.standard_normal()
            for d in range(n_dims)
        ]
        demos.append((t, np.stack(columns, axis=1)))
    return demos


@pytest.fixture
def demos() -> list[tuple[np.ndarray, np.ndarray]]:
    return wavy_demos()


@pytest.fixture
def one_demo() -> list[tuple[np.ndarray, np.ndarray]]:
    t = np.linspace(0.0, 2.0, 200)
    y = np.stack([np.sin(np.pi * t / 2), 0.3 * np.cos(np.pi * t) + t], axis=1)
    return [(t, y)]
