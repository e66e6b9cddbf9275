"""The generalization benchmark: MDN training time and query latency, LOO-EM against plain EM.

All cases use 100 demonstrations of the random-obstacles task (thesis sec. 4.4.2) from the
seeded demonstrator of :mod:`vmp.datasets.obstacles`: queries of 10 numbers (3 obstacle centres,
start, goal) and 2-D VMP weights of 20 kernels per dimension (40 numbers). The full MDN is the
one of the experiment: K = 3, one branch per obstacle, entropy cost and failure cost fed by the
task's success check on 1000 evaluation queries every 100 steps. The two mixture-of-experts
trainings (plain EM and LOO-EM, 3 MLP experts) are timed in turn, so a change of the shared
machine's load strikes both alike, and their ratio is a row of its own. Medians are printed
beside the targets; nothing is asserted.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import torch
from rich import box
from rich.progress import Progress
from rich.table import Table

from app.bench.load import load_average
from app.bench.output import console as bench_console
from vmp import VMP
from vmp.datasets.obstacles import ObstacleCheck, ObstacleWorld
from vmp.datasets.obstacles import make_demos as make_obstacle_demos
from vmp.generalize.generation import SuccessCheck
from vmp.generalize.mdn import MDN
from vmp.generalize.mdn_network import BranchTrunk
from vmp.generalize.moe import MixtureOfExperts

N_DEMOS, N_INPUTS, N_OUTPUTS, N_EVAL = 100, 10, 40, 1000  # N_EVAL as the experiment


@dataclass(frozen=True)
class Sizes:
    """Step counts and the most timed repeats of the MDN and MoE trainings."""

    mdn_steps: int
    moe_steps: int
    moe_loo_steps: int
    moe_iterations: int
    mdn_repeats: int
    moe_repeats: int


# MoE: the MixtureOfExperts defaults (2000 steps per expert and 100 per leave-one-out model and
# M-step, 10 iterations).
FULL = Sizes(
    mdn_steps=2000, moe_steps=2000, moe_loo_steps=100, moe_iterations=10, mdn_repeats=3, moe_repeats=3
)
QUICK = Sizes(mdn_steps=50, moe_steps=20, moe_loo_steps=5, moe_iterations=2, mdn_repeats=1, moe_repeats=2)
RATIO_TARGET = 20.0  # LOO-EM / plain EM training time (issue 14)


@dataclass(frozen=True)
class Case:
    """One table row.

    Attributes:
        label: Row label.
        function: The timed call.
        unit: "s" or "ms" for the table.
        target: Upper target in ``unit``, or None.
        max_repeats: Cap on the timed repeats (trainings), or None for the CLI's ``repeats``.
        interleaved: Timed in turn with the other interleaved cases, repeat by repeat.
    """

    label: str
    function: Callable[[], object]
    unit: str
    target: float | None = None
    max_repeats: int | None = None
    interleaved: bool = False


def obstacle_data(seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray, SuccessCheck]:
    """The random-obstacles task: 100 demonstrations of the seeded demonstrator.

    Returns:
        Training queries (100, 10), their VMP weights (100, 40: 2-D, 20 kernels per dimension,
        line elementary), 1000 evaluation queries (1000, 10), and the task's success check.
    """
    rng = np.random.default_rng(seed)
    world = ObstacleWorld()
    demos = make_obstacle_demos(world, N_DEMOS, rng)
    vmp = VMP(2, n_kernels=N_OUTPUTS // 2, elementary="linear")
    weights = vmp.demo_weights(demos.as_demos())
    return demos.queries, weights, world.sample_queries(N_EVAL, rng), ObstacleCheck(vmp, world)


def _medians_ms(
    functions: Sequence[Callable[[], object]], repeats: int, warm_up: bool, advance: Callable[[], None]
) -> tuple[list[float], list[object]]:
    """Median wall times in ms of the functions, called in turn ``repeats`` times each.

    Returns:
        Each function's median, and its last result; one untimed call each first if ``warm_up``.
    """
    if warm_up:
        for function in functions:
            function()
    seconds: list[list[float]] = [[] for _ in functions]
    results: list[object] = [None] * len(functions)
    for _ in range(repeats):
        for j, function in enumerate(functions):
            start = time.perf_counter()
            results[j] = function()
            seconds[j].append(time.perf_counter() - start)
            advance()
    return [1e3 * statistics.median(times) for times in seconds], results


def _cases(sizes: Sizes) -> list[Case]:
    q, w, eval_q, check = obstacle_data()
    trunk = BranchTrunk(n_branches=3, branch_inputs=2)

    def mdn(full: bool) -> Callable[[], object]:
        every = min(100, max(1, sizes.mdn_steps // 2))  # the thesis's 100; quick runs still refresh
        model = MDN(trunk=trunk if full else None, n_steps=sizes.mdn_steps, failure_every=every, seed=0)
        if full:
            return lambda: model.fit(q, w, success_check=check, eval_queries=eval_q)
        return lambda: model.fit(q, w)

    fitted = MDN(trunk=trunk, n_steps=sizes.mdn_steps, seed=0).fit(q, w)
    batch = eval_q  # (1000, 10)

    def moe(em: str) -> Callable[[], object]:
        model = MixtureOfExperts(
            n_experts=3,
            em=em,
            n_steps=sizes.moe_steps,
            loo_steps=sizes.moe_loo_steps,
            n_iterations=sizes.moe_iterations,
            seed=0,
        )
        return lambda: model.fit(q, w)

    steps, mdn_repeats, moe_repeats = sizes.mdn_steps, sizes.mdn_repeats, sizes.moe_repeats
    return [
        Case(f"MDN train, NLL + entropy, dense trunk ({steps} steps)", mdn(False), "s", None, mdn_repeats),
        Case(
            f"MDN train, full: 3 branches + entropy + failure ({steps} steps)",
            mdn(True),
            "s",
            60.0,
            mdn_repeats,
        ),
        Case("MDN query, 1 query (most_probable)", lambda: fitted.most_probable(eval_q[0]), "ms", 1.0),
        Case("MDN query, 1000 queries batched (predict)", lambda: fitted.predict(batch), "ms"),
        Case(EM_LABEL, moe("em"), "s", None, moe_repeats, interleaved=True),
        Case(LOO_LABEL, moe("loo"), "s", None, moe_repeats, interleaved=True),
    ]


EM_LABEL, LOO_LABEL = "MoE train, plain EM (3 MLP experts)", "MoE train, LOO-EM (3 MLP experts)"
RATIO_LABEL = "MoE train, LOO-EM / plain EM (medians)"


def run(repeats: int = 15, quick: bool = False) -> dict[str, float]:
    """Time every case, print the table and return the medians in ms by label (and the ratio).

    Args:
        repeats: Timed repetitions of the queries (median reported); the trainings repeat at
            most ``Sizes.mdn_repeats`` / ``Sizes.moe_repeats`` times.
        quick: Tiny step counts, for a smoke test.
    """
    started = load_average()
    sizes = QUICK if quick else FULL
    console = bench_console()
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    cases = _cases(sizes)
    counts = [repeats if case.max_repeats is None else min(repeats, case.max_repeats) for case in cases]
    together = [case for case in cases if case.interleaved]
    groups = [[case] for case in cases if not case.interleaved] + [together]
    medians: dict[str, float] = {}
    results: dict[str, object] = {}
    try:
        with Progress(console=console, transient=True) as progress:
            task = progress.add_task("benchmarking", total=sum(counts))
            for group in groups:
                progress.update(task, description=" / ".join(case.label for case in group))
                count = min(counts[cases.index(case)] for case in group)
                warm_up = group[0].max_repeats is None  # the queries; a training has nothing to warm up
                times, last = _medians_ms(
                    [case.function for case in group], count, warm_up, lambda: progress.advance(task)
                )
                medians.update((case.label, ms) for case, ms in zip(group, times, strict=True))
                results.update((case.label, result) for case, result in zip(group, last, strict=True))
    finally:
        torch.set_num_threads(threads)

    title = f"generalization benchmark ({N_DEMOS} demos, query {N_INPUTS}, weights {N_OUTPUTS})"
    table = Table(title=title, box=box.SIMPLE_HEAVY)
    table.add_column("case", no_wrap=True)
    for header in ("median", "repeats", "target", "met"):
        table.add_column(header, justify="right")
    for case, count in zip(cases, counts, strict=True):
        value = medians[case.label] / (1e3 if case.unit == "s" else 1.0)
        target = "-" if case.target is None else f"< {case.target:g} {case.unit}"
        met = "-" if case.target is None else ("yes" if value < case.target else "no")
        table.add_row(case.label, f"{value:#.3g} {case.unit}", str(count), target, met)
    ratio = medians[RATIO_LABEL] = medians[LOO_LABEL] / medians[EM_LABEL]
    met = "yes" if ratio <= RATIO_TARGET else "no"
    table.add_row(
        RATIO_LABEL, f"{ratio:#.3g}x", str(counts[cases.index(together[0])]), f"<= {RATIO_TARGET:g}x", met
    )
    console.print(table)
    notes = [
        f"MoE rounds (M-step + E-step; at most {sizes.moe_iterations}, {sizes.moe_steps} Adam steps per expert "
        f"and {sizes.moe_loo_steps} per leave-one-out model and M-step): "
        f"plain EM {_rounds(results[EM_LABEL])}, LOO-EM {_rounds(results[LOO_LABEL])}; EM stops when no "
        "sample moves, an unconverged run retrains its experts once more.",
        "Query timings include input validation and the conversion to a numpy Mixture.",
        f"torch {torch.__version__}, 1 thread; the machine is shared: medians (queries after a warm-up call).",
    ]
    notes += [f"at the start: {started}", f"at the end: {load_average()}"]
    for line in notes:
        console.print(line, highlight=False)
    return medians


def _rounds(model: object) -> str:
    """``"r (converged)"`` or ``"r (not converged)"`` of a fitted mixture of experts."""
    assert isinstance(model, MixtureOfExperts)
    return f"{model.n_iterations_} ({'converged' if model.converged_ else 'not converged'})"
