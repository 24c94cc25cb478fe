"""The camera faults' parts on their own, with known answers: the wrapper's forwarding property,
the capabilities it finds (data members too), its close, its faults timed from the run's first
frame; which frame a read delivers (a drop, a freeze, a spike with nothing newer) and what the
spike buffer keeps; a blur's frames counted down, drawn for only when none is left; a bounce
between two walls; the distractor's path, its placement clear of the dots (or the clearest place)
and on a border, on each edge and either way along it; the occluder's sweep, reach and shape;
a feature outlier's seeded size and direction."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Protocol

import numpy as np
import pytest

from uvs_core.capabilities import OffloadableRendering
from uvs_core.config.model import FaultsConfig
from uvs_core.context import RunContext, seeded_rng
from uvs_core.errors import ConfigError
from uvs_core.faults import camera as camera_module
from uvs_core.faults import image_ops
from uvs_core.faults.config import BlurFaults, CameraFaultsConfig, DistractorFaults, OccluderFaults
from uvs_core.faults.delivery import FrameDelivery
from uvs_core.faults.feature_outliers import FeatureFaults
from uvs_core.faults.image_faults import Blur
from uvs_core.faults.overlays import DISTRACTOR_CLEARANCE_PX, BlobPath, Distractor, Occluder, Sweep, reflect
from uvs_core.records import Features, Frame
from uvs_core.stages import CameraDriver
from uvs_core.testing.synthetic_images import render_discs


def test_a_forwarded_capability_reads_the_wrapped_cameras_attribute():
    prop = camera_module._forwarded("offload_rendering")
    wrapper = SimpleNamespace(inner=SimpleNamespace(offload_rendering="the inner camera's"))
    assert prop.__get__(wrapper) == "the inner camera's"
    assert prop.__doc__ == "the wrapped camera's offload_rendering"


def test_a_closed_wrapper_is_not_connected():
    inner = SimpleNamespace(close=lambda: None)
    camera = camera_module.FaultInjectingCamera(inner, CameraFaultsConfig())  # type: ignore[arg-type]
    camera._connected = True
    camera.close()
    assert camera.is_connected is False


def frame(t: float, seq: int) -> Frame:
    return Frame(np.zeros((2, 2), np.uint8), t, seq)


def test_a_latency_spike_with_nothing_newer_arrived_repeats_the_last_frame():
    faults = CameraFaultsConfig.model_validate({"latency": {"rate": 1.0, "delay_s": 0.1, "duration_s": 1.0}})
    delivery = FrameDelivery(faults, {"latency": np.random.default_rng(0)})
    last = frame(1.0, 1)
    assert delivery.choose(last, None).kind == "new"
    late = delivery.choose(frame(1.02, 2), last)  # 1.02 - 0.1 is before every frame but the last one
    assert (late.kind, late.source, late.fault) == ("repeat", last, "latency")


class Draws:
    """A generator of the test's: random() gives the listed values in turn and counts its calls."""

    def __init__(self, *values: float):
        self.values, self.calls = list(values), 0

    def random(self) -> float:
        self.calls += 1
        return self.values.pop(0)


def blur(rate: float, frames: int, draws: Draws) -> Blur:
    return Blur(BlurFaults(rate=rate, frames=frames), draws)  # type: ignore[arg-type]


def test_a_blur_lasts_its_frames_and_draws_again_only_once_it_is_over():
    draws = Draws(0.1, 0.9, 0.2)  # 0.1 < 0.5: a blur starts; 0.9: none; 0.2: another starts
    fault = blur(0.5, 3, draws)
    acts = [fault.acts(0.0, np.zeros((2, 2), np.uint8)) for _ in range(7)]
    assert acts == [True, True, True, False, True, True, True] and draws.calls == 3


def test_a_blur_of_one_frame_acts_on_the_frame_it_starts_and_one_of_rate_0_never():
    assert [blur(1.0, 1, Draws(0.5, 0.5)).acts(0.0, np.zeros(1)) for _ in range(1)] == [True]
    never = blur(0.0, 5, Draws(*[0.0001] * 4))
    assert [never.acts(0.0, np.zeros(1)) for _ in range(4)] == [False] * 4


@pytest.mark.parametrize("x, lo, hi, folded", [(17.0, 2.0, 10.0, 3.0), (12.0, 0.0, 10.0, 8.0), (-3.0, 0.0, 10.0, 3.0),
                                               (25.0, 0.0, 10.0, 5.0), (6.0, 2.0, 10.0, 6.0), (5.0, 4.0, 4.0, 4.0)])
