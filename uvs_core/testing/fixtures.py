"""pytest fixtures shipped with uvs (registered through the pytest11 entry point)."""

from __future__ import annotations

import pytest


@pytest.fixture
def uvs_host():
    """A PluginHost with only uvs's built-in plugins: external discovery blocked, so tests do not
    depend on whatever else is installed. Add fakes with host.register(module, name), or build
    such a host in one call with uvs_core.testing.builtin_host(module, ...)."""
    from uvs_core.testing.hosts import builtin_host
    return builtin_host()


@pytest.fixture
def bare_uvs_host():
    """A PluginHost with no plugins at all; register your own with host.register(module, name)."""
    from uvs_core.host import PluginHost
    return PluginHost(discover="none", disabled=set())
