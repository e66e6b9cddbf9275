"""The simulation benchmark's quick run: the printed figures and verdicts are the measured medians,
the local pool's rows always and Ray's beside them when it runs on Ray."""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterator
from pathlib import Path

import pytest
from typer.testing import CliRunner

from app.bench.sim import CASES, RAY_CASES, TARGET, run
from app.cli import app
from app.sim.wiping import live

NUMBER = r"\d+(?:\.\d*)?"


def _check_table(out: str, medians: dict[str, float], cases: dict[str, str]) -> None:
    """Every row of ``cases`` printed once, whole, with its median (and verdict) as measured."""
    assert re.search(r"at the start: load average \(1, 5, 15 min\): [\d.]+, [\d.]+, [\d.]+ on \d+ cores", out)
    assert re.search(r"at the end: load average", out)
    batch_starts = {name.replace("overhead", "batch start") for name in cases if name.startswith("overhead")}
    assert set(medians) == {*cases, "task start", *batch_starts}
    assert all(math.isfinite(value) for value in medians.values())
    assert all(value > 0 for name, value in medians.items() if not name.startswith("overhead"))
    for name, label in cases.items():
        if name.startswith("overhead"):
            start = name.replace("overhead", "batch start")
            pattern = rf"^\s*{re.escape(label)}\s+(-?{NUMBER}) ms/task \(batch start ({NUMBER}) s\)\s+\d+\s+-\s+-\s*$"
            match = re.search(pattern, out, flags=re.MULTILINE)
            assert match, f"row {label!r} missing or malformed in\n{out}"
            assert float(match[1]) == pytest.approx(1e3 * medians[name], abs=1e-3)
            assert float(match[2]) == pytest.approx(medians[start], abs=1e-3)
            continue
        unit = "rollouts/s" if name.startswith("rollouts") else "x real time"
        plain = name.startswith("rollouts") or name == "mujoco"
        target = r"-\s+-" if plain else rf">= {TARGET:g}x real time\s+(?P<met>yes|no)"
        ratio = "" if name.startswith("rollouts") else rf" \(({NUMBER}) of MuJoCo alone\)"
        pattern = rf"^\s*{re.escape(label)}\s+({NUMBER}) ?{re.escape(unit)}{ratio}\s+\d+\s+{target}\s*$"
        match = re.search(pattern, out, flags=re.MULTILINE)
        assert match, f"row {label!r} missing or malformed in\n{out}"
        assert float(match[1]) == pytest.approx(medians[name], rel=0.01)
        if not plain:
            assert match["met"] == ("yes" if medians[name] >= TARGET else "no"), label
        if ratio:
            assert float(match[2]) == pytest.approx(medians[name] / medians["mujoco"], abs=0.01)
    start_row = (
        rf"^\s*\(d\) start compliant wiping, model untrained\s+({NUMBER}) s\s+1\s+< 1 s\s+(?:yes|no)\s*$"
    )
    match = re.search(start_row, out, flags=re.MULTILINE)
    assert match and float(match[1]) == pytest.approx(medians["task start"], abs=1e-3)
    assert "control rate 100 Hz" in out
    assert "MuJoCo timestep 2 ms" in out


@pytest.fixture(autouse=True)
def _no_training_left_running() -> Iterator[None]:
    """The quick run leaves the force-model training of case (d) running in a daemon thread, and
    torch in a daemon thread at interpreter exit crashes the process: wait for it after each test."""
    yield
    for training in list(live._trainings.values()):
        training.wait(timeout=600)


def test_quick_run_prints_the_table(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("COLUMNS", "200")  # a wide console: every row stays on one line
    medians = run(repeats=3, quick=True)
    _check_table(capsys.readouterr().out, medians, CASES)


def test_the_command_on_ray_adds_the_ray_rows(tmp_path: Path, ray_address: str) -> None:
    out = tmp_path / "sim.json"
    command = ["bench", "sim", "--quick", "--repeats", "3", "--backend", "ray", "--ray-address", ray_address]
    result = CliRunner().invoke(app, [*command, "--out", str(out)], env={"COLUMNS": "200"})
    assert result.exit_code == 0, result.output
    medians = json.loads(out.read_text())["figures"]
    cases = {**CASES, **RAY_CASES, "rollouts ray": f"(c) hit-ball rollouts, Ray at {ray_address} (2 CPUs)"}
    _check_table(result.output, medians, cases)
