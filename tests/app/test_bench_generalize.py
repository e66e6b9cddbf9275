"""Smoke test of the generalization benchmark: the quick run completes and prints the table."""

from __future__ import annotations

import math

import pytest

from app.bench.generalize import EM_LABEL, LOO_LABEL, QUICK, _cases, run


def test_quick_run_prints_the_table(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("COLUMNS", "200")  # a wide console: every row stays on one line
    medians = run(repeats=3, quick=True)
    out = capsys.readouterr().out
    labels = [case.label for case in _cases(QUICK)]
    assert set(medians) == set(labels) and {EM_LABEL, LOO_LABEL} <= set(labels)
    assert all(math.isfinite(ms) and ms > 0 for ms in medians.values())
    for label in labels:
        assert label in out
    assert "< 60 s" in out and "< 1 ms" in out
    assert "LOO-EM / plain EM training time" in out
