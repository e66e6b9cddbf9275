"""Write app/data/examples.npz: the demonstrations the studio seeds its first start with.

Seeded generators, not a person: smooth, human-like hand paths with per-demonstration variation
(the thesis's demonstrations were kinesthetic). Run from the repository root:

    .venv/bin/python scripts/make_examples.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from app.experiments.hit_ball import FULL, quintic_demos
from app.sim.controller import site_pose
from app.sim.rollout import HitBallSetup, HitBallSim, rollout_many
from app.sim.scene import Scene
from vmp.elementary import minimum_jerk

OUT = Path(__file__).resolve().parent.parent / "app" / "data" / "examples.npz"
N_STEPS = 150


def arc(start: np.ndarray, goal: np.ndarray, lift: float, sideways: float, s: np.ndarray) -> np.ndarray:
    """(n, 3) path from start to goal along a min-jerk law, lifted by ``lift`` m at mid-way."""
    progress = minimum_jerk(s)[:, None]
    bump = np.sin(np.pi * progress) ** 2
    path = start + progress * (goal - start)
    path[:, 2:3] += lift * bump
    path[:, 1:2] += sideways * bump
    return path


def hand_demos(
    start: np.ndarray, goal: np.ndarray, lifts: np.ndarray, orientation: np.ndarray, rng: np.random.Generator
) -> list[np.ndarray]:
    """Pose demonstrations (n, 7): varied lift, sideways bow, end points and durations."""
    demos = []
    for lift in lifts:
        s = np.linspace(0.0, 1.0, N_STEPS)
        path = arc(
            start + rng.normal(0, 0.005, 3), goal + rng.normal(0, 0.005, 3), lift, rng.normal(0, 0.02), s
        )
        demos.append(np.hstack([path, np.tile(orientation, (N_STEPS, 1))]))
    return demos


def main() -> None:
    rng = np.random.default_rng(7)
    arrays: dict[str, np.ndarray] = {}
    scene = Scene.load("reach")
    home = site_pose(scene, "right")
    # Reach: from beside the rod into the ladder's middle gap (the hand site in the ladder's plane).
    reach = hand_demos(
        np.array([0.50, -0.32, 0.90]),
        np.array([0.65, -0.20, 1.04]),
        rng.uniform(0.04, 0.09, 5),
        home[3:],
        rng,
    )
    # Pick and place: the lower finger on the cube, over the obstacle with the carried cube clear
    # of it, down into the tray.
    place = hand_demos(
        np.array([0.40, -0.23, 0.85]),
        np.array([0.40, -0.54, 0.85]),
        rng.uniform(0.24, 0.30, 5),
        home[3:],
        rng,
    )
    for name, demos, duration in (("reach", reach, 2.5), ("pick_place", place, 3.0)):
        arrays[f"{name}_times"] = np.stack(
            [np.linspace(0, duration * rng.uniform(0.9, 1.1), N_STEPS) for _ in demos]
        )
        arrays[f"{name}_poses"] = np.stack(demos)
    # Hit ball: quintic hand paths with random hitting velocities, and where each ball stopped.
    setup = HitBallSetup()
    sim = HitBallSim(setup)
    demos, _ = quintic_demos(setup, sim.ball_start, 60, FULL, rng)
    weights = sim.vmp.demo_weights(demos)
    arrays["hit_ball_times"] = np.stack([t for t, _ in demos])
    arrays["hit_ball_paths"] = np.stack([y for _, y in demos])
    arrays["hit_ball_stops"] = rollout_many(weights, setup, workers=2)
    OUT.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(OUT, **arrays)
    print(
        f"wrote {OUT} ({OUT.stat().st_size / 1024:.0f} KiB): "
        + ", ".join(f"{k} {v.shape}" for k, v in arrays.items())
    )


if __name__ == "__main__":
    main()
