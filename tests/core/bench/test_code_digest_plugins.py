"""The code digest of stages from plugins packaged otherwise than as a regular package: a compiled
top-level module (its file's bytes count) and a namespace package (its Python files, in each of
its folders)."""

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
