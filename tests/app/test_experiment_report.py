"""The experiment registry, progress reporting while an experiment runs, and seeded determinism."""

from __future__ import annotations

import inspect
import io
import itertools
import json
from importlib import import_module
from pathlib import Path

import pytest
from rich.console import Console

from app.experiments.failure_ablation import VARIANTS
from app.experiments.report import EXPERIMENTS, progress_bar, run_experiment


class Cancelled(Exception):
    """What a job's progress callback raises to cancel it."""


def test_every_registered_experiment_has_a_run_taking_progress_and_a_one_line_summary() -> None:
    for name, experiment in EXPERIMENTS.items():
        run = import_module(f"app.experiments.{experiment.module}").run
        assert list(inspect.signature(run).parameters)[:4] == ["seed", "out", "quick", "progress"], name
        assert experiment.summary.strip() and "\n" not in experiment.summary, name


def test_unknown_experiment_names_the_choices(tmp_path: Path) -> None:
    with pytest.raises(KeyError, match=r"unknown experiment 'docknig'; choose one of \['compliant-wiping'"):
        run_experiment("docknig", 0, tmp_path, True)
    assert not any(tmp_path.iterdir())


def test_progress_increases_to_one_and_the_same_seed_gives_the_same_rows(tmp_path: Path) -> None:
    fractions: list[float] = []
    run_experiment("failure-ablation", 0, tmp_path / "a", True, progress=fractions.append)
    run_experiment("failure-ablation", 0, tmp_path / "b", True)
    # one call per fitted model: 1 training set x every variant at quick size
    n = len(VARIANTS)
    assert fractions == pytest.approx([(k + 1) / n for k in range(n)])
    assert all(a < b for a, b in itertools.pairwise(fractions))
    first, second = (json.loads((tmp_path / run / "results.json").read_text()) for run in "ab")
    assert first["rows"] == second["rows"] and first["data"] == second["data"]


def test_an_exception_from_progress_stops_the_run_and_writes_nothing(tmp_path: Path) -> None:
    calls: list[float] = []

    def cancel(fraction: float) -> None:
        calls.append(fraction)
        raise Cancelled

    with pytest.raises(Cancelled):
        run_experiment("failure-ablation", 0, tmp_path, True, progress=cancel)
    assert calls == [1 / len(VARIANTS)]  # no model is fitted after the first report
    assert not tmp_path.exists() or not any(tmp_path.iterdir())


def test_progress_bar_reports_each_advance_as_a_fraction() -> None:
    fractions: list[float] = []
    with progress_bar("steps", 4, fractions.append) as advance:
        advance()
        advance(2)
        advance()
    assert fractions == [0.25, 0.75, 1.0]
    with pytest.raises(ValueError, match="total >= 1 steps, got 0"), progress_bar("nothing", 0):
        pass


def test_off_a_terminal_the_bar_is_a_plain_line_per_tenth_done() -> None:
    out = io.StringIO()
    fractions: list[float] = []
    with progress_bar("fits", 20, fractions.append, Console(file=out)) as advance:
        for _ in range(20):
            advance()
    lines = out.getvalue().splitlines()
    assert [line.split(" after ")[0] for line in lines] == [f"fits: {2 * k}/20" for k in range(1, 11)]
    assert fractions[-1] == 1.0 and len(fractions) == 20
    out = io.StringIO()
    with progress_bar("big steps", 3, console=Console(file=out)) as advance:
        advance(3)  # one advance past several tenths: one line
    assert out.getvalue().splitlines()[0].startswith("big steps: 3/3 after ")
    assert len(out.getvalue().splitlines()) == 1
