"""The installed package works from any working directory, whatever folders lie there.

The repository's folders install as ``wheelchair_twin.models``, ``.twin``,
``.identification`` and ``.pipeline``; a user's notebook folder with its own ``models/`` or
``pipeline/`` package (a common name) must not shadow them (issue 15 item 3).
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

HOSTILE = ("models", "pipeline", "twin", "identification")


@pytest.fixture
def hostile_dir(tmp_path):
    """A working directory with packages named like the repository's folders, each of
    which raises on import."""
    for name in HOSTILE:
        (tmp_path / name).mkdir()
        (tmp_path / name / "__init__.py").write_text(
            f"raise ImportError('the user\\'s own {name} package was imported')\n")
    return tmp_path


def _python(code: str, cwd) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "MUJOCO_GL")}
    return subprocess.run([sys.executable, "-c", code], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=300)


def test_the_api_runs_from_a_folder_with_models_and_pipeline_packages(hostile_dir):
    code = """
from wheelchair_twin.twin.scenario import load
from wheelchair_twin.pipeline.evaluation.run import run_scenario
from wheelchair_twin import models
sc = load("door-left")
res = run_scenario(sc.with_(time_limit=2.0), seed=0)
print(models.path("wheelchair", "wheelchair.xml").name, len(res.samples))
"""
    proc = _python(code, hostile_dir)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["wheelchair.xml", "20"]


def test_the_command_runs_as_a_module_from_such_a_folder(hostile_dir):
    proc = subprocess.run([sys.executable, "-m", "wheelchair_twin.pipeline.cli", "scenarios"],
                          cwd=hostile_dir, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "door-left" in proc.stdout
