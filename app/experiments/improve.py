"""RL on top of SL on hit-ball (thesis sec. 6.2.2, future work): improve the MDN's failed modes, then feed back.

``vmp-studio experiment improve``. The same demonstrations, reachable area, test targets and
entropy MDN as ``hit-ball`` seed k. The MDN's most probable weights are rolled out at every test
target; the first ``n_targets`` where the ball stops 10 cm or more from the target are improved.
Each starts at the MDN's most probable component, N(mean, spread x diag(variance)) in the
models' units (cm), and three ways spend the same rollouts on it, ``batch_size`` per update for
``n_updates`` updates: CMA-ES and PI^BB (:mod:`vmp.improve`, cost = the stop's distance from the
target in m), and plain sampling from the MDN's mixture at the target. A robot keeps the best
motion it has seen, so each curve is the best stop distance so far (the mode's at 0 rollouts).
All searches of an update are rolled out in one batch of worker processes. At a target CMA-ES and
PI^BB draw from the same random stream, so their first batches are the same weights.

Feedback ("the RL result can be further used to improve SL"): the best weights of CMA-ES and
PI^BB that succeeded join the training set, each with the query where its ball stopped (as the
demonstrations'), and the MDN is refitted with the same seed. Its mode is then rolled out at
``n_near`` held-out reachable targets within ``near_radius`` of every improved target, beside
the first MDN's mode there, and at the improved targets themselves.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from app.experiments import hit_ball
from app.experiments.report import ProgressCallback, Report, one_torch_thread, progress_bar
from app.sim.rollout import HitBallSetup, HitBallSim, rollout_many
from vmp.generalize.base import Mixture
from vmp.generalize.mdn import MDN
from vmp.improve import CMAES, PIBB, START_SPREAD, Search, improve_all

CMA, PI, SAMPLING = "CMA-ES", "PI^BB", "MDN samples"
METHODS = (CMA, PI, SAMPLING)
#: The searches, by the name of their rows.
SEARCHES: dict[str, type[Search]] = {CMA: CMAES, PI: PIBB}
#: Rolls out (..., D) weights in [cm] and returns the (..., 2) stops in [m].
Roll = hit_ball.Roll


@dataclass(frozen=True)
class Settings:
    """Sizes of one run.

    Attributes:
        hit_ball: The hit-ball run whose demonstrations, test targets and MDN are used.
        n_targets: Failed test targets that are improved.
        n_updates: Updates per search.
        batch_size: Rollouts per update.
        spread: Factor on the mode component's variance for the start covariance.
        n_near: Held-out targets near each improved target for the feedback check.
        near_radius: Their largest distance in [m] from it.
    """

    hit_ball: hit_ball.Settings = hit_ball.FULL
    n_targets: int = 10
    n_updates: int = 15
    batch_size: int = 10
    spread: float = START_SPREAD
    n_near: int = 5
    near_radius: float = 0.2

    @property
    def budget(self) -> int:
        """Rollouts per method and target."""
        return self.n_updates * self.batch_size

    def n_rollouts(self) -> int:
        """Rollouts of a run: demonstrations, test modes, the three methods, the two final means,
        the modes before and after the refit near the targets, and after it at the targets."""
        options, t = self.hit_ball, self.n_targets
        setup = options.n_train + options.n_reference + options.n_test
        return setup + len(METHODS) * t * self.budget + len(SEARCHES) * t + 2 * t * self.n_near + t


FULL = Settings()
QUICK = Settings(hit_ball.QUICK, n_targets=2, n_updates=3, batch_size=4, n_near=2)


def nearby_targets(
    centres: np.ndarray,
    reference: np.ndarray,
    n: int,
    radius: float,
    ball_radius: float,
    rng: np.random.Generator,
) -> np.ndarray:
    """(c, n, 2) reachable targets [m] uniform in the disc of ``radius`` round each of (c, 2) centres.

    Reachable as in :func:`app.experiments.hit_ball.reachable_targets`: within 10 cm of one of the
    (R, 2) reference stops, and on the table with the ball's centre ``ball_radius`` inside its borders.
    """
    (x0, x1), (y0, y1) = hit_ball.TABLE
    low, high = np.array([x0 + ball_radius, y0 + ball_radius]), np.array([x1 - ball_radius, y1 - ball_radius])
    found = []
    for centre in centres:
        kept: list[np.ndarray] = []
        while sum(len(k) for k in kept) < n:
            angle, r = rng.uniform(0, 2 * np.pi, 200), radius * np.sqrt(rng.uniform(0, 1, 200))
            points = centre + r[:, None] * np.column_stack([np.cos(angle), np.sin(angle)])
            inside = np.all((points >= low) & (points <= high), axis=1)
            reachable = hit_ball.nearest_distance(points, reference) < hit_ball.RADIUS
            kept.append(points[inside & reachable])
        found.append(np.concatenate(kept)[:n])
    return np.stack(found)


def best_so_far(start: np.ndarray, distances: np.ndarray) -> np.ndarray:
    """(T, 1 + R) best stop distance after 0..R rollouts, from (T,) start and (T, R) distances."""
    return np.minimum.accumulate(np.column_stack([start, distances]), axis=1)


def run(
    seed: int,
    out: Path,
    quick: bool,
    progress: ProgressCallback | None = None,
    settings: Settings | None = None,
) -> Report:
    """Run the experiment; ``out`` is where the caller writes results.json and plot.png."""
    settings = settings or (QUICK if quick else FULL)
    options = settings.hit_ball
    setup = HitBallSetup()
    sim = HitBallSim(setup)
    with progress_bar("improve, hit-ball rollouts", settings.n_rollouts(), progress) as advance:

        def stops(weights_cm: np.ndarray) -> np.ndarray:
            flat = weights_cm.reshape(-1, weights_cm.shape[-1]) / hit_ball.WEIGHT_SCALE
            return rollout_many(flat, setup, options.workers, advance).reshape(*weights_cm.shape[:-1], 2)

        data, _ = hit_ball.demonstrated(seed, options, sim, stops)
        mdn = _fitted(options, seed, data.train_q, data.train_w)
        mixture = mdn.predict(data.test_q)
        mode_distance = np.linalg.norm(stops(mixture.most_probable()) - data.test_q, axis=-1)
        failed = np.flatnonzero(mode_distance >= hit_ball.RADIUS)[: settings.n_targets]
        if len(failed) < settings.n_targets:
            raise ValueError(
                f"the MDN's mode failed at {len(failed)} of {len(data.test_q)} test targets; "
                f"n_targets = {settings.n_targets} needs that many"
            )
        targets, start = data.test_q[failed], mode_distance[failed]
        picked = Mixture(mixture.weights[failed], mixture.means[failed], mixture.variances[failed])
        found = _improve(settings, seed, picked, start, targets, stops)
        near_rng = np.random.default_rng([seed, 18])
        near = nearby_targets(
            targets, data.reference, settings.n_near, settings.near_radius, sim.ball_radius, near_rng
        )
        solved = {name: found[name]["distance"][:, -1] < hit_ball.RADIUS for name in SEARCHES}
        added_q = np.concatenate([found[name]["best_stop"][solved[name]] for name in SEARCHES])
        added_w = np.concatenate([found[name]["best_weights"][solved[name]] for name in SEARCHES])
        flat_near = near.reshape(-1, 2)
        final_means = np.concatenate([found[name]["final_mean"] for name in SEARCHES])  # (2 T, D)
        before = stops(np.concatenate([final_means, mdn.most_probable(flat_near)]))  # one batch
        refitted = _fitted(
            options, seed, np.concatenate([data.train_q, added_q]), np.concatenate([data.train_w, added_w])
        )
        after = stops(refitted.most_probable(np.concatenate([flat_near, targets])))
    t = len(targets)
    final_mean, near_before = (
        before[: len(SEARCHES) * t].reshape(len(SEARCHES), t, 2),
        before[len(SEARCHES) * t :],
    )
    near_after, at_targets_after = after[: len(flat_near)], after[len(flat_near) :]
    report = Report("improve", seed, quick)
    report.data = {
        "settings": asdict(settings),
        "targets": {
            "test_indices": failed.tolist(),
            "improved": targets.tolist(),
            "mode_distance": start.tolist(),
            "mode_success_on_all_test_targets": float(np.mean(mode_distance < hit_ball.RADIUS)),
            "near": near.tolist(),
        },
        "rollouts_axis": list(range(0, settings.budget + 1, settings.batch_size)),
        "curves": {name: _curve(found[name]["distance"], settings) for name in METHODS},
        "best_distance": {name: found[name]["distance"][:, -1].tolist() for name in METHODS},
        "final_mean_distance": {
            name: np.linalg.norm(final_mean[i] - targets, axis=-1).tolist() for i, name in enumerate(SEARCHES)
        },
        "rollouts_spent": {name: found[name]["rollouts"] for name in METHODS},
        "history": {name: found[name]["history"] for name in SEARCHES},
        "rollouts_total": settings.n_rollouts(),
        "feedback": {
            "pairs_added": len(added_q),
            "added_queries": added_q.tolist(),
            "near_success_before": (
                np.linalg.norm(near_before - flat_near, axis=-1) < hit_ball.RADIUS
            ).tolist(),
            "near_success_after": (
                np.linalg.norm(near_after - flat_near, axis=-1) < hit_ball.RADIUS
            ).tolist(),
            "target_distance_after": np.linalg.norm(at_targets_after - targets, axis=-1).tolist(),
        },
    }
    _add_rows(report, settings)
    report.notes = _notes(report.data, settings)
    report.figure = _figure(report.data, settings)
    return report


def _fitted(options: hit_ball.Settings, seed: int, queries: np.ndarray, weights: np.ndarray) -> MDN:
    """hit-ball's entropy MDN of seed ``seed`` fitted to (n, 2) queries [m] and (n, D) weights [cm]."""
    mdn = hit_ball.build_models(options, seed)[hit_ball.MDN_NAME]
    assert isinstance(mdn, MDN)
    with one_torch_thread():
        mdn.fit(queries, weights)
    return mdn


