"""Every registered plugin of every stage passes the conformance checks."""

from uvs_core.config.model import STAGE_BLOCKS
from uvs_core.testing import check_registry


def test_every_registered_stage_conforms(uvs_host):
    checked = check_registry(uvs_host)
    kinds = {entry.split(":")[0] for entry in checked}
    assert kinds == set(STAGE_BLOCKS), f"some stage has no plugin: {checked}"


def test_no_builtin_plugin_failed(uvs_host):
    _ = uvs_host.registry  # building it runs the registration hooks
    failed = {name: info.error for name, info in uvs_host.plugins.items() if info.status != "ok"}
    assert not failed
