"""`rss6 identify [--hardware PATH] [--robot FILE] [--out DIR]`: identify the robot the loop
drives, write ``identified.toml`` (an overlay of robot.toml keys the controller takes as its
nominal model: `rss6 run SCENARIO --nominal identified.toml`) and ``report.md`` with plots
(docs/identify.md)."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--hardware", metavar="PATH", default=None,
                        help="run the excitations through the bus's serial mode on PATH: real "
                             "servos, or, if nothing is at PATH, a lock-step virtual robot "
                             "(as `rss6 run --hardware`)")
    parser.add_argument("--robot", type=Path, default=None, metavar="FILE",
                        help="the simulated robot to identify (the plant's true robot; "
                             "default models/robot.toml); the controller starts from "
                             "models/robot.toml")
    parser.add_argument("--out", type=Path, default=Path("out") / "identify", metavar="DIR",
                        help="output folder: identified.toml, report.md, PNG plots")
    parser.add_argument("--waypoints", type=int, default=40, metavar="N",
                        help="waypoints of the excitation (0.5 s each; default 40)")
    parser.add_argument("--seed", type=int, default=1, help="seed of the excitation design")


def run(args: argparse.Namespace) -> int:
    if args.robot is not None and not args.robot.is_file():
        print(f"rss6 identify: --robot {args.robot}: no such file", file=sys.stderr)
        return 2
    if args.waypoints < 8:
        print(f"rss6 identify: --waypoints {args.waypoints}: at least 8", file=sys.stderr)
        return 2
    from cosim.identify.report import identify
    from cosim.master.errors import CosimError

    try:
        summary = identify(args.out, args.robot.resolve() if args.robot else None,
                           args.waypoints, args.seed, args.hardware)
    except (ValueError, CosimError) as error:
        print(f"rss6 identify: {error}", file=sys.stderr)
        return 1
    for key, value in summary.items():
        print(f"{key:<32} {value:.6g}" if isinstance(value, float) else f"{key:<32} {value}")
    print(f"identified.toml, report.md and plots in {args.out}/")
    return 0 if summary["consistent"] else 1
