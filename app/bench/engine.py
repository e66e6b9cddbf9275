"""The engine benchmark: our VMP against the peer library and the numpy floor.

One run on the same seeded 7-D demonstrations times fitting, generating with via-points,
conditioning and sampling for ``vmp`` and for ``movement_primitives`` (ProMP and DMP), and the
bare numpy products Psi @ W of the same sizes; the orientation VMP's conditioning, which no
peer has, is held against times. Medians and ratios are printed beside the targets; nothing
is asserted.
"""

from __future__ import annotations

import itertools
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from movement_primitives.dmp import DMP
from movement_primitives.promp import ProMP
from rich import box
from rich.progress import Progress
from rich.table import Table

from app.bench.load import load_average
from app.bench.output import console as bench_console
from vmp import VMP, OrientationVMP, ViaPoint
from vmp import quaternion as quat
from vmp.elementary import minimum_jerk

N_DIMS = 7
N_KERNELS = 20
VIA_PHASES = (0.75, 0.5, 0.25)  # x = 1 - t / T
DRAG_STEPS = 200  # the studio's drag preview draws fewer steps than a generated trajectory
DRAG_EVENTS = 10  # a drag is a stream of events: timed 10 in a row, reported per event
PER_EVENT = {"vmp.drag": DRAG_EVENTS, "promp.drag": DRAG_EVENTS}  # timers of several calls
BURST = 5  # calls in a row per fast case and round: the first after the other cases, then four steady ones
FAST_MS = 5.0  # [ms] cases faster than this are timed in bursts; slower ones' caches do not matter


@dataclass(frozen=True)
class Sizes:
    """Problem sizes: demonstrations, output steps per trajectory, sampled trajectories."""

    n_demos: int
    n_steps: int
    n_samples: int


FULL = Sizes(n_demos=30, n_steps=1000, n_samples=1000)
QUICK = Sizes(n_demos=30, n_steps=100, n_samples=20)  # 30 demos: enough rank to condition


@dataclass(frozen=True)
class Row:
    """One table row: our timer against a peer's (speed-up), the floor's (slow-down) or a limit.

    Attributes:
        case: Label of the row.
        ours: Key of our timer.
        other: Key of the peer's or the floor's timer; None for a row with a time limit.
        target: Minimum speed-up peer / ours, or with ``floor`` maximum slow-down ours / floor.
        floor: Whether ``other`` is the numpy floor.
        limit_ms: Maximum median time of ours in ms (a row without ``other``).
    """

    case: str
    ours: str
    other: str | None = None
    target: float | None = None
    floor: bool = False
    limit_ms: float | None = None

    def timings(self, medians: dict[str, float]) -> tuple[str, ...]:
        """The cells without the verdict: case, ours, peer or floor ("-" for a limit), ratio."""
        ours = medians[self.ours]
        if self.other is None:
            return (self.case, _number(ours), "-", "-")
        other = medians[self.other]
        return (self.case, _number(ours), _number(other), f"{_number(self.ratio(medians))}x")

    def ratio(self, medians: dict[str, float]) -> float:
        """peer / ours (a speed-up) or, against the floor, ours / floor (a slow-down)."""
        if self.other is None:
            raise ValueError(f"row {self.case!r} has a time limit, not a peer")
        ours, other = medians[self.ours], medians[self.other]
        return ours / other if self.floor else other / ours

    def cells(self, medians: dict[str, float]) -> tuple[str, ...]:
        """The table cells: case, ours, peer or floor, ratio, target, met."""
        timings = self.timings(medians)
        if self.other is None:
            if self.limit_ms is None:
                raise ValueError(f"row {self.case!r} has neither a peer nor a time limit")
            met = medians[self.ours] <= self.limit_ms
            return (*timings, f"<= {self.limit_ms:g} ms", "yes" if met else "no")
        if self.target is None:
            return (*timings, "-", "-")
        ratio = self.ratio(medians)
        met = ratio <= self.target if self.floor else ratio >= self.target
        return (*timings, f"{'<=' if self.floor else '>='} {self.target:g}x", "yes" if met else "no")


