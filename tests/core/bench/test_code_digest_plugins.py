"""The code digest of stages from plugins packaged otherwise than as a regular package: a compiled
top-level module (its file's bytes count) and a namespace package (its Python files, in each of
its folders); and the files of a package besides its Python: data and C sources count, what a
build or an import leaves does not."""

from __future__ import annotations

import sys
import types

from test_trial_details import fake_module, stage_class

from uvs_core.bench.trials import code_digest


def test_a_compiled_plugin_module_is_digested_by_its_file(tmp_path, monkeypatch):
    library = tmp_path / "acme_compiled.cpython-311-x86_64-linux-gnu.so"
    library.write_bytes(b"\x7fELF one")
    fake_module(monkeypatch, "acme_compiled", library)
    first = code_digest([stage_class("acme_compiled")])
    library.write_bytes(b"\x7fELF two")
    assert code_digest([stage_class("acme_compiled")]) != first


def test_a_namespace_package_plugin_is_digested_by_its_files_in_every_folder(tmp_path, monkeypatch):
    """A namespace package (no __init__.py) has no file, only the folders of its path."""
    for folder in ("one", "two"):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / f"{folder}.py").write_text("# one\n")
    package = types.ModuleType("acme_ns")
    package.__path__ = [str(tmp_path / "one"), str(tmp_path / "two")]
    monkeypatch.setitem(sys.modules, "acme_ns", package)
    first = code_digest([stage_class("acme_ns.one")])
    (tmp_path / "two" / "two.py").write_text("# two\n")  # the other folder's file
    assert code_digest([stage_class("acme_ns.one")]) != first


def test_a_packages_data_and_c_sources_are_digested_and_its_build_output_is_not(tmp_path, monkeypatch):
    """A fitted model, a URDF or a kernel's C source decides a trial as its Python does: changing one
    reruns the trial. Bytecode and a compiled extension differ from machine to machine: not counted."""
    package = tmp_path / "acme_data"
    (package / "__pycache__").mkdir(parents=True)
    files = {"__init__.py": "# one\n", "model.json": "{}", "arm.urdf": "<robot/>", "kernel.c": "int f;"}
    for name, text in files.items():
        (package / name).write_text(text)
    fake_module(monkeypatch, "acme_data", package / "__init__.py")
    cls = stage_class("acme_data")
    before = code_digest([cls])
    (package / "__pycache__" / "model.cpython-311.pyc").write_bytes(b"bytecode")
    (package / "kernel.cpython-311-x86_64-linux-gnu.so").write_bytes(b"\x7fELF")
    assert code_digest([cls]) == before
    for name in ("model.json", "arm.urdf", "kernel.c"):
        (package / name).write_text(files[name] + " ")
        assert code_digest([cls]) != before, name
        before = code_digest([cls])
