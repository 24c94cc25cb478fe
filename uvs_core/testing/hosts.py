"""Plugin hosts for tests: uvs's built-in plugins, nothing else installed, plus the plugins a
test brings (fake stages, a plugin under test)."""

from __future__ import annotations

import types

from ..host import PluginHost


def builtin_host(*plugins: object) -> PluginHost:
    """A PluginHost with only uvs's built-in plugins (external discovery blocked, nothing disabled
    by UVS_DISABLE_PLUGINS) and then each of `plugins` (a module or an object with hookimpls)
    registered under its own name: a module's last dotted part, else its class's name.

        host = builtin_host(kinematic_world)     # + fake_arm, fake_camera, fake_dots
    """
    host = PluginHost(discover="builtin", disabled=set())
    for plugin in plugins:
        host.register(plugin, plugin_name(plugin))
    return host


def plugin_name(plugin: object) -> str:
    if isinstance(plugin, types.ModuleType):
        return plugin.__name__.rpartition(".")[2]
    return type(plugin).__name__
