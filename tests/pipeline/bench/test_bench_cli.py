"""``wheelchair-twin bench`` through the command line: every section runs inside the
command's staged outputs (twin.atomic), and those that write scratch files and read them
back (the recording of ``view``, the bag of ``log``) must still find them."""

from __future__ import annotations

import json

import pytest

from wheelchair_twin.pipeline.cli.main import main


@pytest.mark.slow
@pytest.mark.parametrize("section, key", [("view", "record_html_mb_per_30s"),
                                          ("log", "log_mb_per_30s")])
def test_sections_that_write_scratch_files_run_from_the_command(tmp_path, capsys, section,
                                                                 key):
    out = tmp_path / "bench.json"
    assert main(["bench", "--only", section, "--json", str(out), "-q"]) == 0
    doc = json.loads(out.read_text())
    assert doc[key] > 0.0
    assert key in capsys.readouterr().out
