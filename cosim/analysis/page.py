"""``report.html`` of ``rss6 analyse``: the Markdown report on one page with its figures
(Bode, root locus, steps, stability maps) inline and ``analysis.json`` folded below."""
from __future__ import annotations

import json
from pathlib import Path

from cosim.master.html_page import Page

REPORT_NAME = "report.html"


def write_analysis_page(out_dir: Path) -> Path:
    """Write ``out_dir/report.html`` from ``report.md`` and ``analysis.json`` there."""
    out_dir = Path(out_dir)
    figures = json.loads((out_dir / "analysis.json").read_text())
    markdown = (out_dir / "report.md").read_text()
    title, _, body = markdown.partition("\n")
    page = Page(title.lstrip("# ").strip(), "python-control models of the servo and "
                                            "impedance loops, checked against simulation")
    agreement = figures["sim_agreement"]["passed"]
    servo_ok = figures["servo"]["critically_damped"]
    impedance_ok = figures["impedance"]["critically_damped"]
    verdict = (f"agreement with simulation: {'passed' if agreement else 'FAILED'}; servo loop "
               f"critically damped: {'yes' if servo_ok else 'no'}; impedance modes critically "
               f"damped: {'yes' if impedance_ok else 'no'}")
    page.banner("passed" if agreement and servo_ok and impedance_ok else "failed", verdict)
    page.markdown(body, out_dir)
    page.details("analysis.json", json.dumps(figures, indent=2))
    return page.write(out_dir / REPORT_NAME)
