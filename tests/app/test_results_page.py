"""The results page: generated from results.json only, one column per seed, plots linked."""

import json
import re
from pathlib import Path

import matplotlib.pyplot as plt
import pytest

from app.experiments.report import Report, write
from app.experiments.results_page import PAGE, RUNS, collect, render, write_page


def _run(runs: Path, name: str, seed: int, ours: float, quick: bool = False) -> None:
    report = Report(name, seed, quick)
    report.add("MDN NLL+entropy, 100 demos", "success rate (mode)", ours, thesis=0.82, note="+- 0.01")
    report.add("nearest demonstration", "success rate (mode)", ours / 3, author=0.57)
    report.data = {"settings": {"n_sets": 30}}
    report.notes = [f"seed {seed} note"]
    report.wall_seconds, report.machine = (
        126.0,
        {
            "cpus": 2,
            "load_average_before": 0.1,
            "load_average_after": 1.9,
            "finished": "2026-12-18T00:00:00+00:00",
            "batch": "Ray at 10.0.0.5:6379 (16 CPUs)",
        },
    )
    figure, _ = plt.subplots(figsize=(2, 2))
    report.figure = figure
    write(report, runs / name / f"seed-{seed}")
    plt.close(figure)


def _json_numbers(value: object) -> set[str]:
    if isinstance(value, dict):
        return set().union(*(_json_numbers(v) for v in value.values())) if value else set()
    if isinstance(value, list):
        return set().union(*(_json_numbers(v) for v in value)) if value else set()
    if isinstance(value, float | int) and not isinstance(value, bool):
        return {f"{value:.3g}"}
    return set()


def test_page_puts_seeds_side_by_side_and_every_number_comes_from_the_runs(tmp_path: Path) -> None:
    runs, page = tmp_path / "docs" / "results", tmp_path / "docs" / "results.md"
    _run(runs, "random-obstacles", 0, 0.7234)
    _run(runs, "random-obstacles", 1, 0.6911)
    _run(runs, "docking", 0, 0.25)
    text = write_page(runs, page).read_text()
    # experiments in the registry's order, each with its own table
    assert text.index("## random-obstacles") < text.index("## docking")
    header = next(line for line in text.splitlines() if line.startswith("| method"))
    assert header == "| method | metric | seed 0 | seed 1 | thesis | author's code | note |"
    row = next(line for line in text.splitlines() if line.startswith("| MDN NLL+entropy"))
    assert row.split(" | ")[2:5] == ["0.723", "0.691", "0.82"]
    numbers = set()
    for path in runs.glob("*/seed-*/results.json"):
        numbers |= _json_numbers(json.loads(path.read_text()))
    for line in text.splitlines():
        if line.startswith("| ") and not line.startswith("| method"):
            cells = line.strip("| ").split(" | ")
            for cell in cells[2:-1]:  # the value columns
                assert cell == "–" or cell in numbers, (cell, line)
    assert "2.1 min wall" in text and "load 0.10 before and 1.90 after" in text
    assert "batch work on Ray at 10.0.0.5:6379 (16 CPUs)" in text
    for link in re.findall(r"!\[[^]]*\]\(([^)]+)\)", text):
        assert (page.parent / link).is_file(), link
    assert len(re.findall(r"!\[", text)) == 3


def test_quick_runs_are_marked_as_no_headline(tmp_path: Path) -> None:
    _run(tmp_path, "loo-em", 0, 0.5, quick=True)
    text = render(collect(tmp_path), tmp_path / "page.md")
    assert "quick size (not a headline)" in text


def test_a_run_in_the_wrong_directory_is_refused_by_name(tmp_path: Path) -> None:
    _run(tmp_path, "docking", 0, 0.3)
    (tmp_path / "docking" / "seed-0").rename(tmp_path / "docking" / "seed-3")
    with pytest.raises(ValueError, match=r"seed-3.*docking.*seed 0"):
        collect(tmp_path)


def test_no_runs_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="no runs under"):
        write_page(tmp_path / "empty", tmp_path / "page.md")


def test_the_committed_page_is_the_one_its_runs_generate() -> None:
    root = Path(__file__).resolve().parents[2]
    if not (root / RUNS).is_dir():
        pytest.skip("no runs committed yet")
    assert (root / PAGE).read_text() == render(collect(root / RUNS), root / PAGE)
