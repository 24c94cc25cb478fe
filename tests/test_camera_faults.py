"""The fault-injecting camera (uvs_core/faults): each fault on synthetic frames from a fake camera
whose images are known (white dots on a dark board), determinism from the seed, the inner
camera's capabilities, the faults block's validation, and one short closed loop in SAPIEN."""

from __future__ import annotations

import json
import textwrap

import cv2
import numpy as np
import pytest
from simulator import needs_sim

from uvs_core.capabilities import OffloadableRendering, Steppable
from uvs_core.cli import main as uvs_main
from uvs_core.config import load_pipeline
from uvs_core.context import RunContext, context_for
from uvs_core.errors import ConfigError
from uvs_core.faults.camera import FaultInjectingCamera, injected_counts, with_camera_faults
from uvs_core.faults.config import CameraFaultsConfig
from uvs_core.records import Frame
from uvs_core.runtime.session import RunSession
from uvs_core.stages import CameraDriver, StageConfig
from uvs_core.testing import check_camera_driver
from uvs_core.testing.synthetic_images import BACKGROUND, render_discs
from uvs_plugins.white_blobs import WhiteBlobs

SIZE = (120, 160)  # (H, W)
PERIOD_S = 0.02
DOTS = np.array([[50.0, 40.0], [50.0, 80.0], [110.0, 80.0], [110.0, 40.0]])  # (u, v) px
RADII = np.array([7.5, 5.0, 5.0, 5.0])


class DotsCameraConfig(StageConfig):
    drift_px_s: float = 0.0


class DotsCamera(CameraDriver[DotsCameraConfig]):
    """Four dots drifting right by `drift_px_s`; frame k is captured at k * PERIOD_S. Keeps every
    frame it gave, so a test can tell which capture a delivered image came from."""

    name = "dots_camera"

    def _connect(self, resources) -> None:
        self.frames: list[Frame] = []

    def _close(self) -> None:
        pass

    def image_at(self, t: float) -> np.ndarray:
        return render_discs(SIZE, DOTS + [self.config.drift_px_s * t, 0.0], RADII, supersample=2)

    def read(self) -> Frame:
        t = len(self.frames) * PERIOD_S
        self.frames.append(Frame(self.image_at(t), t, len(self.frames) + 1))
        return self.frames[-1]


class RenderingDotsCamera(DotsCamera):
    """A camera with the OffloadableRendering capability."""

    name = "rendering_dots_camera"
    offloaded = False

    def offload_rendering(self) -> None:
        self.offloaded = True


def faulty(faults: dict, seed: int = 1, drift_px_s: float = 0.0, inner: DotsCamera | None = None):
    camera = with_camera_faults(inner or DotsCamera.from_options(drift_px_s=drift_px_s),
                                CameraFaultsConfig.model_validate(faults))
    camera.connect()
    camera.start_run(context_for("camera", seed))
    return camera


def reads(camera, n: int) -> list[Frame]:
    return [camera.read() for _ in range(n)]


def run_lengths(flags) -> list[int]:
    """Lengths of the runs of True in a sequence of flags."""
    lengths, length = [], 0
    for flag in [*flags, False]:
        if flag:
            length += 1
        elif length:
            lengths.append(length)
            length = 0
    return lengths


# ----- faults that change which frame is delivered ------------------------------------------------

def test_a_dropped_frame_is_the_previous_frame_again():
    camera = faulty({"drop": {"rate": 0.3}}, drift_px_s=20.0)
    frames = reads(camera, 200)
    repeats = [i for i in range(1, len(frames)) if frames[i] is frames[i - 1]]
    assert camera.injected == {"drop": len(repeats)} and 40 <= len(repeats) <= 80
    fresh = [frame for i, frame in enumerate(frames) if i not in repeats]
    assert [f.seq for f in fresh] == list(range(1, len(fresh) + 1))  # nothing new, no new number
    for frame in fresh:  # a delivered frame is the camera's own, untouched
        assert np.array_equal(frame.image, camera.inner.image_at(frame.timestamp))


