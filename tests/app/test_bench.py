"""The engine benchmark's quick run: every printed ratio and verdict follows from the printed medians."""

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
    assert re.search(r"at the start: load average \(1, 5, 15 min\): [\d.]+, [\d.]+, [\d.]+ on \d+ cores", out)
    assert re.search(r"at the end: load average", out)

    assert medians and all(math.isfinite(ms) and ms > 0 for ms in medians.values())
    for header in ("case", "ours (median, ms)", "peer/floor (median, ms)", "ratio", "target", "met"):
        assert header in out
    steady, first = out.split("first call after the other cases")  # the steady table comes first
    for row in _rows(QUICK):  # the first calls' table: case, ours, peer or floor ("-"), ratio ("-")
        ours = medians[f"first_call.{row.ours}"]
        if row.other is None:
            pattern = rf"^\s*{re.escape(row.case)}\s+({NUMBER})\s+-\s+-\s*$"
        else:
            pattern = rf"^\s*{re.escape(row.case)}\s+({NUMBER})\s+({NUMBER})\s+({NUMBER})x\s*$"
        match = re.search(pattern, first, flags=re.MULTILINE)
        assert match, f"first-call row {row.case!r} missing or malformed in\n{first}"
        assert float(match[1]) == pytest.approx(ours, rel=6e-3)
        if row.other is not None:
            other = medians[f"first_call.{row.other}"]
            exact = ours / other if row.floor else other / ours
            assert float(match[3]) == pytest.approx(exact, rel=6e-3), row.case
    notes = first
    out = steady
    for row in _rows(QUICK):
        if row.other is None:  # case, ours (ms), "-", "-", "<= limit ms", met
            assert row.limit_ms is not None
            pattern = rf"^\s*{re.escape(row.case)}\s+({NUMBER})\s+-\s+-\s+<= ({NUMBER}) ms\s+(yes|no)\s*$"
            match = re.search(pattern, out, flags=re.MULTILINE)
            assert match, f"row {row.case!r} missing or malformed in\n{out}"
            assert float(match[1]) == pytest.approx(medians[row.ours], rel=6e-3)
            assert float(match[2]) == row.limit_ms
            assert match[3] == ("yes" if medians[row.ours] <= row.limit_ms else "no"), row.case
            continue
        assert row.other is not None
        # case, ours (ms), peer/floor (ms), ratio ("12.3x"), target, met
        pattern = (
            rf"^\s*{re.escape(row.case)}\s+({NUMBER})\s+({NUMBER})\s+({NUMBER})x\s+(\S.*?)\s+(yes|no|-)\s*$"
        )
        match = re.search(pattern, out, flags=re.MULTILINE)
        assert match, f"row {row.case!r} missing or malformed in\n{out}"
        ours, other, ratio = (float(value) for value in match.groups()[:3])
        # the printed figures are the measured medians, to the 3 digits printed
        assert ours == pytest.approx(medians[row.ours], rel=6e-3)
        assert other == pytest.approx(medians[row.other], rel=6e-3)
        exact = (
            medians[row.ours] / medians[row.other] if row.floor else medians[row.other] / medians[row.ours]
        )
        printed = ours / other if row.floor else other / ours  # slow-down to the floor, speed-up to a peer
        assert ratio == pytest.approx(exact, rel=6e-3), row.case
        assert ratio == pytest.approx(printed, rel=1.6e-2), row.case  # three rounded figures
        if row.target is None:
            assert match[5] == "-"
        else:
            met = exact <= row.target if row.floor else exact >= row.target
            assert match[5] == ("yes" if met else "no"), row.case
    assert "shared and noisy" in notes
    assert "DMP cannot take intermediate via-points" in notes
