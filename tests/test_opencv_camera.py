"""opencv_camera on real video files (one uvs records from the simulator, one written from
synthetic frames) and on fake captures that stall, fail, reconnect or skip frames."""

import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError

cv2 = pytest.importorskip("cv2")

from uvs_core.cli import main as uvs_main  # noqa: E402
from uvs_core.errors import DependencyNotInstalled, DeviceError  # noqa: E402
from uvs_core.records import Frame  # noqa: E402
from uvs_core.resources import Resources  # noqa: E402
from uvs_core.runtime.video import FrameVideo  # noqa: E402
from uvs_core.testing import check_camera_driver, check_stage_class  # noqa: E402
from uvs_plugins.opencv_camera import OpenCVCamera  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
SIZE = (120, 160)  # H, W
N_FRAMES = 12


def dots_image(k: int) -> np.ndarray:
    """White dots on black, the pattern moving with k so that frames differ."""
    image = np.zeros((*SIZE, 3), np.uint8)
    for u, v in [(40, 30), (40, 90), (120, 90), (120, 30)]:
        cv2.circle(image, (u + 3 * k, v), 6, (255, 255, 255), -1)
    return image


@pytest.fixture(scope="session")
def dots_video(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("video") / "dots.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 25, (SIZE[1], SIZE[0]))
    assert writer.isOpened()
    for k in range(N_FRAMES):
        writer.write(dots_image(k))
    writer.release()
    return path


def decoded_frames(path: Path) -> list[np.ndarray]:
    """The file's frames as plain cv2 decodes them, in BGR: what the camera must reproduce."""
    capture, frames = cv2.VideoCapture(str(path)), []
    while True:
        ok, image = capture.read()
        if not ok:
            return frames
        frames.append(image)


def camera(**options) -> OpenCVCamera:
    return OpenCVCamera.from_options(**options)


# -- real video files ------------------------------------------------------------------------------

def test_every_frame_of_a_file_is_read_in_order_with_increasing_seq_and_timestamps(dots_video):
    reference = decoded_frames(dots_video)
    assert len(reference) == N_FRAMES
    with camera(source=str(dots_video)) as cam:
        frames = [cam.read() for _ in range(N_FRAMES)]
        counters = cam.counters
    for frame, expected in zip(frames, reference, strict=True):
        assert frame.image.dtype == np.uint8 and frame.image.shape == SIZE  # grey by default
        np.testing.assert_array_equal(frame.image, cv2.cvtColor(expected, cv2.COLOR_BGR2GRAY))
    assert [f.seq for f in frames] == list(range(N_FRAMES))
    stamps = [f.timestamp for f in frames]
    assert stamps == sorted(stamps)
    assert counters == {"frames": N_FRAMES, "dropped": 0, "stalls": 0, "reconnects": 0}


def test_file_frames_are_stamped_on_the_monotonic_clock_when_read_hands_them_over(dots_video):
    with camera(source=str(dots_video)) as cam:
        time.sleep(0.1)  # the first frame has long been decoded: its stamp must still be fresh
        before = time.monotonic()
        frame = cam.read()
        after = time.monotonic()
    assert before <= frame.timestamp <= after


def test_grey_false_keeps_bgr(dots_video):
    with camera(source=str(dots_video), grey=False) as cam:
        frame = cam.read()
    assert frame.image.shape == (*SIZE, 3) and frame.image.dtype == np.uint8
    np.testing.assert_array_equal(frame.image, decoded_frames(dots_video)[0])


def test_passes_the_stage_and_camera_conformance_checks(dots_video):
    check_stage_class(OpenCVCamera)
    with camera(source=str(dots_video)) as cam:
        check_camera_driver(cam)


def test_end_of_file_is_a_device_error_naming_the_file(dots_video):
    with camera(source=str(dots_video)) as cam:
        for _ in range(N_FRAMES):
            cam.read()
        for _ in range(2):  # and stays one: the camera does not start again on its own
            with pytest.raises(DeviceError, match=r"dots\.avi.*end of video file after 12 frames"):
                cam.read()


def test_loop_rewinds_to_the_first_frame(dots_video):
    with camera(source=str(dots_video), loop=True) as cam:
        frames = [cam.read() for _ in range(2 * N_FRAMES + 2)]
    np.testing.assert_array_equal(frames[N_FRAMES].image, frames[0].image)
    np.testing.assert_array_equal(frames[2 * N_FRAMES + 1].image, frames[1].image)
    assert [f.seq for f in frames] == list(range(2 * N_FRAMES + 2))
    assert cam.counters["dropped"] == 0  # the rewind is not a skip


def test_a_missing_file_or_device_is_a_device_error_naming_it(tmp_path):
    missing = tmp_path / "nothing_here.avi"
    for source, pattern in [(str(missing), r"nothing_here\.avi.*no such file"), (97, r"camera 97: cannot open")]:
        cam = camera(source=source)
        with pytest.raises(DeviceError, match=pattern):
            cam.connect()
        assert not cam.is_connected
        cam.close()  # safe after a failed connect
        with pytest.raises(DeviceError, match="not connected"):
            cam.read()


def test_a_wrong_frame_size_fails_connect(dots_video):
    with pytest.raises(DeviceError, match=r"gives 160x120 frames, the config asks for 320x120"):
        camera(source=str(dots_video), width=320).connect()


# -- a video uvs records from the simulator --------------------------------------------------------

SIM_FRAMES = 30


@pytest.fixture(scope="session")
def sim_video(tmp_path_factory):
    """camera.avi as `record.video: true` writes it: sapien_camera frames of the paper's start pose
    (the arm moving slowly) through uvs's FrameVideo. Also the frames themselves."""
    from uvs_core.host import PluginHost
    host = PluginHost(discover="builtin", disabled=set())
    try:
        arm_cls, camera_cls = host.registry.get("arm", "sapien_arm"), host.registry.get("camera", "sapien_camera")
    except KeyError as exc:
        pytest.skip(f"the sapien_sim plugin is not available: {exc}")
    from uvs_plugins.sapien_sim.geometry.scenario import PAPER_START_JOINTS
    resources = Resources()
    arm, sim_camera = arm_cls(), camera_cls(camera_cls.Config(supersample=1))
    try:
        arm.connect(resources)
        sim_camera.connect(resources)
    except (DependencyNotInstalled, DeviceError) as exc:  # no SAPIEN, or no Vulkan device to render
        resources.close()
        pytest.skip(f"cannot render with SAPIEN here: {exc}")
    path = tmp_path_factory.mktemp("sim") / "camera.avi"
    video, images = FrameVideo(path, fps=50.0), []
    try:
        arm.place(PAPER_START_JOINTS)
        for _ in range(SIM_FRAMES):
            frame = sim_camera.read()
            image = frame.image
            video.write(image, frame.timestamp)
            images.append(image)
            arm.send_velocity(np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.3]))  # roll the view a little
            arm.advance(0.02)
    finally:
        video.close()
        sim_camera.close()
        arm.close()
        resources.close()
    return path, images


