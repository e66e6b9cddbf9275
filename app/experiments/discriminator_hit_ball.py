"""The success discriminator on hit-ball (thesis sec. 4.4.4 and 6.2.2): every check is a MuJoCo rollout.

``vmp-studio experiment discriminator-hit-ball``, the hit-ball half of ``discriminator``.

The same demonstrations, reachable area, test targets and entropy MDN as ``hit-ball`` seed k,
so the most probable mode here is that experiment's MDN mode row. The discriminator learns from
the MDN's K means and ``label_samples`` samples rolled out at ``n_label`` other reachable
targets (success: the ball stops within 10 cm of its target); on the test targets it then picks
one candidate per target, which is rolled out once. The thesis's own discriminator (a fully
connected network) did not beat the most probable mode here.

The "stop model" rows rank by :class:`~vmp.generalize.outcome.OutcomeModel` instead: a Gaussian
process of where weights send the ball, fitted on every rollout of the run before the test (the
demonstrations and the labelled candidates, whatever their target), success the probability
that the stop lies within 10 cm of the target. Its draws come from their own stream, so the
discriminator's rows are those of a run without them.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from app.experiments import hit_ball
from app.experiments.report import ProgressCallback, Report, one_torch_thread, progress_bar
from app.sim.rollout import HitBallSetup, HitBallSim
from vmp.generalize.discriminator import SuccessDiscriminator, candidates
from vmp.generalize.outcome import OutcomeModel


@dataclass(frozen=True)
class Settings:
    """Sizes of the hit-ball part.

    Attributes:
        hit_ball: The hit-ball run whose demonstrations, test targets and MDN are used.
        n_label: Reachable targets (not test targets) whose rolled-out candidates train the discriminator.
        label_samples: Samples per labelled target, besides the K means.
        sample_counts: Numbers of samples the discriminator ranks per test target.
        hidden: The discriminator's hidden layers.
        n_steps: Its training steps.
    """

    hit_ball: hit_ball.Settings = hit_ball.FULL
    n_label: int = 200
    label_samples: int = 4
    sample_counts: tuple[int, ...] = (1, 5, 10, 30)
    hidden: tuple[int, ...] = (64, 64)
    n_steps: int = 1500

    def n_rollouts(self) -> int:
        """Most rollouts of a run: demonstrations and references, labels, the test's K means and both models' picks."""
        k = hit_ball.N_COMPONENTS
        setup = self.hit_ball.n_train + self.hit_ball.n_reference
        return (
            setup
            + self.n_label * (k + self.label_samples)
            + self.hit_ball.n_test * (k + 1 + 2 * len(self.sample_counts))
        )


FULL = Settings()
QUICK = Settings(hit_ball.QUICK, n_label=6, label_samples=2, sample_counts=(1, 2), hidden=(8,), n_steps=30)


def score(seed: int, settings: Settings, progress: ProgressCallback | None = None) -> dict[str, float]:
    """Success on the test targets of the MDN's mode, the discriminator's picks and the best-of-K bound."""
    options = settings.hit_ball
    setup = HitBallSetup()
    sim = HitBallSim(setup)
    with progress_bar("discriminator, hit-ball rollouts", settings.n_rollouts(), progress) as advance:

        def stops(weights_cm: np.ndarray) -> np.ndarray:
            return hit_ball.rollouts(weights_cm / hit_ball.WEIGHT_SCALE, setup, options.workers, advance)

        def hits(queries: np.ndarray, weights_cm: np.ndarray) -> np.ndarray:
            return np.asarray(np.linalg.norm(stops(weights_cm) - queries, axis=-1) < hit_ball.RADIUS)

        data, _ = hit_ball.demonstrated(seed, options, sim, stops)
        test_q = data.test_q
        label_rng = np.random.default_rng([seed, 7])
        label_q, _ = hit_ball.reachable_targets(data.reference, settings.n_label, sim.ball_radius, label_rng)
        mdn = hit_ball.build_models(options, seed)[hit_ball.MDN_NAME]
        with one_torch_thread():
            mdn.fit(data.train_q, data.train_w)
            found = candidates(mdn.predict(label_q), settings.label_samples, label_rng)
            m, n, d = found.weights.shape
            label_stops = stops(found.weights.reshape(m * n, d)).reshape(m, n, 2)
            solved = np.linalg.norm(label_stops - label_q[:, None], axis=-1) < hit_ball.RADIUS
            judge = SuccessDiscriminator(settings.hidden, settings.n_steps, seed=seed).fit(
                label_q, found, solved
            )
        # every rollout labels where weights send the ball, whatever target they were aimed at
        outcome = OutcomeModel(hit_ball.RADIUS, seed=seed).fit(
            np.concatenate([data.train_w, found.weights.reshape(m * n, d)]),
            np.concatenate([data.train_q, label_stops.reshape(m * n, 2)]),
        )
        mixture = mdn.predict(test_q)
        pick_rng = np.random.default_rng([seed, 8])
        per_mode = np.stack([hits(test_q, mixture.means[:, k]) for k in range(mixture.n_components)])
        best = np.argmax(mixture.weights, axis=1)
        ranked, _ = judge.choose(mixture, test_q, 0)
        success = {
            "most probable mode": float(per_mode[best, np.arange(len(test_q))].mean()),
            "top-ranked of the K modes": float(hits(test_q, ranked).mean()),
        }
        for count in settings.sample_counts:
            chosen, _ = judge.choose(mixture, test_q, count, pick_rng, modes=False)
            success[f"top-ranked of {count} sample{'s' * (count > 1)}"] = float(hits(test_q, chosen).mean())
        outcome_rng = np.random.default_rng([seed, 9])
        chosen, _ = outcome.choose(mixture, test_q, 0)
        success[f"{STOP_MODEL}, top-ranked of the K modes"] = float(hits(test_q, chosen).mean())
        for count in settings.sample_counts:
            chosen, _ = outcome.choose(mixture, test_q, count, outcome_rng, modes=False)
            name = f"{STOP_MODEL}, top-ranked of {count} sample{'s' * (count > 1)}"
            success[name] = float(hits(test_q, chosen).mean())
        success["one of the K modes (bound)"] = float(per_mode.any(axis=0).mean())
    success[LABELLED] = float(solved.mean())
    return success


MODE, BOUND = "most probable mode", "one of the K modes (bound)"
#: The rows ranked by the outcome model (:class:`~vmp.generalize.outcome.OutcomeModel`).
STOP_MODEL = "stop model"
LABELLED = "labelled candidates that succeeded"


def run(
    seed: int,
    out: Path,
    quick: bool,
    progress: ProgressCallback | None = None,
    settings: Settings | None = None,
) -> Report:
    """Run the hit-ball part; ``out`` is where the caller writes results.json and plot.png."""
    settings = settings or (QUICK if quick else FULL)
    success = score(seed, settings, progress)
    report = Report("discriminator-hit-ball", seed, quick)
    thesis = hit_ball.THESIS_MODE[hit_ball.MDN_NAME]
    for name, value in success.items():
        if name != LABELLED:
            report.add(
                f"entropy MDN, {name}", "success rate (10 cm)", value, thesis if name == MODE else None
            )
    report.data = {"settings": asdict(settings), "success": success}
    report.notes = [
        f"The same demonstrations, test targets and MDN as hit-ball seed {seed}; the discriminator learns from "
        f"the K means and {settings.label_samples} samples rolled out at each of {settings.n_label} other "
        f"reachable targets ({success[LABELLED]:.2f} of them succeeded). The thesis's discriminator did not "
        "beat the most probable mode here.",
        f"The stop model learns where the weights send the ball from the same {settings.n_label} targets' "
        f"rollouts and the {settings.hit_ball.n_train} demonstrations (a Gaussian process; success = "
        "P(stop within 10 cm of the target)), then ranks the same kinds of candidates.",
    ]
    report.figure = _figure(success)
    return report


def _figure(success: dict[str, float]) -> plt.Figure:
    """Success per way of choosing, the thesis's MDN mode dashed."""
    names = [name for name in success if name != LABELLED]
    figure, axis = plt.subplots(figsize=(8, 4.5))
    colours = [
        "tab:grey" if name in (MODE, BOUND) else "tab:orange" if name.startswith(STOP_MODEL) else "tab:green"
        for name in names
    ]
    axis.bar(range(len(names)), [success[name] for name in names], color=colours)
    axis.axhline(
        hit_ball.THESIS_MODE[hit_ball.MDN_NAME], color="tab:red", ls="--", lw=1, label="thesis, MDN mode"
    )
    axis.set_xticks(
        range(len(names)), [name.replace("top-ranked of ", "rank ") for name in names], rotation=25
    )
    axis.set(
        title="hit-ball: one candidate per target, picked by the discriminator (green) or the stop model (orange)",
        ylabel="success rate (10 cm)",
    )
    axis.set_ylim(0, 1)
    axis.legend(fontsize=8)
    figure.tight_layout()
    return figure
