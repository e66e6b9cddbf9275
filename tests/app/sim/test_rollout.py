"""Headless hit-ball rollouts: deterministic, physical, independent of the worker count and backend."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from app.batch import RayCluster
from app.sim.rollout import HitBallSetup, HitBallSim, rollout_many

SHORT = HitBallSetup(max_roll=3.0)


def _hit(sim: HitBallSim, speed: float, angle: float = 0.0) -> np.ndarray:
    """VMP weights of a quintic from the hand's start to the ball, hitting at ``speed`` [m/s]."""
    t = np.linspace(0.0, sim.setup.duration, 200)
    s = (t / sim.setup.duration)[:, None]
    start = np.asarray(sim.setup.hand_start)
    velocity = speed * sim.setup.duration * np.array([np.cos(angle), np.sin(angle)])
    a = np.linalg.solve(
        np.array([[1.0, 1.0, 1.0], [3.0, 4.0, 5.0], [6.0, 12.0, 20.0]]),
        np.stack([sim.ball_start - start, velocity, np.zeros(2)]),
    )
    return sim.vmp.demo_weights([(t, start + s**3 * a[0] + s**4 * a[1] + s**5 * a[2])])[0]


@pytest.fixture(scope="module")
def sim() -> HitBallSim:
    return HitBallSim(SHORT)


def test_hand_path_runs_from_the_start_to_the_ball(sim: HitBallSim) -> None:
    path = sim.hand_path(_hit(sim, 0.3))
    assert np.allclose(path[0], sim.setup.hand_start) and np.allclose(path[-1], sim.ball_start)


def test_rollout_is_deterministic(sim: HitBallSim) -> None:
    weights = _hit(sim, 0.3, 0.2)
    assert np.array_equal(sim.rollout(weights), sim.rollout(weights))


def test_a_faster_hit_sends_the_ball_further(sim: HitBallSim) -> None:
    distances = [np.linalg.norm(sim.rollout(_hit(sim, v)) - sim.ball_start) for v in (0.1, 0.25, 0.4)]
    assert 0.05 < distances[0] < distances[1] < distances[2]


def test_rollout_many_with_two_workers_equals_one(sim: HitBallSim) -> None:
    batch = np.stack([_hit(sim, v, a) for v, a in ((0.2, -0.3), (0.3, 0.0), (0.25, 0.4))])
    done: list[int] = []
    serial = rollout_many(batch, SHORT, workers=1, progress=done.append)
    parallel = rollout_many(batch, SHORT, workers=2, progress=done.append)
    assert np.array_equal(serial, parallel) and sum(done) == 6
    assert np.array_equal(serial[1], sim.rollout(batch[1]))


def test_rollout_many_on_ray_equals_the_local_pool_bit_for_bit(
    sim: HitBallSim, ray_cluster: RayCluster
) -> None:
    batch = np.stack([_hit(sim, v, a) for v, a in ((0.2, -0.3), (0.3, 0.0), (0.25, 0.4), (0.35, -0.1))])
    done: list[int] = []
    on_ray = rollout_many(batch, SHORT, workers=2, progress=done.append, backend=ray_cluster)
    assert np.array_equal(on_ray, rollout_many(batch, SHORT, workers=2)) and done == [1] * 4
    assert np.array_equal(on_ray[2], sim.rollout(batch[2]))  # and in job order


def test_rollout_many_rejects_zero_workers() -> None:
    with pytest.raises(ValueError, match="workers"):
        rollout_many(np.zeros((1, 20)), SHORT, workers=0)


def test_the_hand_starts_clear_of_the_table_and_its_borders(sim: HitBallSim) -> None:
    model, data = sim.scene.model, sim.scene.data
    sim.scene.reset_home()
    data.qpos[sim._indices.qpos] = sim._q_start
    mujoco.mj_forward(model, data)
    hand = sim.scene.hand_body(sim.setup.arm)
    touching = {
        model.geom(int(g)).name
        for contact in data.contact[: data.ncon]
        for g in (contact.geom1, contact.geom2)
        if model.body(int(model.geom_bodyid[g])).name == hand
    }
    assert not touching


def test_a_fast_hit_pushes_the_ball_along_the_table(sim: HitBallSim) -> None:
    ball = sim.scene.model.body("ball").id
    heights: list[float] = []
    stop = sim.rollout(_hit(sim, 1.0, 0.3), on_frame=lambda t, poses: heights.append(poses[ball, 2]))
    assert np.linalg.norm(stop - sim.ball_start) > 0.5  # the ball was hit, even after the back-swing
    # it rolls: its centre stays within 1 cm of resting on the table top (z = 0.75 m)
    assert np.all(np.abs(np.asarray(heights) - (0.75 + sim.ball_radius)) < 0.01)
