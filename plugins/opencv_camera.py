"""opencv_camera: a USB camera, a video file or a network stream through cv2.VideoCapture.

A background grabber thread owns the capture: it grabs frames, stamps them, counts dropped
frames and reconnects after failures, so a device that hangs inside its read can never hang
the caller; `read()` just waits, with a timeout, for the next frame the thread publishes.

Timestamps are on time.monotonic(), the clock of realtime runs on hardware. A live frame is
stamped right after `grab()` returns (before the possibly slow decode). A file has no capture
time on that clock and is replayed at the reader's pace, one frame per read(), so its frames are
stamped when read() hands them over: a replay looks like a camera without latency. The file's
own clock (CAP_PROP_POS_MSEC) is not used; its frame positions (CAP_PROP_POS_FRAMES) are, to
detect skipped frames.

cv2 is imported only when a camera connects, so this module imports without it.
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import replace
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field, field_validator

from uvs_core import hookimpl
from uvs_core.errors import DependencyNotInstalled, DeviceError
from uvs_core.records import Frame
from uvs_core.resources import Resources
from uvs_core.stages import CameraDriver, StageConfig

log = logging.getLogger(__name__)

BACKENDS = {"any": "CAP_ANY", "v4l2": "CAP_V4L2", "dshow": "CAP_DSHOW", "msmf": "CAP_MSMF",
            "avfoundation": "CAP_AVFOUNDATION", "gstreamer": "CAP_GSTREAMER", "ffmpeg": "CAP_FFMPEG"}

# A gap between two live frames longer than this many frame periods means frames were lost.
DROP_GAP_PERIODS = 1.5
COUNTERS = ("frames", "dropped", "stalls", "reconnects")


def import_cv2():
    try:
        import cv2
    except ImportError as exc:
        raise DependencyNotInstalled(
            f"opencv_camera needs OpenCV: pip install opencv-python-headless ({exc})") from None
    return cv2


class OpenCVCameraConfig(StageConfig):
    source: int | str = Field(default=0, description=(
        "Device index (0 = first camera; a string of digits counts as an index), a video file path, "
        "or a stream URL (rtsp://, http://, ...). Files are replayed one frame per read(), none skipped."))
    width: int | None = Field(default=None, gt=0, description=(
        "Image width to request, px; connecting fails if the frames come out another size (the "
        "desired features are pixel coordinates at one resolution). None: the device's default."))
    height: int | None = Field(default=None, gt=0, description="Image height to request, px; see width.")
    fps: float | None = Field(default=None, gt=0, description=(
        "Frame rate to request from a live device. Dropped frames are counted against the rate "
        "the device then reports (this value when it reports none). None: the device's default."))
    exposure: float | None = Field(default=None, description=(
        "Manual exposure in the backend's units (V4L2: 100 us steps; DirectShow: log2 seconds); "
        "None keeps auto exposure. Live devices only."))
    backend: Literal["any", "v4l2", "dshow", "msmf", "avfoundation", "gstreamer", "ffmpeg"] | None = Field(default=
        None, description="VideoCapture backend to force; None lets OpenCV choose.")
    read_timeout_s: float = Field(default=1.0, gt=0, description=(
        "read() raises DeviceError when no new frame arrives within this, s (a stall). It also bounds "
        "connect's wait for the first frame. Make it longer than a reconnection if reconnecting should "
        "be invisible to the caller."))
    reconnect_attempts: int = Field(default=3, ge=0, description=(
        "After a live source fails (a read returns nothing), reopen it up to this many times before "
        "giving up with a DeviceError; 0: fail at once. Files are not reopened."))
    reconnect_delay_s: float = Field(default=0.5, ge=0, description="Wait before each reconnection attempt, s.")
    loop: bool = Field(default=False, description=(
        "Video files: rewind at the end instead of raising DeviceError('... end of video file ...')."))
    grey: bool = Field(default=True, description="Convert frames to grey uint8 (H, W); false keeps BGR (H, W, 3).")

    @field_validator("source")
    @classmethod
    def _digits_are_an_index(cls, value):
        # `--set camera.source=1` and a quoted "1" in YAML both mean camera 1, not a file named 1
        return int(value) if isinstance(value, str) and value.strip().isdigit() else value


class OpenCVCamera(CameraDriver[OpenCVCameraConfig]):
    """A camera (device index), video file or stream URL read with cv2.VideoCapture in a grabber
    thread: monotonic capture timestamps, dropped-frame and stall detection, reconnection.
    Frames are grey uint8 (H, W) by default, BGR uint8 (H, W, 3) with grey: false."""

    name = "opencv_camera"

    def __init__(self, config: OpenCVCameraConfig | None = None):
        super().__init__(config)
        source = self.config.source
        self.device = f"camera {source}" if isinstance(source, int) else f"camera {str(source)!r}"
        self._grabber: _Grabber | None = None

    @property
    def is_file(self) -> bool:
        """A path (or image-sequence pattern) rather than a device index or a stream URL."""
        return isinstance(self.config.source, str) and "://" not in self.config.source

    @property
    def device_label(self) -> str:
        return self.device

    @property
    def counters(self) -> dict[str, int]:
        """Of the current (or last) connection: frames grabbed from the device, frames dropped
        (gaps in live timestamps, skipped file positions), stalls (read() timeouts) and
        successful reconnections. For the run summary."""
        if self._grabber is None:
            return dict.fromkeys(COUNTERS, 0)
        return self._grabber.counters()

    # -- lifecycle -----------------------------------------------------------------------------

    def _connect(self, resources: Resources) -> None:
        import_cv2()
        # A fresh grabber per connection: one left blocked in a dead device's read by an earlier
        # close() keeps its own capture and state and cannot disturb this one.
        self._grabber = _Grabber(self, self._open())
        try:
            self._grabber.wait_for_first_frame()
        except BaseException:
            self._grabber.stop()
            raise

    def _close(self) -> None:
        if self._grabber is not None:
            self._grabber.stop()

    def _open_capture(self):
        """A new, opened cv2.VideoCapture for the source (the seam tests replace with a fake)."""
        cv2 = import_cv2()
        api = getattr(cv2, BACKENDS[self.config.backend or "any"], cv2.CAP_ANY)
        capture = cv2.VideoCapture(self.config.source, api)
        if not capture.isOpened():
            capture.release()
            hint = ""
            source = self.config.source
            if self.is_file and isinstance(source, str) and "%" not in source and not Path(source).exists():
                hint = " (no such file)"
            elif isinstance(self.config.source, int):
                hint = " (is it plugged in, and not in use by another program?)"
            raise DeviceError(f"{self.device}: cannot open{hint}")
        return capture

    def _open(self):
        """Open and configure the source; called again by the grabber to reconnect."""
        capture = self._open_capture()
        try:
            if not self.is_file:
                self._configure(capture)
        except BaseException:
            capture.release()
            raise
        return capture

    def _configure(self, capture) -> None:
        cv2 = import_cv2()
        c = self.config
        requests = [(cv2.CAP_PROP_FRAME_WIDTH, c.width, "width"), (cv2.CAP_PROP_FRAME_HEIGHT, c.height, "height"),
                    (cv2.CAP_PROP_FPS, c.fps, "fps")]
        if c.exposure is not None:
            # OpenCV passes V4L2's own menu value through (1 = manual); other backends take 0.25
            manual = 1 if _backend_name(capture) == "V4L2" else 0.25
            requests += [(cv2.CAP_PROP_AUTO_EXPOSURE, manual, "manual exposure"),
                         (cv2.CAP_PROP_EXPOSURE, c.exposure, "exposure")]
        for prop, value, what in requests:
            if value is not None and not capture.set(prop, value):
                log.warning("%s: the device did not accept %s = %s", self.device, what, value)

    def convert(self, image: np.ndarray) -> np.ndarray:
        """The device's image as the configured uint8 grey (H, W) or BGR (H, W, 3), size checked."""
        cv2 = import_cv2()
        if image.dtype != np.uint8:
            raise DeviceError(f"{self.device}: gives {image.dtype} images; only 8-bit images are supported")
        if image.ndim == 3 and image.shape[2] == 4:
            image = cv2.cvtColor(image, cv2.COLOR_BGRA2BGR)
        if self.config.grey and image.ndim == 3:
            image = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        c = self.config
        height, width = image.shape[:2]
        if (c.width is not None and width != c.width) or (c.height is not None and height != c.height):
            raise DeviceError(f"{self.device}: gives {width}x{height} frames, the config asks for "
                              f"{c.width or width}x{c.height or height}; use a size the device supports "
                              "or leave width/height unset")
        return image

    # -- CameraDriver --------------------------------------------------------------------------

    def read(self) -> Frame:
        """The next frame the grabber publishes (for live sources the newest one), waiting at most
        read_timeout_s; DeviceError naming the device on a stall, end of file or failure."""
        grabber = self._grabber if self.is_connected else None  # a closed connection's grabber stays, for counters
        return self._require_connected(grabber).next_frame(self.config.read_timeout_s)