def test_a_frozen_frame_repeats_the_old_image_with_a_new_seq_and_time():
    camera = faulty({"freeze": {"rate": 0.1, "frames": 3}}, drift_px_s=20.0)
    frames = reads(camera, 200)
    frozen = [i for i in range(1, len(frames)) if np.array_equal(frames[i].image, frames[i - 1].image)]
    assert camera.injected == {"freeze": len(frozen)} and len(frozen) >= 15
    assert all(frames[i].seq == frames[i - 1].seq + 1 for i in range(1, len(frames)))
    assert all(frames[i].timestamp == camera.inner.frames[i].timestamp for i in range(len(frames)))
    # a freeze lasts 3 frames (the next may follow at once)
    assert set(run_lengths(np.isin(np.arange(200), frozen))) <= {3, 6, 9}


def test_a_latency_spike_delivers_frames_captured_delay_earlier_with_their_capture_times():
    camera = faulty({"latency": {"rate": 0.05, "delay_s": 0.1, "duration_s": 0.3}}, drift_px_s=20.0)
    frames = reads(camera, 300)
    inner = camera.inner.frames
    late = [i for i, f in enumerate(frames) if f.timestamp < inner[i].timestamp]
    waiting = [i for i in late if frames[i] is frames[i - 1]]  # a spike begins: nothing newer has arrived
    arrived = [i for i in late if i not in waiting]
    assert len(arrived) >= 20 and waiting and camera.injected == {"latency": len(late)}
    for i in arrived:
        assert inner[i].timestamp - frames[i].timestamp == pytest.approx(0.1, abs=1e-9)
        assert np.array_equal(frames[i].image, camera.inner.image_at(frames[i].timestamp))  # the true capture time
    stamps = [f.timestamp for f in frames]
    assert stamps == sorted(stamps)  # never older than a frame already delivered
    seqs = [f.seq for f in frames]
    assert all(b == a or (b == a + 1 and tb > ta)
               for a, b, ta, tb in zip(seqs, seqs[1:], stamps, stamps[1:], strict=False))
    assert frames[-1].timestamp == inner[-1].timestamp or late[-1] >= len(frames) - 16  # a spike ends


# ----- faults that change the pixels ------------------------------------------------------------

def test_pixel_noise_has_the_configured_sigma():
    camera = faulty({"noise": {"sigma": 6.0}})
    frame = camera.read()
    difference = frame.image.astype(float) - camera.inner.frames[0].image
    background = camera.inner.frames[0].image < BACKGROUND + 1  # no clipping at 255 there
    assert abs(difference[background].std() - 6.0) < 0.3 and abs(difference[background].mean()) < 0.3
    assert camera.injected == {"noise": 1}


def test_a_brightness_step_scales_and_offsets_the_image_for_its_duration():
    camera = faulty({"brightness": {"rate": 0.05, "gain": 0.5, "offset": 10, "duration_s": 0.2}})
    frames = reads(camera, 300)
    clean = camera.inner.frames[0].image
    stepped = [i for i, f in enumerate(frames) if not np.array_equal(f.image, clean)]
    assert camera.injected == {"brightness": len(stepped)} and len(stepped) >= 30
    expected = np.rint(clean.astype(np.float32) * 0.5 + 10).astype(np.uint8)
    assert all(np.array_equal(frames[i].image, expected) for i in stepped)
    # 0.2 s at 50 frames/s (the next step may follow at once)
    assert set(run_lengths(np.isin(np.arange(300), stepped))) <= {10, 20, 30}


def test_blur_lowers_the_dots_peak_for_its_frames():
    camera = faulty({"blur": {"rate": 0.05, "sigma_px": 2.0, "frames": 4}})
    frames = reads(camera, 200)
    clean = camera.inner.frames[0].image
    blurred = [i for i, f in enumerate(frames) if not np.array_equal(f.image, clean)]
    assert camera.injected == {"blur": len(blurred)} and len(blurred) >= 20
    expected = cv2.GaussianBlur(clean.astype(np.float32), (0, 0), 2.0, borderType=cv2.BORDER_REFLECT)
    for i in blurred:
        assert np.abs(frames[i].image.astype(float) - expected).max() <= 0.5 + 1e-3
        assert np.abs(frames[i].image.astype(int) - clean).max() > 50


