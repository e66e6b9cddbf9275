"""The simulation benchmark: real-time factors of the humanoid under task-space IK, rollout rate,
and the start of the compliant-wiping task.

The humanoid of the reach scene plays a two-arm skill (each hand a 1 s task-space VMP reaching
10 cm forward and 10 cm down, then holding its goal) with one differential-IK QP for both hands
per control tick at 100 Hz, MuJoCo stepping at the model's timestep in between. It is timed
(0) as MuJoCo alone (the same physics steps, no control), (a) as a plain synchronous loop over
the motion planned at once (as :func:`~app.sim.controller.execute` does) and (b) through a
:class:`~app.sim.runner.SkillRunner` stepped by a :class:`~app.sim.loop.SimulationLoop` with
``run_for`` (no realtime sleeping; it reads the skill at every tick from its phase table),
without snapshots and with snapshots at 30 Hz to a subscriber, and with the right arm alone (the
runner's own one-arm use); (c) times batches of hit-ball rollouts with 1 and 2 local worker
processes and, given the Ray backend, as Ray tasks, and the overhead per task of each backend
(:mod:`app.bench.batch`); (d) times ``Simulation.start_task("compliant-wiping")`` in a process
where the force model is not trained yet, and the wait until it is. Medians are printed beside the targets, the real-time
factors also as ratios to MuJoCo alone (measured in the same run); nothing is asserted.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import mujoco
import numpy as np
import numpy.typing as npt
from rich import box
from rich.table import Table

from app.batch import Backend, LocalPool
from app.bench.batch import rollout_seconds, task_overhead
from app.bench.load import load_average
from app.bench.output import console as bench_console
from app.service.simulation import Simulation
from app.sim.controller import Target, TaskSpaceController, site_pose
from app.sim.loop import SimulationLoop, Snapshot
from app.sim.rollout import HitBallSetup, HitBallSim
from app.sim.runner import SkillRunner
from app.sim.scene import Scene
from app.sim.skill_table import SkillTable
from app.sim.wiping import live
from vmp import quaternion as quat
from vmp.elementary import minimum_jerk
from vmp.taskspace import TaskSpaceVMP

ARMS = ("left", "right")
SCENE, CONTROL_DT, SNAPSHOT_HZ, TARGET = "table", 0.01, 30.0, 10.0
#: Most seconds ``POST /api/sim/task/start`` may take for compliant wiping.
TASK_START_TARGET = 1.0


@dataclass(frozen=True)
class Sizes:
    """Simulated seconds per timed run, rollouts per batch, most timed batches, the ball's longest
    roll in [s] and the no-op jobs of the overhead batch."""

    sim_seconds: float
    n_rollouts: int
    rollout_repeats: int
    max_roll: float
    n_noops: int


FULL = Sizes(sim_seconds=2.0, n_rollouts=48, rollout_repeats=3, max_roll=12.0, n_noops=400)
QUICK = Sizes(sim_seconds=0.3, n_rollouts=4, rollout_repeats=1, max_roll=1.0, n_noops=20)
CASES = {
    "mujoco": "(0) MuJoCo alone, same steps",
    "direct": "(a) two-arm skill + IK, direct loop",
    "runner": "(b) two-arm skill + IK, SkillRunner, no snapshots",
    "snapshots": f"(b) two-arm skill + IK, SkillRunner, {SNAPSHOT_HZ:g} Hz snapshots",
    "one arm": f"(b) right-arm skill + IK, SkillRunner, {SNAPSHOT_HZ:g} Hz snapshots",
    "rollouts 1": "(c) hit-ball rollouts, 1 worker",
    "rollouts 2": "(c) hit-ball rollouts, 2 workers",
    "overhead local": "(c) overhead per task, local pool, 2 workers",
}
#: The rows of the Ray backend (with ``backend`` a Ray one).
RAY_CASES = {
    "rollouts ray": "(c) hit-ball rollouts, Ray tasks",
    "overhead ray": "(c) overhead per task, Ray",
}


def reaching_skills(scene: Scene, seed: int = 0) -> dict[str, TaskSpaceVMP]:
    """Per arm, a 1 s skill from the hand's home pose 10 cm forward and down, pitched 0.3 rad."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, 101)
    progress = minimum_jerk(t)
    skills = {}
    for arm in ARMS:
        home = site_pose(scene, arm)
        goal = np.concatenate(
            [home[:3] + np.array([0.10, 0.0, -0.10]), quat.multiply(quat.exp([0, 0.3, 0]), home[3:])]
        )
        orientations = quat.slerp(home[3:], goal[3:], progress)
        demos = []
        for _ in range(4):  # seeded 1 cm mid-way bumps
            bump = np.sin(np.pi * t)[:, None] * rng.normal(0.0, 0.01, 3)
            positions = home[:3] + progress[:, None] * (goal[:3] - home[:3]) + bump
            demos.append((t, np.hstack([positions, orientations])))
        skills[arm] = TaskSpaceVMP(n_kernels=10).fit(demos)
    return skills


