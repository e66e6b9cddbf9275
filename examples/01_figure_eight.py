"""VMP against ProMP on a figure eight (thesis fig. 3.7), saved as a plot.

Ten seeded figure-eight demonstrations; a via-point inside the demonstrated band (both models
agree) and one far outside it (the VMP bends its elementary trajectory and keeps the shape;
the ProMP, forced through its few directions of variance, leaves the demonstrations).
Run: ``python examples/01_figure_eight.py``; writes ``figure_eight.png`` next to this file.
``main()`` returns, per via-point, how far each model departs from its learned mean.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from vmp import VMP, ViaPoint
from vmp.baselines import ProMP

PHASE = 0.75


@dataclass(frozen=True)
class Adaptation:
    """How one model met one via-point.

    Attributes:
        via_point_error: Largest distance of the adapted mean from the via-point at its phase.
        departure: Largest distance of the adapted mean from the learned mean over the motion.
    """

    via_point_error: float
    departure: float


def figure_eights(n_demos: int = 10, seed: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    """Eights drawn from the centre, varying in width and height (seeded)."""
    rng = np.random.default_rng(seed)
    demos = []
    for _ in range(n_demos):
        t = np.linspace(0.0, 2.0, 200)
        width, height = 1.0 + 0.1 * rng.standard_normal(2)
        s = t / 2.0
        y = np.stack([0.5 * width * np.sin(4 * np.pi * s), height * np.sin(2 * np.pi * s)], axis=1)
        demos.append((t, y + 0.01 * rng.standard_normal(y.shape)))
    return demos


def adaptation(
    adapted: np.ndarray, learned: np.ndarray, at_phase: np.ndarray, target: np.ndarray
) -> Adaptation:
    """Compare an adapted mean (n, 2) with the learned one (n, 2) and its value at the via-point's phase (2,)."""
    return Adaptation(float(np.abs(at_phase - target).max()), float(np.abs(adapted - learned).max()))


def main(out: Path | None = None) -> dict[str, dict[str, Adaptation]]:
    """Draw both cases and write the plot.

    Args:
        out: Directory of ``figure_eight.png`` (default: next to this file).

    Returns:
        Per case ("inside the band", "outside the band"), the VMP's and the ProMP's adaptation.
    """
    demos = figure_eights()
    x = np.linspace(1.0, 0.0, 400)
    vmp, promp = VMP(2, n_kernels=20).fit(demos), ProMP(2, 20).fit(demos)
    centre = vmp.mean([PHASE])[0]
    cases = {
        "inside the band": centre + 0.8 * vmp.std([PHASE])[0],
        "outside the band": centre + np.array([1.0, 1.5]),
    }
    figure, axes = plt.subplots(1, 2, figsize=(10, 5), sharex=True, sharey=True)
    results = {}
    for axis, (title, target) in zip(axes, cases.items(), strict=True):
        for _, y in demos:
            axis.plot(y[:, 0], y[:, 1], color="0.8", lw=1)
        adapted = VMP.from_dict(vmp.to_dict())
        mode = adapted.add_via_point(ViaPoint(PHASE, target))
        conditioned = promp.condition(PHASE, target)
        axis.plot(*adapted.mean(x).T, color="tab:green", lw=2, label=f"VMP ({mode})")
        axis.plot(*conditioned.mean(x).T, color="tab:red", lw=2, ls="--", label="ProMP")
        axis.plot(*target, "ko", ms=8, label="via-point")
        axis.set_title(title)
        axis.set_aspect("equal")
        axis.legend(loc="lower right")
        results[title] = {
            "VMP": adaptation(adapted.mean(x), vmp.mean(x), adapted.mean([PHASE])[0], target),
            "ProMP": adaptation(conditioned.mean(x), promp.mean(x), conditioned.mean([PHASE])[0], target),
        }
        print(
            f"{title}: VMP inserted by {mode}, max departure VMP {results[title]['VMP'].departure:.2f}, "
            f"ProMP {results[title]['ProMP'].departure:.2f}"
        )
    path = (out or Path(__file__).parent) / "figure_eight.png"
    figure.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(figure)
    print(f"wrote {path}")
    return results


if __name__ == "__main__":
    main()