# ----- the occluder and the distractor --------------------------------------------------------------

def dot_hidden(image: np.ndarray, centre, radius: float) -> bool:
    """No pixel within radius + 1 px of the dot's centre is brighter than the board."""
    rows, cols = np.mgrid[:image.shape[0], :image.shape[1]]
    near = np.hypot(cols + 0.5 - centre[0], rows + 0.5 - centre[1]) <= radius + 1
    return bool(image[near].max() <= BACKGROUND + 1)


def hidden_dots(image: np.ndarray) -> list[int]:
    return [k for k in range(4) if dot_hidden(image, DOTS[k], RADII[k])]


@pytest.mark.parametrize("shape", ["disc", "rectangle"])
def test_an_occluder_hides_one_dot_for_most_of_its_duration(shape):
    options = {"start_s": 0.4, "duration_s": 1.0, "size_px": 30, "shape": shape}
    if shape == "rectangle":
        options["height_px"] = 26
    camera = faulty({"occluder": options})
    frames = reads(camera, 100)  # 2 s
    clean = camera.inner.frames[0].image
    in_view = [i for i, f in enumerate(frames) if not np.array_equal(f.image, clean)]
    assert in_view == list(range(20, 70)) and camera.injected == {"occluder": 50}  # from 0.4 s for 1 s
    hidden = [hidden_dots(frames[i].image) for i in in_view]
    assert all(len(h) <= 1 for h in hidden)
    fully = [h for h in hidden if h]
    assert len(fully) >= 0.75 * len(in_view) and len({h[0] for h in fully}) == 1  # one dot, most of the time
    features = WhiteBlobs.from_options(count=4)
    assert not features.extract(frames[45]).all_valid  # the extractor loses it
    assert features.extract(frames[80]).all_valid


def test_an_occluder_per_dot_when_several_are_asked_for_and_the_seed_picks_them():
    picked = set()
    for seed in range(4):
        frames = reads(faulty({"occluder": {"start_s": 0.0, "duration_s": 1.0, "dots": 2, "size_px": 30}}, seed), 26)
        hidden = hidden_dots(frames[25].image)  # halfway
        assert len(hidden) == 2
        picked.add(tuple(hidden))
    assert len(picked) > 1


def test_an_occluder_too_small_for_the_dot_is_an_error_naming_the_option():
    camera = faulty({"occluder": {"start_s": 0.0, "duration_s": 1.0, "size_px": 8}})
    with pytest.raises(ConfigError, match=r"faults.camera.occluder.size_px: a disc of 8 x 8 px cannot hide the dot"):
        camera.read()


def test_a_distractor_too_large_for_the_inside_of_the_image_is_an_error_naming_the_option():
    camera = faulty({"distractor": {"radius_px": 70, "place": "inside"}})
    with pytest.raises(ConfigError, match=r"faults.camera.distractor.radius_px: a blob of radius 70 px does not fit"):
        camera.read()


def bright_components(image: np.ndarray):
    count, _, stats, centroids = cv2.connectedComponentsWithStats((image > 128).astype(np.uint8))
    return [(stats[k], centroids[k]) for k in range(1, count)]


def test_a_static_distractor_on_the_border_is_half_in_view_and_stays():
    camera = faulty({"distractor": {"radius_px": 8, "grey": 255, "start_s": 0.1, "duration_s": 0.5}})
    frames = reads(camera, 40)
    assert camera.injected == {"distractor": 25}
    assert np.array_equal(frames[4].image, camera.inner.frames[4].image)
    blobs = [bright_components(frames[i].image) for i in (5, 29)]
    assert [len(b) for b in blobs] == [5, 5]
    (stats, centre), = [(s, c) for s, c in blobs[0] if s[0] == 0 or s[1] == 0 or s[0] + s[2] == SIZE[1]
                        or s[1] + s[3] == SIZE[0]]
    assert stats[4] == pytest.approx(np.pi * 64 / 2, rel=0.2)  # half the disc
    assert any(np.allclose(c, centre) for _, c in blobs[1])  # static
    assert np.array_equal(frames[30].image, camera.inner.frames[30].image)  # gone after 0.5 s


