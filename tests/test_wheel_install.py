"""uvs installed from a wheel (not editable) into a fresh venv, used from a directory outside the
checkout that holds only copies of examples/ and schemas/: the package carries everything else."""

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest
from installed_wheel import ROOT

from uvs_core import DISTRIBUTION, __version__
from uvs_core.errors import ExitCode

BUILTIN_PLUGINS = {"estimators", "markers", "opencv_camera", "projected_sim", "proportional", "sapien_sim",
                   "serial_arm", "white_blobs"}


@pytest.fixture
def outside(tmp_path):
    for folder in ("examples", "schemas"):
        shutil.copytree(ROOT / folder, tmp_path / folder)
    return tmp_path


def uvs(installed, cwd, *args, disable=""):
    env = {**os.environ, "UVS_DISABLE_PLUGINS": disable}
    return subprocess.run([str(installed.uvs), *args], capture_output=True, text=True, cwd=cwd, env=env, timeout=600)


def package_files(installed, cwd) -> list[Path]:
    """The __init__.py files of uvs_core and uvs_plugins as the installed interpreter imports them."""
    code = "import uvs_core, uvs_plugins; print(uvs_core.__file__); print(uvs_plugins.__file__)"
    out = subprocess.run([str(installed.python), "-c", code], capture_output=True, text=True, cwd=cwd, check=True)
    return [Path(line) for line in out.stdout.split()]


def test_the_package_is_imported_from_the_venv_not_the_checkout(installed_venv, outside):
    files = package_files(installed_venv, outside)
    venv_dir = installed_venv.python.parent.parent
    assert all(venv_dir in f.parents and ROOT not in f.parents for f in files), files


def test_the_packages_are_marked_typed(installed_venv, outside):
    files = package_files(installed_venv, outside)
    assert all((f.parent / "py.typed").is_file() for f in files), files


def test_version_and_plugins(installed_venv, outside):
    assert uvs(installed_venv, outside, "--version").stdout.strip() == f"uvs ({DISTRIBUTION}) {__version__}"
    rows = json.loads(uvs(installed_venv, outside, "plugins", "--json").stdout)
    builtin = {r["name"]: r for r in rows if r["package"] == DISTRIBUTION}
    assert set(builtin) == BUILTIN_PLUGINS
    assert all(r["status"] == "ok" and r["version"] == __version__ for r in builtin.values()), builtin


def test_the_examples_validate_and_the_installed_plugins_give_the_committed_schemas(installed_venv, outside):
    for example in sorted((outside / "examples").glob("*.yaml")):
        port = ["--set", "arm.port=/dev/pts/0"] if "arm:\n  type: serial_arm" in example.read_text() else []
        result = uvs(installed_venv, outside, "validate", f"examples/{example.name}", *port)
        assert result.returncode == 0 and "valid" in result.stdout, result.stderr
    # The schema holds every built-in plugin's options, so the wheel lacks none of them (the example
    # plugin installed beside it is left out of the comparison).
    check = uvs(installed_venv, outside, "schema", "--check", disable="broyden_example")
    assert check.returncode == 0 and check.stdout.count("up to date") == 2, check.stdout + check.stderr


@pytest.mark.sim
def test_a_short_lockstep_run_stops_cleanly_not_converged(installed_venv, outside):
    if not installed_venv.has_sapien:
        pytest.skip("SAPIEN is not installed in the test environment, so not in the fresh one either")
    result = uvs(installed_venv, outside, "run", "examples/four_dots.yaml", "--set", "task.max_steps=5",
                 "--set", "record.dir=runs", "--set", "record.name=short", "--set", "record.plots=false")
    assert result.returncode == ExitCode.NOT_CONVERGED, result.stdout + result.stderr
    assert "NOT CONVERGED" in result.stdout
    run_dir = outside / "runs" / "short"
    assert len((run_dir / "steps.jsonl").read_text().splitlines()) == 5
    assert json.loads((run_dir / "summary.json").read_text())["converged"] is False


def test_the_wheel_declares_its_licence_and_python_versions(installed_venv):
    code = (f"import json; from importlib.metadata import metadata; m = metadata({DISTRIBUTION!r}); "
            "print(json.dumps({k: m.get_all(k) for k in ('License-Expression', 'License-File', 'Classifier')}))")
    meta = json.loads(subprocess.run([str(installed_venv.python), "-c", code], capture_output=True, text=True,
                                     check=True).stdout)
    assert meta["License-Expression"] == ["MIT"] and meta["License-File"] == ["LICENSE"]
    assert "Programming Language :: Python :: 3.11" in meta["Classifier"]