def _mujoco(scene: Scene, seconds: float) -> float:
    """Steps MuJoCo alone for ``seconds`` of sim time from home; returns the wall time in [s]."""
    scene.reset_home()
    substeps = max(1, round(CONTROL_DT / scene.model.opt.timestep))
    start = time.perf_counter()
    for _ in range(round(seconds / CONTROL_DT)):
        mujoco.mj_step(scene.model, scene.data, substeps)
    return time.perf_counter() - start


def _direct(scene: Scene, skills: dict[str, TaskSpaceVMP], seconds: float) -> float:
    """Plays both skills from home for ``seconds`` of sim time; returns the wall time in [s]."""
    scene.reset_home()
    controller = TaskSpaceController(scene, ARMS, ik_dt=CONTROL_DT)
    substeps = max(1, round(CONTROL_DT / scene.model.opt.timestep))
    start = time.perf_counter()
    plans = {}  # the whole motion at once, as app.sim.controller.execute does
    for arm, skill in skills.items():
        x = np.clip(1.0 - np.arange(round(seconds / CONTROL_DT)) * CONTROL_DT / skill.duration, 0.0, 1.0)
        twists = skill.velocity(x)
        twists[x <= 0.0] = 0.0
        plans[arm] = (skill.mean(x), twists)
    for k in range(round(seconds / CONTROL_DT)):
        targets: dict[str, Target] = {arm: (pose[k, :3], pose[k, 3:]) for arm, (pose, _) in plans.items()}
        controller.command(targets, {arm: twist[k] for arm, (_, twist) in plans.items()})
        mujoco.mj_step(scene.model, scene.data, substeps)
    return time.perf_counter() - start


class _BothHands:
    """The runner's controller for both hands: adds the left skill at the runner's phase."""

    def __init__(self, runner: SkillRunner, left: TaskSpaceVMP) -> None:
        self.runner, self.left = runner, SkillTable(left)
        self.controller = TaskSpaceController(runner.scene, ARMS, ik_dt=runner.control_dt)

    def command(self, targets: Mapping[str, Target], velocities: Mapping[str, npt.ArrayLike]) -> np.ndarray:
        """One QP for both hands: the runner's right-hand target plus the left skill's pose."""
        x = self.runner.phase
        pose = self.left.pose(x)
        twist = self.left.velocity(x) if self.runner.state == "playing" else np.zeros(6)
        both = {**targets, "left": (pose[:3], pose[3:])}
        return self.controller.command(both, {**velocities, "left": twist})


def _runner(
    scene: Scene, skills: dict[str, TaskSpaceVMP], seconds: float, hz: float | None, both: bool = True
) -> float:
    """Like :func:`_direct` through a SkillRunner in a SimulationLoop, snapshots at ``hz`` (None:
    only the first).

    With ``both`` the left hand joins the runner's QP (see :class:`_BothHands`), else the right
    hand plays alone; returns the wall time in [s] of ``run_for(seconds)``.
    """
    scene.reset_home()
    runner = SkillRunner(scene, skills["right"], "right", CONTROL_DT)
    if both:
        runner.controller = _BothHands(runner, skills["left"])  # type: ignore[assignment]
    loop = SimulationLoop(runner, realtime=False, snapshot_hz=hz or 1e-9)
    received: list[Snapshot] = []
    loop.subscribe(received.append)
    runner.play()
    start = time.perf_counter()
    loop.run_for(seconds)
    wall = time.perf_counter() - start
    expected = 1 if hz is None else round(seconds * hz)
    if abs(len(received) - expected) > 1 or loop.resets:
        raise RuntimeError(f"{len(received)} snapshots (expected {expected}), {loop.resets} resets")
    return wall


