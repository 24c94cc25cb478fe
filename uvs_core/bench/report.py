"""The report of a results file: a markdown table per scenario, a CSV with the same numbers, and
plots (success per variant, CDF of the time to converge, J_hat error along the path).

Ratios to the baseline variant are paired: over the seeds where both the variant and the
baseline succeeded, median(time of the variant) / median(time of the baseline)."""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..errors import ExitCode
from .provenance import describe as describe_provenance
from .results import latest_by_key, read_results
from .trials import PATH_FRACTIONS

# excursion.py's metrics, a median each over a variant's finished trials
EXCURSIONS = ("feature_excursion_px", "camera_translation_excursion_m", "camera_rotation_excursion_deg",
              "joint_limit_margin_rad")

COLUMNS = ("variant", "trials", "failed", "success_pct", "time_median_s", "time_p90_s", "ratio_to_baseline",
           "true_error_median_px", "reprobes_median", "J_hat_error_median", "J_hat_error_max", "compute_ms_median",
           "converged", "ended_clean", "record_lines_lost", "velocity_excess", "acceleration_excess", "position_excess",
           *(f"{name}_median" for name in EXCURSIONS))
HEADER = ("| variant | trials | success | median time s | p90 time s | ratio to baseline | median true error px "
          "| median re-probes | median ‖Ĵ−J‖/‖J‖ | max ‖Ĵ−J‖/‖J‖ | est+ctrl ms/step |")


def report_dir(results: Path) -> Path:
    return Path(results).parent / f"{Path(results).stem}-report"


def summarize(rows: list[dict], baseline: str | None = None) -> dict[str, list[dict]]:
    """Per scenario, one dict per variant with the COLUMNS (in first-seen order)."""
    rows = list(latest_by_key(rows).values())
    baseline = baseline or next((r.get("baseline") for r in rows if r.get("baseline")), None)
    tables: dict[str, list[dict]] = {}
    for scenario in dict.fromkeys(r["scenario"] for r in rows):
        mine = [r for r in rows if r["scenario"] == scenario]
        base_times = {r["seed"]: r["time_to_converge_s"] for r in mine if r["variant"] == baseline and r.get("success")}
        table = []
        for variant in dict.fromkeys(r["variant"] for r in mine):
            table.append(_variant_row(variant, [r for r in mine if r["variant"] == variant], base_times))
        tables[scenario] = table
    return tables


def _variant_row(variant: str, rows: list[dict], base_times: dict) -> dict:
    ok = [r for r in rows if r.get("status") == "ok"]
    won = [r for r in ok if r.get("success")]
    times = [r["time_to_converge_s"] for r in won]
    paired = [(r["time_to_converge_s"], base_times[r["seed"]]) for r in won if r["seed"] in base_times]
    return {
        "variant": variant, "trials": len(rows), "failed": len(rows) - len(ok),
        "success_pct": 100.0 * len(won) / len(rows),  # summarize() passes a variant's rows: never none
        "time_median_s": _median(times), "time_p90_s": _quantile(times, 0.9),
        "ratio_to_baseline": _ratio(_median([a for a, _ in paired]), _median([b for _, b in paired])),
        "true_error_median_px": _median([r["final_true_error_px"] for r in won]),
        "reprobes_median": _median([r["reprobes"] for r in ok]),
        "J_hat_error_median": _median([r["J_hat_error_median"] for r in ok]),
        "J_hat_error_max": max((r["J_hat_error_max"] for r in ok if r.get("J_hat_error_max") is not None),
                               default=None),
        "compute_ms_median": _median([r["compute_ms"] for r in ok]),
        "converged": sum(bool(r.get("converged")) for r in ok),
        "ended_clean": sum(bool(r.get("ended_clean")) for r in ok),
        "record_lines_lost": sum(r.get("record_lines_lost") or 0 for r in ok),
        **{name: _largest(r.get(name) for r in ok) for name in EXCESSES},
        **{f"{name}_median": _median(r.get(name) for r in ok) for name in EXCURSIONS},
    }


