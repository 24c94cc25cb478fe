"""The rerun view: a recording written from a short run and read back; `uvs view RUN_DIR` gives the
same recording; the live path's queue drops (and counts) rather than block; a missing extra is
a clear error. Skipped where the `viewer` extra (rerun-sdk) is absent, except the last."""

from __future__ import annotations

import json
import math
import socket
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
from checkout import ROOT  # noqa: E402
from rrd_contents import entity_rows

from uvs_core.cli import main
from uvs_core.errors import ExitCode
from uvs_core.records import Frame
from uvs_core.runtime.recorder import read_steps

SHORT_RUN = ["--set", "task.max_steps=40", "--set", "record.plots=false", "--set", "record.progress=false",
             "--set", "record.video=true"]


def rerun_or_skip():
    return pytest.importorskip("rerun", reason="the `viewer` extra (rerun-sdk) is not installed")


def run_short(tmp_path: Path, name: str, *view_args: str) -> int:
    return main(["run", str(ROOT / "examples" / "four_dots_fast.yaml"), *SHORT_RUN,
                 "--set", f"record.dir={tmp_path}", "--set", f"record.name={name}", *view_args])


@pytest.fixture(scope="module")
def viewed_run(tmp_path_factory):
    """A 40-step lockstep run in simulation with camera.avi, viewed live into an .rrd file."""
    rerun_or_skip()
    tmp_path = tmp_path_factory.mktemp("viewed")
    code = run_short(tmp_path, "run", "--view-save", str(tmp_path / "live.rrd"))
    if not (tmp_path / "run" / "steps.jsonl").exists():
        pytest.skip("the simulated run could not start here (SAPIEN or its Vulkan device missing)")
    assert code == ExitCode.NOT_CONVERGED  # within 40 steps: the run itself went as without a view
    return tmp_path / "run", tmp_path / "live.rrd"


@pytest.mark.sim
def test_live_recording_holds_every_step_and_frame_with_the_recorded_values(viewed_run):
    run_dir, rrd = viewed_run
    rows, content = read_steps(run_dir), entity_rows(rrd)
    frames = [json.loads(line) for line in (run_dir / "camera.jsonl").read_text().splitlines()]
    assert len(rows) == 40 and len(frames) >= 40
    assert len(content["/camera/image"]) == len(frames)
    for entity in ("/error/log10_px/measured", "/error/log10_px/true", "/jacobian/cond", "/camera/detected"):
        assert len(content[entity]) == len(rows), entity
    assert [t for t, _ in content["/camera/image"]] == [round(f["t"] * 1e9) for f in frames]

    row, (t, logged) = rows[9], content["/error/log10_px/measured"][9]
    assert t == round(row["t"] * 1e9)
    assert logged["Scalars:scalars"] == [pytest.approx(math.log10(row["error_px"]))]
    t, dots = content["/camera/detected"][9]
    assert t == round((row["t"] - row["feature_age_s"]) * 1e9)  # on the frame the dots came from
    np.testing.assert_allclose(dots["Points2D:positions"], np.reshape(row["f"], (-1, 2)), atol=1e-4)  # float32
    _, q = [r for r in content["/joints/q"] if r[0] is not None][9]
    np.testing.assert_allclose(q["Scalars:scalars"], row["q"])
    _, goal = content["/camera/goal"][0]
    np.testing.assert_allclose(goal["Points2D:positions"], np.reshape(row["f_star"], (-1, 2)), atol=1e-4)
    _, pose = [r for r in content["/world/camera"] if r[0] is not None][9]
    np.testing.assert_allclose(pose["Transform3D:translation"][0], np.asarray(row["truth"]["cam2world"])[:3, 3],
                               atol=1e-6)
    _, paths = content["/camera/paths"][-1]
    assert len(paths["LineStrips2D:strips"]) == 4  # one image path per dot


