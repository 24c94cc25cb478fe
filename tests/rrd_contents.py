"""Read an .rrd file back for the tests: per entity, its rows as (time on a timeline, data)."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

CONTROL_COLUMNS = {"rerun.controls.RowId"}
TIMELINES = {"t", "step", "frame", "log_time", "log_tick"}


def entity_rows(path: Path, timeline: str = "t") -> dict[str, list[tuple[int | None, dict]]]:
    """{entity path: [(time on `timeline` in its native unit (ns for t), {component: value})]},
    each entity's rows sorted by time; static rows have time None and come first."""
    from rerun.chunk import RrdReader
    rows: dict[str, list[tuple[int | None, dict]]] = defaultdict(list)
    for chunk in RrdReader(str(path)).stream().to_chunks():
        batch = chunk.to_record_batch()
        names = batch.schema.names
        times = batch.column(timeline).cast("int64").to_pylist() if timeline in names else [None] * batch.num_rows
        data = {name: batch.column(name).to_pylist() for name in names if name not in CONTROL_COLUMNS | TIMELINES}
        for i, time in enumerate(times):
            rows[chunk.entity_path].append((time, {name: values[i] for name, values in data.items()}))
    for entries in rows.values():
        entries.sort(key=lambda row: (row[0] is not None, row[0] or 0))
    return dict(rows)
