"""pytest fixtures shipped with uvs (registered through the pytest11 entry point)."""

from __future__ import annotations

import pytest


@pytest.fixture
def uvs_host():
    """A PluginHost with only uvs's built-in plugins: external discovery blocked, so tests do not
    depend on whatever else is installed."""
    from uvs_core.host import PluginHost
    return PluginHost(discover="builtin", disabled=set())


@pytest.fixture
def bare_uvs_host():
    """A PluginHost with no plugins at all; register your own with host.register(module, name)."""
    from uvs_core.host import PluginHost
    return PluginHost(discover="none", disabled=set())