@pytest.mark.sim
def test_view_of_the_run_directory_is_the_same_recording(viewed_run, tmp_path):
    run_dir, live = viewed_run
    assert main(["view", str(run_dir), "--save", str(tmp_path / "offline.rrd")]) == ExitCode.OK
    offline, online = entity_rows(tmp_path / "offline.rrd"), entity_rows(live)
    for content in (offline, online):
        content.pop("/__properties")  # the recording's start time
    assert offline.keys() == online.keys()
    for entity in online:
        # JPEG of the video's MJPG frames vs of the original frames: same count and times only
        if entity == "/camera/image":
            assert [t for t, _ in offline[entity]] == [t for t, _ in online[entity]]
        else:
            assert offline[entity] == online[entity], entity


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@pytest.mark.sim
def test_live_view_with_no_display_serves_the_run(tmp_path, monkeypatch, capsys):
    rerun_or_skip()
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    port = free_port()
    code = run_short(tmp_path, "served", "--view", "--view-port", str(port))
    out = capsys.readouterr().out
    if not (tmp_path / "served" / "steps.jsonl").exists():
        pytest.skip("the simulated run could not start here (SAPIEN or its Vulkan device missing)")
    assert code == ExitCode.NOT_CONVERGED
    assert "served at rerun+http://" in out and f":{port}/proxy" in out
    assert "view: logged 40 steps" in out and "dropped (queue full): 0" in out


class BlockedLogger:
    """A logger that waits for `release` on its first item: the queue behind it fills up."""

    def __init__(self):
        self.release, self.rows, self.frames = threading.Event(), [], []

    def row(self, row):
        self.release.wait(10)
        self.rows.append(row)

    def frame(self, index, t, image):
        self.frames.append((index, t))


def test_a_full_queue_drops_and_counts_instead_of_blocking_the_run():
    from uvs_core.viewer.live import LiveView
    logger = BlockedLogger()
    view = LiveView(logger, capacity=4)  # type: ignore[arg-type]
    for step in range(20):  # would hang here if offering blocked
        view.row({"step": step})
    view.frame(Frame(np.zeros((2, 2), np.uint8), 1.5, 1))
    logger.release.set()
    view.close()
    stats = view.stats
    assert stats.logged["row"] + stats.dropped["row"] == 20
    assert stats.dropped["row"] >= 20 - 5  # the queue's 4 and at most one taken out before it blocked
    assert stats.dropped["frame"] == 1 and logger.frames == []
    assert [row["step"] for row in logger.rows] == list(range(len(logger.rows)))  # the first ones, in order
    assert f"dropped (queue full): {stats.dropped['row'] + 1}" in stats.line()


def test_a_failing_logger_stops_the_view_not_the_run():
    from uvs_core.viewer.live import LiveView

    class Failing:
        def row(self, row):
            raise RuntimeError("viewer gone")

    with LiveView(Failing()) as view:  # type: ignore[arg-type]
        for step in range(5):
            view.row({"step": step})
    assert view.stats.error == "RuntimeError: viewer gone"
    assert view.stats.logged["row"] == 0
    assert "logging stopped: RuntimeError: viewer gone" in view.stats.line()


def test_image_paths_get_a_vertex_per_half_pixel_of_motion(tmp_path):
    rerun = rerun_or_skip()
    from uvs_core.viewer.logger import RecordLogger
    recording = rerun.RecordingStream("uvs-test")
    recording.save(tmp_path / "paths.rrd")
    logger = RecordLogger(recording)
    for step in range(1, 11):  # dot 1 moves 0.2 px a step, dot 2 1 px a step
        f = [100 + 0.2 * step, 100.0, 200 + step, 100.0]
        logger.row({"step": step, "t": 0.02 * step, "q": [0.0], "u": [0.0], "f": f, "f_star": [0, 0, 0, 0],
                    "error_px": 1.0, "valid": [True, True], "feature_age_s": 0.0, "cond_J_hat": 1.0})
    recording.flush()
    recording.disconnect()
    _, last = entity_rows(tmp_path / "paths.rrd")["/camera/paths"][-1]
    slow, fast = last["LineStrips2D:strips"]
    assert len(fast) == 10 and len(slow) == 4  # slow: at steps 1, 4 (0.6 px on), 7, 10