def task_start_seconds(wait: bool = True) -> tuple[float, float]:
    """Seconds to start the compliant-wiping task with no force model trained in this process
    (what ``POST /api/sim/task/start`` waits for), and seconds until the model is attached
    (NaN without ``wait``)."""
    live._trainings.clear()
    sim = Simulation(SCENE, realtime=True)
    try:
        start = time.perf_counter()
        sim.start_task("compliant-wiping")
        started = time.perf_counter() - start
        if not wait:
            return started, math.nan
        while sim.state().readout["model_ready"] != 1.0:
            time.sleep(0.05)
        return started, time.perf_counter() - start
    finally:
        sim.close()


def hit_weights(n: int, seed: int = 0) -> np.ndarray:
    """(n, 20) hit-ball VMP weights: quintic hand paths hitting at 0.1-0.9 m/s, +-0.3 rad."""
    rng = np.random.default_rng(seed)
    sim, setup = HitBallSim(), HitBallSetup()
    t = np.linspace(0.0, setup.duration, 200)
    s = (t / setup.duration)[:, None]
    start = np.asarray(setup.hand_start)
    demos = []
    for speed, angle in zip(rng.uniform(0.1, 0.9, n), rng.uniform(-0.3, 0.3, n), strict=True):
        velocity = speed * setup.duration * np.array([np.cos(angle), np.sin(angle)])
        a = np.linalg.solve(
            np.array([[1.0, 1.0, 1.0], [3.0, 4.0, 5.0], [6.0, 12.0, 20.0]]),
            np.stack([sim.ball_start - start, velocity, np.zeros(2)]),
        )
        demos.append((t, start + s**3 * a[0] + s**4 * a[1] + s**5 * a[2]))
    return sim.vmp.demo_weights(demos)


