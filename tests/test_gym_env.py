"""uvs/FourDots-v0 (uvs_plugins.gym_env): passes Gymnasium's env checker; seeded resets are
deterministic; the proportional law on the true Jacobian converges in it (terminated); zero
action is truncated at the step limit; losing the dots ends the episode at the cost of staying;
close() closes the SAPIEN world. The same env over another pipeline's stages (the kinematic test
world, no SAPIEN), and pipelines it cannot run refused at their line. Skipped where the `gym`
extra (gymnasium) is absent."""

from __future__ import annotations

import numpy as np
import pytest

from uvs_core.errors import ConfigError, DependencyNotInstalled, DeviceError
from uvs_core.testing import kinematic_world
from uvs_core.testing.kinematic_world import Q_GOAL, Q_START, SQUARE

gymnasium = pytest.importorskip("gymnasium", reason="the `gym` extra (gymnasium) is not installed")

sim = pytest.mark.sim  # the tests of the default pipeline, which renders with SAPIEN


def make(**kwargs):
    import uvs_plugins.gym_env  # noqa: F401 - registers uvs/FourDots-v0
    try:
        return gymnasium.make("uvs/FourDots-v0", **kwargs)
    except (DependencyNotInstalled, DeviceError) as exc:  # no SAPIEN, or no Vulkan device to render
        pytest.skip(f"cannot render with SAPIEN here: {exc}")


@pytest.fixture(scope="module")
def env():
    environment = make(max_steps=40)
    yield environment
    environment.close()


def near_goal():
    from uvs_plugins.sapien_sim.geometry.scenario import PAPER_DESIRED_JOINTS
    return PAPER_DESIRED_JOINTS + np.array([0.03, -0.02, 0.02, 0.0, 0.0, 0.05])


@sim
@pytest.mark.filterwarnings("ignore:.*normalized space:UserWarning")  # the Box is in rad/s on purpose
def test_passes_gymnasiums_env_checker(env):
    from gymnasium.utils.env_checker import check_env
    check_env(env.unwrapped, skip_render_check=False)


@sim
def test_the_same_seed_gives_the_same_start_and_the_same_steps(env):
    first, _ = env.reset(seed=11)
    actions = [np.full(6, 0.05 * k, np.float32) for k in range(3)]
    after_first = [env.step(a)[0] for a in actions]
    second, _ = env.reset(seed=11)
    after_second = [env.step(a)[0] for a in actions]
    other, _ = env.reset(seed=12)
    for key in ("features", "joints"):
        np.testing.assert_array_equal(first[key], second[key])
        for a, b in zip(after_first, after_second, strict=False):
            np.testing.assert_array_equal(a[key], b[key])
    assert not np.array_equal(first["joints"], other["joints"])
    assert env.observation_space.contains(first)


@sim
def test_the_proportional_law_on_the_true_jacobian_converges():
    env = make(max_steps=150)
    arm = env.unwrapped.arm
    observation, info = env.reset(seed=0, options={"start_joints": near_goal()})
    start_error = info["error_px"]
    f_star = env.unwrapped.f_star
    for _ in range(150):
        J = arm.true_jacobian(observation["joints"].astype(float))
        u = 4.0 * np.linalg.pinv(J) @ (f_star - observation["features"])
        observation, reward, terminated, truncated, info = env.step(u.astype(np.float32))
        assert reward == pytest.approx(-info["error_px"])
        if terminated or truncated:
            break
    assert start_error > 10 and terminated and not truncated
    assert info["converged"] and info["error_px"] < env.unwrapped.tolerance_px
    assert info["true_error_px"] < 1.0
    env.close()


@sim
def test_a_still_arm_is_truncated_at_the_step_limit(env):
    env.reset(seed=1)
    for step in range(1, 41):
        _, reward, terminated, truncated, info = env.step(np.zeros(6, np.float32))
        assert not terminated
        assert truncated == (step == 40)
    assert reward == pytest.approx(-info["error_px"])


