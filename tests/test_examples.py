"""The numbered examples run as the suite's tests: each main() runs, writes only where told, and
what it returns holds the property the example shows."""

from __future__ import annotations

import importlib.util
import math
import sys
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import matplotlib
import matplotlib.image
import pytest

matplotlib.use("Agg")  # non-interactive, before any example imports pyplot

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


@pytest.fixture
def load(monkeypatch: pytest.MonkeyPatch) -> Callable[[str], ModuleType]:
    """Imports ``examples/<stem>.py`` (its name starts with a digit, so not through ``import``)."""

    def load(stem: str) -> ModuleType:
        spec = importlib.util.spec_from_file_location(f"example_{stem}", EXAMPLES / f"{stem}.py")
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        monkeypatch.setitem(sys.modules, spec.name, module)  # dataclasses look their module up
        spec.loader.exec_module(module)
        return module

    return load


def test_every_numbered_example_has_a_test() -> None:
    tested = {"00_fit_and_viapoints", "01_figure_eight", "02_task_space_via_points"}
    assert {path.stem for path in EXAMPLES.glob("[0-9][0-9]_*.py")} == tested


def test_fit_and_viapoints_meets_both_via_points_and_the_new_goal(
    load: Callable[[str], ModuleType], capsys: pytest.CaptureFixture[str]
) -> None:
    errors = load("00_fit_and_viapoints").main()
    assert set(errors) == {"x=0.5", "x=0.25", "goal"}
    # conditioning and the elementary trajectory both pass through their points exactly
    assert max(errors.values()) < 1e-9
    assert "inserted by conditioning" in capsys.readouterr().out


def test_figure_eight_vmp_keeps_its_shape_where_the_promp_leaves_it(
    load: Callable[[str], ModuleType], tmp_path: Path
) -> None:
    results = load("01_figure_eight").main(out=tmp_path)
    assert sorted(path.name for path in tmp_path.iterdir()) == ["figure_eight.png"]
    image = matplotlib.image.imread(tmp_path / "figure_eight.png")
    assert image.ndim == 3 and image.shape[1] > image.shape[0]  # two panels side by side
    inside, outside = results["inside the band"], results["outside the band"]
    for case in (inside, outside):
        assert case["VMP"].via_point_error < 1e-9  # the VMP passes exactly through its via-point
    # measured: the far via-point moves the VMP's mean by 1.50 at most, the ProMP's by 3.93
    assert outside["ProMP"].departure > 2.0 * outside["VMP"].departure
    assert outside["VMP"].departure > inside["VMP"].departure


def test_task_space_turns_the_bar_upright_and_replans_without_a_jump(
    load: Callable[[str], ModuleType],
) -> None:
    outcome = load("02_task_space_via_points").main()
    assert outcome.turn == pytest.approx(math.pi / 2, abs=1e-9)
    assert outcome.position_jump < 1e-9 and outcome.velocity_jump < 1e-9
    assert outcome.target_error < 1e-9