def test_reflect_bounces_between_the_walls(x, lo, hi, folded):
    assert reflect(x, lo, hi) == pytest.approx(folded)


def test_the_distractor_moves_at_its_velocity_and_bounces_in_its_box():
    path = BlobPath(np.array([5.0, 5.0]), np.array([3.0, -2.0]), np.array([2.0, 2.0]), np.array([20.0, 20.0]))
    np.testing.assert_allclose(path.at(2.0), [11.0, 3.0])
    np.testing.assert_allclose(path.at(3.0), [14.0, 5.0])  # v: 5 - 6 = -1, 3 below the wall at 2, bounced to 5


def distractor(seed: int, **options) -> Distractor:
    return Distractor(DistractorFaults.model_validate(options), np.random.default_rng(seed))


def test_an_inside_distractor_on_an_image_without_dots_goes_anywhere_inside():
    blob = distractor(3, radius_px=5, place="inside")
    path = blob._plan(np.zeros((60, 80), np.uint8))
    assert (path.start >= [6.0, 6.0]).all() and (path.start <= [74.0, 54.0]).all()


def test_an_inside_distractor_keeps_clear_of_the_dots_or_takes_the_clearest_place():
    image = render_discs((60, 80), np.array([[40.0, 30.0]]), np.array([6.0]), supersample=2)
    for seed in range(5):
        start = distractor(seed, radius_px=4, place="inside")._plan(image).start
        assert np.linalg.norm(start - [40.0, 30.0]) - 4.0 >= DISTRACTOR_CLEARANCE_PX + 6.0  # clear of the disc
    crowded = render_discs((30, 30), np.array([[15.0, 15.0]]), np.array([9.0]), supersample=2)
    blob = distractor(1, radius_px=6, place="inside")  # no place inside is clear of a dot that size
    start = blob._plan(crowded).start
    tries = np.random.default_rng(1)
    tries.uniform(0.0, 2.0 * np.pi)  # the direction, drawn first
    candidates = [tries.uniform([7.0, 7.0], [23.0, 23.0]) for _ in range(200)]
    farthest = max(candidates, key=lambda point: np.linalg.norm(point - [15.0, 15.0]))
    np.testing.assert_allclose(start, farthest)


def border_paths(**options) -> list[tuple[int, BlobPath]]:
    return [(seed, distractor(seed, place="border", **options)._on_border(80, 60, options["radius_px"]))
            for seed in range(24)]


def test_a_border_distractor_is_centred_on_one_of_the_four_edges_and_moves_along_it_either_way():
    edges, directions = set(), set()
    for seed, path in border_paths(radius_px=5, speed_px_s=10):
        (u, v), (du, dv) = path.start, path.velocity
        edge = {v == 0.0: "top", v == 60.0: "bottom", u == 0.0: "left", u == 80.0: "right"}.get(True)
        assert edge is not None, (seed, path.start)
        edges.add(edge)
        along, speed, length = (u, du, 80.0) if edge in ("top", "bottom") else (v, dv, 60.0)
        assert 5.0 <= along <= length - 5.0 and abs(speed) == 10.0, (seed, path)
        assert (dv if edge in ("top", "bottom") else du) == 0.0  # no speed across its edge
        directions.add(np.sign(speed))
        assert (path.lo == path.hi)[1 if edge in ("top", "bottom") else 0]  # it stays on its edge
    assert edges == {"top", "bottom", "left", "right"} and directions == {-1.0, 1.0}


def test_a_border_distractor_wider_than_its_edge_sits_at_the_edges_middle():
    for seed, path in border_paths(radius_px=50):
        u, v = path.start
        middle = 40.0 if v in (0.0, 60.0) else 30.0
        assert (u if v in (0.0, 60.0) else v) == pytest.approx(middle), seed


def test_an_inside_distractor_moves_in_any_direction_within_its_box():
    quadrants = set()
    for seed in range(16):
        path = distractor(seed, radius_px=5, place="inside", speed_px_s=10)._plan(np.zeros((40, 60, 3), np.uint8))
        assert np.linalg.norm(path.velocity) == pytest.approx(10.0)
        quadrants.add(tuple(np.sign(path.velocity)))
        np.testing.assert_array_equal(path.lo, [6.0, 6.0])
        np.testing.assert_array_equal(path.hi, [54.0, 34.0])
    assert quadrants == {(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)}


def test_an_inside_distractor_that_just_fits_stays_at_the_middle():
    path = distractor(0, radius_px=5, place="inside")._plan(np.zeros((12, 12), np.uint8))
    np.testing.assert_array_equal(path.start, [6.0, 6.0])


