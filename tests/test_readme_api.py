"""The README's "Python API" section runs as written: its Python blocks, in order, in one
namespace, in an empty working directory (issue 15 item 2)."""

from __future__ import annotations

import contextlib
import io
import re

import pytest
from paths import REPO


def _section(title: str) -> str:
    text = (REPO / "README.md").read_text(encoding="utf-8")
    start = text.index(f"\n## {title}\n")
    end = text.find("\n## ", start + 1)
    return text[start:end if end > 0 else None]


def test_the_python_api_example_runs(tmp_path, monkeypatch):
    pytest.importorskip("gymnasium")  # the second block uses the `gym` extra
    blocks = re.findall(r"```python\n(.*?)```", _section("Python API"), re.S)
    assert len(blocks) == 2
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": "readme"}
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        for block in blocks:
            exec(compile(block, "README.md", "exec"), namespace)  # noqa: S102
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("mine: crossed True, collision False")
    assert lines[1].startswith("paper: crossed True, collision False")
    assert lines[2] == "gym: True ['ranges', 'returns', 'ticks', 'time', 'velocity']"
    from rosbags.highlevel import AnyReader

    with AnyReader([tmp_path / "door-middle.mcap"]) as reader:
        topics = {c.topic for c in reader.connections}
    assert {"/tf", "/tf_static", "/slam/pose", "/plan", "/scan"} <= topics
