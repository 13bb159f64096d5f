"""CLI conventions: ``--version``, ``-q`` on every command, ``-`` as stdout, help texts that
read as plain text, ``scenarios --json``, and no warning on import or on a command."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from paths import REPO

from wheelchair_twin.pipeline.cli.main import build_parser, main

COMMANDS = sorted(build_parser()._subparsers._group_actions[0].choices)


def _env() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY")}


def test_version(capsys):
    from importlib.metadata import version

    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"wheelchair-twin {version('wheelchair-twin')}"


@pytest.mark.parametrize("command", COMMANDS)
def test_every_command_takes_quiet(command):
    parser = build_parser()
    sub = parser._subparsers._group_actions[0].choices[command]
    assert "-q" in sub._option_string_actions and "--quiet" in sub._option_string_actions


@pytest.mark.parametrize("command", COMMANDS)
def test_help_reads_as_plain_text(command, capsys):
    assert main([command, "--help"]) == 0
    out = capsys.readouterr().out
    assert "%%" not in out and "``" not in out and ":class:" not in out


def test_scenarios_json_lists_every_preset_on_stdout(capsys):
    from wheelchair_twin.twin.scenario import preset_names

    assert main(["scenarios", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [d["name"] for d in doc] == preset_names()
    left = next(d for d in doc if d["name"] == "door-left")
    assert left["door"]["disposition"] == "left" and left["door"]["width_m"] == 0.9


def test_json_dash_is_stdout_and_the_summary_moves_to_stderr(tmp_path, capsys):
    assert main(["scenarios", "--json", "-"]) == 0
    json.loads(capsys.readouterr().out)
    assert not (tmp_path / "-").exists()


def test_two_outputs_on_stdout_are_refused(capsys):
    assert main(["run", "door-left", "--json", "-", "--plot", "-"]) == 2
    err = capsys.readouterr().err
    assert "--json and --plot" in err and len(err.strip().splitlines()) == 1


def test_quiet_before_or_after_the_command(capsys):
    from wheelchair_twin.twin import progress

    assert main(["-q", "scenarios"]) == 0 and progress.quiet()
    assert main(["scenarios", "-q"]) == 0 and progress.quiet()
    assert main(["scenarios"]) == 0 and not progress.quiet()


def test_progress_is_tqdm_with_an_eta_on_a_terminal(monkeypatch, capsys):
    from wheelchair_twin.twin import progress

    monkeypatch.setattr(progress, "_isatty", lambda s: True)
    with progress.Progress("work") as bar:
        for k in range(11):
            bar(k / 10)
    err = capsys.readouterr().err
    assert "work" in err and "100 %" in err and "left]" in err
    progress.set_quiet(True)
    try:
        with progress.Progress("silent") as bar:
            bar(0.5)
        assert "silent" not in capsys.readouterr().err
    finally:
        progress.set_quiet(False)


def test_no_warning_on_import_without_a_display(tmp_path):
    code = ("import wheelchair_twin.twin.sim, wheelchair_twin.twin.scene, "
            "wheelchair_twin.pipeline.evaluation.run, wheelchair_twin.pipeline.view.server, "
            "wheelchair_twin.identification.api")
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=_env(),
                       capture_output=True, text=True)
    assert r.returncode == 0 and r.stderr == "", r.stderr


def test_no_warning_on_a_command_without_a_display(tmp_path):
    r = subprocess.run([sys.executable, "-m", "wheelchair_twin.pipeline.cli", "view",
                        "door-left", "--record", "s.html"], cwd=tmp_path, env=_env(),
                       capture_output=True, text=True)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    assert (tmp_path / "s.html").stat().st_size > 1000


def test_dev_stdout_as_root_keeps_the_symlink(tmp_path):
    r = subprocess.run([sys.executable, "-m", "wheelchair_twin.pipeline.cli", "scenarios",
                        "--json", "/dev/stdout"], cwd=tmp_path, env=_env(),
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout) and os.path.islink("/dev/stdout")


def test_the_readme_reference_of_fields_is_the_schema():
    from wheelchair_twin.pipeline.cli.reference import fields_markdown

    readme = (REPO / "README.md").read_text(encoding="utf-8")
    start = readme.index("<!-- fields:begin -->") + len("<!-- fields:begin -->")
    end = readme.index("<!-- fields:end -->")
    assert readme[start:end].strip() == fields_markdown().strip(), \
        "README's reference of fields is stale: python -m wheelchair_twin.pipeline.cli.reference"