def test_a_moving_distractor_inside_starts_clear_of_the_dots_and_moves_at_its_speed():
    camera = faulty({"distractor": {"radius_px": 5, "place": "inside", "speed_px_s": 40}}, seed=3)
    frames = reads(camera, 3)
    positions = []
    for frame in frames:
        extra = [c for s, c in bright_components(frame.image) if np.min(np.linalg.norm(DOTS - (c + 0.5), axis=1)) > 12]
        assert len(extra) == 1
        positions.append(extra[0])
    assert np.linalg.norm(positions[1] - positions[0]) == pytest.approx(40 * PERIOD_S, abs=0.15)
    assert camera.injected == {"distractor": 3}


# ----- determinism, the wrapper's contract ---------------------------------------------------------

ALL_FAULTS = {"drop": {"rate": 0.1}, "freeze": {"rate": 0.1}, "latency": {"rate": 0.1}, "noise": {"sigma": 2.0},
              "brightness": {"rate": 0.1}, "blur": {"rate": 0.1},
              "occluder": {"start_s": 0.2, "duration_s": 0.5, "size_px": 30},
              "distractor": {"radius_px": 4, "place": "inside", "speed_px_s": 30}}


def test_the_same_seed_gives_the_same_faulted_frames_and_another_seed_others():
    def run(seed):
        camera = faulty(ALL_FAULTS, seed, drift_px_s=5.0)
        return [(f.seq, f.timestamp, f.image.tobytes()) for f in reads(camera, 100)], camera.injected

    (first, counts), (again, counts_again), (other, _) = run(7), run(7), run(8)
    assert first == again and counts == counts_again and all(counts[name] > 0 for name in ALL_FAULTS)
    assert first != other


def test_a_new_run_starts_the_faults_afresh_from_its_seed():
    camera = faulty({"noise": {"sigma": 3.0}, "drop": {"rate": 0.2}}, seed=2)
    first = [f.image.tobytes() for f in reads(camera, 10)]
    camera.start_run(context_for("camera", 2))
    assert camera.injected == {"noise": 0, "drop": 0} and camera.last is None
    camera.inner.frames.clear()
    assert [f.image.tobytes() for f in reads(camera, 10)] == first


def test_the_wrapper_forwards_the_lifecycle_and_the_run_context():
    inner = DotsCamera()
    camera = with_camera_faults(inner, CameraFaultsConfig.model_validate({"noise": {"sigma": 1}}))
    assert not camera.is_connected and camera.name == "dots_camera+faults"
    camera.connect()
    assert camera.is_connected and inner.is_connected
    context = RunContext(11, np.random.default_rng(0))
    camera.start_run(context)
    assert inner.context is context  # the inner camera's own stream, as without faults
    check_camera_driver(camera)
    camera.close()
    assert not camera.is_connected and not inner.is_connected
    camera.close()  # twice is safe


def test_the_inner_cameras_capabilities_stay_visible_and_no_others_are_claimed():
    faults = CameraFaultsConfig.model_validate({"noise": {"sigma": 1}})
    rendering = with_camera_faults(RenderingDotsCamera(), faults)
    assert isinstance(rendering, OffloadableRendering) and isinstance(rendering, FaultInjectingCamera)
    rendering.offload_rendering()
    assert rendering.inner.offloaded
    plain = with_camera_faults(DotsCamera(), faults)
    assert not isinstance(plain, OffloadableRendering) and not isinstance(plain, Steppable)
    assert not hasattr(plain, "offload_rendering")
    assert type(with_camera_faults(RenderingDotsCamera(), faults)) is type(rendering)  # one class per kind


