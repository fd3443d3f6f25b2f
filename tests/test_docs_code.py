"""The Python code blocks in README.md and docs/*.md run as written.

The blocks of one file run in order in one namespace (a later block may use an earlier
one's names), in an empty working folder."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FILES = sorted([ROOT / "README.md", *(ROOT / "docs").glob("*.md")])
#: Files whose examples run whole pipelines (trim, ROM, synthesis, simulations): slow.
SLOW = {"control.md", "flight.md", "gla.md", "rom.md"}


def python_blocks(path: Path) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", path.read_text(), flags=re.S | re.M)


WITH_CODE = [f for f in FILES if python_blocks(f)]


def test_the_docs_have_python_examples():
    assert {f.name for f in WITH_CODE} >= {"control.md", "gla.md", "rom.md", "flight.md",
                                           "model-format.md"}


@pytest.mark.parametrize("path", [pytest.param(f, marks=pytest.mark.slow) if f.name in SLOW
                                  else f for f in WITH_CODE], ids=lambda f: f.name)
def test_code_blocks_run(path, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": "__docs__"}
    for k, block in enumerate(python_blocks(path)):
        exec(compile(block, f"{path.name}[block {k}]", "exec"), namespace)
