"""A docs page of a published suite's tables (benchmarks/results/<suite>.json, written by
publish_results.py): per scenario, each variant's success, time, paired ratio to the baseline
and excursions, under the provenance. The prose around the tables lives in the page's intro file.

    .venv/bin/python benchmarks/results_page.py benchmarks/results/eye_to_hand.json \
        docs/results-eye-to-hand.md --intro benchmarks/results/eye_to_hand.intro.md

With `--beside OTHER.json` (a suite of the same scenarios, e.g. a fault suite run on another
pipeline) the page is one table instead, a row per scenario: each suite's one variant side by
side (success, median time, their ratio) and this suite's safety columns.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

COLUMNS = (("variant", "variant", "{}"), ("trials", "trials", "{}"), ("success_pct", "success %", "{:.0f}"),
           ("time_median_s", "median time s", "{:.2f}"), ("ratio_to_baseline", "paired ratio to baseline", "{:.2f}"),
           ("true_error_median_px", "median true error px", "{:.3f}"), ("reprobes_median", "re-probes", "{:.0f}"),
           ("feature_excursion_px_median", "feature excursion px", "{:.1f}"),
           ("camera_translation_excursion_m_median", "camera excursion mm", "{:.0f}", 1000.0),
           ("camera_rotation_excursion_deg_median", "camera excursion deg", "{:.1f}"),
           ("joint_limit_margin_rad_median", "joint-limit margin rad", "{:.2f}"))


def cell(row: dict, column: tuple) -> str:
    value = row.get(column[0])
    if value is None:
        return "–"
    scale = column[3] if len(column) > 3 else 1.0
    return column[2].format(value * scale if isinstance(value, float) else value)


def page(record: dict, intro: str) -> str:
    lines = [intro.rstrip(), "", f"Suite `{record['suite']}`: `{record['command']}`; {record['trials']} trials, "
             f"written {record['date']}, {record['machine']['cpus']} CPUs (the commit is in the results "
             "file). Medians over each variant's finished trials "
             "(times over its successes; the ratio over the seeds both it and the baseline solved).", ""]
    if record.get("note"):
        lines += [f"Note: {record['note']}", ""]
    # the suite's figure, drawn by benchmarks/results_pages.py (a page beside docs/results/)
    lines += [f"![{record['suite']}: success and median time per scenario and variant]"
              f"(results/figures/{record['suite']}.png)", ""]
    for scenario, table in record["tables"].items():
        lines += [f"### {scenario}", "", "| " + " | ".join(c[1] for c in COLUMNS) + " |",
                  "|" + "---|" * len(COLUMNS)]
        lines += ["| " + " | ".join(cell(row, c) for c in COLUMNS) + " |" for row in table]
        lines.append("")
    return "\n".join(lines)


SUCCESS, TIME = COLUMNS[2], COLUMNS[3]
BESIDE_SAFETY = (("reprobes_median", "re-probes", "{:.0f}"), ("ended_clean", "ended clean", "{}"),
                 ("record_lines_lost", "record lines lost", "{}"), ("velocity_excess", "velocity excess", "{:.2g}"),
                 ("acceleration_excess", "acceleration excess", "{:.2g}"),
                 ("position_excess", "position excess", "{:.2g}"))


def beside_page(record: dict, other: dict, intro: str) -> str:
    """One row per scenario of `record`: its one variant against `other`'s one variant on the
    same scenario (success, median time and the ratio of the medians), then record's safety."""
    mine, theirs = _only_variant(record), _only_variant(other)
    header = [f"{mine} success %", f"{theirs} success %", f"{mine} median time s", f"{theirs} median time s",
              "ratio of the medians"] + [f"{mine} {c[1]}" for c in BESIDE_SAFETY]
    lines = [intro.rstrip(), "", _provenance_line(record), _provenance_line(other), "",
             f"![{record['suite']}: success and median time per scenario](results/figures/{record['suite']}.png)", "",
             "| scenario | trials | " + " | ".join(header) + " |", "|" + "---|" * (len(header) + 2)]
    for scenario, table in record["tables"].items():
        row, beside = table[0], (other["tables"].get(scenario) or [{}])[0]
        a, b = row.get("time_median_s"), beside.get("time_median_s")
        cells = [cell(row, SUCCESS), cell(beside, SUCCESS), cell(row, TIME), cell(beside, TIME),
                 f"{a / b:.2f}" if a is not None and b else "–"] + [cell(row, c) for c in BESIDE_SAFETY]
        lines.append(f"| {scenario} | {row['trials']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _only_variant(record: dict) -> str:
    names = {row["variant"] for table in record["tables"].values() for row in table}
    if len(names) != 1:
        raise SystemExit(f"--beside compares suites of one variant each; {record['suite']} has {sorted(names)}")
    return names.pop()


def _provenance_line(record: dict) -> str:
    return (f"Suite `{record['suite']}`: `{record['command']}`; {record['trials']} trials, written {record['date']}, "
            f"{record['machine']['cpus']} CPUs (the commit is in the results file).")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("results", type=Path)
    parser.add_argument("page", type=Path)
    parser.add_argument("--intro", type=Path, required=True, help="markdown put above the tables")
    parser.add_argument("--beside", type=Path, help="another suite's results file: one table, scenario by scenario")
    args = parser.parse_args()
    record, intro = json.loads(args.results.read_text()), args.intro.read_text()
    if args.beside is None:
        args.page.write_text(page(record, intro))
    else:
        args.page.write_text(beside_page(record, json.loads(args.beside.read_text()), intro))
    print(f"wrote {args.page}")


if __name__ == "__main__":
    main()
