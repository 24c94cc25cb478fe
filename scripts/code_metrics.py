"""Size and shape of the code, for the architecture notes: lines and the largest classes of a
folder, and the import cycles among the modules of uvs_core and uvs_plugins (imports inside
functions included: a cycle there is still two modules that need each other).

    python scripts/code_metrics.py [FOLDER ...]     # default: uvs_core/runtime plugins/sapien_sim
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = {"uvs_core": ROOT / "uvs_core", "uvs_plugins": ROOT / "plugins"}


def module_files() -> dict[str, Path]:
    """Dotted module name -> file, for every module of the two packages."""
    modules = {}
    for package, folder in PACKAGES.items():
        for file in folder.rglob("*.py"):
            parts = [package, *file.relative_to(folder).with_suffix("").parts]
            modules[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = file
    return modules


def imported_modules(module: str, file: Path, modules: dict[str, Path]) -> set[str]:
    """The project modules that `module` imports (a `from package import name` counts for the
    submodule `package.name` when there is one)."""
    package = module.split(".") if file.name == "__init__.py" else module.split(".")[:-1]
    found = set()
    for node in ast.walk(ast.parse(file.read_text())):
        if isinstance(node, ast.ImportFrom):
            base = ".".join(package[:len(package) - node.level + 1] + ([node.module] if node.module else [])) \
                if node.level else (node.module or "")
            for alias in node.names:
                found |= {next((c for c in (f"{base}.{alias.name}", base) if c in modules), "")}
        elif isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names if alias.name in modules}
    return found - {"", module}


def import_cycles() -> list[list[str]]:
    """The groups of modules that import each other, directly or round a loop (Tarjan's SCCs)."""
    modules = module_files()
    graph = {m: imported_modules(m, f, modules) for m, f in modules.items()}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    cycles: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while (w := stack.pop()) != v:
                group.append(w)
            if group:
                cycles.append(sorted([v, *group]))

    for module in graph:
        if module not in index:
            visit(module)
    return cycles


def folder_size(folder: Path, most: int = 3) -> tuple[int, int, list[tuple[int, str]]]:
    """Lines, files and the `most` largest classes (lines, file:name) under folder."""
    lines, files, classes = 0, 0, []
    for file in sorted(folder.rglob("*.py")):
        source = file.read_text()
        lines, files = lines + len(source.splitlines()), files + 1
        classes += [(node.end_lineno - node.lineno + 1, f"{file.relative_to(ROOT)}:{node.name}")
                    for node in ast.walk(ast.parse(source)) if isinstance(node, ast.ClassDef) and node.end_lineno]
    return lines, files, sorted(classes, reverse=True)[:most]


def main(argv: list[str]) -> int:
    for name in argv or ["uvs_core/runtime", "plugins/sapien_sim"]:
        lines, files, classes = folder_size(ROOT / name)
        largest = ", ".join(f"{where} {n}" for n, where in classes)
        print(f"{name}: {lines} lines in {files} files; largest classes: {largest}")
    cycles = import_cycles()
    print(f"import cycles: {len(cycles)}")
    for group in cycles:
        print("  " + " <-> ".join(group))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