@pytest.mark.sim
def test_reads_the_video_uvs_records_from_the_simulator(sim_video, uvs_host):
    path, originals = sim_video
    extractor = uvs_host.registry.get("features", "white_blobs")()
    with camera(source=str(path)) as cam:
        frames = [cam.read() for _ in range(SIM_FRAMES)]
        with pytest.raises(DeviceError, match="end of video file after 30 frames"):
            cam.read()
    assert [f.seq for f in frames] == list(range(SIM_FRAMES))
    for frame, original in zip(frames, originals, strict=True):
        assert frame.image.shape == original.shape and frame.image.dtype == np.uint8
        # MJPG is lossy: the four dots must still be found where the simulator's frame has them
        seen, rendered = extractor.extract(frame), extractor.extract(Frame(original, 0.0, 0))
        assert seen.all_valid and rendered.all_valid, seen.lost_reason or rendered.lost_reason
        np.testing.assert_allclose(seen.f, rendered.f, atol=0.5)


# -- fake captures: stalls, failures, reconnection, skipped positions ---------------------------------

class FakeCapture:
    """Stands in for cv2.VideoCapture: delivers `frames` frames (after the given delays), then
    fails (grab() -> False) or blocks in grab() until `unblock` is set, like a hung device."""

    def __init__(self, frames, then="fail", delays=None, positions=None, fps=0.0, undecodable=()):
        self.frames, self.then, self.fps = frames, then, fps
        self.undecodable = set(undecodable)  # frames (1-based) that grab() gets but retrieve() cannot decode
        self.delays = delays or [0.0] * frames
        self.positions = positions
        self.delivered = 0
        self.unblock = threading.Event()
        self.released = False

    def isOpened(self):
        return True

    def grab(self):
        if self.delivered < self.frames:
            time.sleep(self.delays[self.delivered])
            self.delivered += 1
            return True
        if self.then == "block":
            self.unblock.wait()
        return False

    def retrieve(self):
        if self.delivered in self.undecodable:
            return False, None
        return True, np.full((*SIZE, 3), self.delivered, np.uint8)

    def get(self, prop):
        if prop == cv2.CAP_PROP_FPS:
            return self.fps
        if prop == cv2.CAP_PROP_POS_FRAMES:
            return float(self.positions[self.delivered - 1] if self.positions and self.delivered else self.delivered)
        return 0.0

    def set(self, prop, value):
        return True

    def release(self):
        self.released = True


