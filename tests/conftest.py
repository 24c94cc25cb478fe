import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))  # tests' own helper modules


@pytest.fixture(scope="session")
def installed_venv(tmp_path_factory):
    """uvs from a wheel of this checkout plus README's example plugin, in a fresh venv (built once)."""
    from installed_wheel import create_installed_venv
    return create_installed_venv(tmp_path_factory.mktemp("installed"))


@pytest.fixture(scope="session")
def fake_host():
    """A plugin host with the built-in stages and the test fakes of realtime_fakes (fake_arm, ...);
    one for the session: it holds only the registered stage classes."""
    import realtime_fakes

    from uvs_core.testing import builtin_host
    return builtin_host(realtime_fakes)
