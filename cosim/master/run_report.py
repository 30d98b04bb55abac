"""``report.html`` of a run: one page from what the run wrote to its folder.

Read from the folder only (``summary.json``, the ``*.png`` plots, ``scenario.toml``, an
``animation.mp4``/``.gif`` when `rss6 animate` made one), so it can be written again at any
time: by the run itself, and by `rss6 animate` once the animation exists. A failed or
interrupted run says so in the page's first line.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from cosim.master.html_page import Page
from cosim.master.results import read_results

REPORT_NAME = "report.html"
VIEWER_SCRIPT = Path(__file__).with_name("signal_viewer.js")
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


MAX_POINTS = 1500          # per signal in the page's viewer (the PNG plots have every sample)
SHOWN_FIRST = ("plant.pose[1]", "plant.pose[2]", "plant.true_wrench[1]",
               "plant.true_wrench[2]", "plant.true_wrench[3]", "controller.wrench_est[1]",
               "controller.wrench_est[2]", "controller.wrench_est[3]")


def signal_units(summary: dict) -> dict[str, str]:
    """Unit per ``component.variable`` from the model descriptions of the run's FMUs."""
    from fmpy import read_model_description

    units = {}
    for component, fmu in summary.get("fmus", {}).items():
        if not Path(fmu["path"]).is_file():
            continue
        for variable in read_model_description(fmu["path"], validate=False).modelVariables:
            unit = variable.unit or (variable.declaredType.unit if variable.declaredType else None)
            if unit:
                units[f"{component}.{variable.name}"] = unit
    return units


def signal_data(results: np.ndarray, units: dict[str, str], animation: dict | None) -> dict:
    """The viewer's data: at most `MAX_POINTS` rows of every recorded signal, their units,
    the signals shown first, and the animation's start and speed (to follow its time)."""
    step = max(1, math.ceil(len(results) / MAX_POINTS))
    rows = results[::step]

    def finite(values):
        return [float(v) if math.isfinite(v) else None for v in values.astype(float)]

    names = [n for n in results.dtype.names if n != "time"]
    shown = [n for n in SHOWN_FIRST if n in names] or names[:3]
    return {"time": finite(rows["time"]),
            "signals": [{"name": n, "unit": units.get(n), "values": finite(rows[n])}
                        for n in names],
            "shown": shown,
            "animation": None if animation is None else {"start_s": animation["start_s"],
                                                         "speed": animation["speed"]}}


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
    if (out_dir / "results.npy").is_file():
        made = out_dir / "animation.json"
        page.heading("Signals")
        page.paragraph("Every recorded signal: tick one to plot it (one panel per unit), hover "
                       "for values, click to move the animation there.")
        page.raw('<div id="signal-picker" class="picker"></div>'
                 '<div id="signal-readout" class="readout"></div><div id="signal-panels"></div>')
        page.data("signal-data", signal_data(
            read_results(out_dir / "results.npy"), signal_units(summary),
            json.loads(made.read_text()) if animation is not None and made.is_file() else None))
        page.script(VIEWER_SCRIPT.read_text())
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
