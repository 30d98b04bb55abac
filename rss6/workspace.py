"""`rss6 workspace`: check the design cylinder; writes workspace.png and workspace.json.

The check itself is :mod:`cosim.analysis.workspace`.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from cosim.analysis.workspace import check_cylinder, plot_report
from models.params import load_robot


def configure(parser: argparse.ArgumentParser) -> None:
    parser.description = ("Check that the design cylinder is reachable within "
                          "joint limits; writes DIR/workspace.png and DIR/workspace.json.")
    parser.add_argument("--robot", type=Path, help="parameter file (default models/robot.toml)")
    parser.add_argument("--out", type=Path, default=Path("out/workspace"), metavar="DIR")
    parser.add_argument("--json", type=Path, metavar="FILE",
                        help="also write the figures here (default DIR/workspace.json)")


def run(args: argparse.Namespace) -> int:
    report = check_cylinder(load_robot(args.robot))
    summary = report.summary()
    json_path = args.json or args.out / "workspace.json"
    json_path.parent.mkdir(parents=True, exist_ok=True)
    json_path.write_text(json.dumps(summary, indent=2) + "\n")
    plot_report(report, args.out / "workspace.png")
    print(f"cylinder_reachable {summary['cylinder_reachable']}  max_cond_Gu "
          f"{summary['max_cond_Gu']:.3f}  gci {summary['gci']:.3f}  "
          f"({summary['n_points']} poses, {summary['n_infeasible']} infeasible)")
    for failure in report.failures[:5]:
        print("  infeasible:", failure)
    print(f"wrote {json_path} and {args.out / 'workspace.png'}")
    return 0 if report.cylinder_reachable else 1