EXCESSES = ("velocity_excess", "acceleration_excess", "position_excess")
SAFETY_HEADER = ("| variant | trials | converged | ended clean, arm stopped | record lines lost | max velocity excess "
                 "rad/s | max acceleration excess rad/s per step | max position excess rad |")


def _largest(values) -> float | None:
    values = _clean(values)
    return max(values) if values else None


def _clean(values) -> list[float]:
    return [float(v) for v in values if v is not None and np.isfinite(v)]


def _ratio(a: float | None, b: float | None) -> float | None:
    return a / b if a is not None and b is not None else None


def _median(values) -> float | None:
    values = _clean(values)
    return float(np.median(values)) if values else None


def _quantile(values, q: float) -> float | None:
    values = _clean(values)
    return float(np.quantile(values, q)) if values else None


def significant(value, digits: int):
    """`value` rounded to `digits` significant digits (None, ints, 0 and non-finite as they are)."""
    if not isinstance(value, float) or value == 0 or not math.isfinite(value):
        return value
    return round(value, digits - 1 - math.floor(math.log10(abs(value))))


MD_DIGITS, CSV_DIGITS = 3, 4  # significant digits in report.md and report.csv


def _fmt(value, suffix: str = "") -> str:
    if value is None:
        return "-"
    return f"{significant(float(value), MD_DIGITS):g}{suffix}"


def markdown(tables: dict[str, list[dict]], provenance: Sequence[tuple[str, str]] = ()) -> str:
    parts = [f"- {what}: {value}" for what, value in provenance] + ([""] if provenance else [])
    for scenario, table in tables.items():
        parts += [f"### scenario `{scenario}`", "", HEADER, "|" + "|".join(["---"] * (HEADER.count("|") - 1)) + "|"]
        for row in table:
            failed = f" ({row['failed']} crashed)" if row["failed"] else ""
            parts.append(
                f"| {row['variant']} | {row['trials']}{failed} | {_fmt(row['success_pct'], ' %')} | "
                f"{_fmt(row['time_median_s'])} | {_fmt(row['time_p90_s'])} | {_fmt(row['ratio_to_baseline'])} | "
                f"{_fmt(row['true_error_median_px'])} | {_fmt(row['reprobes_median'])} | "
                f"{_fmt(row['J_hat_error_median'])} | {_fmt(row['J_hat_error_max'])} | "
                f"{_fmt(row['compute_ms_median'])} |")
        parts += ["", SAFETY_HEADER, "|" + "|".join(["---"] * (SAFETY_HEADER.count("|") - 1)) + "|"]
        for row in table:
            parts.append(f"| {row['variant']} | {row['trials']} | {row['converged']} | {row['ended_clean']} | "
                         f"{row['record_lines_lost']} | " + " | ".join(_fmt(row[name]) for name in EXCESSES) + " |")
        parts.append("")
    return "\n".join(parts)


def write_csv(target: Path, tables: dict[str, list[dict]], provenance: Sequence[tuple[str, str]] = ()) -> None:
    """The tables' numbers to CSV_DIGITS significant digits, after `# what: value` provenance lines
    (pandas: read_csv(path, comment="#"))."""
    with open(target, "w", newline="") as handle:
        handle.writelines(f"# {what}: {value}\n" for what, value in provenance)
        writer = csv.DictWriter(handle, fieldnames=("scenario", *COLUMNS))
        writer.writeheader()
        for scenario, table in tables.items():
            for row in table:
                writer.writerow({"scenario": scenario, **{k: significant(v, CSV_DIGITS) for k, v in row.items()}})


def exit_status(rows: list[dict]) -> int:
    """`uvs bench`'s exit status from the rows of its suite: 1 while any trial crashed (a failed
    row), else 0; the same whether this run ran the trials or found them in the results file."""
    failed = any(row.get("status") != "ok" for row in latest_by_key(rows).values())
    return ExitCode.NOT_CONVERGED if failed else ExitCode.OK