def make_demos(sizes: Sizes, seed: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    """Smooth reaching-like demonstrations with varying shape, duration and length.

    Each demo is a minimum-jerk reach between jittered start and goal plus, per dimension, two
    bumps of random height, centre and width, sampled at its own number of steps.
    """
    rng = np.random.default_rng(seed)
    start, goal = rng.uniform(-1.0, 1.0, (2, N_DIMS))
    demos = []
    for _ in range(sizes.n_demos):
        n_steps = int(rng.integers(sizes.n_steps // 2, sizes.n_steps + 1))
        t = np.linspace(0.0, rng.uniform(1.5, 2.5), n_steps)
        s = (t / t[-1])[:, None]
        reach = minimum_jerk(s)
        height = rng.normal(0.0, 0.2, (2, 1, N_DIMS))
        centre = rng.uniform(0.25, 0.75, (2, 1, N_DIMS))
        width = rng.uniform(0.1, 0.25, (2, 1, N_DIMS))
        bumps = height * np.exp(-0.5 * ((s - centre) / width) ** 2)
        shape = np.sin(np.pi * s) * bumps.sum(axis=0)
        ends = [p + rng.normal(0.0, 0.03, N_DIMS) for p in (start, goal)]
        demos.append((t, ends[0] + (ends[1] - ends[0]) * reach + shape))
    return demos


def _via_point_sets(vmp: VMP, count: int = 64) -> list[tuple[np.ndarray, np.ndarray]]:
    """``count`` sets of 3 (phases, values) near VIA_PHASES, each inside the 2-sigma band.

    Timers cycle through them, so every call solves at phases not solved just before: the
    engine's caches of the previous solve do not apply (only a drag, which keeps its phase,
    reuses them).
    """
    rng = np.random.default_rng(2)
    sets = []
    for _ in range(count):
        xs = np.array(VIA_PHASES) + rng.uniform(-0.02, 0.02, len(VIA_PHASES))
        sets.append((xs, vmp.mean(xs) + 0.5 * vmp.std(xs)))  # inside the band: "auto" conditions
    return sets


def _timers(sizes: Sizes) -> dict[str, Callable[[], object]]:
    """Fitted models and the timed callables, keyed by name."""
    demos = make_demos(sizes)
    x = np.linspace(1.0, 0.0, sizes.n_steps)
    x_drag = np.linspace(1.0, 0.0, DRAG_STEPS)
    t_unit = 1.0 - x  # the ProMP's normalised time; copied per call, its basis divides in place
    t_drag = 1.0 - x_drag
    rng = np.random.default_rng(1)

    vmp = VMP(N_DIMS, N_KERNELS).fit(demos)
    query = VMP(N_DIMS, N_KERNELS).fit(demos)
    sets = _via_point_sets(vmp)
    turn = itertools.count()

    def next_set() -> tuple[np.ndarray, np.ndarray]:
        return sets[next(turn) % len(sets)]

    def add_via_points(mode: str, one_by_one: bool = False) -> VMP:
        xs, values = next_set()
        points = [ViaPoint(phase, y) for phase, y in zip(xs, values, strict=True)]
        vmp.clear_via_points()
        if one_by_one:
            for point in points:
                vmp.add_via_point(point, mode)
        else:
            vmp.add_via_points(points, mode)
        return vmp

    if {mode for _, mode in add_via_points("auto").via_points} != {"conditioning"}:
        raise RuntimeError(f"'auto' did not condition the via-points: {vmp.via_points}")

    dragged = VMP(N_DIMS, N_KERNELS).fit(demos)
    drag_x, drag_values = sets[0]
    dragged.add_via_points([ViaPoint(phase, y) for phase, y in zip(drag_x, drag_values, strict=True)])
    drag_offsets = 0.01 * np.sin(np.arange(50))[:, None] * np.ones(N_DIMS)  # a 1 cm wobble

    def drag() -> np.ndarray:
        """DRAG_EVENTS drag events in a row: the middle via-point moves, re-solve, the preview's mean."""
        for offset in drag_offsets[next(turn) % 5 :: 5][:DRAG_EVENTS]:
            dragged.add_via_point(ViaPoint(drag_x[1], drag_values[1] + offset))
            mean = dragged.mean(x_drag)
        return mean

    def promp_drag() -> np.ndarray:
        """The peer's equivalent of DRAG_EVENTS drag events: conditioning anew and the mean each."""
        xs, values = sets[0]
        for offset in drag_offsets[next(turn) % 5 :: 5][:DRAG_EVENTS]:
            moved = values.copy()
            moved[1] += offset
            mean = promp_condition(xs, moved).mean_trajectory(t_drag.copy())
        return mean

    promp = ProMP(N_DIMS, N_KERNELS)

    def promp_fit() -> ProMP:
        weights = np.array([promp.weights(t / t[-1], y) for t, y in demos])
        return promp.from_weight_distribution(weights.mean(axis=0), np.cov(weights, rowvar=False))

    def promp_condition(xs: np.ndarray, values: np.ndarray) -> ProMP:
        conditioned = promp
        for phase, y in zip(xs, values, strict=True):
            conditioned = conditioned.condition_position(y, t=1.0 - phase, t_max=1.0)
        return conditioned

    promp_fit()
    t0, y0 = demos[0]
    dmp = DMP(N_DIMS, execution_time=t0[-1], dt=t0[-1] / (sizes.n_steps - 1), n_weights_per_dim=N_KERNELS)
    dmp.imitate(t0, y0)
    new_goal = y0[-1] + 0.05

    def dmp_generate() -> np.ndarray:
        dmp.configure(start_y=y0[0], goal_y=new_goal)
        # run_t half a step short of the end: np.arange then yields exactly n_steps
        return dmp.open_loop(run_t=t0[-1] - 0.5 * dmp.dt_, step_function="rk4-cython")[1]

    psi = vmp.basis(x)
    centres, scale = vmp.basis.centres, -0.5 / vmp.basis.sigma**2
    w_one = rng.standard_normal((N_KERNELS, N_DIMS))
    w_many = rng.standard_normal((N_KERNELS, N_DIMS * sizes.n_samples))

    def psi_times(w: np.ndarray) -> np.ndarray:
        return np.exp(scale * (x[:, None] - centres[None, :]) ** 2) @ w

    return {
        "vmp.fit": lambda: VMP(N_DIMS, N_KERNELS).fit(demos),
        "promp.fit": promp_fit,
        "dmp.imitate": lambda: dmp.imitate(t0, y0),
        "vmp.generate.auto": lambda: add_via_points("auto").mean(x),
        "vmp.generate.auto.one_by_one": lambda: add_via_points("auto", one_by_one=True).mean(x),
        "vmp.generate.elementary": lambda: add_via_points("elementary").mean(x),
        "promp.generate": lambda: promp_condition(*next_set()).mean_trajectory(t_unit.copy()),
        "dmp.generate": dmp_generate,
        "vmp.drag": drag,
        "promp.drag": promp_drag,
        "vmp.condition": lambda: add_via_points("conditioning"),
        "promp.condition": lambda: promp_condition(*next_set()),
        "vmp.mean": lambda: query.mean(x),
        "vmp.sample": lambda: query.sample(x, sizes.n_samples, rng),
        "promp.sample": lambda: promp.sample_trajectories(
            t_unit.copy(), sizes.n_samples, np.random.RandomState(1)
        ),
        "floor.mean": lambda: psi @ w_one,
        "floor.mean+psi": lambda: psi_times(w_one),
        "floor.sample": lambda: psi @ w_many,
        "floor.sample+psi": lambda: psi_times(w_many),
    }


# Orientation VMP conditioning (issue 14): absolute targets, no peer has orientation via-points.

ORIENTATION_VIA_PHASES = (0.75, 0.5, 0.25)
ORIENTATION_FAR = 0.8  # [rad] off the mean: the elementary via-point that takes the most Newton steps


def make_orientation_demos(sizes: Sizes, seed: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    """Smooth rotations (unit quaternions): a minimum-jerk turn plus two random wobbles each."""
    rng = np.random.default_rng(seed)
    base = quat.exp(rng.uniform(-0.5, 0.5, 3))
    demos = []
    for _ in range(sizes.n_demos):
        n_steps = int(rng.integers(sizes.n_steps // 2, sizes.n_steps + 1))
        t = np.linspace(0.0, rng.uniform(1.5, 2.5), n_steps)
        s = (t / t[-1])[:, None]
        wobble = 0.3 * rng.standard_normal((2, 1, 3))  # [rad]
        rotvec = minimum_jerk(s) * [1.2, 0.4, -0.8] + np.sin(np.pi * s) * wobble[0]
        rotvec = rotvec + np.sin(2.0 * np.pi * s) * wobble[1]
        demos.append((t, quat.multiply(base, quat.exp(rotvec))))
    return demos


def _orientation_timers(sizes: Sizes) -> dict[str, Callable[[], object]]:
    """Conditioning an OrientationVMP: 3 conditioning via-points; a far elementary one and 2.

    Targets lie on a drawn sample (inside the learned distribution). The timed call takes the
    last conditioning via-point out and puts it back: one conditioning solve with all of them.
    """
    demos = make_orientation_demos(sizes)
    models = {}
    for name, phases in (("near", ORIENTATION_VIA_PHASES), ("far", ORIENTATION_VIA_PHASES[::2])):
        model = OrientationVMP(N_KERNELS).fit(demos)
        if name == "far":
            axis = np.array([0.3, 0.8, -0.52]) / np.linalg.norm([0.3, 0.8, -0.52])
            mean = model.mean([0.5])[0]
            model.add_via_point(ViaPoint(0.5, quat.multiply(mean, quat.exp(ORIENTATION_FAR * axis))))
        targets = model.sample(np.array(phases), 1, rng=3)[0]
        for phase, target in zip(phases, targets, strict=True):
            model.add_via_point(ViaPoint(phase, target), mode="conditioning")
        models[name] = model

    def condition(model: OrientationVMP) -> OrientationVMP:
        point = model.remove_via_point(ORIENTATION_VIA_PHASES[-1])
        model.add_via_point(point, mode="conditioning")
        return model

    # cold: the last via-point moves to one of 64 new phases near 0.25 each call (no plan or warm
    # start applies); the targets lie on one drawn sample, so every set of three can be met
    moving = OrientationVMP(N_KERNELS).fit(demos)
    shifted = ORIENTATION_VIA_PHASES[-1] + np.random.default_rng(4).uniform(-0.02, 0.02, 64)
    fixed = np.array(ORIENTATION_VIA_PHASES[:-1])
    drawn = moving.sample(np.concatenate([fixed, shifted]), 1, rng=5)[0]
    for phase, target in zip(fixed, drawn, strict=False):
        moving.add_via_point(ViaPoint(phase, target), mode="conditioning")
    moved = [ViaPoint(phase, target) for phase, target in zip(shifted, drawn[fixed.size :], strict=True)]
    turn = itertools.count()

    def condition_at_a_new_phase() -> OrientationVMP:
        k = next(turn)
        if k:
            moving.remove_via_point(moved[(k - 1) % len(moved)].x)
        moving.add_via_point(moved[k % len(moved)], mode="conditioning")
        return moving

    return {
        "orientation.condition": lambda: condition(models["near"]),
        "orientation.condition.far": lambda: condition(models["far"]),
        "orientation.condition.cold": condition_at_a_new_phase,
    }


def _orientation_rows() -> list[Row]:
    return [
        Row("orientation condition 3 vp, time", "orientation.condition", limit_ms=1.0),
        Row("orientation condition 2 vp + far elem, time", "orientation.condition.far", limit_ms=1.0),
        Row("orientation condition 3 vp, new phase, time", "orientation.condition.cold", limit_ms=1.0),
    ]


def _rows(sizes: Sizes) -> list[Row]:
    """The table rows; targets from the issue (DMP rows: a new goal only, see the notes)."""
    n = sizes.n_samples
    return [
        Row(f"fit {sizes.n_demos} demos vs ProMP", "vmp.fit", "promp.fit"),
        Row("fit vs DMP (1 demo)", "vmp.fit", "dmp.imitate"),
        Row("gen 3 vp auto, time", "vmp.generate.auto", limit_ms=0.25),
        Row("gen 3 vp auto vs ProMP", "vmp.generate.auto", "promp.generate", 4.0),
        Row("gen 3 vp auto vs DMP*", "vmp.generate.auto", "dmp.generate", 100.0),
        Row("gen 3 vp auto 1 by 1, time", "vmp.generate.auto.one_by_one", limit_ms=0.25),
        Row("gen 3 vp auto 1 by 1 vs ProMP", "vmp.generate.auto.one_by_one", "promp.generate", 4.0),
        Row("gen 3 vp auto 1 by 1 vs DMP*", "vmp.generate.auto.one_by_one", "dmp.generate", 100.0),
        Row("gen 3 vp elem vs ProMP", "vmp.generate.elementary", "promp.generate", 4.0),
        Row("gen 3 vp elem vs DMP*", "vmp.generate.elementary", "dmp.generate", 100.0),
        Row(f"drag 1 vp, {DRAG_STEPS} steps, time", "vmp.drag", limit_ms=0.1),
        Row(f"drag 1 vp, {DRAG_STEPS} steps vs ProMP", "vmp.drag", "promp.drag"),
        Row("condition 3 vp vs ProMP", "vmp.condition", "promp.condition", 1.0),
        Row(f"sample {n} vs ProMP", "vmp.sample", "promp.sample"),
        Row("mean vs floor", "vmp.mean", "floor.mean", 10.0, floor=True),
        Row("mean vs floor+exp", "vmp.mean", "floor.mean+psi", 10.0, floor=True),
        Row(f"sample {n} vs floor", "vmp.sample", "floor.sample", 2.0, floor=True),
        Row(f"sample {n} vs floor+exp", "vmp.sample", "floor.sample+psi", 2.0, floor=True),
        *_orientation_rows(),
    ]


@dataclass(frozen=True)
class Medians:
    """Median wall time in ms of every timer, per call (a drag timer's per event).

    Attributes:
        steady: Calls right after a call of the same case: what the case costs in a loop of
            its own (a drag, a studio re-planning through the via-points), as ``timeit`` times.
        first: The first call after the other cases: code and data come back from main
            memory, after the sampling case wrote 56 MB and the DMP ran its integrator.
    """

    steady: dict[str, float]
    first: dict[str, float]

    def figures(self) -> dict[str, float]:
        """Steady medians by timer name, first-call ones as ``first_call.<name>`` (the JSON figures)."""
        return {**self.steady, **{f"first_call.{name}": ms for name, ms in self.first.items()}}


def _medians_ms(timers: dict[str, Callable[[], object]], repeats: int, progress: Progress) -> Medians:
    """Time every timer: two warm-up calls each, then ``repeats`` interleaved rounds.

    Each round calls every case under :data:`FAST_MS` (as its second warm-up call took) :data:`BURST` times
    in a row: the first call follows the other cases, the rest follow calls of their own (the
    caches take a call or two to fill again). Slower cases are called once per round, and their
    first and steady medians are of the same calls. Rounds interleave the cases, so load that
    drifts on a shared machine hits ours and the peer's alike.
    """
    task = progress.add_task("warm-up", total=len(timers) * repeats)
    first: dict[str, list[float]] = {name: [] for name in timers}
    steady: dict[str, list[float]] = {name: [] for name in timers}
    calls: dict[str, int] = {}  # per round
    for name, function in timers.items():  # two warm-up calls: the first builds what a case caches
        function()
        start = time.perf_counter()
        function()
        calls[name] = BURST if time.perf_counter() - start < FAST_MS / 1e3 else 1
    for _ in range(repeats):
        for name, function in timers.items():
            progress.update(task, description=name)
            for call in range(calls[name]):
                start = time.perf_counter()
                function()
                elapsed = time.perf_counter() - start
                if call == 0:
                    first[name].append(elapsed)
                if call or calls[name] == 1:
                    steady[name].append(elapsed)
            progress.advance(task)

    def per_call(seconds: dict[str, list[float]]) -> dict[str, float]:
        return {
            name: 1e3 * statistics.median(values) / PER_EVENT.get(name, 1) for name, values in seconds.items()
        }

    return Medians(steady=per_call(steady), first=per_call(first))


def _number(value: float) -> str:
    """Three significant digits, without exponent notation from 10 up."""
    return f"{value:.1f}" if value >= 10 else f"{value:.3g}"


def blas_info() -> str | None:
    """One line describing numpy's BLAS (via threadpoolctl), or None without threadpoolctl."""
    try:
        from threadpoolctl import threadpool_info
    except ImportError:
        return None
    blas = [lib for lib in threadpool_info() if lib["user_api"] == "blas"]
    blas = [lib for lib in blas if "numpy" in lib["filepath"]] or blas  # numpy's own, if bundled
    libraries = [
        f"{lib['internal_api']} {lib['version']} ({lib.get('architecture', '?')}, "
        f"{lib['num_threads']} threads)"
        for lib in blas
    ]
    return f"numpy {np.__version__}, BLAS: {'; '.join(libraries) or 'none found'}"


def run(repeats: int = 15, quick: bool = False) -> dict[str, float]:
    """Time every case, print the tables and return the medians in ms by timer name.

    The steady medians are keyed by timer name, the first-call ones by ``first_call.<name>``.

    Args:
        repeats: Timed repetitions per timer (the median is reported), after two warm-up calls.
        quick: Small sizes, for a smoke test.
    """
    started = load_average()
    if repeats < 1:
        raise ValueError(f"repeats must be >= 1, got {repeats}")
    sizes = QUICK if quick else FULL
    console = bench_console()
    timers = {**_timers(sizes), **_orientation_timers(sizes)}
    with Progress(console=console, transient=True) as progress:
        medians = _medians_ms(timers, repeats, progress)

    title = f"vmp engine benchmark ({sizes.n_demos} demos, {N_DIMS}-D, {sizes.n_steps} steps)"
    table = Table(title=f"{title}: steady, calls after a call of the same case", box=box.SIMPLE_HEAVY)
    table.add_column("case", no_wrap=True)
    for header in ("ours (median, ms)", "peer/floor (median, ms)", "ratio", "target", "met"):
        table.add_column(header, justify="right")
    first = Table(title=f"{title}: first call after the other cases", box=box.SIMPLE_HEAVY)
    first.add_column("case", no_wrap=True)
    for header in ("ours, first (median, ms)", "peer/floor, first (median, ms)", "ratio, first"):
        first.add_column(header, justify="right")
    for row in _rows(sizes):
        table.add_row(*row.cells(medians.steady))
        first.add_row(*row.timings(medians.first))
    console.print(table)
    console.print(first)
    notes = [
        "ratio: peer / ours (speed-up) against a peer; ours / floor (slow-down) against the floor.",
        "ours: fit = VMP.fit; gen = 3 new ViaPoints + clear_via_points + add_via_points(3) (one solve; auto "
        "-> conditioning, or elementary) or 3 x add_via_point (1 by 1: a solve each) + mean; each call "
        "takes the next of 64 phase sets, so no solve is reused; condition = the same without the mean; "
        f"drag = the middle of 3 via-points moves (a new ViaPoint, same phase) + mean of {DRAG_STEPS} steps, "
        f"which reuses what the move leaves unchanged: {DRAG_EVENTS} events in a row, per event; mean and sample query the fitted VMP without "
        "via-points.",
        "ProMP: fit = weights per demo + Gaussian fit; gen = 3 x condition_position + mean_trajectory "
        f"(drag: of {DRAG_STEPS} steps, with the middle target moved, {DRAG_EVENTS} in a row, per event).",
        "* the DMP cannot take intermediate via-points: it is timed for a new goal only "
        f"(configure + open_loop, {sizes.n_steps} steps, rk4-cython); its imitate learns one demo.",
        f"floor: Psi @ W with Psi ({sizes.n_steps}, {N_KERNELS}), W ({N_KERNELS}, {N_DIMS}) for mean, "
        f"({N_KERNELS}, {N_DIMS} x {sizes.n_samples}) for sample; +exp also computes Psi.",
        "orientation: OrientationVMP (20 kernels) conditioned on 3 via-points on a drawn sample (x = 0.75, "
        f"0.5, 0.25), or on 2 (0.75, 0.25) beside an elementary one {ORIENTATION_FAR:g} rad off the mean at "
        "0.5; timed: remove + re-add the last one (one solve, warm-started from the last one, as a drag re-solves); "
        "new phase: the last of 3 moves to one of 64 new phases near 0.25 (a cold solve); targets in ms, no peer.",
        f"The machine is shared and noisy: medians of {repeats} interleaved rounds after a warm-up; each round "
        f"calls every case under {FAST_MS:g} ms {BURST} times in a row, slower ones once. Steady: the calls after "
        "the first (the targets are read there); first: the first call of each round, after the other cases "
        "(cold caches).",
    ]
    info = blas_info()
    notes += [f"at the start: {started}", f"at the end: {load_average()}"]
    for line in [*notes, *([info] if info else [])]:
        console.print(line, highlight=False)
    return medians.figures()
