"""`rss6 sweep STUDY.toml [--scheduler ADDRESS] [--workers N] [--plant NAME] [--out DIR]`.

Runs a study on Dask (a local cluster unless ``--scheduler`` names one), resuming in ``--out``
if it already holds results, then writes ``results.csv``, ``report.json``, the plots and
``report.html`` (all of them on one page).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

from cosim.master.paths import PLANT_FMUS

DEFAULT_OUT = Path("out") / "sweeps"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("study", type=Path, help="study file (e.g. studies/mismatch_wrench.toml)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="run on this Dask scheduler (tcp://host:port) instead of a local "
                             "cluster")
    parser.add_argument("--plant", choices=sorted(PLANT_FMUS),
                        help="run the study on this plant (the study's plant = ... otherwise)")
    parser.add_argument("--workers", type=int, default=2, metavar="N",
                        help="workers of the local cluster (default 2; ignored with --scheduler)")
    parser.add_argument("--out", type=Path, metavar="DIR",
                        help=f"output folder (default {DEFAULT_OUT}/<study name>); an existing "
                             "one is resumed")


def write_outputs(study, result, out_dir: Path) -> tuple[dict, list[Path], Path]:
    """``report.json``, the plots and ``report.html`` of a finished study in `out_dir`;
    returns the report, the plot paths and the page's path."""
    from cosim.sweep.page import write_sweep_page
    from cosim.sweep.plots import draw_plots
    from cosim.sweep.report import study_report

    report = study_report(study, result.records)
    (out_dir / "report.json").write_text(json.dumps(report, indent=2) + "\n")
    plots = draw_plots(study, result.records, out_dir)
    page = write_sweep_page(study, report, result.records, plots, out_dir, result.wall_s)
    return report, plots, page


def run(args: argparse.Namespace) -> int:
    from cosim.master.errors import CosimError

    from cosim.sweep.cluster import dask_client
    from cosim.sweep.runner import check_scenario_targets, run_study
    from cosim.sweep.study import SCENARIO_RUNNERS, StudyError, load_study

    try:
        study = load_study(args.study)
    except StudyError as error:
        print(f"rss6 sweep: {error}", file=sys.stderr)
        return 2
    if args.plant is not None:
        study = dataclasses.replace(study, plant=args.plant)
    if args.workers < 1:
        print(f"rss6 sweep: --workers must be at least 1, got {args.workers}", file=sys.stderr)
        return 2
    try:   # a scenario that cannot run stops the study before a cluster starts
        if study.runner in SCENARIO_RUNNERS:
            check_scenario_targets(study)
    except (StudyError, CosimError) as error:
        print(f"rss6 sweep: {error}", file=sys.stderr)
        return 2
    out_dir = args.out if args.out is not None else DEFAULT_OUT / study.name
    with dask_client(args.scheduler, args.workers) as client:
        print(f"dask dashboard: {client.dashboard_link}", flush=True)
        result = run_study(study, out_dir, client, progress=sys.stderr)
    report, plots, page = write_outputs(study, result, out_dir)
    print(f"{study.name}: {result.executed} runs executed in {result.wall_s:.1f} s, "
          f"{len(result.records) - result.executed} resumed from {out_dir}")
    for column, stats in report["figures"].items():
        shown = ", ".join(f"{k} {v:.4g}" for k, v in stats.items()
                          if k not in ("count", "non_finite"))
        print(f"  {column} ({stats['count']} finite, {stats['non_finite']} not): {shown}")
    for outcome, agreement in report.get("agreement", {}).items():
        print(f"  {outcome}: agrees with the prediction at {100 * agreement['share']:.1f} % "
              f"of {agreement['count']} points")
    print(f"wrote {result.table}, {out_dir / 'report.json'}, {page} and {len(plots)} plots")
    for failure in report["failed"]:
        print(f"  run {failure['run_id']} failed: {failure['error']}", file=sys.stderr)
    if report["failed"]:
        print(f"rss6 sweep: {len(report['failed'])} runs failed (recorded in {result.table}); "
              "run the same command again to retry them", file=sys.stderr)
        return 1
    return 0
