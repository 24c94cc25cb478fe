"""The code is ruff-clean and pyright-clean (basic mode, uvs_core/ and plugins/), with the settings
in pyproject.toml. Both tools are in the `dev` extra that `scripts/install.sh --test` installs."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def tool(name: str) -> str:
    path = shutil.which(name, path=str(Path(sys.executable).parent)) or shutil.which(name)
    if path is None:
        pytest.skip(f"{name} is not installed (it is in the dev extra: pip install -e '.[dev]')")
    return path


def test_ruff_check_is_clean():
    result = subprocess.run([tool("ruff"), "check", "--no-cache", "."], cwd=ROOT, capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_pyright_finds_no_errors():
    # --pythonpath: the interpreter whose packages (numpy, pydantic, sapien, ...) the code imports.
    result = subprocess.run([tool("pyright"), "--pythonpath", sys.executable], cwd=ROOT, capture_output=True,
                            text=True, timeout=600)
    summary = result.stdout.strip().splitlines()[-1] if result.stdout.strip() else ""
    assert result.returncode == 0 and summary.startswith("0 errors"), result.stdout + result.stderr
