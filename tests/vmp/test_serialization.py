"""A learned VMP round-trips through a plain dict of lists and through .npz, bit for bit."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from vmp import VMP, SerializationError, ViaPoint

X = np.linspace(1.0, 0.0, 301)


def adapted(demos: list, kind: str) -> VMP:
    vmp = VMP(2, n_kernels=12, elementary=kind, sigma_f=0.01).fit(demos)
    vmp.set_goal([2.0, 1.0])
    vmp.add_via_point(ViaPoint(0.3, [5.0, 5.0], sigma=0.0))
    vmp.add_via_point(
        ViaPoint(0.6, vmp.sample([0.6], 1, rng=2)[0, 0], sigma=[0.01, 0.02]), mode="conditioning"
    )
    return vmp


def same_outputs(a: VMP, b: VMP) -> None:
    np.testing.assert_array_equal(a.mean(X), b.mean(X))
    np.testing.assert_array_equal(a.mean(X, 2), b.mean(X, 2))
    np.testing.assert_array_equal(a.std(X), b.std(X))
    np.testing.assert_array_equal(a.sample(X, 5, rng=4), b.sample(X, 5, rng=4))


@pytest.mark.parametrize("kind", ["linear", "minjerk", "optimized", "zero"])
def test_dict_round_trip_through_json_is_exact(demos: list, kind: str) -> None:
    vmp = adapted(demos, kind) if kind != "zero" else VMP(2, elementary="zero").fit(demos)
    data = vmp.to_dict()
    text = json.dumps(data)  # a plain dict of lists, numbers and strings
    restored = VMP.from_dict(json.loads(text))
    assert restored.to_dict() == data
    same_outputs(vmp, restored)


def test_npz_round_trip_is_exact(demos: list, tmp_path: Path) -> None:
    vmp = adapted(demos, "minjerk")
    path = tmp_path / "skill.npz"
    vmp.save(str(path))
    restored = VMP.load(str(path))
    assert restored.to_dict() == vmp.to_dict()
    same_outputs(vmp, restored)
    with np.load(path, allow_pickle=False) as archive:  # readable without pickle
        assert archive.files


def test_unreadable_files_are_rejected(tmp_path: Path, demos: list) -> None:
    path = tmp_path / "other.npz"
    np.savez(path, weights=np.zeros(3))
    with pytest.raises(SerializationError, match="was not written by vmp"):
        VMP.load(str(path))
    data = VMP(2).fit(demos).to_dict()
    data["version"] = 99
    with pytest.raises(SerializationError, match="version 99 is not supported"):
        VMP.from_dict(data)