@sim
def test_losing_the_dots_ends_the_episode_at_the_cost_of_the_steps_left(env):
    env.reset(seed=2)
    for step in range(1, 41):  # noqa: B007 - read after the loop
        _, reward, terminated, truncated, info = env.step(env.action_space.high)  # 3.15 rad/s on every joint
        if terminated or truncated:
            break
    assert terminated and not truncated and info["lost"] and not info["converged"]
    assert step < 40
    assert reward == pytest.approx(-info["error_px"] * (40 - step + 1))


@sim
def test_close_stops_the_arm_and_closes_the_world():
    environment = make(max_steps=5)
    world = environment.unwrapped.arm.world
    environment.reset(seed=0)
    environment.close()
    assert world.closed and not environment.unwrapped.arm.is_connected


def test_a_missing_gym_extra_is_named(monkeypatch):
    import importlib
    import sys
    monkeypatch.setitem(sys.modules, "gymnasium", None)  # import gymnasium now raises ImportError
    monkeypatch.delitem(sys.modules, "uvs_plugins.gym_env", raising=False)
    with pytest.raises(DependencyNotInstalled, match=r"needs gymnasium, the `gym` extra: pip install"):
        importlib.import_module("uvs_plugins.gym_env")


# -- the env over another pipeline: the kinematic world's arm, camera and features ------------------

def kinematic_env(tmp_path, *overrides, text=None, **kwargs):
    """uvs/FourDots-v0 over uvs_core.testing.kinematic_world's pipeline (fake_arm: velocity limit
    2 rad/s, no random starts, no ground truth; fake_camera: 640x480; fake_dots: 4 points)."""
    import uvs_plugins.gym_env  # noqa: F401 - registers uvs/FourDots-v0
    path = tmp_path / "kinematic.yaml"
    path.write_text(text or kinematic_world.pipeline_text(tmp_path / "runs", mode="lockstep"))
    return gymnasium.make("uvs/FourDots-v0", pipeline=path, overrides=list(overrides),
                          plugins=["uvs_core.testing.kinematic_world"], **kwargs)


def fake_jacobian(world, q):
    """d image_points / dq of the kinematic world: A + B diag(cos(q - Q_GOAL)), px/rad."""
    return world.A + world.B * np.cos(q - Q_GOAL)


def test_the_spaces_goal_and_start_come_from_the_pipelines_stages(tmp_path):
    env = kinematic_env(tmp_path, "arm.velocity_limit_rad_s=1.5")
    try:
        assert env.action_space == gymnasium.spaces.Box(-1.5, 1.5, shape=(6,), dtype=np.float32)
        features, joints = env.observation_space["features"], env.observation_space["joints"]
        np.testing.assert_array_equal(features.high, np.tile([640, 480], 4))
        np.testing.assert_array_equal(joints.low, np.full(6, -np.pi, np.float32))
        np.testing.assert_allclose(env.unwrapped.f_star, SQUARE, atol=1e-9)  # taught at task.desired.from_joints
        for seed in (0, 1):  # fake_arm draws no random starts: every reset starts at task.start.joints
            observation, info = env.reset(seed=seed)
            np.testing.assert_array_equal(observation["joints"], Q_START.astype(np.float32))
        assert info["true_error_px"] is None and info["lost"] is None  # no ground truth in this world
        start_image = kinematic_world.WORLDS[-1].image_points(Q_START)
        assert info["error_px"] == pytest.approx(np.linalg.norm(SQUARE - start_image))
    finally:
        env.close()


@pytest.mark.filterwarnings("ignore:.*normalized space:UserWarning")
def test_the_kinematic_env_passes_gymnasiums_env_checker(tmp_path):
    from gymnasium.utils.env_checker import check_env
    env = kinematic_env(tmp_path, render_mode="rgb_array")
    try:
        check_env(env.unwrapped, skip_render_check=False)
        env.reset(seed=0)
        image = env.render()  # fake_camera's gray frame as RGB
        assert image.shape == (480, 640, 3) and image.dtype == np.uint8
    finally:
        env.close()


def test_an_action_is_held_for_one_control_period_of_the_pipeline(tmp_path):
    env = kinematic_env(tmp_path, control_period_s=0.05)
    try:
        env.reset(seed=0)
        action = np.array([0.5, -0.5, 0.25, 0, 0, 3.0], np.float32)  # the last beyond the 2 rad/s Box
        observation, *_ = env.step(action)
        world = kinematic_world.WORLDS[-1]
        expected = Q_START + 0.05 * np.clip(action.astype(float), -2, 2)
        np.testing.assert_allclose(world.q, expected, atol=1e-12)
        np.testing.assert_allclose(observation["features"], world.image_points(world.q), rtol=1e-6)
    finally:
        env.close()


