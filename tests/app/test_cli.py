"""The command line: help that lists what can be run, where the token comes from, exposing viser,
where batch work runs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import typer
from click.testing import Result
from pydantic import ValidationError
from typer.testing import CliRunner

from app.cli import BENCHMARKS, TOKEN_ENV, app, read_token
from app.experiments.report import EXPERIMENTS
from app.settings import Settings
from tests.support.ray_head import free_port

runner = CliRunner()


def help_text(*command: str) -> str:
    result = runner.invoke(app, [*command, "--help"], env={"COLUMNS": "200", "NO_COLOR": "1"})
    assert result.exit_code == 0, result.output
    return result.output


def test_experiment_help_lists_every_experiment_one_per_line() -> None:
    lines = help_text("experiment").splitlines()
    for name in EXPERIMENTS:
        assert sum(line.strip().lstrip("•* ").split(":")[0] == name for line in lines) == 1, name


def test_bench_help_lists_every_benchmark_with_its_summary() -> None:
    text = help_text("bench")
    for name, summary in BENCHMARKS.items():
        assert f"{name}: {summary}" in text


def test_serve_help_says_where_the_token_comes_from() -> None:
    text = " ".join(help_text("serve").split())
    assert "--token-file" in text and TOKEN_ENV in text and "--expose-viser" in text
    assert "Deprecated" in text


def test_the_token_comes_from_a_file_the_environment_or_the_deprecated_flag(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    secret = tmp_path / "token"
    secret.write_text("s3cret-from-file\n")
    assert read_token(None, secret, {TOKEN_ENV: "from-env"}) == "s3cret-from-file"
    assert read_token(None, None, {TOKEN_ENV: "from-env"}) == "from-env"
    assert read_token(None, None, {}) is None
    assert capsys.readouterr().err == ""
    assert read_token("on-the-command-line", None, {}) == "on-the-command-line"
    assert "--token is deprecated" in capsys.readouterr().err
    with pytest.raises(typer.BadParameter, match="not both"):
        read_token("x", secret, {})
    (tmp_path / "empty").write_text("\n")
    with pytest.raises(typer.BadParameter, match=f"the token file {tmp_path / 'empty'} is empty"):
        read_token(None, tmp_path / "empty", {})
    with pytest.raises(typer.BadParameter, match="cannot read the token file"):
        read_token(None, tmp_path / "missing", {})


def test_a_viser_host_off_loopback_needs_the_opt_in(tmp_path: Path) -> None:
    with pytest.raises(ValidationError, match="--expose-viser"):
        Settings(viser_host="0.0.0.0", db=tmp_path / "s.db")
    assert Settings(viser_host="0.0.0.0", expose_viser=True, db=tmp_path / "s.db").expose_viser
    assert Settings(viser_host="0.0.0.0", viser_port=None, db=tmp_path / "s.db").viser_port is None
    result = runner.invoke(app, ["serve", "--viser-host", "0.0.0.0", "--db", str(tmp_path / "s.db")])
    assert result.exit_code == 2 and "--expose-viser" in result.output


def test_a_piped_benchmark_prints_whole_rows_and_writes_its_figures(tmp_path: Path) -> None:
    """Piped output (here: captured, no terminal, no COLUMNS) is not cut to 80 columns."""
    from app.bench.engine import QUICK, _rows

    out = tmp_path / "engine.json"
    result = runner.invoke(app, ["bench", "engine", "--quick", "--repeats", "3", "--out", str(out)], env={})
    assert result.exit_code == 0, result.output
    assert "…" not in result.output
    for header in ("ours (median, ms)", "peer/floor (median, ms)"):  # at 80 columns each wraps over 3 lines
        assert header in result.output
    for case in (row.case for row in _rows(QUICK)):  # each row whole on one line, verdict last
        steady, first = [line for line in result.output.splitlines() if line.strip().startswith(case + " ")]
        assert steady.rstrip().endswith(("yes", "no", "-")), steady
        assert first.rstrip().endswith(("x", "-")), first  # the first calls' table: ratio last
    report = json.loads(out.read_text())
    assert report["benchmark"] == "engine" and report["load"].startswith("load average")
    assert set(report["figures"]) >= {row.ours for row in _rows(QUICK)}
    assert set(report["figures"]) >= {f"first_call.{row.ours}" for row in _rows(QUICK)}
    assert all(isinstance(ms, float) and ms > 0 for ms in report["figures"].values())


def _said(result: Result) -> str:
    """The command's output with rich's wrapping and panel borders undone."""
    return " ".join(result.output.replace("│", " ").split())


def test_a_bad_backend_or_a_silent_ray_address_fails_before_the_run_by_name(tmp_path: Path) -> None:
    wide = {"COLUMNS": "200", "NO_COLOR": "1"}
    result = runner.invoke(app, ["experiment", "planner", "--quick", "--backend", "foo"], env=wide)
    assert result.exit_code == 2
    assert "unknown backend 'foo'; choose one of ['local', 'ray']" in _said(result)
    address = f"127.0.0.1:{free_port()}"
    command = ["experiment", "planner", "--quick", "--backend", "ray", "--ray-address", address]
    result = runner.invoke(app, [*command, "--out", str(tmp_path)], env=wide)
    assert result.exit_code == 2 and f"no Ray cluster answers at '{address}'" in _said(result)
    assert not (tmp_path / "results.json").exists()
    result = runner.invoke(app, ["bench", "engine", "--backend", "ray"], env=wide)
    assert result.exit_code == 2 and "--backend and --ray-address are for the sim benchmark" in _said(result)


def test_an_experiment_on_ray_at_the_environment_address_gives_the_local_results(
    tmp_path: Path, ray_address: str
) -> None:
    here, there = tmp_path / "here", tmp_path / "there"
    result = runner.invoke(app, ["experiment", "planner", "--quick", "--out", str(here)])
    assert result.exit_code == 0, result.output
    assert "batch work on local process pool" in result.output
    command = ["experiment", "planner", "--quick", "--backend", "ray", "--out", str(there)]
    result = runner.invoke(app, command, env={"RAY_ADDRESS": ray_address})
    assert result.exit_code == 0, result.output
    assert f"batch work on Ray at {ray_address} (2 CPUs)" in result.output
    local, on_ray = (json.loads((out / "results.json").read_text()) for out in (here, there))
    assert (local["rows"], local["data"]) == (on_ray["rows"], on_ray["data"])
    assert local["machine"]["batch"].startswith("local process pool")
    assert on_ray["machine"]["batch"] == f"Ray at {ray_address} (2 CPUs)"


@pytest.mark.parametrize(
    ("command", "message"),
    [
        (["serve", "--db", "mysql://host/studio"], "--db mysql://... is not supported"),
        (["export", "1", "--db", "postgresql://user:secret@host"], "names no database"),
    ],
)
def test_a_db_that_is_neither_a_file_nor_a_postgresql_url_is_refused_by_name(
    command: list[str], message: str
) -> None:
    result = runner.invoke(app, command, env={"COLUMNS": "200", "NO_COLOR": "1"})
    assert result.exit_code != 0
    output = " ".join(result.output.split())
    assert message in output and "postgresql://[USER[:PASSWORD]@]HOST" in output  # what is allowed
    assert "secret" not in output