@pytest.fixture
def fake_device(monkeypatch):
    """Make OpenCVCamera open the given fakes one after another; after the last, the device is gone."""
    opened = []

    def install(*captures):
        queue = list(captures)

        def open_capture(self):
            if not queue:
                raise DeviceError(f"{self.device}: cannot open")
            opened.append(queue.pop(0))
            return opened[-1]

        monkeypatch.setattr(OpenCVCamera, "_open_capture", open_capture)
        return opened

    yield install
    for capture in opened:  # let grabber threads blocked in a fake grab() finish
        capture.unblock.set()


def test_a_camera_that_stops_delivering_raises_within_read_timeout_and_close_does_not_hang(fake_device):
    hung = FakeCapture(2, then="block")
    fake_device(hung)
    cam = camera(source=0, read_timeout_s=0.3)
    cam.connect()
    cam.read()
    start = time.monotonic()
    while True:  # the second frame may already have replaced the first: read until the stall
        try:
            cam.read()
        except DeviceError as exc:
            message = str(exc)
            break
        start = time.monotonic()
    waited = time.monotonic() - start
    assert 0.3 <= waited < 0.8
    assert message.startswith("camera 0: no frame for 0.3 s") and "waiting for the device" in message
    assert cam.counters["stalls"] == 1
    start = time.monotonic()
    cam.close()  # the grabber is still stuck inside grab(): close gives up waiting for it
    assert time.monotonic() - start < 0.8
    assert not hung.released  # never released from under a thread blocked in it...
    hung.unblock.set()
    time.sleep(0.2)
    assert hung.released  # ...but as soon as that grab() returns


def test_a_camera_that_opens_but_never_delivers_fails_connect(fake_device):
    fake_device(FakeCapture(0, then="block"))
    cam = camera(source=0, read_timeout_s=0.2)
    start = time.monotonic()
    with pytest.raises(DeviceError, match=r"camera 0: opened, but no frame arrived within 0.2 s"):
        cam.connect()
    assert time.monotonic() - start < 0.8
    assert not cam.is_connected


def test_reconnects_after_a_transient_failure(fake_device):
    first, second = FakeCapture(3, then="fail"), FakeCapture(5, then="block")
    fake_device(first, second)
    with camera(source=0, reconnect_delay_s=0.01) as cam:
        seqs = [cam.read().seq]
        while seqs[-1] < 7:  # 3 frames before the failure, 5 after
            seqs.append(cam.read().seq)
        counters = cam.counters
        second.unblock.set()
    assert seqs == sorted(set(seqs))
    assert first.released
    assert counters["reconnects"] == 1 and counters["frames"] == 8 and counters["stalls"] == 0


def test_gives_up_after_the_configured_reconnection_attempts(fake_device):
    fake_device(FakeCapture(2, then="fail"))  # then the device is gone: every reopen fails
    with camera(source=0, reconnect_attempts=2, reconnect_delay_s=0.01) as cam:
        with pytest.raises(DeviceError, match=r"camera 0: grab\(\) returned no frame; gave up after 2 "
                                              r"reconnection attempts \(camera 0: cannot open\)"):
            for _ in range(3):
                cam.read()
        assert cam.counters["reconnects"] == 0


