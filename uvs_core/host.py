"""The plugin host: one pluggy PluginManager for the `uvs` entry-point group, and the typed
registry of stage classes that the plugins' hooks fill.

Built-in plugins are declared under the same entry-point group as third-party ones (see
pyproject.toml), so both are discovered and registered the same way.
"""

from __future__ import annotations

import difflib
import os
import traceback
from dataclasses import dataclass, field
from importlib import metadata
from typing import Literal

import pluggy

from . import DISTRIBUTION, hookspecs
from .errors import PluginError
from .stages import STAGE_BASES, Stage

ENTRY_POINT_GROUP = "uvs"
DISABLE_ENV = "UVS_DISABLE_PLUGINS"


@dataclass
class PluginInfo:
    """One plugin (an entry point or an object registered directly) and what became of it."""

    name: str
    package: str
    version: str
    status: Literal["ok", "failed", "disabled"] = "ok"
    error: str | None = None
    traceback: str | None = None
    stages: list[tuple[str, str]] = field(default_factory=list)  # (kind, name)


@dataclass(frozen=True)
class RegisteredStage:
    cls: type[Stage]
    plugin: str


class StageRegistry:
    """Stage classes by kind ("arm", "camera", ...) and name."""

    def __init__(self):
        self._by_kind: dict[str, dict[str, RegisteredStage]] = {kind: {} for kind in STAGE_BASES}

    def add(self, cls: type, plugin: str) -> None:
        kind = stage_kind_of(cls)
        name = getattr(cls, "name", None)
        if not isinstance(name, str) or not name.isidentifier():
            raise PluginError(f"plugin {plugin!r}: {cls.__qualname__} needs a class attribute `name` "
                              f"that is an identifier, got {name!r}")
        existing = self._by_kind[kind].get(name)
        if existing is not None and existing.cls is not cls:
            raise PluginError(f"{kind} stage name {name!r} is provided twice: by plugin {existing.plugin!r} "
                              f"({existing.cls.__module__}.{existing.cls.__qualname__}) and by plugin {plugin!r} "
                              f"({cls.__module__}.{cls.__qualname__}); disable one with {DISABLE_ENV}")
        self._by_kind[kind][name] = RegisteredStage(cls, plugin)

    def names(self, kind: str) -> list[str]:
        return sorted(self._by_kind[kind])

    def get(self, kind: str, name: str) -> type[Stage]:
        try:
            return self._by_kind[kind][name].cls
        except KeyError:
            raise KeyError(unknown_name_message(kind, name, self.names(kind))) from None

    def all(self) -> list[tuple[str, str, RegisteredStage]]:
        return [(kind, name, reg) for kind, regs in self._by_kind.items() for name, reg in sorted(regs.items())]


def stage_kind_of(cls: type) -> str:
    for kind, base in STAGE_BASES.items():
        if isinstance(cls, type) and issubclass(cls, base):
            return kind
    raise PluginError(f"{cls!r} is not a stage class: subclass one of "
                      + ", ".join(base.__name__ for base in STAGE_BASES.values()))


def unknown_name_message(kind: str, name: str, installed: list[str]) -> str:
    message = f"unknown {kind} type {name!r}; installed: {', '.join(installed) or 'none'}"
    close = difflib.get_close_matches(name, installed, n=1)
    return message + (f"; did you mean {close[0]!r}?" if close else "")


def disabled_from_env() -> set[str]:
    return {name.strip() for name in os.environ.get(DISABLE_ENV, "").split(",") if name.strip()}


class PluginHost:
    """Loads plugins and builds the stage registry.

    discover: "all" loads every entry point of the `uvs` group, "builtin" only those of the uvs
    distribution itself (what the testing fixture uses), "none" nothing (register by hand).
    """

    def __init__(self, discover: Literal["all", "builtin", "none"] = "all", disabled: set[str] | None = None):
        self.pm = pluggy.PluginManager(ENTRY_POINT_GROUP)
        self.pm.add_hookspecs(hookspecs)
        self.disabled = disabled_from_env() if disabled is None else set(disabled)
        self.plugins: dict[str, PluginInfo] = {}
        self._registry: StageRegistry | None = None
        if discover != "none":
            self._load_entry_points(builtin_only=(discover == "builtin"))

    def _load_entry_points(self, builtin_only: bool) -> None:
        for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
            package = ep.dist.name if ep.dist else "?"
            if builtin_only and package != DISTRIBUTION:
                continue
            info = PluginInfo(ep.name, package, ep.dist.version if ep.dist else "?")
            self.plugins[ep.name] = info
            if ep.name in self.disabled:
                info.status = "disabled"
                self.pm.set_blocked(ep.name)
                continue
            try:
                module = ep.load()
                self.pm.register(module, name=ep.name)
            except Exception as exc:  # a broken plugin must not break pipelines that don't use it
                info.status, info.error = "failed", f"{type(exc).__name__}: {exc}"
                info.traceback = traceback.format_exc()

    def register(self, plugin: object, name: str, package: str = "(in-process)", version: str = "") -> None:
        """Register a plugin object (module or instance with hookimpls) directly."""
        if name in self.disabled:
            self.plugins[name] = PluginInfo(name, package, version, status="disabled")
            return
        self.pm.register(plugin, name=name)
        self.plugins[name] = PluginInfo(name, package, version)
        self._registry = None

    @property
    def registry(self) -> StageRegistry:
        if self._registry is None:
            self._registry = self._build_registry()
        return self._registry

    def _build_registry(self) -> StageRegistry:
        registry = StageRegistry()
        for impl in self.pm.hook.uvs_register_stages.get_hookimpls():
            info = self.plugins.setdefault(impl.plugin_name, PluginInfo(impl.plugin_name, "?", "?"))
            info.stages = []

            def register(cls, _plugin=impl.plugin_name, _info=info):
                registry.add(cls, _plugin)
                _info.stages.append((stage_kind_of(cls), cls.name))

            try:
                impl.function(register=register)
            except PluginError:
                raise
            except Exception as exc:
                info.status, info.error = "failed", f"uvs_register_stages raised {type(exc).__name__}: {exc}"
        return registry

    def commands(self) -> list[tuple[str, str, object, object]]:
        """CLI sub-commands contributed by plugins: (name, help, add_arguments, run)."""
        found: list[tuple[str, str, object, object]] = []
        for impl in self.pm.hook.uvs_register_commands.get_hookimpls():
            try:
                impl.function(register=lambda name, help, add_arguments, run:
                              found.append((name, help, add_arguments, run)))
            except Exception as exc:
                info = self.plugins.get(impl.plugin_name)
                if info:
                    info.status, info.error = "failed", f"uvs_register_commands raised {type(exc).__name__}: {exc}"
        return found

    def failure_for(self, kind: str, name: str) -> str | None:
        """For an unknown stage `name`: a hint about plugins that failed or are disabled."""
        broken = [p for p in self.plugins.values() if p.status != "ok"]
        likely = [p for p in broken if p.name == name or difflib.get_close_matches(name, [p.name], n=1)]
        if likely:
            return "; ".join(f"plugin {p.name!r} ({p.package}) is {p.status}" + (f": {p.error}" if p.error else "")
                             for p in likely)
        if broken:
            return f"{len(broken)} plugin(s) failed to load or are disabled: see `uvs plugins`"
        return None
