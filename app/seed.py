"""First start: seed an empty store with example skills learned from the bundled demonstrations;
"Reset examples": replace them with fresh ones.

``app/data/examples.npz`` (written by ``scripts/make_examples.py`` from seeded generators, not
from a person) holds a reach to the ladder's gap, a pick-and-place over an obstacle, and hit-ball
hand paths with where each ball stopped. The hit-ball generalizer (an entropy MDN, where the ball
should stop -> the hand's VMP weights, thesis fig. 4.8) trains in the background.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from app.service import Studio
from app.sim.rollout import HitBallSetup

logger = logging.getLogger(__name__)

EXAMPLES = Path(__file__).resolve().parent / "data" / "examples.npz"

#: The hit-ball generalizer's MDN: K = 3 with the entropy cost (weight 50), trained in [cm].
HIT_BALL_MDN = {"n_components": 3, "entropy_weight": 50.0, "n_steps": 2000, "seed": 0}
#: The task-space examples: (key in the examples file, skill name, scene).
_POSE_EXAMPLES = (("reach", "reach to the gap", "reach"), ("pick_place", "pick and place", "pick_place"))
HIT_BALL = "hit ball"
HIT_BALL_GENERALIZER = "hit ball: where the ball stops"
#: Names of the example skills.
EXAMPLE_SKILLS = (*(label for _, label, _ in _POSE_EXAMPLES), HIT_BALL)


def seed_examples(studio: Studio, train: bool = True) -> bool:
    """Add the example skills if the store has no skill yet; True if it seeded."""
    if studio.skills.all():
        return False
    _add_examples(studio, train)
    return True


def reset_examples(studio: Studio, train: bool = True) -> None:
    """Replace the example skills (those named as in :data:`EXAMPLE_SKILLS`) and the hit-ball
    generalizer with freshly seeded ones; every other skill and generalizer stays as it is."""
    for generalizer in studio.generalizers.all():
        if generalizer.name == HIT_BALL_GENERALIZER:
            studio.generalizers.delete(generalizer.id)
    for skill in studio.skills.all():
        if skill.name in EXAMPLE_SKILLS:
            studio.skills.delete(skill.id)
    _add_examples(studio, train)


def _add_examples(studio: Studio, train: bool) -> None:
    with np.load(EXAMPLES, allow_pickle=False) as data:
        arrays = {name: data[name] for name in data.files}
    for name, label, scene in _POSE_EXAMPLES:
        skill = studio.skills.create(label, {"kind": "taskspace", "n_kernels": 20}, scene=scene, arm="right")
        demos = [
            (f"{label} {i + 1}", t, poses)
            for i, (t, poses) in enumerate(zip(arrays[f"{name}_times"], arrays[f"{name}_poses"], strict=True))
        ]
        studio.skills.add_demonstrations(skill.id, demos, source="bundled")
        studio.skills.fit(skill.id)
    setup = HitBallSetup()
    config = {"kind": "position", "n_dims": 2, "n_kernels": setup.n_kernels, "elementary": "linear"}
    skill = studio.skills.create(HIT_BALL, config, scene="hit_ball", arm=setup.arm)
    paths = zip(arrays["hit_ball_times"], arrays["hit_ball_paths"], strict=True)
    demos = [(f"hit {i + 1}", t, path) for i, (t, path) in enumerate(paths)]
    views = studio.skills.add_demonstrations(skill.id, demos, source="bundled")
    studio.skills.fit(skill.id)
    generalizer = studio.generalizers.create(
        HIT_BALL_GENERALIZER,
        skill.id,
        "mdn",
        ["stop_x", "stop_y"],
        HIT_BALL_MDN,
        task_name="hit_ball",
        weight_scale=100.0,
    )
    if train:
        studio.generalizers.train(
            generalizer.id, arrays["hit_ball_stops"], demonstration_ids=[v.id for v in views]
        )
    logger.info("seeded the store with 3 example skills and the hit-ball generalizer")


def select_default(studio: Studio) -> None:
    """Put the first task-space skill into the simulation, so the studio is interactive at once."""
    if not studio.has_simulation:
        return
    for skill in studio.skills.all():
        if skill.kind == "taskspace" and skill.fitted:
            studio.select(skill.id)
            return