def write_report(results: Path, baseline: str | None = None, keep=None) -> str:
    """Write <results>-report/{report.md, report.csv, *.png}; return the markdown. `keep`
    (row -> bool) selects the rows (default: the latest row of every trial in the file)."""
    results = Path(results)
    rows = list(latest_by_key(read_results(results)).values())
    rows = [row for row in rows if keep is None or keep(row)]
    if not rows:
        return f"{results}: no results yet"
    note = _mixed_code_note(rows)
    tables = summarize(rows, baseline)
    provenance = [("results", str(results)), *describe_provenance(rows)]
    out = report_dir(results)
    out.mkdir(parents=True, exist_ok=True)
    text = markdown(tables, provenance)
    (out / "report.md").write_text(text)
    write_csv(out / "report.csv", tables, provenance)
    plots = [plot_summary(tables, out / "summary.png", provenance), *plot_report(rows, out, provenance)]
    files = [out / "report.md", out / "report.csv", *plots]
    return note + text + "\nreport files: " + ", ".join(str(p) for p in files)


def _mixed_code_note(rows: list[dict]) -> str:
    """A warning when rows of one variant in one scenario come from more than one version of
    the code (a file that several suite runs with edits in between appended to). Variants that
    run other plugins have other code digests: that is no mix."""
    codes: dict[tuple[str, str], set[str]] = {}
    for row in rows:
        if row.get("code"):
            codes.setdefault((row["variant"], row["scenario"]), set()).add(str(row["code"]))
    mixed = {pair: sorted(found) for pair, found in codes.items() if len(found) > 1}
    if not mixed:
        return ""
    listed = "; ".join(f"{variant} in {scenario}: {', '.join(found)}" for (variant, scenario), found in mixed.items())
    count = len({code for found in mixed.values() for code in found})
    return (f"note: rows of the same variant come from {count} versions of the code ({listed}); "
            "rerun the suite to bring every trial to the current one\n\n")


def cdf_points(times, trials: int, until: float) -> tuple[np.ndarray, np.ndarray]:
    """The steps of the fraction of `trials` converged by time t: from (0, 0) (none has converged
    at t = 0), up by 1 / trials at each time, flat to `until`."""
    times = np.sort(_clean(times))
    x = np.concatenate([[0.0], times, [max(until, times[-1] if times.size else 0.0)]])
    y = np.concatenate([[0.0], np.arange(1, times.size + 1), [times.size]]) / max(trials, 1)
    return x, y


# mathtext: a plain "_F" would print as it is
J_ERROR_LABEL = r"$\|\hat{J} - J\|_F\ /\ \|J\|_F$"


def _lay_out_with_footer(figure, provenance: Sequence[tuple[str, str]]) -> None:
    """The provenance (but the results file's path) in small print under the plots, then the layout."""
    footer = "   ".join(f"{what}: {value}" for what, value in provenance if what != "results")
    if footer:
        figure.text(0.005, 0.005, footer, fontsize=7, color="0.35", ha="left", va="bottom", wrap=True)
    figure.tight_layout(rect=(0, 0.04 if footer else 0, 1, 1))


