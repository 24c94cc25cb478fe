"""The plugin host: typed registry, duplicate names, broken and disabled plugins."""

import json
import types

import pytest
from cli import uvs

from uvs_core import hookimpl
from uvs_core.errors import PluginError
from uvs_core.host import PluginHost
from uvs_plugins.estimators import KalmanJacobian


def plugin_module(name, *classes, fail=False):
    module = types.ModuleType(name)

    @hookimpl
    def uvs_register_stages(register):
        if fail:
            raise RuntimeError("boom")
        for cls in classes:
            register(cls)

    module.uvs_register_stages = uvs_register_stages
    return module


class OtherKalman(KalmanJacobian):
    """Same name as the built-in: must clash."""


def test_builtins_are_registered_by_kind_and_name(uvs_host):
    registry = uvs_host.registry
    assert registry.get("estimator", "kalman") is KalmanJacobian
    assert "proportional" in registry.names("controller")
    with pytest.raises(KeyError, match="did you mean 'kalman'"):
        registry.get("estimator", "kalmn")


def test_duplicate_name_names_both_providers(uvs_host):
    uvs_host.register(plugin_module("mine", OtherKalman), name="my_plugin", package="my-dist")
    with pytest.raises(PluginError) as caught:
        _ = uvs_host.registry  # building it runs the hooks
    assert "'kalman'" in str(caught.value) and "'kalman'" in str(caught.value)
    assert "by plugin 'estimators'" in str(caught.value) and "by plugin 'my_plugin'" in str(caught.value)


def test_registering_a_non_stage_is_an_error(bare_uvs_host):
    bare_uvs_host.register(plugin_module("bad", dict), name="bad")
    with pytest.raises(PluginError, match="not a stage class"):
        _ = bare_uvs_host.registry  # building it runs the hooks


def test_failing_plugin_is_reported_and_others_still_work(uvs_host):
    uvs_host.register(plugin_module("broken", fail=True), name="broken")
    assert uvs_host.registry.get("estimator", "kalman") is KalmanJacobian
    assert uvs_host.plugins["broken"].status == "failed"
    assert "boom" in uvs_host.plugins["broken"].error


def test_builtin_host_adds_each_plugin_under_its_own_name_even_where_the_environment_disables(monkeypatch):
    from uvs_core.testing import builtin_host, kinematic_world

    class ExtraKalman(KalmanJacobian):
        name = "extra_kalman"

    class Extra:
        @hookimpl
        def uvs_register_stages(self, register):
            register(ExtraKalman)

    monkeypatch.setenv("UVS_DISABLE_PLUGINS", "estimators,kinematic_world")
    host = builtin_host(kinematic_world, plugin_module("uvs_plugins.testing_extra"), Extra())
    assert {"estimators", "kinematic_world", "testing_extra", "Extra"} <= set(host.plugins)
    assert all(info.status == "ok" for info in host.plugins.values())
    assert host.registry.get("arm", "fake_arm") is kinematic_world.FakeArm
    assert host.plugins["Extra"].stages == [("estimator", "extra_kalman")]
    assert "sapien_arm" in host.registry.names("arm")  # the built-ins are there too


def test_disabled_plugins_are_not_loaded():
    host = PluginHost(discover="builtin", disabled={"estimators"})
    assert host.plugins["estimators"].status == "disabled"
    assert "kalman" not in host.registry.names("estimator")
    assert "proportional" in host.registry.names("controller")


def test_disable_by_environment_variable_shows_in_uvs_plugins():
    out = uvs("plugins", env={"UVS_DISABLE_PLUGINS": "estimators, proportional", "PATH": ""}, check=True).stdout
    assert any(line.startswith("estimators") and "disabled" in line for line in out.splitlines())
    assert any(line.startswith("proportional") and "disabled" in line for line in out.splitlines())


def test_uvs_plugins_lists_each_builtin_plugin_with_its_stages_as_text_and_json(capsys):
    from uvs_core.cli import main as uvs_main
    assert uvs_main(["plugins"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert any(line.startswith("estimators") and "estimator:kalman" in line and " ok " in line for line in lines)
    assert any("estimator:oracle (calibrated baseline, simulation only)" in line for line in lines)
    assert uvs_main(["plugins", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    stages = {(s["kind"], s["name"]) for row in rows for s in row["stages"]}
    assert {("estimator", "kalman"), ("controller", "proportional"), ("features", "white_blobs"),
            ("arm", "sapien_arm"), ("arm", "serial_arm"), ("camera", "opencv_camera")} <= stages