def _improve(
    settings: Settings,
    seed: int,
    mixture: Mixture,
    start: np.ndarray,
    targets: np.ndarray,
    stops: Roll,
) -> dict[str, dict[str, Any]]:
    """Every method at the (T, 2) targets, from their (T,) mode distances ``start`` [m] and their
    mixtures: (T, 1 + R) best-so-far distances and (T,) rollouts spent; for the searches also
    their (T, D) best weights [cm] with the (T, 2) stops [m] they gave, final means and history."""
    t, b = len(targets), settings.batch_size
    component = np.argmax(mixture.weights, axis=1)  # (T,)
    rows = np.arange(t)
    means = mixture.means[rows, component]  # (T, D) [cm]
    variances = settings.spread * mixture.variances[rows, component]  # (T, D) [cm^2]
    streams = np.random.SeedSequence([seed, 16]).spawn(t)  # one per target, shared by the searches
    searches = [
        SEARCHES[name](means[i], np.diag(variances[i]), b, rng=np.random.default_rng(streams[i]))
        for name in SEARCHES
        for i in range(t)
    ]
    owners = np.tile(targets, (len(SEARCHES), 1))  # (P, 2): the target of each search
    seen: list[np.ndarray] = []

    def evaluate(batch: np.ndarray) -> np.ndarray:
        seen.append(stops(batch))  # (P, B, 2)
        return np.linalg.norm(seen[-1] - owners[:, None], axis=-1)

    results = improve_all(searches, evaluate, settings.n_updates)
    visited = np.stack(seen, axis=1).reshape(len(searches), -1, 2)  # (P, U B, 2) in the order evaluated
    found: dict[str, dict[str, Any]] = {}
    for j, name in enumerate(SEARCHES):
        mine = results[j * t : (j + 1) * t]
        costs = np.stack([result.costs.reshape(-1) for result in mine])  # (T, U B)
        best = np.argmin(costs, axis=1)
        found[name] = {
            "distance": best_so_far(start, costs),
            "rollouts": [result.rollouts for result in mine],
            "best_weights": np.stack([result.best_weights for result in mine]),
            "best_stop": visited[j * t + rows, best],
            "final_mean": np.stack([result.final_mean for result in mine]),
            "history": [
                [
                    {"mean_cost": u.mean_cost, "best_cost": u.best_cost, "rollouts": u.rollouts}
                    for u in result.history
                ]
                for result in mine
            ],
        }
    samples = mixture.sample(settings.budget, np.random.default_rng([seed, 17]))  # (T, R, D)
    distance = np.linalg.norm(stops(samples) - targets[:, None], axis=-1)  # (T, R)
    found[SAMPLING] = {"distance": best_so_far(start, distance), "rollouts": [settings.budget] * t}
    return found


