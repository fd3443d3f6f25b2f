"""Every row of the bad-input table in docs/bad-input.md, run as written: exit code, one
clean error line naming the problem, no traceback, nothing written."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from casgla import cli

DOC = Path(__file__).resolve().parents[1] / "docs" / "bad-input.md"
MODELS = Path(__file__).resolve().parents[1] / "models"

BEAM = """\
name = "beam"
description = "2 m cantilever without aerodynamic strips"
[boundary]
type = "clamped"
node = [0.0, 0.0, 0.0]
[[beams]]
name = "wing"
up = [0.0, 0.0, 1.0]
segments = [{ start = [0.0, 0.0, 0.0], end = [0.0, 2.0, 0.0], elements = 6 }]
EA = 1.0e9
GA2 = 1.0e9
GA3 = 1.0e9
GJ = 1.0e3
EI2 = 1.0e3
EI3 = 1.0e4
mass = 1.0
I1 = 1.0e-2
I2 = 1.0e-5
I3 = 1.0e-5
"""


def table_rows() -> list[tuple[str, int, str]]:
    """(command line, exit code, message fragment) of each row of the table."""
    rows = []
    for line in DOC.read_text().splitlines():
        m = re.fullmatch(r"\|\s*`(casgla[^`]*)`\s*\|\s*(\d+)\s*\|\s*`([^`]*)`\s*\|", line.strip())
        if m:
            rows.append((m.group(1), int(m.group(2)), m.group(3)))
    return rows


ROWS = table_rows()


def test_the_table_has_at_least_30_rows_and_no_malformed_one():
    body = [ln for ln in DOC.read_text().splitlines() if ln.startswith("| `casgla")]
    assert len(ROWS) == len(body) >= 30


@pytest.fixture
def folder(tmp_path, monkeypatch):
    (tmp_path / "wing.toml").write_text((MODELS / "patil_wing.toml").read_text().replace(
        "elements = 48", "elements = 6"))
    (tmp_path / "beam.toml").write_text(BEAM)
    (tmp_path / "bad.toml").write_text(BEAM.replace("EI2 = 1.0e3", "EI2 = -1.0"))
    (tmp_path / "exists.json").write_text("{}")
    (tmp_path / "exists").mkdir()
    (tmp_path / "file").write_text("")
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.mark.parametrize(("command", "code", "message"), ROWS, ids=[r[0] for r in ROWS])
def test_bad_input_row(folder, capsys, command, code, message):
    before = sorted(p.name for p in folder.iterdir())
    got = cli.main(shlex.split(command)[1:])
    out = capsys.readouterr()
    assert got == code, out.err
    assert message in out.err
    assert "Traceback" not in out.err + out.out
    errors = [ln for ln in out.err.splitlines() if ": error: " in ln]
    assert len(errors) == 1 and errors[0].startswith("casgla")
    # nothing written, nothing left behind (no temporary folders either)
    assert sorted(p.name for p in folder.iterdir()) == before
    assert (folder / "exists.json").read_text() == "{}"
