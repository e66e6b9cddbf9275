"""Fit a VMP to demonstrations, then bend it through via-points.

Shows the engine on its own: five seeded 2-D demonstrations, a minimum-jerk VMP learned from
them, a new goal, one via-point inside the learned band (inserted by conditioning) and one far
outside (inserted through the elementary trajectory), and how exactly each is met.
Run: ``python examples/00_fit_and_viapoints.py``; ``main()`` returns the errors it prints.
"""

from __future__ import annotations

import numpy as np

from vmp import VMP, ViaPoint


def demonstrations(seed: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    """Five wavy 2-D reaching motions of different durations (seeded)."""
    rng = np.random.default_rng(seed)
    demos = []
    for i in range(5):
        t = np.linspace(0.0, 1.5 + 0.5 * rng.random(), 150 + 10 * i)
        s = t / t[-1]
        bump = (1.0 + 0.2 * rng.standard_normal()) * np.sin(np.pi * s)
        demos.append((t, np.stack([s + 0.3 * bump, 0.5 * s + bump], axis=1)))
    return demos


def main() -> dict[str, float]:
    """Fit, move the goal, insert both via-points and print how exactly each is met.

    Returns:
        Largest error [same units as the demos] at each via-point ("x=0.5", "x=0.25") and at
        the new goal ("goal").
    """
    vmp = VMP(2, n_kernels=20, elementary="minjerk").fit(demonstrations())
    x = np.linspace(1.0, 0.0, 11)
    print(f"learned from {vmp.n_demos} demos, duration {vmp.duration:.2f} s")
    print("mean at x = 1 .. 0:\n", np.round(vmp.mean(x), 3))

    vmp.set_goal([1.5, 0.0])
    inside = ViaPoint(0.5, vmp.sample([0.5], 1, rng=1)[0, 0])
    outside = ViaPoint(0.25, [2.5, 3.0])
    errors = {}
    for point in (inside, outside):
        mode = vmp.add_via_point(point)
        errors[f"x={point.x}"] = float(np.abs(vmp.mean([point.x])[0] - point.y).max())
        print(f"via-point at x={point.x}: inserted by {mode}, error {errors[f'x={point.x}']:.1e}")
    errors["goal"] = float(np.abs(vmp.mean([0.0])[0] - vmp.goal).max())
    print(f"goal error {errors['goal']:.1e}")
    print("std at the via-points:", np.round(vmp.std([0.5, 0.25]), 9).tolist())
    print("adapted mean:\n", np.round(vmp.mean(x), 3))
    return errors


if __name__ == "__main__":
    main()
