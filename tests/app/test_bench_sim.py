"""The simulation benchmark's quick run: the printed figures and verdicts are the measured medians."""

from __future__ import annotations

import math
import re
import time

import pytest

from app.bench.sim import CASES, TARGET, run

NUMBER = r"\d+(?:\.\d*)?"


def test_quick_run_prints_the_table(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("COLUMNS", "200")  # a wide console: every row stays on one line
    start = time.perf_counter()
    medians = run(repeats=3, quick=True)
    elapsed = time.perf_counter() - start
    out = capsys.readouterr().out

    assert elapsed < 20.0
    assert set(medians) == set(CASES)
    assert all(math.isfinite(value) and value > 0 for value in medians.values())
    for name, label in CASES.items():
        unit = "rollouts/s" if name.startswith("rollouts") else "x real time"
        target = r"-\s+(-)" if name.startswith("rollouts") else rf">= {TARGET:g}x real time\s+(yes|no)"
        pattern = rf"^\s*{re.escape(label)}\s+({NUMBER}) ?{re.escape(unit)}\s+\d+\s+{target}\s*$"
        match = re.search(pattern, out, flags=re.MULTILINE)
        assert match, f"row {label!r} missing or malformed in\n{out}"
        assert float(match[1]) == pytest.approx(medians[name], rel=0.01)
        if not name.startswith("rollouts"):
            assert match[2] == ("yes" if medians[name] >= TARGET else "no"), label
    assert "control rate 100 Hz" in out
    assert "MuJoCo timestep 2 ms" in out
