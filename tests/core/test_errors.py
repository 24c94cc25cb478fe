"""README's exit-status table is uvs_core.errors.ExitCode, row for row."""

import re

from readme import README

from uvs_core.errors import (
    ConfigError,
    DependencyNotInstalled,
    DeviceError,
    ExitCode,
    PluginError,
    RunAborted,
    UvsError,
    exit_code_for,
)


def test_the_readme_table_lists_every_exit_code_and_nothing_else():
    text = README.read_text()
    table = text[text.index("Exit status of every `uvs` command"):]
    table = table[:table.index("\n\n", table.index("| status |"))]
    statuses = [int(code) for code in re.findall(r"^\| (\d+) \|", table, re.M)]
    assert statuses == sorted(code.value for code in ExitCode)


def test_each_error_kind_maps_to_its_row():
    assert exit_code_for(ConfigError.at("task", "bad")) == ExitCode.CONFIG
    assert exit_code_for(DependencyNotInstalled("pip install x")) == ExitCode.CONFIG
    assert exit_code_for(PluginError("bad plugin")) == ExitCode.CONFIG
    assert exit_code_for(UvsError("bad argument")) == ExitCode.CONFIG
    assert exit_code_for(DeviceError("serial port gone")) == ExitCode.STAGE_FAILED
    assert exit_code_for(RunAborted("features lost")) == ExitCode.ABORTED
    assert exit_code_for(RuntimeError("a plugin bug")) == ExitCode.STAGE_FAILED
    assert exit_code_for(KeyboardInterrupt()) == ExitCode.INTERRUPTED