def run(repeats: int = 15, quick: bool = False, backend: Backend | None = None) -> dict[str, float]:
    """Time every case, print the table and return the medians (sim s / wall s, rollouts / s;
    ``overhead *`` and ``batch start *`` in [s]).

    Args:
        repeats: Timed runs of the skill cases, interleaved (median reported) after a warm-up;
            the rollout batches repeat at most ``Sizes.rollout_repeats`` times.
        quick: Short runs and few rollouts, for a smoke test.
        backend: A Ray backend also times the rollouts and the overhead as Ray tasks (the local
            pool is always timed).
    """
    started = load_average()
    if repeats < 1:
        raise ValueError(f"repeats must be >= 1, got {repeats}")
    sizes, console = QUICK if quick else FULL, bench_console()
    scene = Scene.load(SCENE)
    skills, seconds = reaching_skills(scene), sizes.sim_seconds
    timers: dict[str, Callable[[], float]] = {
        "mujoco": lambda: _mujoco(scene, seconds),
        "direct": lambda: _direct(scene, skills, seconds),
        "runner": lambda: _runner(scene, skills, seconds, None),
        "snapshots": lambda: _runner(scene, skills, seconds, SNAPSHOT_HZ),
        "one arm": lambda: _runner(scene, skills, seconds, SNAPSHOT_HZ, both=False),
    }
    walls: dict[str, list[float]] = {name: [] for name in timers}
    with console.status("benchmarking the skill cases"):
        for timer in timers.values():
            timer()
        for _ in range(repeats):
            for name, timer in timers.items():
                walls[name].append(timer())
    medians = {name: seconds / statistics.median(values) for name, values in walls.items()}
    setup, weights = HitBallSetup(max_roll=sizes.max_roll), hit_weights(sizes.n_rollouts)
    n_batches = min(repeats, sizes.rollout_repeats)
    # row key -> (backend, local workers)
    rollouts: dict[str, tuple[Backend, int]] = {"1": (LocalPool(), 1), "2": (LocalPool(), 2)}
    overheads: dict[str, tuple[Backend, int]] = {"local": (LocalPool(), 2)}
    cases = dict(CASES)
    if backend is not None and backend.name == "ray":
        rollouts["ray"] = overheads["ray"] = (backend, 2)
        cases.update({**RAY_CASES, "rollouts ray": f"(c) hit-ball rollouts, {backend.describe()}"})
    with console.status("benchmarking the rollouts"):
        for key, (timed, workers) in rollouts.items():
            batches = [rollout_seconds(timed, weights, setup, workers) for _ in range(n_batches)]
            medians[f"rollouts {key}"] = sizes.n_rollouts / statistics.median(batches)
    with console.status("benchmarking the overhead per task"):
        for key, (timed, workers) in overheads.items():
            costs = [task_overhead(timed, workers, sizes.n_noops) for _ in range(n_batches)]
            medians[f"overhead {key}"] = statistics.median(cost.per_task for cost in costs)
            medians[f"batch start {key}"] = statistics.median(cost.start for cost in costs)
    with console.status("starting the compliant-wiping task (force model not trained yet)"):
        medians["task start"], ready = task_start_seconds(wait=not quick)

    table = Table(title=f"simulation benchmark (humanoid, scene {SCENE!r})", box=box.SIMPLE_HEAVY)
    table.add_column("case", no_wrap=True)
    for header in ("median", "repeats", "target", "met"):
        table.add_column(header, justify="right")
    for name, label in cases.items():
        if name.startswith("rollouts"):
            table.add_row(label, f"{medians[name]:#.3g} rollouts/s", str(n_batches), "-", "-")
            continue
        if name.startswith("overhead"):
            start = medians[name.replace("overhead", "batch start")]
            cost = f"{1e3 * medians[name]:.3f} ms/task (batch start {start:.3f} s)"
            table.add_row(label, cost, str(n_batches), "-", "-")
            continue
        met = "yes" if medians[name] >= TARGET else "no"
        ratio = medians[name] / medians["mujoco"]
        table.add_row(
            label,
            f"{medians[name]:#.3g}x real time ({ratio:.2f} of MuJoCo alone)",
            str(repeats),
            f">= {TARGET:g}x real time" if name != "mujoco" else "-",
            met if name != "mujoco" else "-",
        )
    met = "yes" if medians["task start"] < TASK_START_TARGET else "no"
    table.add_row(
        "(d) start compliant wiping, model untrained",
        f"{medians['task start']:.3f} s",
        "1",
        f"< {TASK_START_TARGET:g} s",
        met,
    )
    if not quick:
        medians["model ready"] = ready
        table.add_row("(d) ... until the force model adapts", f"{ready:.1f} s", "1", "-", "-")
    console.print(table)
    notes = [
        f"control rate {1 / CONTROL_DT:g} Hz (one mink QP for both hands per tick), MuJoCo timestep "
        f"{scene.model.opt.timestep * 1e3:g} ms ({mujoco.mjtIntegrator(scene.model.opt.integrator).name}), "
        f"{seconds:g} s simulated per run, synchronous (no realtime sleeping).",
        "x real time = simulated s / wall s. (a) plans each hand's whole motion with one mean + velocity "
        "call; the runner queries mean + velocity at one phase per tick and arm (two-arm: the left hand "
        "is added to its QP); 'no snapshots' publishes only the first one.",
        f"rollouts: {sizes.n_rollouts} hit-ball rollouts per batch (max_roll {sizes.max_roll:g} s), wall time "
        "of rollout_many including the workers' spawn and scene loading (a local pool spawns its "
        "processes per batch; Ray keeps its workers, so only its first batch loads their scenes).",
        f"overhead per task: the wall time each no-op job adds to a batch of {sizes.n_noops} (against a "
        "batch of 2, whose wall time is the batch start).",
        f"mujoco {mujoco.__version__}; the machine is shared: medians of interleaved runs after a warm-up.",
    ]
    notes += [f"at the start: {started}", f"at the end: {load_average()}"]
    for line in notes:
        console.print(line, highlight=False)
    return medians
