"""Every Python block of python/README.md runs (in a scratch folder that sees scenes/)."""

import os
import pathlib
import re

import pytest

import glint

REPO = pathlib.Path(__file__).resolve().parents[2]
BLOCKS = re.findall(r"```python\n(.*?)```", (REPO / "python" / "README.md").read_text(), re.S)


def test_readme_has_examples():
    assert len(BLOCKS) >= 3


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_readme_block_runs(index, tmp_path, monkeypatch):
    (tmp_path / "scenes").symlink_to(REPO / "scenes")
    monkeypatch.chdir(tmp_path)
    code = BLOCKS[index].replace("spp=64", "spp=4")
    try:
        exec(compile(code, f"README.md block {index + 1}", "exec"), {"__name__": "readme"})
    except glint.GpuUnavailableError as e:
        # The GPU example, on a machine where wgpu finds no adapter (lavapipe is one).
        pytest.skip(f"README block {index + 1} renders on the GPU and there is no adapter: {e}")


def test_quickstart_example_runs(tmp_path):
    import subprocess
    import sys

    script = REPO / "python" / "examples" / "quickstart.py"
    r = subprocess.run([sys.executable, str(script), str(tmp_path)], capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    for name in ("quickstart.png", "quickstart.exr", "showcase.png", "cbox.png"):
        assert (tmp_path / name).stat().st_size > 0, name