def plot_report(rows: list[dict], out: Path, provenance: Sequence[tuple[str, str]] = ()) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    for scenario in dict.fromkeys(r["scenario"] for r in rows):
        mine = [r for r in rows if r["scenario"] == scenario]
        variants = list(dict.fromkeys(r["variant"] for r in mine))
        figure, (success, cdf, path) = plt.subplots(1, 3, figsize=(17, 5.2))
        rates = [100 * np.mean([bool(r.get("success")) for r in mine if r["variant"] == v]) for v in variants]
        success.bar(range(len(variants)), rates, color="tab:blue")
        success.set_xticks(range(len(variants)), variants, rotation=30, ha="right")
        success.set(ylabel="success %", ylim=(0, 105), title=f"{scenario}: success (converged, true error < tol)")
        longest = max(_clean(r.get("time_to_converge_s") for r in mine if r.get("success")), default=1.0)
        for v in variants:
            times = [r["time_to_converge_s"] for r in mine if r["variant"] == v and r.get("success")]
            cdf.step(*cdf_points(times, sum(r["variant"] == v for r in mine), longest), where="post", label=v)
            curves = np.array([r["J_hat_error_path"] for r in mine
                               if r["variant"] == v and r.get("J_hat_error_path") is not None], dtype=float)
            if curves.size:
                line, = path.plot(PATH_FRACTIONS, np.median(curves, axis=0), label=v)
                path.fill_between(PATH_FRACTIONS, np.quantile(curves, 0.1, axis=0), np.quantile(curves, 0.9, axis=0),
                                  color=line.get_color(), alpha=0.15)
        cdf.set(xlabel="simulated time to converge, s", ylabel="fraction of trials converged",
                title="CDF of the time to converge", xlim=(0, None), ylim=(0, 1.02))
        path.set(xlabel="fraction of the run's control steps", ylabel=J_ERROR_LABEL,
                 title="J_hat error along the path (median, 10-90 %)", yscale="log")
        for axis in (cdf, path):
            if axis.lines:
                axis.legend(fontsize=8)
            axis.grid(alpha=0.3)
        _lay_out_with_footer(figure, provenance)
        target = out / f"{scenario}.png"
        figure.savefig(target, dpi=110, metadata={"Description": "; ".join(f"{w}: {v}" for w, v in provenance)})
        plt.close(figure)
        written.append(target)
    return written


def plot_summary(tables: dict[str, list[dict]], target: Path, provenance: Sequence[tuple[str, str]] = ()) -> Path:
    """One figure of a report's tables: each scenario's success % and median time to converge,
    a bar per variant (the p90 as a whisker). Drawn from the tables alone, so a published results
    file (benchmarks/results/*.json) gives the same figure as the run's rows."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenarios = list(tables)
    variants = list(dict.fromkeys(row["variant"] for rows in tables.values() for row in rows))
    width = 0.8 / max(1, len(variants))
    bars = len(scenarios) * len(variants)
    figure, (success, time) = plt.subplots(2, 1, figsize=(min(16.0, max(8.0, 0.1 * bars + 3)), 7), sharex=True)
    for k, variant in enumerate(variants):
        rows = [next((r for r in tables[s] if r["variant"] == variant), None) for s in scenarios]
        x = np.arange(len(scenarios)) + (k - (len(variants) - 1) / 2) * width
        rates = [np.nan if r is None else r.get("success_pct", np.nan) for r in rows]
        medians = np.array([np.nan if r is None or r.get("time_median_s") is None else r["time_median_s"]
                            for r in rows], dtype=float)
        p90 = np.array([np.nan if r is None or r.get("time_p90_s") is None else r["time_p90_s"] for r in rows],
                       dtype=float)
        success.bar(x, rates, width, label=variant)
        time.bar(x, medians, width, yerr=[np.zeros_like(medians), np.nan_to_num(p90 - medians)], capsize=2,
                 label=variant)
    success.set(ylabel="success %", ylim=(0, 105), title="success (converged, true error < tol)")
    time.set(ylabel="time to converge, s", title="median time to converge (whisker: p90), over the successes")
    time.set_xticks(range(len(scenarios)), scenarios, rotation=30, ha="right")
    for axis in (success, time):
        axis.grid(alpha=0.3, axis="y")
    success.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    _lay_out_with_footer(figure, provenance)
    target.parent.mkdir(parents=True, exist_ok=True)
    # no creation date in the file: the same tables give the same bytes on the same matplotlib
    figure.savefig(target, dpi=100, bbox_inches="tight", metadata={"Software": None, "Description": "; ".join(
        f"{w}: {v}" for w, v in provenance)})
    plt.close(figure)
    return target
