"""Every Python block of python/README.md runs (in a scratch folder that sees scenes/)."""

import os
import pathlib
import re

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
BLOCKS = re.findall(r"```python\n(.*?)```", (REPO / "python" / "README.md").read_text(), re.S)


def test_readme_has_examples():
    assert len(BLOCKS) >= 3


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_readme_block_runs(index, tmp_path, monkeypatch):
    (tmp_path / "scenes").symlink_to(REPO / "scenes")
    monkeypatch.chdir(tmp_path)
    code = BLOCKS[index].replace("spp=64", "spp=4")
    exec(compile(code, f"README.md block {index + 1}", "exec"), {"__name__": "readme"})
