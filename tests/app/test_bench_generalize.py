"""The generalization benchmark's quick run: the printed figures are the measured medians."""

from __future__ import annotations

import math
import re

import pytest

from app.bench.generalize import EM_LABEL, LOO_LABEL, QUICK, RATIO_LABEL, _cases, run

NUMBER = r"\d+(?:\.\d*)?(?:e[+-]?\d+)?"
REPEATS = 3


def test_quick_run_prints_the_measured_medians_and_their_ratio(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("COLUMNS", "200")  # a wide console: every row stays on one line
    medians = run(repeats=REPEATS, quick=True)
    out = capsys.readouterr().out
    assert re.search(r"at the start: load average \(1, 5, 15 min\): [\d.]+, [\d.]+, [\d.]+ on \d+ cores", out)
    assert re.search(r"at the end: load average", out)
    cases = _cases(QUICK)
    assert set(medians) == {case.label for case in cases} | {RATIO_LABEL}
    assert {EM_LABEL, LOO_LABEL} <= set(medians)
    assert all(math.isfinite(ms) and ms > 0 for ms in medians.values())
    for case in cases:
        # label, median with unit, repeats, target, met
        pattern = (
            rf"^\s*{re.escape(case.label)}\s+({NUMBER}) (s|ms)\s+(\d+)\s+(-|< \S+ (?:s|ms))\s+(yes|no|-)\s*$"
        )
        match = re.search(pattern, out, flags=re.MULTILINE)
        assert match, f"row {case.label!r} missing or malformed in\n{out}"
        assert match[2] == case.unit
        value = medians[case.label] / (1e3 if case.unit == "s" else 1.0)
        assert float(match[1]) == pytest.approx(value, rel=6e-3), case.label
        count = REPEATS if case.max_repeats is None else min(REPEATS, case.max_repeats)
        assert int(match[3]) == count, case.label
        if case.target is None:
            assert (match[4], match[5]) == ("-", "-")
        else:
            assert match[5] == ("yes" if value < case.target else "no"), case.label
    ratio = medians[RATIO_LABEL]
    assert ratio == medians[LOO_LABEL] / medians[EM_LABEL]
    count = min(REPEATS, QUICK.moe_repeats)  # EM and LOO-EM timed in turn, as often
    row = re.search(
        rf"^\s*{re.escape(RATIO_LABEL)}\s+({NUMBER})x\s+{count}\s+<= 20x\s+(yes|no)\s*$", out, re.M
    )
    assert row, f"ratio row missing or malformed in\n{out}"
    assert float(row[1]) == pytest.approx(ratio, rel=6e-3) and row[2] == ("yes" if ratio <= 20 else "no")
    assert re.search(r"plain EM \d+ \((?:not )?converged\), LOO-EM \d+ \((?:not )?converged\)", out)