def test_the_session_wraps_the_camera_only_when_a_camera_fault_is_on(uvs_host, tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text(PIPELINE)
    plain = RunSession(load_pipeline(path, uvs_host))
    assert not isinstance(plain.camera, FaultInjectingCamera) and injected_counts(plain.camera) == {}
    faulted = RunSession(load_pipeline(path, uvs_host, ["faults.camera.drop.rate=0.1"]))
    assert isinstance(faulted.camera, FaultInjectingCamera) and faulted.stages["camera"] is faulted.camera
    assert isinstance(faulted.camera, OffloadableRendering)  # sapien_camera's capability
    assert faulted.camera.inner.name == "sapien_camera" and injected_counts(faulted.camera) == {"drop": 0}


# ----- validation ----------------------------------------------------------------------------------

PIPELINE = textwrap.dedent("""\
    arm: {type: sapien_arm}
    camera: {type: sapien_camera}
    features: {type: white_blobs}
    estimator: {type: kalman, init: identity}
    controller: {type: proportional}
    task:
      desired: {features: [1, 2, 3, 4, 5, 6, 7, 8]}
""")


def test_uvs_validate_names_the_key_and_line_of_a_bad_faults_block(tmp_path, capsys):
    path = tmp_path / "p.yaml"
    path.write_text(PIPELINE + textwrap.dedent("""\
        faults:
          camera:
            drop: {rate: 1.5}
            blurr: {sigma_px: 2}
            occluder:
              shape: disc
              height_px: 10
    """))
    assert uvs_main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"faults.camera.drop.rate at {path}:10:" in err and "less than or equal to 1" in err
    assert f"faults.camera.blurr at {path}:11:5: unknown key; did you mean 'blur'?" in err
    assert f"faults.camera.occluder.height_px at {path}:14:7:" in err
    assert "height_px is for shape: rectangle only" in err


def test_one_set_turns_a_fault_on_and_is_validated_like_the_file(tmp_path, capsys):
    path = tmp_path / "p.yaml"
    path.write_text(PIPELINE)
    assert uvs_main(["validate", str(path), "--set", "faults.camera.noise.sigma=2"]) == 0
    assert uvs_main(["validate", str(path), "--set", "faults.camera.noise.sigma=-1"]) == 2
    assert "faults.camera.noise.sigma at --set faults.camera.noise.sigma=-1" in capsys.readouterr().err
    assert CameraFaultsConfig().active == [] and not CameraFaultsConfig().on


def test_the_camera_faults_suite_turns_on_one_fault_class_per_scenario(uvs_host):
    from uvs_core.bench.suite import load_suite
    loaded = load_suite("benchmarks/suites/camera_faults.yaml", uvs_host)
    active = {scenario: pipeline.config.faults.camera.active for (_, scenario), pipeline in loaded.pipelines.items()}
    assert active.pop("no_faults") == []
    assert active.pop("feature_outliers") == []  # a fault of the features (faults.feature_outliers), not the camera
    assert sorted(name for faults in active.values() for name in faults) == sorted(
        ["drop", "freeze", "latency", "noise", "brightness", "blur", "occluder", "occluder",
         "distractor", "distractor", "distractor"])


# ----- closed loop ----------------------------------------------------------------------------------

@pytest.mark.sim
@needs_sim
def test_the_fast_example_still_converges_with_pixel_noise(uvs_host, tmp_path):
    from uvs_core.runtime.runner import run_pipeline
    # Short: from 15 % of the example's way to the goal, to 0.5 px (~520 steps; the whole way to
    # 0.1 px takes ~930 steps with or without this noise).
    overrides = [f"record.dir={tmp_path}", "record.name=noisy", "record.progress=false", "record.plots=false",
                 "faults.camera.noise.sigma=2", "task.start.joints=[-0.2536, -1.5237, 2.229, -2.276, -1.5708, -0.0179]",
                 "task.tolerance_px=0.5", "task.hold_steps=10", "task.max_steps=650"]
    result = run_pipeline(load_pipeline("examples/four_dots_fast.yaml", uvs_host, overrides))
    summary = json.loads((tmp_path / "noisy" / "summary.json").read_text())
    assert result.exit_code == 0 and summary["converged"], summary["end_reason"]
    assert summary["final_true_error_px"] < 0.6
    frames = summary["camera_faults_injected"]["noise"]
    assert frames > summary["steps"] and list(summary["camera_faults_injected"]) == ["noise"]
