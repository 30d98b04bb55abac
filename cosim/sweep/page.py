"""``report.html`` of a study: the verdict, the figures' statistics, the agreement with the
analysis's prediction, the failed runs, every run's row, the plots and the study file."""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

from cosim.master.html_page import Page

from .report import PERCENTILES
from .study import Study
from .table import table_columns

REPORT_NAME = "report.html"
STATISTICS = ("count", "non_finite", "mean", "std", "min",
              *(f"p{p}" for p in PERCENTILES), "max")


def write_sweep_page(study: Study, report: Mapping[str, Any], records: list[Mapping[str, Any]],
                     plots: list[Path], out_dir: Path, wall_s: float | None = None) -> Path:
    """Write ``out_dir/report.html`` for `study` from its `report` (cosim.sweep.report), run
    `records` and `plots`; return its path."""
    page = Page(f"rss6 sweep: {study.name}",
                f"{report['runs']} runs of {study.scenario}"
                + (f" ({wall_s:.1f} s of execution this session)" if wall_s is not None else ""))
    failed = report["failed"]
    if failed:
        page.banner("failed", f"{len(failed)} of {report['runs']} runs FAILED (listed below); "
                              "the same command again retries them")
    else:
        page.banner("passed", f"all {report['runs']} runs succeeded")
    page.heading("Figures")
    page.table(("figure", *STATISTICS),
               [(name, *(stats.get(key) for key in STATISTICS))
                for name, stats in report["figures"].items()], table_id="figures")
    if report.get("agreement"):
        page.heading("Agreement with the prediction")
        page.table(("outcome", f"share agreeing with {study.prediction}", "points"),
                   [(outcome, a["share"], a["count"]) for outcome, a in report["agreement"].items()],
                   table_id="agreement")
    if failed:
        page.heading("Failed runs")
        page.table(("run", "error"), [(f["run_id"], f["error"]) for f in failed],
                   table_id="failed")
    if plots:
        page.heading("Plots")
        for plot in plots:
            page.image(plot, plot.stem)
    page.heading("Runs")
    columns = table_columns(study)
    page.table(columns, [[record.get(c) for c in columns]
                         for record in sorted(records, key=lambda r: r["run_id"])],
               table_id="runs")
    if study.source is not None and Path(study.source).is_file():
        page.heading("Study as run")
        page.code(Path(study.source).read_text(), str(study.source))
    return page.write(Path(out_dir) / REPORT_NAME)
