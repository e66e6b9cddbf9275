"""The simulation benchmark's quick run: the printed figures and verdicts are the measured medians."""

from __future__ import annotations

import math
import re

import pytest

from app.bench.sim import CASES, TARGET, run

NUMBER = r"\d+(?:\.\d*)?"


def test_quick_run_prints_the_table(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("COLUMNS", "200")  # a wide console: every row stays on one line
    medians = run(repeats=3, quick=True)
    out = capsys.readouterr().out
    assert re.search(r"at the start: load average \(1, 5, 15 min\): [\d.]+, [\d.]+, [\d.]+ on \d+ cores", out)
    assert re.search(r"at the end: load average", out)

    assert set(medians) == {*CASES, "task start"}
    assert all(math.isfinite(value) and value > 0 for value in medians.values())
    for name, label in CASES.items():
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