def test_the_distractor_is_painted_where_its_path_is_since_it_appeared():
    blob = distractor(2, radius_px=3, place="inside", speed_px_s=8, start_s=1.0, grey=200)
    raw = np.zeros((40, 60), np.uint8)
    assert blob.acts(1.0, raw)
    image = blob.paint(raw.astype(np.float32), 2.5)
    rows, cols = np.indices(image.shape)
    centroid = np.array([(image * (cols + 0.5)).sum(), (image * (rows + 0.5)).sum()]) / image.sum()
    np.testing.assert_allclose(centroid, blob.path.at(1.5), atol=0.05)  # type: ignore[union-attr]
    assert image.max() == pytest.approx(200.0)


@pytest.mark.parametrize("fault, message", [
    (lambda: distractor(0, radius_px=3), "distractor: paint() before acts() planned the path"),
    (lambda: occluder(0), "occluder: paint() before acts() planned the sweeps")])
def test_painting_before_the_fault_acted_is_an_error(fault, message):
    with pytest.raises(RuntimeError) as caught:
        fault().paint(np.zeros((4, 4), np.float32), 0.0)
    assert str(caught.value) == message


def occluder(seed: int, **options) -> Occluder:
    return Occluder(OccluderFaults.model_validate({"duration_s": 2.0, "start_s": 1.0, **options}),
                    np.random.default_rng(seed))


def test_a_sweep_enters_hides_the_dot_whole_crosses_and_leaves():
    sweep = Sweep(np.array([10.0, 10.0]), np.array([1.0, 0.0]), cover=2.0, free=5.0)
    at = {phase: sweep.centre_at(phase)[0] for phase in (0.0, 0.1, 0.5, 0.9, 1.0)}
    assert at == pytest.approx({0.0: 5.0, 0.1: 8.0, 0.5: 10.0, 0.9: 12.0, 1.0: 15.0})


@pytest.mark.parametrize("shape, direction, reach", [
    ("disc", (1.0, 0.0), (7.0, 13.0)), ("disc", (0.6, 0.8), (7.0, 13.0)), ("rectangle", (1.0, 0.0), (7.0, 13.0)),
    ("rectangle", (0.6, 0.8), (2.5, 10.0)), ("rectangle", (0.0, 1.0), (2.0, 8.0))])
def test_an_occluder_hides_a_dot_up_to_its_reach_along_the_sweep(shape, direction, reach):
    blocker = occluder(0, shape=shape, size_px=20, height_px=None if shape == "disc" else 10)
    assert blocker._reach(np.array(direction), 3.0) == pytest.approx(reach)


def test_an_occluder_that_only_just_covers_the_dot_is_refused_and_a_little_larger_is_not():
    dot = [image_ops.BrightDot(np.array([30.0, 20.0]), 10.0)]
    with pytest.raises(ConfigError) as caught:
        occluder(0, size_px=20)._plan(dot)
    assert str(caught.value.problems[0]) == ("faults.camera.occluder.size_px: a disc of 20 x 20 px cannot hide the "
                                             "dot at (30, 20) px, 20 px across with its edge: give a larger size")
    assert len(occluder(0, size_px=21)._plan(dot)) == 1


def test_occluders_sweep_distinct_dots_in_every_direction():
    dots = [image_ops.BrightDot(np.array([10.0 * i, 5.0]), 2.0) for i in range(4)]
    quadrants = set()
    for seed in range(12):
        sweeps = occluder(seed, dots=4, size_px=10)._plan(dots)
        assert sorted(s.dot[0] for s in sweeps) == [0.0, 10.0, 20.0, 30.0]
        quadrants |= {tuple(np.sign(s.direction)) for s in sweeps}
    assert quadrants == {(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)}


def test_occluders_sweep_in_directions_drawn_uniformly_round_the_circle():
    dots = [image_ops.BrightDot(np.array([10.0 * i, 5.0]), 2.0) for i in range(4)]
    angles = np.array([np.arctan2(*s.direction[::-1]) % (2 * np.pi)
                       for seed in range(200) for s in occluder(seed, dots=4, size_px=10)._plan(dots)])
    quarters = np.histogram(angles, bins=4, range=(0.0, 2 * np.pi))[0] / angles.size
    np.testing.assert_allclose(quarters, 0.25, atol=0.05)  # 800 directions: 0.015 standard deviation
    assert np.mean(angles < 1.0) > 0.1  # the first radian too (1 / 2 pi = 0.16)


