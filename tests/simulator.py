"""Whether SAPIEN can render here, for tests that need the simulator: they are marked `sim` and
skipped, saying why, without it."""

import pytest

from uvs_core.errors import DependencyNotInstalled, DeviceError


def why_no_simulator() -> str | None:
    """None when SAPIEN imports and finds a render device; else the reason, as the plugin says it."""
    from uvs_plugins.sapien_sim import scene_setup
    try:
        scene_setup.pick_render_device(scene_setup.import_sapien(), "auto")
    except (DependencyNotInstalled, DeviceError) as exc:
        return str(exc)
    return None


NO_SIM = why_no_simulator()
needs_sim = pytest.mark.skipif(NO_SIM is not None, reason=f"no simulator: {NO_SIM}")
