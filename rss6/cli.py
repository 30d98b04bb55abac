"""The `rss6` command: one subcommand per job, each implemented in the package that owns it.

A subcommand module exposes ``configure(parser)`` and ``run(args) -> int``; it is imported
only when its command runs, so ``rss6 --help`` stays instant.
"""
from __future__ import annotations

import argparse
import importlib
import sys

# name -> (module, one line saying what the command produces)
COMMANDS: dict[str, tuple[str, str]] = {
    "bench": ("rss6.bench", "benchmarks: print figures and write --json (core, ...)"),
    "sweep": ("rss6.sweep", "parameter sweeps and Monte-Carlo studies on Dask: results.csv, report.json, plots, report.html"),
    "workspace": ("rss6.workspace", "check the design cylinder: writes workspace.png and workspace.json"),
    "draw": ("rss6.draw", "draw the robot at a pose: writes a PNG"),
    "run": ("rss6.run", "run a scenario: DIR/summary.json, results.csv/.npy, PNG plots, report.html"),
    "animate": ("rss6.animate", "animate a run from its recorded truth: RESULT_DIR/animation.mp4 (or .gif), into its report.html"),
    "identify": ("rss6.identify", "identify the robot through the loop: identified.toml (an overlay for rss6 run --nominal), report.md with the fit, its condition number, validation residuals, plots"),
    "compare": ("rss6.compare", "compare a result with a reference, per-signal tolerances"),
    "scenarios": ("rss6.scenarios", "list the committed scenarios, one line each"),
    "analyse": ("rss6.analyse", "stability of the servo and impedance loops: report.md, report.html, analysis.json, PNG figures"),
    "hosts": ("rss6.hosts", "run every FMU in fmus/build/ in fmusim, FMUComplianceChecker and fmpy at 1 and 2 ms: a pass/fail table (--out FILE writes it)"),
    "servo-emulator": ("rss6.servo_emulator", "emulate six MX-64 servos (Protocol 1.0) on a pseudo-terminal; prints its path"),
    "virtual-robot": ("rss6.virtual_robot", "six MX-64T servos on a pseudo-terminal moved by a plant FMU (lock-step or real time); prints its path"),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rss6",
        description="Co-simulation workbench for sensorless full-body compliance of a 6-RSS robot.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, (module_name, summary) in COMMANDS.items():
        command_parser = sub.add_parser(name, help=summary, description=summary)
        command_parser.set_defaults(_module=module_name)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    # Parse the command name first, then let its module add its own options.
    known, _ = parser.parse_known_args(argv[:1] or ["--help"])
    module = importlib.import_module(known._module)
    command_parser = parser._subparsers._group_actions[0].choices[known.command]
    module.configure(command_parser)
    args = parser.parse_args(argv)
    return int(module.run(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
