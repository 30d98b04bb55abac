"""`rss6 run SCENARIO [--out DIR] [--swap ROLE=PATH.fmu] [--set NAME=VALUE] [--robot FILE]
[--nominal FILE]`."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cosim.master.errors import ScenarioError
from cosim.master.paths import resolve_scenario


def _pairs(values: list[str], option: str) -> dict[str, str]:
    pairs = {}
    for item in values:
        name, eq, value = item.partition("=")
        if not eq or not name:
            raise ScenarioError(f"{option} {item!r}: expected NAME=VALUE")
        pairs[name] = value
    return pairs


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", help="scenario name (see `rss6 scenarios`) or TOML path")
    parser.add_argument("--out", type=Path, default=None, metavar="DIR",
                        help="output folder (default out/<scenario>)")
    parser.add_argument("--swap", action="append", default=[], metavar="ROLE=PATH.fmu",
                        help="replace a component's FMU (checked against its role's contract)")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="set component.parameter (or scenario.stop_time_s)")
    parser.add_argument("--robot", type=Path, metavar="FILE",
                        help="the robot of the plant and the controller together: a robot file "
                             "(every robot.toml key) or an overlay of some keys over "
                             "models/robot.toml; --set robot.KEY=VALUE changes the plant's alone")
    parser.add_argument("--nominal", type=Path, metavar="FILE",
                        help="the controller's nominal model, if not the plant's robot: a robot "
                             "file or an overlay over the run's robot; --set nominal.KEY=VALUE "
                             "changes one key")
    parser.add_argument("--hardware", metavar="PATH",
                        help="the bus in serial mode on PATH with the plant behind it: real "
                             "servos (no loads applied), or, if nothing is at PATH, a lock-step "
                             "`rss6 virtual-robot` the run starts there with the scenario's loads")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--check", action="store_true",
                        help="exit with status 1 when the verdict fails (a failed check)")
    parser.add_argument("--write-reference", type=float, default=None, metavar="INTERVAL_S",
                        help="also write the results, decimated to INTERVAL_S, as the "
                             "scenario's committed reference (scenarios/references/NAME.csv)")


def run(args: argparse.Namespace) -> int:
    from cosim.master.runner import run_scenario
    from cosim.master.verdict import describe_failed
    from cosim.robots import robot_setup, split_robot_sets

    path = resolve_scenario(args.scenario)
    out = args.out if args.out is not None else Path("out") / path.stem
    swaps = {k: Path(v) for k, v in _pairs(args.swap, "--swap").items()}
    sets, truth, nominal = split_robot_sets(_pairs(args.set, "--set"))
    setup = robot_setup(args.robot, args.nominal, truth, nominal)
    summary = run_scenario(path, out, sets, swaps, progress=not args.no_progress,
                           hardware=args.hardware, setup=setup)
    for key, value in summary.items():
        if isinstance(value, (int, float, bool, str)) and key != "description":
            print(f"{key:<26} {value:.6g}" if isinstance(value, float) and not isinstance(value, bool)
                  else f"{key:<26} {value}")
    for line in describe_failed(summary.get("checks", [])):
        print(line)
    if "hardware" in summary:
        entry = summary["hardware"]
        print(f"{'hardware':<26} {entry['servo_end']} on {entry['device']}; loads "
              f"{'applied' if entry['loads_applied'] else 'NOT applied'}")
    print(f"results, summary.json and plots in {out}/")
    if "interrupted_at_s" in summary:
        print(f"rss6 run: interrupted ({summary['interrupted_by']}) at t = "
              f"{summary['interrupted_at_s']:.6g} s; what it computed is in {out}/",
              file=sys.stderr)
        return 130
    if args.write_reference is not None:
        from cosim.master.paths import REFERENCE_DIR
        from cosim.master.results import decimate, read_results, write_csv

        reference = write_csv(decimate(read_results(out / "results.npy"), args.write_reference),
                              REFERENCE_DIR / f"{path.stem}.csv", significant_digits=9)
        print(f"reference written to {reference}")
    return 1 if args.check and summary.get("passed") is False else 0
