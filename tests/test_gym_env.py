"""uvs/FourDots-v0 (uvs_plugins.gym_env): passes Gymnasium's env checker; seeded resets are
deterministic; the proportional law on the true Jacobian converges in it (terminated); zero
action is truncated at the step limit; losing the dots ends the episode at the cost of staying;
close() closes the SAPIEN world. Skipped where the `gym` extra (gymnasium) is absent."""

from __future__ import annotations

import numpy as np
import pytest

from uvs_core.errors import DependencyNotInstalled, DeviceError

gymnasium = pytest.importorskip("gymnasium", reason="the `gym` extra (gymnasium) is not installed")

pytestmark = pytest.mark.sim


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


@pytest.mark.filterwarnings("ignore:.*normalized space:UserWarning")  # the Box is in rad/s on purpose
def test_passes_gymnasiums_env_checker(env):
    from gymnasium.utils.env_checker import check_env
    check_env(env.unwrapped, skip_render_check=False)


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


def test_a_still_arm_is_truncated_at_the_step_limit(env):
    env.reset(seed=1)
    for step in range(1, 41):
        _, reward, terminated, truncated, info = env.step(np.zeros(6, np.float32))
        assert not terminated
        assert truncated == (step == 40)
    assert reward == pytest.approx(-info["error_px"])


def test_losing_the_dots_ends_the_episode_at_the_cost_of_the_steps_left(env):
    env.reset(seed=2)
    for step in range(1, 41):  # noqa: B007 - read after the loop
        _, reward, terminated, truncated, info = env.step(env.action_space.high)  # 3.15 rad/s on every joint
        if terminated or truncated:
            break
    assert terminated and not truncated and info["lost"] and not info["converged"]
    assert step < 40
    assert reward == pytest.approx(-info["error_px"] * (40 - step + 1))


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