def test_a_missing_viewer_extra_is_named_before_any_device_is_touched(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "rerun", None)  # import rerun now raises ImportError
    code = main(["run", str(ROOT / "examples" / "four_dots.yaml"), "--set", f"record.dir={tmp_path}",
                 "--view-save", str(tmp_path / "x.rrd")])
    assert code == ExitCode.CONFIG  # a missing optional package
    assert "rerun-sdk, the `viewer` extra: pip install" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []  # no run directory: the run never started
    assert main(["view", str(tmp_path)]) == ExitCode.CONFIG
    assert "the `viewer` extra" in capsys.readouterr().err


def listening_addresses(port: int) -> set[str]:
    """The local addresses a socket listens on at `port`, from /proc/net/tcp and tcp6 (Linux)."""
    import ipaddress
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            local, state = line.split()[1], line.split()[3]
            address, hex_port = local.split(":")
            if state == "0A" and int(hex_port, 16) == port:  # 0A: LISTEN
                raw = bytes.fromhex(address)  # the kernel's words, each in the host's byte order
                words = b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4)) if sys.byteorder == "little" \
                    else raw
                found.add(str(ipaddress.ip_address(words)))
    return found


def sigint_as_in_a_terminal():
    """A shell without job control starts background commands with SIGINT ignored, and Python keeps
    an ignored SIGINT ignored: the server must get Ctrl-C as from a terminal, wherever the suite ran."""
    import signal
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def serve_a_run_dir(tmp_path: Path, *bind_args: str):
    """`uvs view RUN_DIR` with no display, on a terminal: it serves until Ctrl-C. Yields (port, the
    addresses it listens on, its output up to 'still serving')."""
    import os
    import pty
    import signal
    import subprocess
    import time
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    rows = [{"step": k + 1, "t": 0.02 * k, "q": [0.0] * 6, "u": [0.0] * 6} for k in range(3)]
    (run_dir / "steps.jsonl").write_text("".join(json.dumps(row) + "\n" for row in rows))
    port = free_port()
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    controller, terminal = pty.openpty()  # stdin a terminal: the server is held until SIGINT
    process = subprocess.Popen([sys.executable, "-m", "uvs_core.cli", "view", str(run_dir), "--port", str(port),
                                *bind_args], stdin=terminal, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               text=True, env=env, preexec_fn=sigint_as_in_a_terminal)
    try:
        out = ""
        while "still serving" not in out:
            line = process.stdout.readline()
            assert line, f"uvs view ended: {out}"
            out += line
        deadline = time.monotonic() + 10
        while not listening_addresses(port) and time.monotonic() < deadline:
            time.sleep(0.05)
        return port, listening_addresses(port), out
    finally:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(10)
        finally:
            if process.poll() is None:  # not ended by Ctrl-C: fail without leaving a server behind
                process.kill()
                process.wait()
            os.close(controller)
            os.close(terminal)


@pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="reads the listening sockets from /proc (Linux)")
def test_a_served_recording_listens_on_this_machine_only_and_says_how_to_reach_it(tmp_path):
    rerun_or_skip()
    port, addresses, out = serve_a_run_dir(tmp_path)
    assert addresses == {"127.0.0.1"}, out
    assert f"served at rerun+http://127.0.0.1:{port}/proxy, this machine only" in out
    assert f"ssh -L {port}:localhost:{port} HOST" in out and f"rerun+http://localhost:{port}/proxy" in out


@pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="reads the listening sockets from /proc (Linux)")
def test_view_bind_opens_it_to_the_network_when_asked(tmp_path):
    rerun_or_skip()
    port, addresses, out = serve_a_run_dir(tmp_path, "--bind", "0.0.0.0")
    assert addresses == {"0.0.0.0"}, out
    assert "to every machine that can reach 0.0.0.0" in out


@pytest.mark.parametrize("command", [["run", str(ROOT / "examples" / "four_dots_fast.yaml"), "--view", "--view-bind"],
                                     ["view", "runs/x", "--bind"]])
def test_a_bind_address_that_is_not_an_ip_is_refused_before_anything_runs(command, capsys):
    with pytest.raises(SystemExit) as exited:
        main([*command, "localhost:9876"])
    assert exited.value.code == 2
    assert "not an IP address: 'localhost:9876'" in capsys.readouterr().err
