"""No two modules of uvs_core and uvs_plugins need each other, directly or round a loop
(imports inside functions included): scripts/code_metrics.py finds them."""

import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parent.parent / "scripts" / "code_metrics.py"


def test_there_are_no_import_cycles():
    out = subprocess.run([sys.executable, str(SCRIPT)], capture_output=True, text=True, check=True).stdout
    assert "import cycles: 0\n" in out, out
