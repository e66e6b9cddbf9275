"""``vmp-studio import-demos``: the CLI reads files as the upload route does (one decoding module)."""

from __future__ import annotations

import io

import numpy as np
from typer.testing import CliRunner

from app.cli import app
from app.service.events import Events
from app.service.skills import Skills
from app.store import Store


def test_import_demos_adds_a_files_demonstrations_and_refuses_a_bad_one(tmp_path):
    db = tmp_path / "s.db"
    store = Store(db)
    skill = Skills(store, Events()).create("path", {"kind": "position", "n_dims": 2}).id
    store.close()
    t = np.linspace(0.0, 1.0, 30)
    buffer = io.BytesIO()
    np.savez(buffer, times=t, values=np.column_stack([t, t**2]))
    good = tmp_path / "reach.npz"
    good.write_bytes(buffer.getvalue())
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x,y\n0,0,0\n0,1,1\n")  # times do not increase

    result = CliRunner().invoke(app, ["import-demos", str(skill), str(good), "--db", str(db)])
    assert result.exit_code == 0, result.output
    assert "'reach': 30 samples, 1 s" in result.output
    result = CliRunner().invoke(app, ["import-demos", str(skill), str(bad), "--db", str(db)])
    assert result.exit_code == 2 and "times must increase strictly" in result.output
    store = Store(db)
    try:
        (demo,) = Skills(store, Events()).demonstrations(skill)
        assert (demo.name, demo.n_steps) == ("reach", 30)
    finally:
        store.close()
