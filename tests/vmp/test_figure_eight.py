"""Fig. 3.7: a figure eight with a via-point inside and outside the demonstrated band.

Inside, VMP and ProMP behave alike. Outside, the VMP bends its elementary trajectory and stays
within the via-point's offset of the demonstrations, while the ProMP, forced through its few
directions of variance, departs far from them.
"""

from __future__ import annotations

import numpy as np
import pytest

from vmp import VMP, ViaPoint
from vmp.baselines import ProMP

X = np.linspace(1.0, 0.0, 400)
PHASE = 0.75  # the top of the eight


def figure_eights(n_demos: int = 10, seed: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    """Eights drawn from the centre, varying in width and height (seeded)."""
    rng = np.random.default_rng(seed)
    demos = []
    for _ in range(n_demos):
        t = np.linspace(0.0, 2.0, 200)
        s = t / 2.0
        width, height = 1.0 + 0.1 * rng.standard_normal(2)
        y = np.stack([0.5 * width * np.sin(4 * np.pi * s), height * np.sin(2 * np.pi * s)], axis=1)
        demos.append((t, y + 0.01 * rng.standard_normal(y.shape)))
    return demos


@pytest.fixture(scope="module")
def models() -> tuple[VMP, ProMP]:
    demos = figure_eights()
    return VMP(2, n_kernels=20).fit(demos), ProMP(2, 20).fit(demos)


def test_inside_the_band_vmp_and_promp_agree(models: tuple[VMP, ProMP]) -> None:
    vmp, promp = models
    y = vmp.mean([PHASE])[0] + 0.5 * vmp.std([PHASE])[0] * np.array([1.0, 0.0])
    adapted = VMP.from_dict(vmp.to_dict())
    assert adapted.add_via_point(ViaPoint(PHASE, y)) == "conditioning"
    conditioned = promp.condition(PHASE, y)
    np.testing.assert_allclose(adapted.mean([PHASE])[0], y, atol=1e-9)
    np.testing.assert_allclose(conditioned.mean([PHASE])[0], y, atol=1e-9)
    # The eight spans 1 x 2; both stay within 0.03 of each other and of the demonstrations.
    assert np.abs(adapted.mean(X) - conditioned.mean(X)).max() < 0.03
    assert np.abs(adapted.mean(X) - vmp.mean(X)).max() < 0.03


@pytest.mark.parametrize("kind", ["minjerk", "linear"])
def test_outside_the_band_vmp_stays_bounded_where_promp_departs(models: tuple[VMP, ProMP], kind: str) -> None:
    vmp, promp = models
    offset = np.array([1.0, 1.5])
    y = vmp.mean([PHASE])[0] + offset
    adapted = VMP(2, n_kernels=20, elementary=kind).fit(figure_eights())
    before = adapted.mean(X)
    assert adapted.add_via_point(ViaPoint(PHASE, y)) == "elementary"
    conditioned = promp.condition(PHASE, y)
    vmp_departure = np.abs(adapted.mean(X) - before).max()
    promp_departure = np.abs(conditioned.mean(X) - promp.mean(X)).max()
    # Bound: the VMP moves no point further than 1.05 times the via-point's largest offset
    # (measured 1.000 for both kinds); the ProMP moves points more than twice as far (2.6).
    assert vmp_departure <= 1.05 * np.abs(offset).max()
    assert promp_departure > 2.0 * np.abs(offset).max()
    np.testing.assert_allclose(adapted.mean([PHASE])[0], y, atol=1e-9)
