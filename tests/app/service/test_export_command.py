"""``vmp-studio export``: the CLI writes what the export route sends, from the SQLite store."""

from __future__ import annotations

import io

import numpy as np
from mcap.reader import make_reader
from typer.testing import CliRunner

from app.cli import app
from app.seed import EXAMPLES
from app.service.events import Events
from app.service.exports import Exports
from app.service.skills import Skills
from app.store import Store


def test_export_writes_the_file_and_prints_the_ik_report(tmp_path, monkeypatch):
    db = tmp_path / "s.db"
    store = Store(db)
    skills = Skills(store, Events())
    skill = skills.create("reach to the gap", {"kind": "taskspace", "n_kernels": 20}, scene="reach").id
    with np.load(EXAMPLES) as data:
        skills.add_demonstrations(skill, [("reach", data["reach_times"][0], data["reach_poses"][0])])
    skills.fit(skill)
    path = skills.create("path", {"kind": "position", "n_dims": 2}).id
    expected = Exports(skills).export(skill, "joints-npz", 25.0)
    store.close()

    out = tmp_path / "reach.npz"
    command = [
        "export",
        str(skill),
        "--format",
        "joints-npz",
        "--rate",
        "25",
        "--out",
        str(out),
        "--db",
        str(db),
    ]
    result = CliRunner().invoke(app, command)
    assert result.exit_code == 0, result.output
    assert f"wrote {out}" in result.output
    assert f"IK within tolerance: {expected.report.summary()}" in result.output
    assert out.read_bytes() == expected.file.content

    monkeypatch.chdir(tmp_path)  # without --out the file is written here, under its own name
    result = CliRunner().invoke(app, ["export", str(skill), "--format", "mcap", "--db", str(db)])
    assert result.exit_code == 0, result.output
    written = tmp_path / "reach_to_the_gap.mcap"
    assert "wrote reach_to_the_gap.mcap" in result.output
    summary = make_reader(io.BytesIO(written.read_bytes())).get_summary()
    assert summary is not None and {c.topic for c in summary.channels.values()} >= {"/skill/joint_trajectory"}

    result = CliRunner().invoke(app, ["export", str(skill), "--rate", "0", "--db", str(db)])
    assert result.exit_code == 2 and "rate must be a number in (0, 1000] Hz, got 0.0" in result.output
    result = CliRunner().invoke(app, ["export", "99", "--db", str(db)])
    assert result.exit_code == 2 and "no skill with id 99" in result.output
    result = CliRunner().invoke(app, ["export", str(path), "--format", "joints-csv", "--db", str(db)])
    assert result.exit_code == 1 and "cannot export: skill 'path' is a position skill" in result.output
