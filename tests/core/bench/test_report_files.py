"""The files `uvs bench report` writes carry the provenance of the rows they show: the summary
figure's PNG metadata names the results file, the suite and the commit like report.md does."""

from __future__ import annotations

from PIL import Image
from test_report import synthetic_rows

from uvs_core.bench.report import write_report
from uvs_core.bench.results import ResultsFile


def test_the_summary_figure_names_the_results_file_and_the_rows_provenance(tmp_path):
    results = tmp_path / "r.jsonl"
    for r in synthetic_rows():
        ResultsFile(results).append({**r, "provenance": {"suite_file": "suite.yaml", "suite_digest": "abc123",
                                                         "commit": "0123456789ab", "machine": "test machine"}})
    write_report(results)
    description = Image.open(tmp_path / "r-report" / "summary.png").text["Description"]
    assert description.startswith(f"results: {results}; ")
    assert "; suite: suite.yaml (sha256 abc123); " in description and "; commit: 0123456789ab; " in description
