"""`uvs export`'s command line: --format has no default, so a run directory alone is a usage
error that names it (no guess between an MCAP file and a rosbag2 directory)."""

from __future__ import annotations

import pytest

from uvs_core.cli import main


def test_without_format_the_command_line_is_refused(tmp_path, capsys):
    (tmp_path / "steps.jsonl").write_text("")
    with pytest.raises(SystemExit) as caught:
        main(["export", str(tmp_path)])
    assert caught.value.code == 2
    assert "the following arguments are required: --format" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["steps.jsonl"]  # nothing written
