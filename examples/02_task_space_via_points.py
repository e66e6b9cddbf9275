"""A task-space skill: pass a long object through a narrow gap (thesis fig. 3.10), then re-plan.

Seeded demonstrations of a hand carrying a bar from left to right while turning it by 45
degrees. A pose via-point in the middle turns the bar upright to fit through a vertical gap
(orientation only: the path stays the demonstrated one); then, half way through the motion,
the target moves and the rest of the position trajectory is re-planned from the hand's
current position and velocity (sec. 3.3.4) without a jump.
Run: ``python examples/02_task_space_via_points.py``; ``main()`` returns what it prints.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from vmp import PoseViaPoint, TaskSpaceVMP, ViaPoint
from vmp.elementary import minimum_jerk


def wxyz(rotation: Rotation) -> np.ndarray:
    """(n, 4) quaternions in (w, x, y, z) order from a scipy rotation."""
    return np.roll(rotation.as_quat(), 1, axis=-1)


def demonstrations(seed: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    """Five carrying motions (t, poses (n, 7) as x, y, z, qw, qx, qy, qz), seeded."""
    rng = np.random.default_rng(seed)
    demos = []
    for _ in range(5):
        t = np.linspace(0.0, 2.0, 200)
        s = t / 2.0
        lift = 0.15 + 0.02 * rng.standard_normal()
        position = np.stack([0.6 * s - 0.3, 0.4 + 0.0 * s, 0.9 + lift * np.sin(np.pi * s)], axis=1)
        angle = np.deg2rad(45.0 + 5.0 * rng.standard_normal()) * minimum_jerk(s)
        orientation = wxyz(Rotation.from_rotvec(angle[:, None] * np.array([1.0, 0.0, 0.0])))
        demos.append((t, np.hstack([position, orientation])))
    return demos


@dataclass(frozen=True)
class Outcome:
    """What the example measures.

    Attributes:
        turn: Rotation [rad] of the bar at x = 0.5 from the identity (the via-point asks pi / 2).
        position_jump: Largest jump [m] of the position where the re-plan starts.
        velocity_jump: Largest jump [m/s] of the velocity there.
        target_error: Largest distance [m] of the re-planned path from the moved target.
    """

    turn: float
    position_jump: float
    velocity_jump: float
    target_error: float


def main() -> Outcome:
    """Turn the bar upright mid-way, then re-plan half way to a moved target; print and return the errors."""
    skill = TaskSpaceVMP(n_kernels=20).fit(demonstrations())
    x = np.linspace(1.0, 0.0, 101)
    upright = wxyz(Rotation.from_rotvec([np.pi / 2, 0.0, 0.0]))
    modes = skill.add_via_point(PoseViaPoint(0.5, orientation=upright))
    pose = skill.mean(x)
    middle = skill.mean([0.5])[0]
    turned = Rotation.from_quat(np.roll(middle[3:], -1)).magnitude()
    print(f"orientation via-point ({modes}): the bar turns {np.rad2deg(turned):.1f} deg at x = 0.5")
    print(f"start {np.round(pose[0, :3], 3)}  goal {np.round(pose[-1, :3], 3)}")

    position = skill.position
    x_now = 0.5
    y_now, v_now = position.mean([x_now])[0], position.velocity([x_now])[0]
    target = ViaPoint(0.2, y_now + np.array([0.1, 0.15, 0.0]))  # the object moved
    position.replan(x_now, y_now, v_now, [target])
    jump = np.abs(position.mean([x_now])[0] - y_now).max()
    velocity_jump = np.abs(position.velocity([x_now])[0] - v_now).max()
    print(f"re-planned at x = {x_now}: position jump {jump:.1e} m, velocity jump {velocity_jump:.1e} m/s")
    target_error = float(np.abs(position.mean([0.2])[0] - target.y).max())
    print(f"moved target met within {target_error:.1e} m")
    return Outcome(float(turned), float(jump), float(velocity_jump), target_error)


if __name__ == "__main__":
    main()