def test_the_law_on_the_kinematic_worlds_jacobian_converges_and_a_still_arm_is_truncated(tmp_path):
    env = kinematic_env(tmp_path, max_steps=60, tolerance_px=0.5)
    try:
        observation, _ = env.reset(seed=0)
        world, f_star = kinematic_world.WORLDS[-1], env.unwrapped.f_star
        for step in range(1, 61):  # noqa: B007 - read after the loop
            u = 5.0 * np.linalg.pinv(fake_jacobian(world, world.q)) @ (f_star - observation["features"])
            observation, reward, terminated, truncated, info = env.step(u.astype(np.float32))
            if terminated or truncated:
                break
        assert terminated and not truncated and info["converged"] and step < 60
        assert info["error_px"] < 0.5 and reward == pytest.approx(-info["error_px"])
        env.reset(seed=0)
        for step in range(1, 61):
            *_, terminated, truncated, info = env.step(np.zeros(6, np.float32))
            assert not terminated and truncated == (step == 60)
    finally:
        env.close()


def test_a_pipeline_whose_arm_is_not_a_simulator_is_refused_at_its_line(tmp_path):
    """A pipeline `uvs run` takes (a hardware arm in realtime, the goal given as features): the
    env, which steps the clock and places the arm, refuses it before connecting anything."""
    text = kinematic_world.pipeline_text(tmp_path / "runs", mode="realtime", arm_type="serial_arm",
                                         arm="port: /dev/ttyUSB9")
    given_goal = ["task.desired.from_joints=null", f"task.desired.features={SQUARE.tolist()}", "task.start.joints=null"]
    with pytest.raises(ConfigError, match=r"^arm.type at .*kinematic.yaml:2:\d+: .*arm type 'serial_arm' is not a "
                                          r"simulator \(Steppable and Placeable\)$"):
        kinematic_env(tmp_path, *given_goal, text=text)


def test_an_arm_without_random_starts_needs_a_start_and_takes_no_start_distribution(tmp_path):
    with pytest.raises(ConfigError, match=r"^task.start.joints at .*kinematic.yaml:\d+:\d+: arm type 'fake_arm' "
                                          r"draws no random starts: give the env a start"):
        kinematic_env(tmp_path, "task.start.joints=null")
    with pytest.raises(ValueError, match=r"^starts: arm type 'fake_arm' draws no random starts here"):
        kinematic_env(tmp_path, starts={"roll_deg": [-10, 10]})


def test_an_override_that_does_not_validate_is_named():
    import uvs_plugins.gym_env  # noqa: F401 - registers uvs/FourDots-v0
    with pytest.raises(ConfigError, match=r"task.max_steps at --set task.max_steps=0: .*greater than or equal to 1"):
        gymnasium.make("uvs/FourDots-v0", max_steps=0)


def test_a_goal_given_as_features_is_the_envs_goal(tmp_path):
    goal = SQUARE + 5.0
    env = kinematic_env(tmp_path, "task.desired.from_joints=null", f"task.desired.features={goal.tolist()}")
    try:
        np.testing.assert_array_equal(env.unwrapped.f_star, goal)
        observation, info = env.reset(seed=0)
        assert info["error_px"] == pytest.approx(np.linalg.norm(goal - observation["features"]), rel=1e-6)
        assert info["true_error_px"] is None
    finally:
        env.close()


@sim
def test_the_pipelines_camera_faults_are_injected():
    env = make(max_steps=5, overrides=["faults.camera.drop.rate=1.0"])  # each read delivers the frame before
    try:
        first, _ = env.reset(seed=0)
        moved, *_ = env.step(np.full(6, 0.5, np.float32))
        assert not np.allclose(moved["joints"], first["joints"], atol=1e-3)  # the arm moved, the image did not
        np.testing.assert_array_equal(moved["features"], first["features"])
    finally:
        env.close()
