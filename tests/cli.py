"""The `uvs` command in a subprocess of this interpreter, as a user's shell runs it: tests that
need a process of its own (an exit status, a signal, an environment variable read at start)."""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Mapping
from pathlib import Path

UVS = [sys.executable, "-m", "uvs_core.cli"]  # the installed `uvs` script may be another checkout's


def uvs(*args: str, cwd: str | Path | None = None, env: Mapping[str, str] | None = None,
        check: bool = False) -> subprocess.CompletedProcess[str]:
    """Run `uvs ARGS...` to its end; stdout and stderr captured as text."""
    return subprocess.run([*UVS, *args], capture_output=True, text=True, cwd=cwd, env=env, check=check)


def start_uvs(*args: str, cwd: str | Path | None = None) -> subprocess.Popen[str]:
    """Start `uvs ARGS...` and return at once (to signal it while it runs); stdout and stderr
    piped as text: read them with communicate()."""
    return subprocess.Popen([*UVS, *args], cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
