"""docs/reference/cli.md is what scripts/cli_reference.py makes from the parsers of today's code:
a help text, default or argument changed without regenerating the page fails here. The page is
built in this process (not by running the script), so the mutation runs see which argument
definitions it reads."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def load_script():
    spec = importlib.util.spec_from_file_location("cli_reference", ROOT / "scripts" / "cli_reference.py")
    module = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
    sys.modules.setdefault("cli_reference", module)
    spec.loader.exec_module(module)  # type: ignore[union-attr]
    return module


def test_the_committed_cli_reference_is_what_the_script_makes():
    script = load_script()
    assert script.PAGE.read_text() == script.page(), "run .venv/bin/python scripts/cli_reference.py and commit it"


def test_every_command_and_option_is_on_the_page():
    import argparse

    from uvs_core.cli import build_parser
    from uvs_core.host import PluginHost
    text = (ROOT / "docs" / "reference" / "cli.md").read_text()
    commands = next(a for a in build_parser(PluginHost())._actions if isinstance(a, argparse._SubParsersAction))
    for name, parser in commands.choices.items():
        assert f"## uvs {name}\n" in text
        for action in parser._actions:
            if isinstance(action, argparse._HelpAction):  # -h, --help: every command has it
                continue
            for option in action.option_strings:
                assert f"`{option}" in text, (name, option)
