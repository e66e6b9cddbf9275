"""The recordings benchmark's quick run: it reads every episode and prints the medians it returns."""

from __future__ import annotations

import math
import re

import pytest

from app.bench.recordings import CASES, QUICK, run


def test_quick_run_prints_the_table(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("COLUMNS", "200")  # a wide console: every row stays on one line
    medians = run(repeats=3, quick=True)
    out = capsys.readouterr().out
    assert f"{QUICK.episodes} episodes x {QUICK.frames} frames, {QUICK.dims}-D state" in out
    assert re.search(r"at the start: load average \(1, 5, 15 min\): [\d.]+, [\d.]+, [\d.]+ on \d+ cores", out)
    assert re.search(r"at the end: load average", out)
    assert set(medians) == set(CASES) and all(math.isfinite(ms) and ms > 0 for ms in medians.values())
    for name, label in CASES.items():
        match = re.search(rf"^\s*{re.escape(label)}\s+([\d.]+)\s+([\d.]+)\s+3\s*$", out, flags=re.MULTILINE)
        assert match, f"row {label!r} missing in\n{out}"
        assert float(match[1]) == pytest.approx(medians[name], abs=0.05)
        assert float(match[2]) == pytest.approx(medians[name] / QUICK.episodes, abs=0.005)