class _Grabber:
    """One connection's background thread: owns the capture (opened, reconnected and released
    only here), stamps and converts frames, counts drops, and hands frames to read()."""

    def __init__(self, camera: OpenCVCamera, capture):
        self.camera, self.config, self.device = camera, camera.config, camera.device
        self.is_file = camera.is_file
        self._cond = threading.Condition()
        self._stop = threading.Event()
        self._slot: Frame | None = None  # the newest frame not yet taken by read()
        self._error: DeviceError | None = None  # fatal: every later read() raises it
        self._activity = "starting"
        self._counts: dict[str, int] = dict.fromkeys(COUNTERS, 0)
        self._seq = 0
        self._thread = threading.Thread(target=self._run, args=(capture,), daemon=True,
                                        name=f"opencv_camera grabber ({self.config.source})")
        self._thread.start()

    def counters(self) -> dict[str, int]:
        with self._cond:
            return dict(self._counts)

    # -- the reader's side ---------------------------------------------------------------------

    def next_frame(self, timeout: float) -> Frame:
        with self._cond:
            self._cond.wait_for(lambda: self._slot is not None or self._error is not None, timeout)
            if self._slot is not None:  # a frame published before a failure is still delivered
                frame, self._slot = self._slot, None
                self._cond.notify_all()
                # a file's next frame is decoded ahead and waits for the reader: stamp it now
                return replace(frame, timestamp=time.monotonic()) if self.is_file else frame
            if self._error is not None:
                raise self._error
            self._counts["stalls"] += 1
            activity = self._activity
        raise DeviceError(f"{self.device}: no frame for {timeout:g} s (read_timeout_s) while {activity}")

    def wait_for_first_frame(self) -> None:
        """Fail in connect, not in the first read, when the device opens but delivers nothing."""
        timeout = self.config.read_timeout_s
        with self._cond:
            arrived = self._cond.wait_for(lambda: self._slot is not None or self._error is not None, timeout)
            if self._error is not None:
                raise self._error
        if not arrived:
            raise DeviceError(f"{self.device}: opened, but no frame arrived within {timeout:g} s (read_timeout_s)")

    def stop(self) -> None:
        self._stop.set()
        with self._cond:
            self._cond.notify_all()
        self._thread.join(self.config.read_timeout_s)
        if self._thread.is_alive():
            # Releasing a capture while another thread is inside its grab() can crash the native
            # code, so the thread keeps it and releases it when that grab() returns.
            log.warning("%s: the device is blocked in a read; it is released when that read returns", self.device)

    # -- the thread ----------------------------------------------------------------------------

    def _run(self, capture) -> None:
        try:
            self._start_stream(capture)
            while not self._stop.is_set():
                if self.is_file:  # a file is paced by the reader, so no frame is skipped
                    with self._cond:
                        self._cond.wait_for(lambda: self._slot is None or self._stop.is_set())
                    if self._stop.is_set():
                        break
                capture = self._grab(capture)
        except DeviceError as exc:
            self._fail(exc)
        except Exception as exc:  # cv2.error or a bug: still a handled error naming the device
            self._fail(DeviceError(f"{self.device}: capture failed: {type(exc).__name__}: {exc}"))
        finally:
            if capture is not None:
                capture.release()

    def _start_stream(self, capture) -> None:
        """Reset what drop detection compares against, after opening, reconnecting or rewinding."""
        cv2 = import_cv2()
        reported = capture.get(cv2.CAP_PROP_FPS)
        self._fps = reported if reported and reported > 0 else self.config.fps
        self._last_stamp = None
        self._position = capture.get(cv2.CAP_PROP_POS_FRAMES) if self.is_file else None
        self._frames_in_stream = 0

    def _grab(self, capture):
        """Grab, stamp and publish one frame; return the capture to use next (reopened after a failure)."""
        cv2 = import_cv2()
        with self._cond:
            self._activity = "waiting for the device"
        if not capture.grab():
            return self._no_frame(capture, "grab() returned no frame")
        stamp = time.monotonic()  # at grab, before the (possibly slow) decode in retrieve()
        ok, image = capture.retrieve()
        if not ok or image is None:
            return self._no_frame(capture, "retrieve() returned no image")
        if self._stop.is_set():  # closed while this thread was blocked in grab()
            return capture
        dropped = self._dropped(stamp, capture.get(cv2.CAP_PROP_POS_FRAMES) if self.is_file else None)
        frame = Frame(self.camera.convert(image), stamp, self._seq)
        self._seq += 1
        self._frames_in_stream += 1
        with self._cond:
            self._counts["frames"] += 1
            self._counts["dropped"] += dropped
            self._slot = frame  # a live frame read() has not taken yet is superseded: freshest wins
            self._cond.notify_all()
        return capture

    def _dropped(self, stamp: float, position: float | None) -> int:
        """Frames lost between the previous frame and this one."""
        if position is not None:  # a file: the decoder's position jumped
            assert self._position is not None, "_start_stream sets it for a file"
            expected, self._position = self._position + 1, position
            return max(0, int(round(position - expected)))
        previous, self._last_stamp = self._last_stamp, stamp
        if previous is None or not self._fps:
            return 0
        gap = stamp - previous
        return max(1, int(round(gap * self._fps)) - 1) if gap > DROP_GAP_PERIODS / self._fps else 0

    def _no_frame(self, capture, what: str):
        if not self.is_file:
            return self._reconnect(capture, what)
        if not (self.config.loop and self._frames_in_stream > 0):  # an empty file must not spin
            raise DeviceError(f"{self.device}: end of video file after {self._counts['frames']} frames "
                              "(set loop: true to replay it)")
        cv2 = import_cv2()
        if not capture.set(cv2.CAP_PROP_POS_FRAMES, 0):  # a container that cannot seek: reopen it
            capture.release()
            capture = self.camera._open()
        self._start_stream(capture)
        return capture

    def _reconnect(self, capture, what: str):
        capture.release()
        attempts, problem = self.config.reconnect_attempts, "reconnect_attempts is 0"
        for attempt in range(1, attempts + 1):
            with self._cond:
                self._activity = f"reconnecting (attempt {attempt} of {attempts}) after {what}"
            if self._stop.wait(self.config.reconnect_delay_s):
                return None
            try:
                capture = self.camera._open()
            except DeviceError as exc:
                problem = str(exc)
                log.warning("%s: reconnection attempt %d of %d failed: %s", self.device, attempt, attempts, exc)
                continue
            with self._cond:
                self._counts["reconnects"] += 1
            log.warning("%s: reconnected after %s", self.device, what)
            self._start_stream(capture)
            return capture
        raise DeviceError(f"{self.device}: {what}; gave up after {attempts} reconnection attempts ({problem})")

    def _fail(self, error: DeviceError) -> None:
        with self._cond:
            self._error = error
            self._cond.notify_all()


def _backend_name(capture) -> str:
    try:
        return capture.getBackendName()
    except Exception:  # not every capture (or build) can name its backend
        return ""


@hookimpl
def uvs_register_stages(register):
    register(OpenCVCamera)