def _curve(distance: np.ndarray, settings: Settings) -> dict[str, list[float]]:
    """Median best distance [m] and success rate over the targets at every update's rollout count."""
    at = distance[:, :: settings.batch_size]  # (T, 1 + U)
    return {
        "median_distance": np.median(at, axis=0).tolist(),
        "success_rate": (at < hit_ball.RADIUS).mean(axis=0).tolist(),
    }


def _add_rows(report: Report, settings: Settings) -> None:
    """The results table, from ``report.data``: the start, each method's budget, the feedback."""
    data, budget = report.data, settings.budget
    start = np.asarray(data["targets"]["mode_distance"])
    report.add(
        "entropy MDN, most probable mode",
        "success rate (all test targets)",
        data["targets"]["mode_success_on_all_test_targets"],
        note="hit-ball's mode row; the improved targets are the first it failed",
    )
    report.add(
        "entropy MDN, most probable mode",
        "median stop distance at the improved targets [m]",
        np.median(start),
    )
    half = settings.n_updates // 2
    for name in METHODS:
        curve = data["curves"][name]
        for k in sorted({half, settings.n_updates}):
            rollouts = data["rollouts_axis"][k]
            report.add(name, f"success rate (best of {rollouts} rollouts)", curve["success_rate"][k])
        report.add(
            name, f"median best stop distance after {budget} rollouts [m]", curve["median_distance"][-1]
        )
    for name in SEARCHES:
        final = np.asarray(data["final_mean_distance"][name])
        report.add(name, "success rate of the final mean (1 rollout)", np.mean(final < hit_ball.RADIUS))
    feedback = data["feedback"]
    note = f"refitted with {feedback['pairs_added']} improved pairs"
    report.add(
        "entropy MDN, mode near the improved targets",
        "success rate (before feedback)",
        np.mean(feedback["near_success_before"]),
    )
    report.add(
        "entropy MDN, mode near the improved targets",
        "success rate (after feedback)",
        np.mean(feedback["near_success_after"]),
        note=note,
    )
    after = np.asarray(feedback["target_distance_after"])
    report.add(
        "entropy MDN, mode at the improved targets",
        "success rate (after feedback; 0 before)",
        np.mean(after < hit_ball.RADIUS),
        note=note,
    )


