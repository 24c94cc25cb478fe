"""What `uvs plugins` shows: every plugin, its package, status and the stages it provides."""

from __future__ import annotations

from . import DISTRIBUTION
from .host import PluginHost


def plugin_rows(host: PluginHost) -> list[dict]:
    registry = host.registry  # building it runs the registration hooks and records their failures
    rows = []
    for info in sorted(host.plugins.values(), key=lambda p: (p.package != DISTRIBUTION, p.name)):
        stages = []
        for kind, name in info.stages:
            cls = registry.get(kind, name)
            stage: dict[str, str | bool] = {"kind": kind, "name": name, "class": f"{cls.__module__}.{cls.__qualname__}"}
            if getattr(cls, "calibrated", False):  # uses ground truth: a baseline, not an uncalibrated method
                stage["calibrated_baseline"] = True
            stages.append(stage)
        rows.append({"name": info.name, "package": info.package, "version": info.version,
                     "status": info.status, "error": info.error, "stages": stages})
    return rows
