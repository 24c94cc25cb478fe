import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))  # tests' own helper modules


@pytest.fixture(scope="session")
def installed_venv(tmp_path_factory):
    """uvs from a wheel of this checkout plus README's example plugin, in a fresh venv (built once)."""
    from installed_wheel import create_installed_venv
    return create_installed_venv(tmp_path_factory.mktemp("installed"))
