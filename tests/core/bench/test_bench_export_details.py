"""Details of the numbers' paths a reader relies on: the MCAP header names its ROS 2 profile and
writer, the export asks for mcap only when it writes one, the agreement's trials keep no run
directory whatever the suite keeps, its CPU seconds are a trial's own, a speed-up needs both
worlds' times."""

from __future__ import annotations

import pytest

pytest.importorskip("rosbags", reason="the `export` extra (rosbags, mcap) is not installed")
pytest.importorskip("mcap", reason="the `export` extra (rosbags, mcap) is not installed")

from checkout import ROOT  # noqa: E402

from uvs_core.bench import agreement  # noqa: E402
from uvs_core.export import command as export_command  # noqa: E402
from uvs_core.export.messages import Message  # noqa: E402
from uvs_core.export.writers import write_mcap  # noqa: E402


def test_the_mcap_header_and_schemas_are_ros2s(tmp_path):
    from mcap.reader import make_reader
    from rosbags.typesys import Stores, get_typestore
    typestore = get_typestore(Stores.ROS2_JAZZY)
    message = typestore.types["std_msgs/msg/Float64"](data=1.5)
    path = tmp_path / "one.mcap"
    assert write_mcap(path, [Message("/uvs/error_px", 5, message), Message("/uvs/error_px", 6, message)],
                      typestore) == 2
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        header, summary = reader.get_header(), reader.get_summary()
    assert (header.profile, header.library) == ("ros2", "uvs")
    schema, = summary.schemas.values()
    assert (schema.name, schema.encoding) == ("std_msgs/msg/Float64", "ros2msg")
    assert schema.data.decode() == typestore.generate_msgdef("std_msgs/msg/Float64", ros_version=2)[0]
    channel, = summary.channels.values()
    assert (channel.topic, channel.message_encoding) == ("/uvs/error_px", "cdr")


@pytest.mark.parametrize("fmt, needed", [("mcap", ["rosbags", "mcap"]), ("rosbag2", ["rosbags"])])
def test_the_export_asks_for_mcap_only_to_write_one(tmp_path, monkeypatch, fmt, needed):
    asked = []
    monkeypatch.setattr(export_command, "require", asked.append)
    with pytest.raises(Exception, match="not a run directory"):
        export_command.export_run(tmp_path, fmt, tmp_path / "out")
    assert asked == needed


def test_the_agreements_trials_keep_no_run_directory_whatever_the_suite_keeps(uvs_host, tmp_path):
    suite = tmp_path / "suite.yaml"
    suite.write_text((ROOT / "benchmarks" / "suites" / "agreement.yaml").read_text()
                     .replace("pipeline: ../../examples/", f"pipeline: {ROOT}/examples/")
                     .replace("keep_runs: none", "keep_runs: all")
                     .replace("    pipeline: ../../examples/", f"    pipeline: {ROOT}/examples/"))
    trials = agreement.world_trials(suite, uvs_host, "projected", 1, ["fast"], tmp_path)
    assert [t.keep_run for t in trials] == ["none"]


def test_a_trials_cpu_seconds_are_its_own(uvs_host, tmp_path, monkeypatch):
    suite = ROOT / "benchmarks" / "suites" / "agreement.yaml"
    clock = iter([100.0, 100.25, 200.0, 200.5])
    monkeypatch.setattr(agreement.time, "process_time", lambda: next(clock))
    monkeypatch.setattr(agreement, "run_trial", lambda trial: {**trial.head(), "status": "ok"})
    rows = agreement.run_worlds(suite, uvs_host, 1, ["fast"], tmp_path)
    assert rows["rendered"][0]["cpu_s"] == 0.25 and rows["projected"][0]["cpu_s"] == 0.5


def test_a_speedup_needs_both_worlds_cpu_time():
    def row(cpu=None):
        found = {"variant": "a", "scenario": "s", "seed": 0, "success": True, "time_to_converge_s": 1.0,
                 "J_hat_error_median": 0.1}
        return {**found, "cpu_s": cpu} if cpu is not None else found
    assert agreement.compare({"rendered": [row(2.0)], "projected": [row()]})["a"]["speedup"] is None
    assert agreement.compare({"rendered": [row()], "projected": [row(2.0)]})["a"]["speedup"] is None
    assert agreement.compare({"rendered": [row(3.0)], "projected": [row(0.5)]})["a"]["speedup"] == 6.0
