"""Smoke test of the engine benchmark: the quick run completes and prints the table."""

from __future__ import annotations

import contextlib
import math
import re

import pytest

from app.bench.engine import QUICK, _rows, run

NUMBER = r"\d+(?:\.\d*)?(?:e[+-]?\d+)?"


def one_blas_thread() -> contextlib.AbstractContextManager[object]:
    """One BLAS thread: two threads contending on a loaded machine make the quick run 4x slower."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return contextlib.nullcontext()
    return threadpool_limits(1)


def test_quick_run_prints_the_table(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("COLUMNS", "200")  # a wide console: every row stays on one line
    with one_blas_thread():
        medians = run(repeats=3, quick=True)
    out = capsys.readouterr().out

    assert medians and all(math.isfinite(ms) and ms > 0 for ms in medians.values())
    for header in ("case", "ours (median, ms)", "peer/floor (median, ms)", "ratio", "target", "met"):
        assert header in out
    for row in _rows(QUICK):
        # case, ours (ms), peer/floor (ms), ratio ("12.3x"), target, met
        pattern = (
            rf"^\s*{re.escape(row.case)}\s+({NUMBER})\s+({NUMBER})\s+({NUMBER})x\s+(\S.*?)\s+(yes|no|-)\s*$"
        )
        match = re.search(pattern, out, flags=re.MULTILINE)
        assert match, f"row {row.case!r} missing or malformed in\n{out}"
        ours, other, ratio = (float(value) for value in match.groups()[:3])
        assert ours > 0 and other > 0 and ratio > 0
        assert (match[5] == "-") == (row.target is None)
    assert "shared and noisy" in out
    assert "DMP cannot take intermediate via-points" in out