def test_an_occluder_waits_for_dots_in_view_then_paints_its_shape_where_the_sweep_is():
    blocker = occluder(4, size_px=16, shape="rectangle", height_px=12, grey=30)
    assert not blocker.acts(1.5, np.zeros((40, 60), np.uint8))  # no dot yet: no sweep planned
    image = render_discs((40, 60), np.array([[30.0, 20.0]]), np.array([3.0]), supersample=2)
    assert blocker.acts(1.6, image)
    white = np.full((40, 60), 255.0, np.float32)
    painted = blocker.paint(white.copy(), 2.0)  # phase 0.5: centred on the dot
    dark = painted < 255.0
    assert (255.0 - painted).sum() / (255.0 - 30.0) == pytest.approx(16 * 12)  # its area, edge pixels in part
    assert painted.min() == pytest.approx(30.0)
    rows, cols = np.nonzero(dark)
    weights = 255.0 - painted[dark]
    centre = [(weights * (cols + 0.5)).sum() / weights.sum(), (weights * (rows + 0.5)).sum() / weights.sum()]
    np.testing.assert_allclose(centre, blocker.sweeps[0].centre_at(0.5), atol=0.05)  # type: ignore[index]


def test_a_disc_occluder_paints_a_disc():
    blocker = occluder(4, size_px=10, grey=0)
    blocker.sweeps = [Sweep(np.array([30.0, 20.0]), np.array([1.0, 0.0]), cover=1.0, free=9.0)]
    painted = blocker.paint(np.full((40, 60), 255.0, np.float32), 2.0)
    assert (255.0 - painted).sum() / 255.0 == pytest.approx(np.pi * 25.0, rel=0.02)


class Moving(Protocol):
    """A capability of the test's with a data member as well as a method."""

    speed: float

    def go(self) -> None: ...


def test_a_capabilitys_members_are_its_methods_and_its_data_members():
    assert camera_module._members(Moving) == ["go", "speed"]
    assert camera_module._members(OffloadableRendering) == ["offload_rendering"]


def test_a_camera_has_a_capability_whose_data_member_it_holds_even_when_none(monkeypatch):
    monkeypatch.setattr(camera_module, "CAPABILITIES", (Moving,))

    class Still(SimpleNamespace):
        speed = None

        def go(self) -> None: ...

    assert camera_module._capabilities_of(Still()) == (Moving,)  # type: ignore[arg-type]
    assert camera_module._capabilities_of(SimpleNamespace()) == ()  # type: ignore[arg-type]


class LateCamera(CameraDriver):
    """Frames of one bright dot, the first captured at t = 100 s, one every 20 ms."""

    name = "late_camera"

    def _connect(self, resources) -> None:
        self.count = 0

    def _close(self) -> None:
        pass

    def read(self) -> Frame:
        self.count += 1
        image = render_discs((40, 60), np.array([[30.0, 20.0]]), np.array([4.0]), supersample=2)
        return Frame(image, 100.0 + 0.02 * (self.count - 1), self.count)


def test_the_image_faults_are_timed_from_the_runs_first_frame_and_the_wrapper_keeps_the_context():
    faults = CameraFaultsConfig.model_validate({"occluder": {"start_s": 0.04, "duration_s": 0.1, "size_px": 30}})
    camera = camera_module.with_camera_faults(LateCamera(), faults)
    camera.connect()
    context = RunContext(3, np.random.default_rng(0))
    camera.start_run(context)
    assert camera.context is context
    for _ in range(10):
        camera.read()
    assert camera.injected == {"occluder": 5}  # the frames 0.04, 0.06, 0.08, 0.10 and 0.12 s after the first


def test_the_faults_of_a_camera_not_started_are_those_of_seed_0_each_from_its_own_stream():
    faults = CameraFaultsConfig.model_validate({"drop": {"rate": 0.5}, "noise": {"sigma": 2.0}})
    unstarted = camera_module.with_camera_faults(LateCamera(), faults)
    started = camera_module.with_camera_faults(LateCamera(), faults)
    started.start_run(RunContext(0, np.random.default_rng(0)))
    names = list(CameraFaultsConfig.model_fields)
    seeds = seeded_rng(0, camera_module.RNG_STREAM).integers(2**63, size=len(names))  # one per fault, in order
    for camera in (unstarted, started):
        assert camera.delivery.rngs["drop"].random() == np.random.default_rng(seeds[names.index("drop")]).random()
        (noise,) = camera.image_faults
        assert noise.rng.random() == np.random.default_rng(seeds[names.index("noise")]).random()


