"""The docs' generated pages are what their scripts make from the committed files: the results
pages from benchmarks/results/*.json, the options reference from schemas/. A results file rerun
or a plugin option added without regenerating the page fails here."""

import json
import re
import shutil
import subprocess
import sys

from checkout import ROOT, load_script


def run_check(script):
    return subprocess.run([sys.executable, str(ROOT / script), "--check"], cwd=ROOT, capture_output=True, text=True)


def test_committed_results_pages_are_what_the_script_makes():
    result = run_check("benchmarks/results_pages.py")
    assert result.returncode == 0, result.stderr


def test_committed_options_reference_is_what_the_script_makes():
    result = run_check("scripts/options_reference.py")
    assert result.returncode == 0, result.stderr


def test_a_changed_results_file_makes_the_committed_page_stale(tmp_path, monkeypatch):
    pages = load_script(ROOT / "benchmarks" / "results_pages.py")
    results = tmp_path / "results"
    shutil.copytree(ROOT / "benchmarks" / "results", results)
    monkeypatch.setattr(pages, "RESULTS_DIR", results)
    monkeypatch.setattr(pages, "PAGES_DIR", tmp_path / "pages")
    assert pages.main.__module__  # loaded
    monkeypatch.setattr(sys, "argv", ["results_pages.py"])
    assert pages.main() == 0
    monkeypatch.setattr(sys, "argv", ["results_pages.py", "--check"])
    assert pages.main() == 0

    record = json.loads((results / "serial.json").read_text())
    record["commit"], record["date"] = "0123abc", "2031-01-02 03:04:05 UTC"
    record["results"]["wire_ms"] = 12.3456789
    (results / "serial.json").write_text(json.dumps(record))
    assert pages.main() == 1
    page = pages.render_pages()[tmp_path / "pages" / "benchmarks.md"]
    serial = page[page.index("## serial"):]
    assert "- commit: 0123abc" in serial and "- date: 2031-01-02 03:04:05 UTC" in serial
    assert "- wire_ms: 12.35" in serial  # rounded to 4 significant digits


def test_every_results_file_is_on_the_index_with_its_provenance():
    index = (ROOT / "docs" / "results" / "index.md").read_text()
    for path in sorted((ROOT / "benchmarks" / "results").glob("*.json")):
        record = json.loads(path.read_text())
        row = next(line for line in index.splitlines() if line.startswith(f"| [{path.stem}]("))
        assert record["date"] in row and record["commit"] in row, row


def test_the_options_reference_has_every_plugin_and_option_of_the_schema():
    schema = json.loads((ROOT / "schemas" / "pipeline.schema.json").read_text())
    page = (ROOT / "docs" / "reference" / "options.md").read_text()
    for name, definition in schema["$defs"].items():
        assert re.search(rf"^#+ .*{re.escape(name.partition('_')[2] or name)}", page, re.M), name
        for option in definition.get("properties", {}):
            assert f"| `{option}` |" in page, (name, option)


# A commit hash in prose is history: it goes to CHANGELOG.md and git, never into the README or a
# page describing the project as it is. Generated pages show the commit each results file names.
COMMIT = re.compile(r"\b(?=[0-9a-f]*[a-f])(?=[0-9a-f]*[0-9])[0-9a-f]{7,12}\b")
# Pages other branches are rewriting at the time of writing; checked once their edits are merged.
NOT_YET_CHECKED: set[str] = set()


def test_readme_and_docs_name_no_commit():
    pages = [ROOT / "README.md"] + [path for path in (ROOT / "docs").rglob("*.md")
                                    if path.parent.name != "results" and path.name not in NOT_YET_CHECKED]
    found = [f"{path.relative_to(ROOT)}:{number}: {match.group(0)}"
             for path in pages for number, line in enumerate(path.read_text().splitlines(), 1)
             for match in COMMIT.finditer(line)]
    assert not found, "\n".join(found)


def test_a_suites_figure_drawn_from_another_record_makes_the_check_fail(tmp_path, monkeypatch):
    pages = load_script(ROOT / "benchmarks" / "results_pages.py")
    results = tmp_path / "results"
    results.mkdir()
    for name in ("eye_to_hand", "canonical"):
        shutil.copy(ROOT / "benchmarks" / "results" / f"{name}.json", results)
    monkeypatch.setattr(pages, "RESULTS_DIR", results)
    monkeypatch.setattr(pages, "PAGES_DIR", tmp_path / "pages")
    monkeypatch.setattr(sys, "argv", ["results_pages.py"])
    assert pages.main() == 0
    monkeypatch.setattr(sys, "argv", ["results_pages.py", "--check"])
    assert pages.main() == 0
    figures = tmp_path / "pages" / "figures"
    shutil.copy(figures / "canonical.png", figures / "eye_to_hand.png")  # a figure of other tables
    assert pages.main() == 1
