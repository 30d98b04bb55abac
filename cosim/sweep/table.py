"""The results table: one CSV row per run with its parameters, figures and status.

Columns: ``run_id, status, <parameters in file order>, <figures in file order>, error``.
Rows in design order. Floats are written with ``repr`` so they read back bit-identical;
a missing figure (a failed run) is an empty cell. Pure apart from writing the file.
"""
from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any, Iterable, Mapping

from .study import Study

TABLE_NAME = "results.csv"


def table_columns(study: Study) -> list[str]:
    """The table's column names, in order."""
    return ["run_id", "status", *(p.name for p in study.parameters), *study.figures, "error"]


def format_cell(value: Any) -> str:
    """One value as CSV text: floats round-trip, booleans ``true``/``false``, None empty."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def table_text(study: Study, records: Iterable[Mapping[str, Any]]) -> str:
    """The table as CSV text, rows sorted by run id."""
    columns = table_columns(study)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(columns)
    for record in sorted(records, key=lambda r: r["run_id"]):
        writer.writerow([format_cell(record.get(column)) for column in columns])
    return buffer.getvalue()


def write_table(path: Path, study: Study, records: Iterable[Mapping[str, Any]]) -> Path:
    """Write the table atomically (a reader never sees half a file)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_suffix(".csv.part")
    partial.write_text(table_text(study, records))
    partial.replace(path)
    return path