def test_a_frame_that_cannot_be_decoded_reconnects_a_live_device(fake_device):
    # grab() succeeds but retrieve() has no image (a corrupt USB transfer): the device is reopened,
    # and no frame of the bad grab is handed out
    first, second = FakeCapture(3, then="fail", undecodable={3}), FakeCapture(4, then="block")
    fake_device(first, second)
    with camera(source=0, reconnect_delay_s=0.01) as cam:
        frames = [cam.read()]
        while frames[-1].seq < 5:  # 2 good frames before the bad one, 4 after reopening
            frames.append(cam.read())
        counters = cam.counters
        second.unblock.set()
    assert [f.seq for f in frames] == sorted(set(f.seq for f in frames))
    assert first.released and counters["reconnects"] == 1 and counters["frames"] == 6  # the bad grab not counted


def test_a_device_whose_frames_cannot_be_decoded_gives_up_naming_retrieve(fake_device):
    fake_device(FakeCapture(2, then="fail", undecodable={2}))
    with camera(source=0, reconnect_attempts=1, reconnect_delay_s=0.01) as cam:
        with pytest.raises(DeviceError, match=r"camera 0: retrieve\(\) returned no image; gave up after 1 "
                                              r"reconnection attempt"):
            for _ in range(3):
                cam.read()


def test_skipped_file_positions_are_counted_as_dropped(fake_device):
    fake_device(FakeCapture(6, positions=[1, 2, 5, 6, 7, 10]))  # 3, 4 and 8, 9 were skipped
    with camera(source="recorded.avi") as cam:
        frames = [cam.read() for _ in range(6)]
        with pytest.raises(DeviceError, match="end of video file"):
            cam.read()
        assert cam.counters["dropped"] == 4 and cam.counters["frames"] == 6
    assert [f.seq for f in frames] == list(range(6))


def test_gaps_in_live_timestamps_are_counted_as_dropped(fake_device):
    # 10 fps: one gap of 0.5 s (4 frame periods missing) among gaps of 0.1 s
    capture = FakeCapture(6, delays=[0.0, 0.1, 0.1, 0.5, 0.1, 0.1], fps=10.0)
    fake_device(capture)
    with camera(source=0, reconnect_attempts=0) as cam:
        while capture.delivered < 6:
            time.sleep(0.02)
        time.sleep(0.05)
        counters = cam.counters
    assert counters["frames"] == 6
    assert 3 <= counters["dropped"] <= 5


# -- configuration and packaging -------------------------------------------------------------------

def test_config_rejects_unknown_keys_and_reads_digit_strings_as_device_indices():
    with pytest.raises(ValidationError, match="sourc"):
        OpenCVCamera.Config(sourc=0)
    with pytest.raises(ValidationError, match="backend"):
        OpenCVCamera.Config(backend="v4l3")
    assert OpenCVCamera.Config(source="1").source == 1
    assert OpenCVCamera.Config(source="clip.avi").source == "clip.avi"


def test_imports_without_cv2_and_says_what_to_install_when_connecting(monkeypatch):
    code = ("import sys; sys.modules['cv2'] = None; import uvs_plugins.opencv_camera as m; "
            "assert m.OpenCVCamera.name == 'opencv_camera'")
    subprocess.run([sys.executable, "-c", code], check=True)
    monkeypatch.setitem(sys.modules, "cv2", None)
    with pytest.raises(DependencyNotInstalled, match="opencv-python-headless"):
        camera(source=0).connect()


def test_is_registered_as_a_camera(uvs_host):
    assert uvs_host.registry.get("camera", "opencv_camera") is OpenCVCamera


def test_the_hardware_example_validates(uvs_host, capsys):
    example = REPO / "examples" / "hardware.yaml"
    assert example.read_text().startswith("# yaml-language-server: $schema=../schemas/pipeline.schema.json\n")
    assert uvs_main(["validate", str(example)]) == 0
    assert "camera=opencv_camera" in capsys.readouterr().out
