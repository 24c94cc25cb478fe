"""docs/plugins.md's test file for the README's example plugin, run as a plugin author runs it:
its own pytest, in its own folder, beside the module, with uvs's fixtures from the installed
pytest plugin (no conftest.py)."""

import re
import subprocess
import sys

from checkout import ROOT
from readme import readme_block


def docs_block(marker: str) -> str:
    text = (ROOT / "docs" / "plugins.md").read_text()
    found = re.search(rf"<!-- {re.escape(marker)} -->\s*```\w*\n(.*?)```", text, re.S)
    assert found, f"docs/plugins.md has no code block after <!-- {marker} -->"
    return found.group(1)


def test_the_documented_plugin_tests_pass_in_the_plugins_own_pytest(tmp_path):
    (tmp_path / "uvs_broyden_example.py").write_text(readme_block("example-plugin-module"))
    (tmp_path / "test_broyden_example.py").write_text(docs_block("example-plugin-test"))
    result = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--rootdir", str(tmp_path),
                             "test_broyden_example.py"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "4 passed" in result.stdout, result.stdout
