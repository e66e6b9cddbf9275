"""The studio benchmark's quick run: it serves the real studio, and its figures relate as they must."""

from __future__ import annotations

import math
import re

import pytest

from app.bench.studio import run

NUMBER = r"(?:\d+(?:\.\d*)?(?:e[+-]?\d+)?|nan)"


def test_quick_studio_benchmark_figures_are_consistent(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("COLUMNS", "200")  # a wide console: every row stays on one line
    results = run(quick=True)
    out = capsys.readouterr().out
    assert set(results) == {"0 clients", "8 clients"}
    for column in results.values():
        for figure, value in column.items():
            if figure != "viser KiB/s per client":
                assert math.isfinite(value) and value > 0, figure
        # the server's time is part of each call the client observes, so its median is no larger
        assert column["generate p50 ms (server)"] <= column["generate p50 ms (client, loopback)"]
    assert results["8 clients"]["viser KiB/s per client"] > 0  # the 8 clients really receive the scene
    assert math.isnan(results["0 clients"]["viser KiB/s per client"])
    for figure in results["0 clients"]:
        match = re.search(rf"^\s*{re.escape(figure)}\s+({NUMBER})\s+({NUMBER})\s", out, flags=re.MULTILINE)
        assert match, f"row {figure!r} missing or malformed in\n{out}"
        for printed, column in zip(match.groups(), results.values(), strict=True):
            value = column[figure]
            assert (
                (printed == "nan") if math.isnan(value) else float(printed) == pytest.approx(value, rel=6e-3)
            )
