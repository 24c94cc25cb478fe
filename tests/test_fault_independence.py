"""Each fault draws from its own random stream: turning one fault on leaves the draws of another
unchanged (a fault suite compares scenarios that differ by one fault, on the same seeds). Camera
faults (uvs_core.faults) per fault; the servo loop's feature outliers (FeatureFaults) on a stream
of their own, drawn at every sample whatever the features and the rate."""

from __future__ import annotations

import numpy as np
import pytest

from uvs_core.config.model import FaultsConfig
from uvs_core.context import RunContext, seeded_rng
from uvs_core.faults.camera import FaultInjectingCamera
from uvs_core.faults.config import CameraFaultsConfig
from uvs_core.faults.feature_outliers import FeatureFaults
from uvs_core.records import Features, Frame

READS, PERIOD_S = 200, 0.02


class GreyCamera:
    """A camera whose frames are a flat grey 100 (no clipping by any fault here), a new array
    each read, 50 frames/s."""

    def __init__(self):
        self.seq = 0

    def start_run(self, context) -> None:
        self.seq = 0

    def read(self) -> Frame:
        self.seq += 1
        return Frame(np.full((24, 32), 100, np.uint8), timestamp=self.seq * PERIOD_S, seq=self.seq)


def delivered(faults: dict, seed: int = 11) -> list[Frame]:
    camera = FaultInjectingCamera(GreyCamera(), CameraFaultsConfig.model_validate(faults))  # type: ignore[arg-type]
    camera.start_run(RunContext(seed, seeded_rng(seed, "camera")))
    return [camera.read() for _ in range(READS)]


def dropped(frames: list[Frame]) -> list[int]:
    """The reads that delivered no new frame (the seq of the read before)."""
    return [k for k in range(1, len(frames)) if frames[k].seq == frames[k - 1].seq]


NOISE = {"noise": {"sigma": 4.0}}
# a brightness step and a blur that change nothing in a flat grey image: only their draws remain
NEUTRAL = {"brightness": {"rate": 0.2, "gain": 1.0, "duration_s": 0.1}, "blur": {"rate": 0.2, "sigma_px": 1.0}}


def test_pixel_noise_is_the_same_whichever_image_faults_are_on():
    alone = [f.image for f in delivered(NOISE)]
    with_others = [f.image for f in delivered({**NOISE, **NEUTRAL})]
    assert not np.array_equal(alone[0], alone[1])  # the noise differs from frame to frame
    for a, b in zip(alone, with_others, strict=True):
        np.testing.assert_array_equal(a, b)
    assert not np.array_equal(alone[5], [f.image for f in delivered(NOISE, seed=12)][5])  # and with the seed


def test_the_dropped_reads_are_the_same_whichever_other_faults_are_on():
    alone = dropped(delivered({"drop": {"rate": 0.2}}))
    assert 20 < len(alone) < 60  # about 0.2 of 199 reads
    others = {"freeze": {"rate": 0.05}, **NOISE, **NEUTRAL, "distractor": {"radius_px": 3.0}}
    assert dropped(delivered({"drop": {"rate": 0.2}, **others})) == alone
    # a latency spike repeats frames of its own: every dropped read is still among the repeats
    late = dropped(delivered({"drop": {"rate": 0.2}, "latency": {"rate": 0.05}, **others}))
    assert set(alone) <= set(late) and len(late) > len(alone)


def test_the_faults_of_the_camera_do_not_move_the_feature_outliers():
    # the loop draws outliers from seeded_rng(seed, "faults"), the camera from its own stream
    assert seeded_rng(5, "faults").random() != seeded_rng(5, "camera_faults").random()
    delivered({"drop": {"rate": 0.5}, **NOISE}, seed=5)  # draws of the camera's stream
    first = FeatureFaults(FaultsConfig.model_validate({"feature_outliers": {"rate": 0.1}}), seeded_rng(5, "faults"))
    assert first.rng.random() == seeded_rng(5, "faults").random()


def features(valid: bool = True) -> Features:
    f = np.arange(8, dtype=float)
    mask = np.ones(4, bool)
    mask[2] = valid
    return Features(f=f, valid=mask, timestamp=0.0, seq=0, frame_seq=0)


def outliers(rate: float, invalid_at=()) -> list[np.ndarray | None]:
    faults = FeatureFaults(FaultsConfig.model_validate({"feature_outliers": {"rate": rate, "min_px": 5,
                                                                             "max_px": 9}}), seeded_rng(9, "faults"))
    out = []
    for k in range(300):
        sample = features(valid=k not in invalid_at)
        result = faults.apply(sample)
        out.append(None if result is sample else result.f - sample.f)
    return out


def test_feature_outliers_of_a_higher_rate_include_those_of_a_lower_one():
    low, high = outliers(0.05), outliers(0.3)
    hits_low = [k for k, d in enumerate(low) if d is not None]
    assert 5 < len(hits_low) < 30 and sum(d is not None for d in high) > 2 * len(hits_low)
    for k in hits_low:  # the same draw: hit at 0.05 is a hit at 0.3, with the same displacement
        np.testing.assert_array_equal(low[k], high[k])
        assert 5 <= np.linalg.norm(low[k]) <= 9 and np.count_nonzero(low[k]) <= 2


def test_a_sample_with_a_lost_point_takes_its_draws_too():
    base = outliers(0.3)
    lost = outliers(0.3, invalid_at=range(10, 20))
    assert all(d is None for d in lost[10:20])  # no outlier on a sample with a lost point
    for a, b in zip(base[20:], lost[20:], strict=True):  # and the samples after keep their draws
        assert (a is None and b is None) or np.array_equal(a, b)


@pytest.mark.parametrize("other", [{"drop": {"rate": 0.3}}, {"latency": {"rate": 0.2, "delay_s": 0.05}}])
def test_a_freeze_starts_at_the_same_reads_whatever_else_is_on(other):
    def freezes(frames):  # a read that stamps the previous image as new
        return [k for k in range(1, len(frames)) if frames[k].seq != frames[k - 1].seq
                and frames[k].image is frames[k - 1].image]
    alone = freezes(delivered({"freeze": {"rate": 0.05, "frames": 2}}))
    both = freezes(delivered({"freeze": {"rate": 0.05, "frames": 2}, **other}))
    assert alone and set(both) <= set(alone), (alone, both)


@pytest.mark.parametrize("other", [{"drop": {"rate": 0.3}}, {"freeze": {"rate": 0.1, "frames": 3}}])
def test_a_brightness_step_hits_the_same_frames_whatever_else_is_on(other):
    def dimmed(frames):  # the capture times of new frames the step darkened (grey 100 -> 50; not frozen)
        return {round(f.timestamp, 6) for k, f in enumerate(frames)
                if f.image[0, 0] == 50 and (k == 0 or f.image is not frames[k - 1].image)}
    step = {"brightness": {"rate": 0.1, "gain": 0.5, "duration_s": 0.06}}
    alone, both = dimmed(delivered(step)), dimmed(delivered({**step, **other}))
    assert len(alone) > 20 and both and both <= alone, (sorted(alone), sorted(both))
