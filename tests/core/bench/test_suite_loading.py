"""Loading a suite (uvs_core/bench/suite.py): the overrides every trial runs in order, which
(variant, scenario) pairs get a pipeline, a failing pipeline named with both places, random starts
refused by an arm that cannot draw them or a goal without joints, and the load-time draw check
shared by pipelines with the same world, camera and goal."""

from __future__ import annotations

import pytest
from checkout import ROOT

from uvs_core.bench import suite as suite_module
from uvs_core.bench.suite import PROJECTED_WORLD, load_suite
from uvs_core.errors import ConfigError
from uvs_core.testing import kinematic_world

FAST = ROOT / "examples" / "four_dots_fast.yaml"
WIDE = "{random: {roll_deg: [-120, 120], tilt_deg: 20, lateral_m: 0.1, distance_m: [0.35, 1.0]}}"


def write(tmp_path, text: str):
    path = tmp_path / "suite.yaml"
    path.write_text(text)
    return path


def the_one_problem(path, host) -> str:
    """The single problem loading the suite reports."""
    with pytest.raises(ConfigError) as caught:
        load_suite(path, host)
    problem, = map(str, caught.value.problems)
    return problem


def test_the_overrides_of_a_trial_in_order_world_suite_variant_scenario(uvs_host, tmp_path):
    path = write(tmp_path, f"""\
name: s
pipeline: {FAST}
world: projected
set: [task.max_steps=11]
variants:
  - {{name: a, set: [controller.gain=0.4]}}
  - {{name: b}}
scenarios:
  - {{name: x, set: [task.hold_steps=3], variants: [a]}}
  - {{name: y}}
""")
    loaded = load_suite(path, uvs_host)
    a, b = loaded.suite.variants
    x, y = loaded.suite.scenarios
    assert loaded.overrides(a, x) == (*PROJECTED_WORLD, "task.max_steps=11", "controller.gain=0.4", "task.hold_steps=3")
    assert loaded.overrides(b, y) == (*PROJECTED_WORLD, "task.max_steps=11")
    assert sorted(loaded.pipelines) == [("a", "x"), ("a", "y"), ("b", "y")]  # x runs variant a only
    assert loaded.pipelines[("a", "x")].config.task.hold_steps == 3
    assert loaded.pipelines[("b", "y")].config.controller.gain != 0.4
    assert loaded.pipeline_path(a) == FAST.resolve()


def test_a_pipeline_that_fails_is_named_with_its_variant_and_scenario(uvs_host, tmp_path):
    path = write(tmp_path, f"""\
name: s
pipeline: {FAST}
variants:
  - name: good
  - name: bad
    set: [controller.gain=-1]
scenarios:
  - name: x
  - name: y
""")
    with pytest.raises(ConfigError) as caught:
        load_suite(path, uvs_host)
    problems = [str(p) for p in caught.value.problems]
    assert len(problems) == 2 and all("controller.gain" in p for p in problems)
    assert problems[0].endswith(f"(in variants.1 (bad) at {path}:5:5 in scenario 'x' at {path}:8:5)")
    assert problems[1].endswith(f"(in variants.1 (bad) at {path}:5:5 in scenario 'y' at {path}:9:5)")


def test_random_starts_need_an_arm_that_draws_them(fake_host, tmp_path):
    (tmp_path / "pipeline.yaml").write_text(kinematic_world.pipeline_text(tmp_path / "runs", mode="lockstep"))
    path = write(tmp_path, f"""\
name: s
pipeline: pipeline.yaml
variants: [{{name: v}}]
scenarios:
  - {{name: wide, start: {WIDE}}}
""")
    problem = the_one_problem(path, fake_host)
    assert problem.startswith(f"scenarios.0.start.random at {path}:5:")
    assert "cannot draw random starts (a simulated arm such as sapien_arm can)" in problem and "variant 'v'" in problem


def test_random_starts_need_the_goal_as_joints(uvs_host, tmp_path):
    goal = "[300, 200, 340, 200, 340, 240, 300, 240]"
    path = write(tmp_path, f"""\
name: s
pipeline: {FAST}
world: projected
variants:
  - name: by_features
    pipeline: {ROOT / "examples" / "four_dots.yaml"}
    set: ["task.desired={{features: {goal}}}"]
scenarios:
  - {{name: wide, start: {WIDE}}}
""")
    problem = the_one_problem(path, uvs_host)
    assert problem.startswith(f"scenarios.0.start.random at {path}:9:")
    assert "random starts need the goal pose: variant 'by_features' gives task.desired.features, not from_joints" \
        in problem


def test_pipelines_with_the_same_world_camera_and_goal_share_one_draw_check(uvs_host, tmp_path, monkeypatch):
    from uvs_plugins.projected_sim.arm import ProjectedArm
    calls = []
    real = ProjectedArm.random_start.__func__

    def counted(cls, configs, desired, rng, distribution, max_draws):
        calls.append(max_draws)
        return real(cls, configs, desired, rng, distribution, max_draws=max_draws)
    monkeypatch.setattr(ProjectedArm, "random_start", classmethod(counted))
    path = write(tmp_path, f"""\
name: s
pipeline: {FAST}
world: projected
first_seed: 3
variants:
  - name: fast
  - name: rls
    set: ["estimator={{type: rls}}"]
  - name: wider_image
    set: [camera.width=800]
scenarios:
  - {{name: wide, start: {WIDE}}}
  - {{name: also_wide, start: {WIDE}}}
""")
    load_suite(path, uvs_host)
    assert calls == [suite_module.LOAD_CHECK_DRAWS] * 2  # fast and rls share one; another camera is another


def test_a_start_no_draw_passes_names_the_seed_it_sampled_from(uvs_host, tmp_path):
    path = write(tmp_path, f"""\
name: s
pipeline: {FAST}
world: projected
first_seed: 5
variants: [{{name: a}}, {{name: b}}]
scenarios:
  - {{name: near, start: {{random: {{distance_m: [0.1, 0.2]}}}}}}
""")
    problem = the_one_problem(path, uvs_host)  # both variants: the same problem, once
    assert f"no acceptable start in {suite_module.LOAD_CHECK_DRAWS} draws" in problem
    assert problem.endswith("(sampled from seed 5 when the suite loads)")


def test_a_suite_that_is_not_a_mapping_or_has_bad_keys_is_named_by_line(uvs_host, tmp_path):
    with pytest.raises(ConfigError) as caught:
        load_suite(write(tmp_path, "- just\n- a list\n"), uvs_host)
    assert str(caught.value.problems[0]).endswith("a suite file must be a mapping")
    assert f"{tmp_path / 'suite.yaml'}:1:1" in str(caught.value.problems[0])
    with pytest.raises(ConfigError) as caught:
        load_suite(write(tmp_path, f"name: s\npipeline: {FAST}\ntrials: 0\nvariants: []\nscenarios: [{{name: x}}]\n"),
                   uvs_host)
    lines = [p.line for p in caught.value.problems]
    assert len(lines) == 2 and lines == sorted(lines)  # trials (line 3) before variants (line 4)
