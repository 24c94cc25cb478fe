"""A real third-party plugin: README's example distribution is pip-installed, with its dependency on
uvs resolved to a wheel of this checkout (tests/installed_wheel.py), discovered through the `uvs`
entry-point group, validated and run."""

import json
import subprocess

import pytest
from installed_wheel import ROOT

from uvs_core.errors import ExitCode


def uvs(installed, *args, check=True):
    return subprocess.run([str(installed.uvs), *args], capture_output=True, text=True, cwd=ROOT, check=check)


def test_uvs_plugins_lists_the_installed_plugin(installed_venv):
    rows = json.loads(uvs(installed_venv, "plugins", "--json").stdout)
    row = next(r for r in rows if r["name"] == "broyden_example")
    assert row["package"] == "uvs-broyden-example" and row["version"] == "0.1.0" and row["status"] == "ok"
    assert {r["package"] for r in rows} == {"uvs-broyden-example", "uvs-servo"}  # its dependency, not PyPI's `uvs`
    assert row["stages"] == [{"kind": "estimator", "name": "broyden_example",
                              "class": "uvs_broyden_example.GuardedBroyden"}]


def test_the_plugin_passes_conformance(installed_venv):
    code = ("import uvs_broyden_example as m; from uvs_core.testing import check_stage_class; "
            "check_stage_class(m.GuardedBroyden); print('conforms')")
    out = subprocess.run([str(installed_venv.python), "-c", code], capture_output=True, text=True, check=True).stdout
    assert "conforms" in out


def test_pipeline_selecting_it_validates_and_its_options_are_checked(installed_venv):
    example = "examples/four_dots.yaml"
    ok = uvs(installed_venv, "validate", example, "--set", "estimator={type: broyden_example, alpha: 0.2}")
    assert "estimator=broyden_example" in ok.stdout
    bad = uvs(installed_venv, "validate", example, "--set", "estimator={type: broyden_example, alpah: 0.2}",
              check=False)
    assert bad.returncode == 2 and "estimator.alpah" in bad.stderr and "did you mean 'alpha'" in bad.stderr


@pytest.mark.parametrize("example", ["examples/four_dots.yaml", "examples/four_dots_fast.yaml"])
def test_selecting_it_by_type_as_the_readme_writes_it(installed_venv, example):
    ok = uvs(installed_venv, "validate", example, "--set", "estimator.type=broyden_example",
             "--set", "estimator.alpha=0.2")
    assert "estimator=broyden_example" in ok.stdout
    assert ok.stderr.startswith("note: estimator.type=broyden_example: dropped estimator.")
    assert ok.stderr.count("\n") == 1
    assert "estimator.alpha" not in ok.stderr and "(options of " in ok.stderr


@pytest.mark.sim
def test_a_run_executes_the_plugin_code(installed_venv, tmp_path):
    if not installed_venv.has_sapien:
        pytest.skip("SAPIEN is not installed in the test environment, so not in the fresh one either")
    result = uvs(installed_venv, "run", "examples/four_dots.yaml", "--set", "estimator={type: broyden_example}",
                 "--set", "task.max_steps=25", "--set", f"record.dir={tmp_path}", "--set", "record.name=broyden",
                 "--set", "record.plots=false", check=False)
    run_dir = tmp_path / "broyden"
    assert result.returncode == ExitCode.NOT_CONVERGED, result.stderr  # 25 steps: ran, did not finish
    assert (run_dir / "steps.jsonl").exists(), result.stderr
    goal = json.loads((run_dir / "goal.json").read_text())
    assert len(goal["probes"]) == 6  # the kit's probe_moves ran (init: explore, one move per joint)
    rows = [json.loads(line) for line in (run_dir / "steps.jsonl").read_text().splitlines()]
    assert len(rows) == 25
    assert "skipped" in rows[-1]["estimator_info"]  # the kit's estimate record
    assert rows[-1]["J_hat"] != rows[0]["J_hat"]  # the plugin's correct() ran: the kit alone never changes J
    assert rows[-1]["error_px"] < rows[0]["error_px"]
