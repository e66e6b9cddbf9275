"""Smoke test of the studio benchmark: the quick run serves the real studio and measures every figure."""

from __future__ import annotations

import math

from app.bench.studio import run


def test_quick_studio_benchmark_measures_every_figure(capsys):
    results = run(quick=True)
    assert set(results) == {"0 clients", "8 clients"}
    for column in results.values():
        for figure in ("drag p99 ms", "generate p50 ms (server)", "generate req/s (4 clients)", "RSS MiB"):
            assert math.isfinite(column[figure]) and column[figure] > 0, figure
    assert results["8 clients"]["viser KiB/s per client"] > 0  # the 8 clients really receive the scene
    assert "drag p99 ms" in capsys.readouterr().out
