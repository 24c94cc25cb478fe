"""A frozen sensor (the last image stamped as new) must not teach the estimator that the joints
move nothing: a sample of the same image as the frame before is not fed, and an exploratory move
whose features did not change is made again."""

import json

import numpy as np
import pytest

from uvs_core.errors import ExitCode
from uvs_core.runtime import task
from uvs_core.runtime.recorder import read_steps
from uvs_core.runtime.runner import run_pipeline
from uvs_core.testing import kinematic_world


def probes_of(result) -> list[dict]:
    return json.loads((result.run_dir / "goal.json").read_text())["probes"]


def test_an_exploratory_move_seen_through_a_frozen_camera_is_measured_on_a_new_image_at_rest(fake_host, tmp_path,
                                                                                              monkeypatch):
    # frame 2 starts the first exploratory move; frames 3-8 repeat its image (the whole move and
    # the first frame at rest): the end is measured on the first new image, at rest (in one try)
    monkeypatch.setattr(task, "PROBE_ATTEMPTS", 1)
    result = run_pipeline(kinematic_world.fake_pipeline(fake_host, str(tmp_path), name="rest", mode="lockstep",
                                                        camera="frozen_frames: [3, 9]"))
    assert result.exit_code == ExitCode.OK, result.summary["end_reason"]
    first = probes_of(result)[0]
    world = kinematic_world.WORLDS[-1]
    np.testing.assert_allclose(first["f1"], world.image_points(np.asarray(first["q1"])), atol=1e-9)


def test_a_frame_dropped_in_the_middle_of_an_exploratory_move_costs_no_wait_at_rest(fake_host, tmp_path):
    # frame 4, in the middle of the first move, repeats frame 3 (a dropped frame); the move's last
    # image is new, and at rest the camera repeats it as a camera watching a still arm does: the end
    # is measured at once, not after schedule.feature_loss_timeout_s (2 s) of waiting for a change
    def first_probe(name, camera):
        result = run_pipeline(kinematic_world.fake_pipeline(fake_host, str(tmp_path), name=name, mode="lockstep",
                                                            camera=camera, max_steps=5))
        return probes_of(result)[0]

    clean = first_probe("clean", "pose_images: true")
    dropped = first_probe("dropped", "pose_images: true, frozen_frames: [4, 5]")
    assert dropped["t1"] - dropped["t0"] == pytest.approx(clean["t1"] - clean["t0"])
    assert dropped["f1"] == clean["f1"]


def test_an_exploratory_move_frozen_for_longer_than_the_wait_is_made_again(fake_host, tmp_path, monkeypatch):
    # frozen for longer than schedule.feature_loss_timeout_s (2 s, 100 frames): the end is taken
    # on the old image after the wait, the move measures nothing, and it is made again
    frozen = "frozen_frames: [3, 150]"
    result = run_pipeline(kinematic_world.fake_pipeline(fake_host, str(tmp_path), name="again", mode="lockstep",
                                                        camera=frozen))
    assert result.exit_code == ExitCode.OK, result.summary["end_reason"]
    assert all(np.any(np.asarray(p["f1"]) != np.asarray(p["f0"])) for p in probes_of(result))
    monkeypatch.setattr(task, "PROBE_ATTEMPTS", 1)  # without the second try, that move measures nothing
    once = run_pipeline(kinematic_world.fake_pipeline(fake_host, str(tmp_path), name="once", mode="lockstep",
                                                      camera=frozen, max_steps=5))
    assert np.array_equal(probes_of(once)[0]["f1"], probes_of(once)[0]["f0"])


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_frozen_frames_while_servoing_are_not_fed_to_the_estimator(fake_host, tmp_path, mode):
    result = run_pipeline(kinematic_world.fake_pipeline(fake_host, str(tmp_path), name="servo", mode=mode,
                                                       camera="frozen_frames: [60, 72]"))
    assert result.exit_code == ExitCode.OK, result.summary["end_reason"]
    assert result.summary["samples_unchanged"] >= 3
    fed = [i for row in read_steps(result.run_dir) for i in row["increments"]]
    assert fed and not any(np.array_equal(i["f0"], i["f1"]) for i in fed)
