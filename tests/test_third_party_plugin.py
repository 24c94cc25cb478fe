"""A real third-party plugin: README's example distribution is built, pip-installed into a
throwaway directory, discovered through the `uvs` entry-point group, validated and run."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from readme import readme_block

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def plugin_site(tmp_path_factory):
    """A directory holding the installed example plugin; put it on PYTHONPATH to 'install' it."""
    source = tmp_path_factory.mktemp("uvs-broyden-example")
    (source / "uvs_broyden_example.py").write_text(readme_block("example-plugin-module"))
    (source / "pyproject.toml").write_text(readme_block("example-plugin-pyproject"))
    site = tmp_path_factory.mktemp("site")
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation",
                    "--target", str(site), str(source)], check=True, capture_output=True)
    return site


def uvs(site, *args, check=True):
    env = {**os.environ, "PYTHONPATH": str(site)}
    return subprocess.run([sys.executable, "-m", "uvs_core.cli", *args], capture_output=True, text=True,
                          env=env, cwd=ROOT, check=check)


def test_uvs_plugins_lists_the_installed_plugin(plugin_site):
    rows = json.loads(uvs(plugin_site, "plugins", "--json").stdout)
    row = next(r for r in rows if r["name"] == "broyden_example")
    assert row["package"] == "uvs-broyden-example" and row["version"] == "0.1.0" and row["status"] == "ok"
    assert row["stages"] == [{"kind": "estimator", "name": "broyden_example",
                              "class": "uvs_broyden_example.GuardedBroyden"}]


def test_the_plugin_passes_conformance(plugin_site):
    code = ("import uvs_broyden_example as m; from uvs_core.testing import check_stage_class; "
            "check_stage_class(m.GuardedBroyden); print('conforms')")
    out = subprocess.run([sys.executable, "-c", code], env={**os.environ, "PYTHONPATH": str(plugin_site)},
                         capture_output=True, text=True, check=True).stdout
    assert "conforms" in out


def test_pipeline_selecting_it_validates_and_its_options_are_checked(plugin_site):
    example = "examples/four_dots.yaml"
    ok = uvs(plugin_site, "validate", example, "--set", "estimator={type: broyden_example, alpha: 0.2}")
    assert "estimator=broyden_example" in ok.stdout
    bad = uvs(plugin_site, "validate", example, "--set", "estimator={type: broyden_example, alpah: 0.2}", check=False)
    assert bad.returncode == 2 and "estimator.alpah" in bad.stderr and "did you mean 'alpha'" in bad.stderr


@pytest.mark.sim
def test_a_run_executes_the_plugin_code(plugin_site, tmp_path):
    result = uvs(plugin_site, "run", "examples/four_dots.yaml", "--set", "estimator={type: broyden_example}",
                 "--set", "task.max_steps=25", "--set", f"record.dir={tmp_path}", "--set", "record.name=broyden",
                 "--set", "record.plots=false", check=False)
    run_dir = tmp_path / "broyden"
    assert (run_dir / "steps.jsonl").exists(), result.stderr
    goal = json.loads((run_dir / "goal.json").read_text())
    assert len(goal["probes"]) == 6  # the plugin's probe_moves ran
    rows = [json.loads(line) for line in (run_dir / "steps.jsonl").read_text().splitlines()]
    assert len(rows) == 25
    assert rows[-1]["estimator_info"]["broyden_example_updates"] > 0  # the plugin's own update ran
    assert rows[-1]["J_hat"] != rows[0]["J_hat"]  # and changed the estimate
    assert rows[-1]["error_px"] < rows[0]["error_px"]
