"""The uvs hook specifications. Plugins implement them with `uvs_core.hookimpl`."""

from __future__ import annotations

from typing import Callable

import pluggy

hookspec = pluggy.HookspecMarker("uvs")
hookimpl = pluggy.HookimplMarker("uvs")


@hookspec
def uvs_register_stages(register: Callable[[type], None]) -> None:
    """Register stage classes (subclasses of the bases in uvs_core.stages) by calling register(cls)."""


@hookspec
def uvs_register_commands(register: Callable[..., None]) -> None:
    """Add CLI sub-commands: register(name, help, add_arguments, run) with run(args) -> exit code."""