def _notes(data: dict[str, Any], settings: Settings) -> list[str]:
    return [
        f"The same demonstrations, test targets and entropy MDN as hit-ball; the first {settings.n_targets} "
        "test targets where the MDN's mode stops the ball 10 cm or more away are improved.",
        f"Each method spends {settings.budget} rollouts per target ({settings.n_updates} updates of "
        f"{settings.batch_size}); CMA-ES and PI^BB start at N(mode mean, {settings.spread:g} x the mode "
        "component's variance), cost = the stop's distance from the target; curves are the best stop so far.",
        f"Feedback: the {data['feedback']['pairs_added']} successful best weights of CMA-ES and PI^BB join the "
        f"{settings.hit_ball.n_train} demonstrations (query: where the ball stopped) and the MDN is refitted with the same seed; its "
        f"mode is checked at {settings.n_near} held-out reachable targets within {settings.near_radius:g} m of "
        "each improved target.",
        f"{data['rollouts_total']} rollouts in all.",
    ]


def _figure(data: dict[str, Any], settings: Settings) -> plt.Figure:
    """Median best distance and success rate against rollouts per method; the feedback's success."""
    figure, (left, middle, right) = plt.subplots(1, 3, figsize=(16, 4.8))
    colours = {CMA: "tab:blue", PI: "tab:orange", SAMPLING: "tab:green"}
    axis = data["rollouts_axis"]
    for name in METHODS:
        curve = data["curves"][name]
        left.plot(axis, curve["median_distance"], "o-", color=colours[name], label=name, ms=3)
        middle.plot(axis, curve["success_rate"], "o-", color=colours[name], label=name, ms=3)
    left.axhline(hit_ball.RADIUS, color="k", ls=":", lw=0.8, label="success radius")
    left.set(xlabel="rollouts per target", ylabel="median best stop distance [m]", yscale="log")
    left.set_title(f"{settings.n_targets} targets the MDN's mode failed", fontsize=10)
    left.legend(fontsize=8)
    middle.set(xlabel="rollouts per target", ylabel="success rate (10 cm)", ylim=(0, 1.02))
    middle.set_title("best motion so far within 10 cm", fontsize=10)
    middle.legend(fontsize=8)
    feedback = data["feedback"]
    labels = ["near, before", "near, after", "at targets, before", "at targets, after"]
    values = [
        np.mean(feedback["near_success_before"]),
        np.mean(feedback["near_success_after"]),
        0.0,
        np.mean(np.asarray(feedback["target_distance_after"]) < hit_ball.RADIUS),
    ]
    right.bar(range(4), values, color=["tab:grey", "tab:purple", "tab:grey", "tab:purple"])
    right.set_xticks(range(4), labels, fontsize=8)
    right.set(ylim=(0, 1), ylabel="MDN mode success rate (10 cm)")
    right.set_title(f"feedback: refitted with {feedback['pairs_added']} improved pairs", fontsize=10)
    figure.tight_layout()
    return figure
