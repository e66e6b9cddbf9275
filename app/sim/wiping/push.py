"""A scripted push on the wiping arm: a person's hand grabbing a body and pulling it along a
path (a spring-damper capped at a person's force), or a constant force, over a time window.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Push:
    """A scripted external force on an arm body through ``data.xfrc_applied`` (a person's push).

    The person's hand grabs the body's centre of mass at ``start`` and moves from there by
    ``displacement`` along a minimum-jerk path over the first ``ramp`` of ``duration``, then
    holds; it pulls the body like a spring-damper (``stiffness``, ``damping``), at most
    ``max_force``, and lets go at ``start + duration``. With ``constant`` given, the force is that
    constant vector over the window instead.

    Attributes:
        start: Time the push begins [s] (controller time).
        duration: Length of the push [s].
        displacement: (3,) world displacement [m] of the person's hand over the push.
        stiffness: Spring of the grip [N/m].
        damping: Damping of the grip [N s/m].
        max_force: Largest force magnitude [N].
        ramp: Fraction of ``duration`` the hand takes to reach the displacement.
        body: Body pushed.
        constant: (3,) constant world force [N] instead of the grip, or None.
    """

    start: float
    duration: float
    displacement: tuple[float, float, float] = (0.0, 0.0, 0.0)
    stiffness: float = 400.0
    damping: float = 30.0
    max_force: float = 60.0
    ramp: float = 0.4
    body: str = "right_forearm"
    constant: tuple[float, float, float] | None = None

    @property
    def end(self) -> float:
        """Time the push ends [s]."""
        return self.start + self.duration

    def active(self, t: float) -> bool:
        """Whether the push acts at time t [s]."""
        return self.start <= t < self.end
