"""The generated trajectory's JSON body: the same document as one encoding, a piece at a time."""

from __future__ import annotations

import json
import tracemalloc

import msgspec
import numpy as np
import pytest

from app.io.trajectories import generated_json
from app.service.views import Trajectory


def generated(kind: str, n_steps: int, n_samples: int, dims: int, velocity: bool) -> Trajectory:
    rng = np.random.default_rng(0)
    phase = np.linspace(1.0, 0.0, n_steps)
    return Trajectory(
        kind=kind,
        phase=phase,
        time=2.0 * (1.0 - phase),
        mean=rng.standard_normal((n_steps, dims)),
        std=rng.random((n_steps, dims - 1 if kind == "taskspace" else dims)),
        samples=rng.standard_normal((n_samples, n_steps, dims)),
        velocity=rng.standard_normal((n_steps, dims)) if velocity else None,
    )


def whole(trajectory: Trajectory) -> dict:
    """The body as one dict of lists (what the route sent before it streamed)."""
    body = {key: getattr(trajectory, key).tolist() for key in ("phase", "time", "mean", "std", "samples")}
    if trajectory.velocity is not None:
        body["velocity"] = trajectory.velocity.tolist()
    body["positions"] = trajectory.positions.tolist()
    if trajectory.kind == "taskspace":
        body["poses"] = trajectory.mean.tolist()
    return body


@pytest.mark.parametrize(
    ("kind", "n_steps", "n_samples", "dims", "velocity"),
    [
        ("position", 21, 0, 2, False),  # one piece per array, no samples
        ("position", 9_000, 3, 1, True),  # 9000 rows: three pieces per array
        ("taskspace", 4_097, 2, 7, True),  # one row past a piece
    ],
)
def test_the_pieces_make_the_whole_document_with_every_float_exact(
    kind: str, n_steps: int, n_samples: int, dims: int, velocity: bool
) -> None:
    trajectory = generated(kind, n_steps, n_samples, dims, velocity)
    body = b"".join(generated_json(trajectory))
    expected = whole(trajectory)
    parsed = json.loads(body)
    assert parsed == expected  # floats round-trip exactly through JSON
    assert list(parsed) == list(expected)  # the same keys in the same order
    assert body == msgspec.json.encode(expected)


def test_streaming_holds_one_piece_of_python_floats_not_the_whole_body() -> None:
    """8 samples of 10,000 2-D steps: 180,000 numbers, about 6 MB as Python floats and lists."""
    trajectory = generated("position", 10_000, 8, 2, False)
    tracemalloc.start()
    try:
        sent = 0
        for piece in generated_json(trajectory):
            sent += len(piece)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert sent > 3_500_000  # the body itself
    assert peak < 1_500_000, f"encoding held {peak / 1e6:.1f} MB at once"
