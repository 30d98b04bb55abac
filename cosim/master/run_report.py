"""``report.html`` of a run: one page from what the run wrote to its folder.

Read from the folder only (``summary.json``, the ``*.png`` plots, ``scenario.toml``, an
``animation.mp4``/``.gif`` when `rss6 animate` made one), so it can be written again at any
time: by the run itself, and by `rss6 animate` once the animation exists. A failed or
interrupted run says so in the page's first line.
"""
from __future__ import annotations

import json
from pathlib import Path

from cosim.master.html_page import Page

REPORT_NAME = "report.html"
ANIMATION_NAMES = ("animation.mp4", "animation.gif")
TIMING_KEYS = (("stop_time_s", "simulated time [s]"), ("ticks", "base steps"),
               ("wall_time_s", "wall time [s]"), ("realtime_factor", "real-time factor"),
               ("master_overhead_fraction", "wall time outside doStep"),
               ("fmu_exchange_fraction", "wall time in the FMUs' get/set"),
               ("overruns", "real-time overruns"), ("max_lateness_s", "largest lateness [s]"))
# summary keys that are not figures of the run
_NOT_FIGURES = {"scenario", "description", "algorithm", "steps_s", "step_wall_time_s",
                "exchange_wall_time_s", "plots", "fmus", "overrides", "scenario_file", "checks",
                "passed", "failed_checks", "error", "component", "step", "time_s", "interrupted_at_s",
                "report",
                *(key for key, _ in TIMING_KEYS)}


CHECK_COLUMNS = ("check", "kind", "value", "limit", "unit", "verdict", "detail")


def check_rows(summary: dict) -> list[tuple]:
    """Rows (check, kind, value, limit, unit, verdict, detail) of the run's checks.

    ``summary["checks"]`` (docs/scenarios.md, "Checks") when the summary has them; otherwise
    (a summary written before checks, or a failed run's) the figures with no limit, and the
    overall ``passed`` as the last row.
    """
    if summary.get("checks"):
        return [(c.get("name"), c.get("kind"), c.get("value"), c.get("limit"), c.get("unit"),
                 c.get("passed"), c.get("detail")) for c in summary["checks"]]
    rows = [(key, "figure", value, None, None, None, None) for key, value in summary.items()
            if key not in _NOT_FIGURES and isinstance(value, (int, float, str, bool))]
    rows.append(("passed", "verdict", summary.get("passed"), None, None, summary.get("passed"),
                 None))
    return rows


def verdict_banner(summary: dict) -> tuple[str, str]:
    """(kind, text) of the page's first line: failed, interrupted, passed, or no verdict."""
    if "error" in summary:
        where = f" at t = {summary['time_s']:.6g} s" if summary.get("time_s") is not None else ""
        return "failed", (f"This run FAILED{where} ({summary.get('component', '?')}): "
                          f"{summary['error']}")
    if summary.get("interrupted_at_s") is not None:
        return "interrupted", (f"This run was INTERRUPTED at t = {summary['interrupted_at_s']:.6g} s "
                               f"of {summary.get('stop_time_s', '?')} s: the results stop there "
                               "and the verdict is failed")
    if summary.get("passed") is True:
        return "passed", "Passed: every check below holds"
    if summary.get("passed") is False:
        failed = summary.get("failed_checks") or [
            row[0] for row in check_rows(summary) if row[5] is False and row[0] != "passed"]
        named = f" the check(s) {', '.join(failed)}" if failed else ""
        return "failed", f"FAILED{named}"
    return "notice", "No verdict: the scenario has no pass figures"


def animation_path(out_dir: Path) -> Path | None:
    """The run's animation in `out_dir`, if `rss6 animate` made one there."""
    return next((out_dir / n for n in ANIMATION_NAMES if (out_dir / n).is_file()), None)


def write_run_report(out_dir: Path) -> Path:
    """Write ``out_dir/report.html`` from the run's files there; return its path."""
    out_dir = Path(out_dir)
    summary = json.loads((out_dir / "summary.json").read_text())
    page = Page(f"rss6 run: {summary.get('scenario', out_dir.name)}", summary.get("description"))
    page.banner(*verdict_banner(summary))
    page.heading("Checks")
    page.table(CHECK_COLUMNS, check_rows(summary), table_id="checks", verdict_column=5)
    animation = animation_path(out_dir)
    page.heading("Animation")
    if animation is not None:
        page.video(animation, "the robot from the recorded truth: applied load, estimated "
                              "wrench, contact and mode (rss6 animate)")
    else:
        page.paragraph(f"No animation yet: `rss6 animate {out_dir}` makes one and adds it here.")
    plots = sorted(out_dir.glob("*.png"))
    if plots:
        page.heading("Plots")
        for plot in plots:
            page.image(plot, plot.stem)
    page.heading("Timing")
    page.table(("figure", "value"), [(label, summary[key]) for key, label in TIMING_KEYS
                                     if key in summary])
    for key, label in (("step_wall_time_s", "doStep"), ("exchange_wall_time_s", "get/set")):
        if summary.get(key):
            page.table(("component", f"wall time in {label} [s]"), sorted(summary[key].items()))
    if summary.get("fmus"):
        page.heading("FMUs")
        page.table(("component", "FMU", "model", "GUID", "FMI", "model version", "generated by",
                    "generated at"),
                   [(name, fmu["path"], fmu["model_name"], fmu["guid"], fmu["fmi_version"],
                     fmu["model_version"], fmu["generation_tool"], fmu["generation_date"])
                    for name, fmu in summary["fmus"].items()], table_id="fmus")
    scenario = out_dir / "scenario.toml"
    if scenario.is_file():
        page.heading("Scenario as run")
        page.code(scenario.read_text(), summary.get("scenario_file"))
    page.details("summary.json", json.dumps(summary, indent=2))
    return page.write(out_dir / REPORT_NAME)