def test_an_occluder_in_the_middle_of_its_window_hides_its_dot_however_late_the_first_frame():
    faults = CameraFaultsConfig.model_validate({"occluder": {"start_s": 0.04, "duration_s": 0.1, "size_px": 30}})
    camera = camera_module.with_camera_faults(LateCamera(), faults)
    camera.connect()
    camera.start_run(RunContext(3, np.random.default_rng(0)))
    frames = [camera.read() for _ in range(6)]  # the last captured 0.1 s after the first: phase 0.6
    assert image_ops.find_bright_dots(frames[0].image) and not image_ops.find_bright_dots(frames[5].image)


def test_a_freeze_is_drawn_for_from_the_first_read_and_the_spike_buffer_is_bounded():
    draws = Draws(*[0.9] * 5)
    delivery = FrameDelivery(CameraFaultsConfig.model_validate({"freeze": {"rate": 0.5}}),
                             {"freeze": draws})  # type: ignore[dict-item]
    deliver(delivery, [0.02 * k for k in range(5)])
    assert draws.calls == 5
    long = FrameDelivery(CameraFaultsConfig.model_validate({"latency": {"rate": 0.0001, "delay_s": 5.0}}),
                         {"latency": np.random.default_rng(0)})
    deliver(long, [0.01 * k for k in range(300)])  # 3 s at 100 frames/s, all within the delay
    assert len(long.buffer) == 256


def deliver(delivery: FrameDelivery, times) -> None:
    """Reads of frames captured at `times`, each after the one before."""
    last = None
    for k, t in enumerate(times):
        raw = frame(t, k + 1)
        delivery.choose(raw, last)
        last = raw


def test_during_a_spike_no_new_one_is_drawn_and_the_buffer_keeps_one_frame_before_the_delay():
    faults = CameraFaultsConfig.model_validate({"latency": {"rate": 0.5, "delay_s": 0.1, "duration_s": 0.1}})
    draws = Draws(0.0, *[0.9] * 20)  # a spike at the first frame, none after
    delivery = FrameDelivery(faults, {"latency": draws})  # type: ignore[dict-item]
    deliver(delivery, [0.02 * k for k in range(11)])
    assert draws.calls == 11 - 4  # the spike's frames 0.02 to 0.08 s draw nothing
    assert [f.timestamp for f in delivery.buffer] == pytest.approx([0.1, 0.12, 0.14, 0.16, 0.18, 0.2])


@pytest.mark.parametrize("fault, kind", [("drop", "repeat"), ("freeze", "frozen")])
def test_a_dropped_read_repeats_the_last_frame_and_a_frozen_one_restamps_the_new(fault, kind):
    options = {"drop": {"rate": 1.0}, "freeze": {"rate": 1.0, "frames": 2}}[fault]
    delivery = FrameDelivery(CameraFaultsConfig.model_validate({fault: options}), {fault: np.random.default_rng(0)})
    last, raw = frame(0.0, 1), frame(0.02, 2)
    delivery.choose(last, None)
    chosen = delivery.choose(raw, last)
    assert (chosen.kind, chosen.source, chosen.fault) == (kind, last if fault == "drop" else raw, fault)


def features(n: int = 4) -> Features:
    return Features(f=np.arange(2.0 * n), valid=np.ones(n, bool), timestamp=0.0, seq=1)


def test_an_outlier_moves_one_point_by_the_seeded_size_and_direction():
    faults = FeatureFaults(FaultsConfig.model_validate({"feature_outliers": {"rate": 1.0, "min_px": 5, "max_px": 9}}),
                           np.random.default_rng(4))
    moved = faults.apply(features())
    draws = np.random.default_rng(4)  # the same draws, in their order: hit, point, size, direction
    draws.random()
    point, size, angle = draws.integers(4), draws.uniform(5, 9), draws.uniform(0, 2 * np.pi)
    expected = features().f
    expected[2 * point:2 * point + 2] += size * np.array([np.cos(angle), np.sin(angle)])
    np.testing.assert_allclose(moved.f, expected)
    assert faults.injected == 1


def test_outliers_point_in_directions_drawn_uniformly_round_the_circle():
    faults = FeatureFaults(FaultsConfig.model_validate({"feature_outliers": {"rate": 1.0, "min_px": 1, "max_px": 1}}),
                           np.random.default_rng(0))
    steps = np.array([faults.apply(features(1)).f - features(1).f for _ in range(800)])
    angles = np.arctan2(steps[:, 1], steps[:, 0]) % (2 * np.pi)
    quarters = np.histogram(angles, bins=4, range=(0.0, 2 * np.pi))[0] / angles.size
    np.testing.assert_allclose(quarters, 0.25, atol=0.05)
    assert np.mean(angles < 1.0) > 0.1
